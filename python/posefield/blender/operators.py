"""The add-on's operators. Every failure a user can cause is reported Blender's way (a one-line
error in the status bar, `{'CANCELLED'}`), never as a traceback: `run` is the one place that turns
exceptions into reports.

Modules that need numpy (rig, session, bake) are imported once posefield was found: where Blender
has no numpy of its own, posefield's installation provides it (see locate.py).
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType
from typing import Any

import bpy
from bpy.props import StringProperty

from . import live, locate
from .properties import preference


def run(operator, context, work: Callable[[ModuleType], str]) -> set[str]:
    """Runs `work(posefield)`; its one-line result is reported as info, any failure as an error."""
    try:
        pf = locate.import_posefield(preference(context))
    except locate.NotFound as e:
        operator.report({"ERROR"}, str(e))
        return {"CANCELLED"}
    from .rig import RigProblem

    try:
        message = work(pf)
    except (RigProblem, pf.PosefieldError, OSError) as e:
        message = str(e).splitlines()[0] if str(e) else type(e).__name__
        if isinstance(e, pf.RigError):  # posefield's own words name its command line's options
            message += "; in Blender: map the roles in the posefield panel (Roles > Detect, then edit)"
        operator.report({"ERROR"}, message)
        return {"CANCELLED"}
    operator.report({"INFO"}, message)
    return {"FINISHED"}


class Reporting:
    """Mixin of the operators: `execute` runs the operator's `work(context, posefield)` through
    `run` (a mixin, not an Operator subclass: Blender registers only the classes that use it).
    Every operator here changes the file (roles, targets, the pose, the action): all undoable.
    Undo after live mode brings back the pose (and rotation modes) from before it."""

    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        return run(self, context, lambda pf: self.work(context, pf))


def panel_settings(context) -> Any:
    """The active armature's panel settings, or None."""
    obj = context.active_object
    return obj.posefield if obj is not None and obj.type == "ARMATURE" else None


def roles_of(panel) -> dict[str, str]:
    return {item.role: item.bones for item in panel.roles} if panel else {}


def targets_of(panel) -> dict[str, str]:
    """{effector: object name} of the panel's targets that have an object."""
    return {t.effector: t.target.name for t in panel.targets if t.target} if panel else {}


def armature_settings(
    context, database: str = "", targets: str = "", method: str = "", look_at: str = ""
) -> dict[str, Any]:
    """What a session needs: the operator's own values where given, else the panel's."""
    from .session import parse_targets

    panel = panel_settings(context)
    return {
        "database": database or (panel.database if panel else ""),
        "method": method or (panel.method if panel else "apf"),
        "targets": parse_targets(targets) if targets.strip() else targets_of(panel),
        "roles": roles_of(panel),
        "turning": [t.effector for t in panel.targets if t.turns] if panel else [],
        "look_at": look_at or (panel.look_at.name if panel and panel.look_at else ""),
    }


def rest_character(pf: ModuleType, context, roles: dict[str, str] | None = None):
    """The active armature's rig and its posefield character (roles as the panel maps them, or
    as given: {} detects them all)."""
    from .rig import Rig
    from .session import character_motion

    rig = Rig.of(context.active_object)
    return rig, character_motion(pf, rig, roles_of(panel_settings(context)) if roles is None else roles)


class POSEFIELD_OT_detect_roles(Reporting, bpy.types.Operator):
    """Map the armature's bones to roles with posefield's role detection (edit them below)"""

    bl_idname = "posefield.detect_roles"
    bl_label = "Detect roles"

    def work(self, context, pf: ModuleType) -> str:
        rig, character = rest_character(pf, context, roles={})  # afresh, not through the current mapping
        panel = context.active_object.posefield
        detected = character.skeleton.roles
        bone = dict(zip(rig.joints, rig.names, strict=True))
        panel.roles.clear()
        for role in pf._core.ROLES:
            joints = detected.get(role, [])
            item = panel.roles.add()
            item.role = role
            item.bones = ",".join(bone[j] for j in ([joints] if isinstance(joints, str) else joints))
        missing = [item.role for item in panel.roles if not item.bones]
        return f"{len(detected)} roles detected" + (f"; none for {', '.join(missing)}" if missing else "")


def refresh_targets(pf: ModuleType, panel):
    """Makes the panel's target list the database's effectors (keeping assigned objects); returns
    the database."""
    from .session import load_database

    db = load_database(pf, panel.database)
    effectors = list(db.effectors)
    assigned = targets_of(panel)
    panel.targets.clear()
    for effector in effectors:
        item = panel.targets.add()
        item.effector = effector
        item.target = bpy.data.objects.get(assigned.get(effector, ""))
    return db


class POSEFIELD_OT_create_targets(Reporting, bpy.types.Operator):
    """Create an Empty at each effector's current position (for effectors without a target)"""

    bl_idname = "posefield.create_targets"
    bl_label = "Create targets"

    def work(self, context, pf: ModuleType) -> str:
        obj = context.active_object
        rig, character = rest_character(pf, context)
        panel = obj.posefield
        db = refresh_targets(pf, panel)
        joints = pf.Solver(db, character=character, effectors=list(db.effectors)).effectors
        made = []
        for item, joint in zip(panel.targets, joints, strict=True):
            if item.target is None:
                head = obj.matrix_world @ obj.pose.bones[rig.names[rig.joints.index(joint)]].head
                item.target = new_empty(context, f"{item.effector} target", head, max(obj.dimensions))
                made.append(item.target.name)
        return f"created {', '.join(made)}" if made else "every effector has a target already"


def new_empty(context, name: str, location, body_size: float):
    """An Empty (a small sphere, about 5 cm across on a human-sized body) in the active collection."""
    empty = bpy.data.objects.new(name, None)
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = 0.015 * body_size
    empty.location = location
    context.collection.objects.link(empty)
    return empty


class POSEFIELD_OT_live(Reporting, bpy.types.Operator):
    """Start or stop live mode: moving a target moves the armature"""

    bl_idname = "posefield.live"
    bl_label = "Live"

    def work(self, context, pf: ModuleType) -> str:
        from .session import Session

        if live.running():
            live.stop()
            return "live mode off"
        scene = context.scene
        settings = armature_settings(context)
        live.start(Session.start(pf, context.active_object, settings, scene.render.fps_base / scene.render.fps))
        return f"live mode on: {', '.join(settings['targets'])}"


class POSEFIELD_OT_bake(Reporting, bpy.types.Operator):
    """Follow the animated targets over the scene's frame range and key the pose into a new action"""

    bl_idname = "posefield.bake"
    bl_label = "Bake"

    database: StringProperty(name="Pose database", subtype="FILE_PATH", description="Default: the panel's")
    targets: StringProperty(name="Targets", description="EFFECTOR=OBJECT, comma-separated (default: the panel's)")
    method: StringProperty(name="Method", description="apf, dls or nearest (default: the panel's)")
    look_at: StringProperty(name="Look at", description="The object the head faces (default: the panel's)")

    def work(self, context, pf: ModuleType) -> str:
        from .bake import bake

        live.stop()  # one solver per armature at a time
        settings = armature_settings(context, self.database, self.targets, self.method, self.look_at)
        return bake(pf, context, settings)


CLASSES = [POSEFIELD_OT_detect_roles, POSEFIELD_OT_create_targets, POSEFIELD_OT_live, POSEFIELD_OT_bake]
