"""Baking: the solver follows the animated targets over the scene's frame range, one step per
frame, and the poses become a new action on the armature (every pose bone's quaternion, the
location of every bone that is not connected to its parent: a connected bone's location is
ignored by Blender). The action replaces the armature's current one; undo brings that back.
"""

from __future__ import annotations

from types import ModuleType
from typing import Any

import bpy
import numpy as np

from .rig import Rig
from .session import Session


def bake(pf: ModuleType, context, settings: dict[str, Any]) -> str:
    """Bakes the active armature; returns what it did, in one line."""
    scene, obj = context.scene, context.active_object
    frames = list(range(scene.frame_start, scene.frame_end + 1))
    current = scene.frame_current
    try:
        scene.frame_set(frames[0])  # the character starts from its pose at the range's start
        session = Session.start(pf, obj, settings, scene.render.fps_base / scene.render.fps)
        quaternions, locations = follow(session, scene, frames)
    finally:
        scene.frame_set(current)
    action = write_action(obj, frames, continuous(quaternions), locations)
    scene.frame_set(current)  # again: the armature now shows the new action
    effectors = ", ".join(settings["targets"])
    said = f"baked {len(frames)} frames into '{action.name}': {effectors} within {max(last['residual_cm']):.3f} cm"
    if session.turning:
        said += f", turned within {max(last['orientation_error_deg']):.2f}°"
    if session.look_at is not None:
        said += f", gaze within {max(last['look_at_error_deg']):.2f}°"
    return said + " (max)"


#: The last bake's errors, frame by frame: the largest residual (cm), orientation and gaze
#: errors (degrees).
last: dict[str, list[float]] = {}


def follow(session: Session, scene, frames: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """One step per frame toward the targets as animated: the pose bones' quaternions and
    locations, (frames, bones, 4) and (frames, bones, 3); the largest errors go to `last`."""
    quaternions, locations = [], []
    last.update(residual_cm=[], orientation_error_deg=[], look_at_error_deg=[])
    for frame in frames:
        scene.frame_set(frame)
        q, loc = session.rig.blender_pose(*session.step(session.inputs()))
        quaternions.append(q)
        locations.append(loc)
        report = session.solver.last_step
        last["residual_cm"].append(max(session.solver.residuals_cm))
        last["orientation_error_deg"].append(report.orientation_error_deg)
        last["look_at_error_deg"].append(report.look_at_error_deg)
    return np.array(quaternions), np.array(locations)


def continuous(quaternions: np.ndarray) -> np.ndarray:
    """(frames, bones, 4) quaternions with signs chosen so that consecutive frames agree: q and -q
    are the same rotation, but Blender interpolates the components between keys."""
    flips = np.einsum("fbk,fbk->fb", quaternions[1:], quaternions[:-1]) < 0
    signs = np.cumprod(np.where(flips, -1.0, 1.0), axis=0)
    out = quaternions.copy()
    out[1:] *= signs[..., None]
    return out


def write_action(obj, frames: list[int], quaternions: np.ndarray, locations: np.ndarray):
    """A new action keying every pose bone (in `obj.pose.bones` order) at `frames`, assigned."""
    action = bpy.data.actions.new(f"{obj.name} posefield")
    Rig.use_quaternions(obj)
    for b, pose_bone in enumerate(obj.pose.bones):
        key_channels(action, pose_bone, "rotation_quaternion", frames, quaternions[:, b])
        if not pose_bone.bone.use_connect:
            key_channels(action, pose_bone, "location", frames, locations[:, b])
    if obj.animation_data is None:
        obj.animation_data_create()
    obj.animation_data.action = action
    return action


def key_channels(action, pose_bone, prop: str, frames: list[int], values: np.ndarray) -> None:
    """One F-curve per component of `pose_bone.prop`, keyed at every frame, linear between."""
    path = pose_bone.path_from_id(prop)
    for i in range(values.shape[1]):
        curve = action.fcurves.new(path, index=i, action_group=pose_bone.name)
        curve.keyframe_points.add(len(frames))
        # Written in one call (keyframe_insert per key costs a depsgraph lookup each).
        curve.keyframe_points.foreach_set("co", np.column_stack([frames, values[:, i]]).ravel())
        for key in curve.keyframe_points:
            key.interpolation = "LINEAR"
        curve.update()
