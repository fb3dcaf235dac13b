"""Run by Blender, not by pytest (tests/test_blender_addon.py): drives the installed posefield
add-on as a user's script would and writes what it saw to a JSON file.

    blender -b --python-exit-code 1 --python tests/blender_addon_check.py -- CLIP.bvh DB.pfdb OUT.json

Blender must start with the add-on enabled (a user configuration it was installed into, through
BLENDER_USER_SCRIPTS / BLENDER_USER_CONFIG). The script imports CLIP (a character, in metres),
maps its roles, creates the right hand's target, animates it along a circle through the hand,
bakes, reads the action back frame by frame, then runs live mode on the same target. Any failure
raises, so that `--python-exit-code 1` makes Blender exit with status 1.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from pathlib import Path

import addon_utils
import bpy

sys.path.insert(0, str(Path(__file__).parent))
from blender_import import _builtin_open, import_armature

ADDON = "posefield_blender"
FRAMES = 120
#: The target's circle's radius (m).
RADIUS_M = 0.10
#: Live mode goes twice round the circle (and back to its start, where the bake begins).
LIVE_UPDATES = 2 * FRAMES


def addon():
    """The add-on's package, checked to be installed and enabled by the user configuration."""
    default, loaded = addon_utils.check(ADDON)
    if not loaded:
        raise RuntimeError(f"the add-on {ADDON} is not enabled (addon_utils.check: {default}, {loaded})")
    return sys.modules[ADDON]


def failure(**kwargs) -> str:
    """The one-line error the bake operator reports for these arguments (it must fail)."""
    try:
        bpy.ops.posefield.bake(**kwargs)
    except RuntimeError as e:
        return str(e)
    raise RuntimeError(f"bake({kwargs}) did not fail")


def not_importable(database: str) -> str:
    """The error when posefield cannot be found (run before anything imports posefield)."""
    os.environ["POSEFIELD_PYTHONPATH"] = "/nonexistent/posefield"
    try:
        return failure(database=database, targets="right_hand=Empty")
    finally:
        del os.environ["POSEFIELD_PYTHONPATH"]


def errors(database: str, arm) -> dict[str, str]:
    """Every other failure a user can cause, as Blender reports it."""
    good = {"database": database, "targets": "right_hand=right_hand target", "method": "apf"}
    out = {}
    out["missing database"] = failure(**{**good, "database": "/nonexistent/poses.pfdb"})
    out["unknown role"] = failure(**{**good, "targets": "right_hnad=right_hand target"})
    out["missing empty"] = failure(**{**good, "targets": "right_hand=Nowhere"})
    out["bad method"] = failure(**{**good, "method": "apff"})
    target = bpy.data.objects["right_hand target"]
    select(target)
    out["wrong object"] = failure(**good)
    bpy.ops.object.armature_add()  # one bone: no human
    out["wrong armature"] = failure(**good)
    bpy.data.objects.remove(bpy.context.active_object)
    select(arm)
    return out


def select(obj) -> None:
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def circle(start, frame: int) -> tuple[float, float, float]:
    """The target at `frame` (1-based): once round a circle through `start` (frame 1's point) in
    the world's x-z plane (across the character and up) over FRAMES frames."""
    angle = 2 * math.pi * (frame - 1) / FRAMES
    return (start[0] + RADIUS_M * (math.cos(angle) - 1), start[1], start[2] + RADIUS_M * math.sin(angle))


def animate(empty, start) -> None:
    for frame in range(1, FRAMES + 1):
        empty.location = circle(start, frame)
        empty.keyframe_insert("location", frame=frame)


def hand_error_cm(arm, hand: str, empty) -> float:
    head = arm.matrix_world @ arm.pose.bones[hand].head
    return 100 * (head - empty.matrix_world.translation).length


def baked_rotations(pf_rig, arm, frame: int) -> list:
    """The baked action evaluated at `frame`, as posefield's local rotations (joints, 4)."""
    import numpy as np

    action = arm.animation_data.action
    quaternions, locations = [], []
    for pose_bone in arm.pose.bones:
        rotation = pose_bone.path_from_id("rotation_quaternion")
        location = pose_bone.path_from_id("location")
        quaternions.append([action.fcurves.find(rotation, index=i).evaluate(frame) for i in range(4)])
        curves = [action.fcurves.find(location, index=i) for i in range(3)]
        locations.append([c.evaluate(frame) if c else 0.0 for c in curves])
    rotations, _ = pf_rig.posefield_pose(np.array(quaternions), np.array(locations))
    return rotations.tolist()


def live_run(package, arm, hand: str, empty, start) -> dict:
    """Live mode while a script moves the target: the handler's own cost and the hand's error.
    Run on the freshly imported armature, whose bones rotate in Euler modes."""
    bpy.ops.posefield.live()
    errors_cm, updates_s = [], []
    for i in range(1, LIVE_UPDATES + 1):
        empty.location = circle(start, 1 + i % FRAMES)
        began = time.perf_counter()
        bpy.context.view_layer.update()  # the handler steps and writes the pose
        updates_s.append(time.perf_counter() - began)
        bpy.context.view_layer.update()  # Blender evaluates the pose written
        errors_cm.append(hand_error_cm(arm, hand, empty))
    bpy.ops.posefield.live()
    return {
        "handler_s": list(package.live.timings),
        "update_s": updates_s,
        "hand_error_cm": errors_cm,
        "status": package.live.state["status"],
    }


#: The aimed bake turns the hand's target by these (degrees, about x and z) over its frames.
TURN_DEG = (20.0, 35.0)


def aimed_bake(package, arm, hand: str, head: str, empty, database: str) -> dict:
    """A second bake with the hand turning with its target (which now turns too) and the head
    facing a look-at Empty a metre ahead of it (toward the hand's target): per frame, how far the
    hand's rotation relative to its target strays from the start's, degrees."""
    scene = bpy.context.scene
    for frame in range(1, FRAMES + 1):
        share = (frame - 1) / (FRAMES - 1)
        empty.rotation_euler = (math.radians(TURN_DEG[0]) * share, 0.0, math.radians(TURN_DEG[1]) * share)
        empty.keyframe_insert("rotation_euler", frame=frame)
    scene.frame_set(1)
    head_at = arm.matrix_world @ arm.pose.bones[head].head
    ahead = empty.matrix_world.translation - head_at
    ahead.z = 0.0
    look = bpy.data.objects.new("look here", None)
    look.location = head_at + ahead.normalized() + type(ahead)((0.0, 0.0, 0.1))
    bpy.context.collection.objects.link(look)
    arm.posefield.targets[0].turns = True
    arm.posefield.look_at = look

    def relative(frame: int):
        scene.frame_set(frame)
        hand_world = (arm.matrix_world @ arm.pose.bones[hand].matrix).to_quaternion()
        return empty.matrix_world.to_3x3().normalized().to_quaternion().inverted() @ hand_world

    start = relative(1)
    result = bpy.ops.posefield.bake(database=database, targets=f"right_hand={empty.name}", method="apf")
    strays = [math.degrees(start.rotation_difference(relative(f)).angle) for f in range(1, FRAMES + 1)]
    return {"result": sorted(result), "hand_turn_error_deg": strays, "last": dict(package.bake.last)}


def main(argv: list[str]) -> None:
    clip, database, out = argv[argv.index("--") + 1 :]
    package = addon()
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    scene = bpy.context.scene
    arm = import_armature(clip, global_scale=0.01)  # the clip is in cm; Blender's scene in metres
    scene.frame_start, scene.frame_end, scene.render.fps, scene.render.fps_base = 1, FRAMES, 30, 1.0
    scene.frame_set(1)
    select(arm)

    missing_posefield = not_importable(database)
    arm.posefield.database = database
    bpy.ops.posefield.detect_roles()
    bpy.ops.posefield.create_targets()
    roles = {item.role: item.bones for item in arm.posefield.roles}
    empty = arm.posefield.targets[0].target
    start = tuple(empty.location)
    reported = {"posefield not importable": missing_posefield, **errors(database, arm)}
    live = live_run(package, arm, roles["right_hand"], empty, start)

    # What the bake starts from, read as the add-on reads it, for posefield's own solution in pytest.
    rig = package.rig.Rig.of(arm)
    rotations, translations = rig.read_pose(arm)
    heads = [list(arm.matrix_world @ arm.pose.bones[name].head) for name in rig.names]
    animate(empty, start)
    scene.frame_set(1)
    began = time.perf_counter()
    result = bpy.ops.posefield.bake(database=database, targets=f"right_hand={empty.name}", method="apf")
    bake_s = time.perf_counter() - began
    hand = roles["right_hand"]
    hand_cm, baked, targets = [], [], []
    for frame in range(1, FRAMES + 1):
        scene.frame_set(frame)
        # The target as Blender evaluates it (single precision), which is what the bake stepped to.
        targets.append(list(empty.matrix_world.translation))
        hand_cm.append(hand_error_cm(arm, hand, empty))
        baked.append(baked_rotations(rig, arm, frame))
    report = {
        "blender": bpy.app.version_string,
        "bake_result": sorted(result),
        "bake_options": sorted(bpy.ops.posefield.bake.bl_options),
        "bake_s": bake_s,
        "action": arm.animation_data.action.name,
        "roles": roles,
        "errors": reported,
        "skeleton_bvh": rig.bvh(),
        "start_rotations": rotations.tolist(),
        "start_translations": translations.tolist(),
        "start_heads": heads,
        "frame_time": scene.render.fps_base / scene.render.fps,
        "targets": targets,
        "hand_error_cm": hand_cm,
        "baked_rotations": baked,
        "live": live,
        "aimed": aimed_bake(package, arm, hand, roles["head"], empty, database),
    }
    with _builtin_open(out, "w") as f:
        json.dump(report, f)


if __name__ == "__main__":
    main(sys.argv)
