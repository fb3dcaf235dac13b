"""The sidebar panel (View3D > Sidebar > posefield): database, method, roles, targets, live, bake."""

from __future__ import annotations

import bpy

from . import live


class POSEFIELD_PT_panel(bpy.types.Panel):
    bl_label = "posefield"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "posefield"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        if obj is None or obj.type != "ARMATURE":
            layout.label(text="Select an armature", icon="ARMATURE_DATA")
            return
        settings = obj.posefield
        layout.label(text=obj.name, icon="ARMATURE_DATA")
        layout.label(text="Pose database")
        layout.prop(settings, "database", text="")
        layout.row().prop(settings, "method", expand=True)
        self.draw_roles(layout.box(), obj, settings)
        self.draw_targets(layout.box(), settings)
        row = layout.row(align=True)
        on = live.running()
        row.operator("posefield.live", text="Stop live" if on else "Live", icon="PAUSE" if on else "PLAY", depress=on)
        row.operator("posefield.bake", icon="KEYINGSET")
        if live.state["status"]:
            layout.label(text=live.state["status"], icon="ERROR")

    @staticmethod
    def draw_roles(box, obj, settings) -> None:
        header = box.row()
        icon = "TRIA_DOWN" if settings.show_roles else "TRIA_RIGHT"
        header.prop(settings, "show_roles", icon=icon, emboss=False)
        header.operator("posefield.detect_roles", text="Detect", icon="VIEWZOOM")
        if not settings.show_roles:
            return
        if not settings.roles:
            box.label(text="Detect to map bones to roles")
        for item in settings.roles:
            row = box.split(factor=0.42, align=True)
            row.label(text=item.role.replace("_", " "))
            if item.role == "spine":
                row.prop(item, "bones", text="")  # several bones: a comma-separated list
            else:
                row.prop_search(item, "bones", obj.data, "bones", text="", icon="NONE")

    @staticmethod
    def draw_targets(box, settings) -> None:
        header = box.row()
        header.label(text="Targets")
        header.operator("posefield.create_targets", text="Create", icon="EMPTY_AXIS")
        if not settings.targets:
            box.label(text="Create makes one per effector of the database")
        for item in settings.targets:
            row = box.split(factor=0.42, align=True)
            row.label(text=item.effector.replace("_", " "))
            pick = row.row(align=True)
            pick.prop(item, "target", text="")
            pick.prop(item, "turns", text="", icon="ORIENTATION_GIMBAL", toggle=True)
        row = box.split(factor=0.42, align=True)
        row.label(text="look at")
        row.prop(settings, "look_at", text="")


CLASSES = [POSEFIELD_PT_panel]
