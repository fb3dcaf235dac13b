"""A posefield solver driving one armature: the armature as the character (the pose database
retargeted onto it once), its pose when the session starts as the starting pose, and one target
object per effector. An effector may turn with its target (keeping the rotation relative to it
that it had when the session started, as a Child Of constraint with its inverse set), and the head
may face a look-at object.

The character root (the hips) stays where it is when the session starts: the arm reaches, the body
does not walk. Joints the database does not move (fingers, face) keep their pose of that moment.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import bpy
import mathutils
import numpy as np

from .rig import Rig, RigProblem

#: Loaded pose databases by (path, modification time, size): reading one again only when it changed.
_databases: dict[tuple[str, int, int], Any] = {}


def load_database(pf: ModuleType, path: str):
    """The pose database at `path` (Blender's '//' relative paths allowed), loaded once."""
    if not path.strip():
        raise RigProblem("no pose database: choose one in the posefield panel (or pass database=PATH)")
    path = bpy.path.abspath(path)
    try:
        stat = os.stat(path)
    except OSError as e:
        raise RigProblem(f"pose database {path}: {e.strerror}") from None
    key = (path, stat.st_mtime_ns, stat.st_size)
    if key not in _databases:
        _databases.clear()  # one database at a time is what a scene uses; do not hoard memory
        _databases[key] = pf.PoseDatabase.load(path)
    return _databases[key]


def parse_targets(text: str) -> dict[str, str]:
    """'right_hand=Empty,left_hand=Empty.001' -> {'right_hand': 'Empty', 'left_hand': 'Empty.001'}."""
    targets = {}
    for item in (part.strip() for part in text.split(",")):
        if not item:
            continue
        effector, sep, name = (s.strip() for s in item.partition("="))
        if not sep or not effector or not name:
            raise RigProblem(f"targets: '{item}' is not EFFECTOR=OBJECT (e.g. right_hand=Empty)")
        targets[effector] = name
    return targets


def target_objects(targets: dict[str, str]) -> list:
    """The target objects, in the targets' order; every name must exist."""
    if not targets:
        raise RigProblem(
            "no targets: give each effector an object (the panel's Targets, or targets='right_hand=Empty')"
        )
    missing = [f"'{name}' (for {effector})" for effector, name in targets.items() if name not in bpy.data.objects]
    if missing:
        raise RigProblem(f"no object named {', '.join(missing)} in this file")
    return [bpy.data.objects[name] for name in targets.values()]


def mapping_of(rig: Rig, roles: dict[str, str]) -> dict[str, Any]:
    """A posefield mapping file's content for roles edited in the panel (bone names)."""
    known = set(rig.names)
    mapped = {}
    for role, bones in roles.items():
        names = [b.strip() for b in bones.split(",") if b.strip()]
        unknown = [b for b in names if b not in known]
        if unknown:
            raise RigProblem(f"role {role}: no bone {', '.join(map(repr, unknown))} in the armature")
        if names:
            mapped[role] = ",".join(rig.joints[rig.names.index(b)] for b in names)
    return {"up": "z", "roles": mapped}


def character_motion(pf: ModuleType, rig: Rig, roles: dict[str, str]):
    """The armature's rest skeleton as a one-frame posefield motion (up z; units detected from its
    height, so a rig in centimetres works too), roles as given (detected where none are)."""
    with tempfile.TemporaryDirectory(prefix="posefield-") as folder:
        bvh = Path(folder) / "armature.bvh"
        bvh.write_text(rig.bvh())
        mapping = None
        if any(b.strip() for b in roles.values()):
            mapping = Path(folder) / "mapping.json"
            mapping.write_text(json.dumps(mapping_of(rig, roles)))
        motion = pf.load_motion(bvh, up="z", mapping=mapping)
    if motion.skeleton.names != rig.joints:
        raise RigProblem("posefield read the armature's joints in another order (a bug: please report it)")
    return motion


def world_rotation(obj) -> mathutils.Quaternion:
    """`obj`'s world rotation (its scale left out)."""
    return obj.matrix_world.to_3x3().normalized().to_quaternion()


@dataclass
class Session:
    """One armature, its solver and its targets."""

    armature: str  # object names, not objects: an undo step invalidates Python references
    rig: Rig
    solver: Any
    root: list[float]  # the character root's world transform: x, y, z, qx, qy, qz, qw
    targets: list[str]
    #: The effectors (indices) that turn with their target, and for each its rotation relative to
    #: the target at the start.
    turning: list[int] = field(default_factory=list)
    offsets: list[mathutils.Quaternion] = field(default_factory=list)
    look_at: str | None = None  # the object the head faces, if any

    @classmethod
    def start(cls, pf: ModuleType, obj, settings: dict[str, Any], frame_time: float) -> Session:
        """`settings`: database (path), method, targets ({effector: object name}), roles ({role:
        bones}); optionally turning (the effectors that turn with their targets) and look_at (an
        object name)."""
        rig = Rig.of(obj)
        db = load_database(pf, settings["database"])
        targets = target_objects(settings["targets"])
        look_at = settings.get("look_at") or None
        if look_at is not None:
            target_objects({"look-at": look_at})
        rest = character_motion(pf, rig, settings.get("roles", {}))
        rotations, translations = rig.read_pose(obj)
        character = pf.Motion(rest.skeleton, rotations[None], translations[None], frame_time)
        solver = pf.Solver(
            db, settings["method"], character=character, effectors=list(settings["targets"]), frame_time_s=frame_time
        )
        start = character.pose(0)
        solver.reset(start)
        r = rest.skeleton.root
        root = [*start.positions("world")[r], *start.orientations("world")[r]]
        effectors = list(settings["targets"])
        turning = [effectors.index(e) for e in settings.get("turning", []) if e in effectors]
        # The start pose's own effector rotations, where it stands (the solver's root is not
        # placed until its first step).
        world = start.orientations("world")[[rest.skeleton.joint(name) for name in solver.effectors]]
        hands = [mathutils.Quaternion((q[3], q[0], q[1], q[2])) for q in world]
        offsets = [world_rotation(targets[k]).inverted() @ hands[k] for k in turning]
        return cls(obj.name, rig, solver, root, [t.name for t in targets], turning, offsets, look_at)

    def inputs(self) -> np.ndarray:
        """Everything a step reads from the scene, flat: each target's position, then the world
        rotation (w, x, y, z) of each target an effector turns with, then the look-at point."""
        objects = bpy.data.objects
        values = [objects[name].matrix_world.translation for name in self.targets]
        values += [world_rotation(objects[self.targets[k]]) for k in self.turning]
        if self.look_at is not None:
            values.append(objects[self.look_at].matrix_world.translation)
        return np.concatenate([np.array(v, dtype=float) for v in values])

    def step(self, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One solver step toward what `inputs` (as `inputs()` reads them) hold: the pose's local
        rotations and translations."""
        e = len(self.targets)
        targets = inputs[: 3 * e].reshape(e, 3)
        goals: list[list[float] | None] = [None] * e
        for i, (k, offset) in enumerate(zip(self.turning, self.offsets, strict=True)):
            goal = mathutils.Quaternion(inputs[3 * e + 4 * i : 3 * e + 4 * i + 4]) @ offset
            goals[k] = [goal.x, goal.y, goal.z, goal.w]
        orientation = None if not self.turning else goals[0] if e == 1 else goals
        look_at = inputs[-3:] if self.look_at is not None else None
        pose = self.solver.step(targets, root=self.root, orientation=orientation, look_at=look_at)
        return pose.rotations, pose.translations

    def effector_joints(self) -> list[int]:
        skeleton = self.solver.character
        return [skeleton.joint(name) for name in self.solver.effectors]
