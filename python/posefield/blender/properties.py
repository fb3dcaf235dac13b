"""What the panel edits, stored in the .blend file on each armature object (`obj.posefield`), and
the add-on's preference (where posefield is installed)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, PointerProperty, StringProperty

from . import locate

#: Used when posefield cannot be imported yet, so that the panel still draws.
FALLBACK_METHODS = ["apf", "dls", "nearest"]
METHOD_HELP = {
    "apf": "Potential-field guided IK: natural poses from the pose database",
    "dls": "Damped least-squares IK alone (the arm only)",
    "nearest": "The stored pose nearest the target, no IK",
}
# Blender keeps only pointers to the strings an items callback returns: keep the list alive here.
_method_items: list[tuple[str, str, str]] = []


def preference(context) -> str:
    """The add-on preference 'posefield location' ('' when unset or the add-on is not registered)."""
    addon = context.preferences.addons.get(__package__)
    return addon.preferences.python_path if addon else ""


def method_items(_self, context) -> list[tuple[str, str, str]]:
    if not _method_items:
        try:
            methods = list(locate.import_posefield(preference(context))._core.METHODS)
        except locate.NotFound:
            methods = FALLBACK_METHODS
        _method_items.extend((m, m, METHOD_HELP.get(m, m)) for m in methods)
    return _method_items


class PosefieldRole(bpy.types.PropertyGroup):
    """One role of posefield's role detection and the bone (for the spine: bones) playing it."""

    role: StringProperty(name="Role")
    bones: StringProperty(
        name="Bone", description="The bone in this role (spine: bones from the hips up, comma-separated)"
    )


def _is_empty(_self, obj) -> bool:
    return obj.type == "EMPTY"


class PosefieldTarget(bpy.types.PropertyGroup):
    """One effector of the pose database and the object whose position it reaches for."""

    effector: StringProperty(name="Effector")
    target: PointerProperty(type=bpy.types.Object, name="Target", poll=_is_empty, description="The Empty to reach for")
    turns: BoolProperty(
        name="Turn",
        default=False,
        description="The effector turns with its target, keeping the rotation relative to it it had at the start",
    )


class PosefieldSettings(bpy.types.PropertyGroup):
    database: StringProperty(
        name="Pose database", subtype="FILE_PATH", description="The pose database (.pfdb, `posefield build`)"
    )
    method: EnumProperty(name="Method", items=method_items, description="How the solver reaches")
    roles: CollectionProperty(type=PosefieldRole)
    targets: CollectionProperty(type=PosefieldTarget)
    look_at: PointerProperty(
        type=bpy.types.Object, name="Look at", description="The object the head faces (none: the head does not aim)"
    )
    show_roles: BoolProperty(name="Roles", default=False, description="Show the bones mapped to roles")


class PosefieldPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    python_path: StringProperty(
        name="posefield location",
        subtype="DIR_PATH",
        description=f"The folder holding the posefield package (default: the installation that wrote this add-on; "
        f"${locate.ENVIRONMENT} also works). Takes effect in a new Blender session",
    )

    def draw(self, _context):
        self.layout.prop(self, "python_path")
        origin = ", ".join(locate.search_path("")[0]) or "-"
        self.layout.label(text=f"When empty: {origin}")


CLASSES = [PosefieldRole, PosefieldTarget, PosefieldSettings, PosefieldPreferences]


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Object.posefield = PointerProperty(type=PosefieldSettings)


def unregister() -> None:
    del bpy.types.Object.posefield
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
