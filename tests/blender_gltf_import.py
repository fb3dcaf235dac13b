"""Run by Blender, not by pytest: imports glTF files with Blender's own glTF importer and writes, for
every pose bone and every checked frame, the bone's world head position in glTF's axes to a JSON file;
optionally exports the imported scene back to glTF with Blender's exporter.

    blender -b --factory-startup --python-exit-code 1 --python tests/blender_gltf_import.py -- \
        IN.glb FPS STRIDE OUT.json EXPORT.glb|- [...]

Debian's Blender 3.4 imports glTF only after `numpy.bool = bool` (numpy 1.24 removed it; see
../shared/docs/real-clients.md). The scene's frame rate is set to the clip's (FPS) before the import, so
that the importer puts key k (time k / FPS) on frame k; every STRIDE-th key is checked. Blender is +Z up:
a point (x, y, z) of the file is (x, -z, y) in Blender, so (x, y, z)_file = (x, z, -y)_blender. Any
error raises, so that `--python-exit-code 1` makes Blender exit with status 1.

The JSON holds {"blender": version, "file": path, "frames": [key indices], "positions": {bone: [[x, y, z],
...]}}.
"""

from __future__ import annotations

import json
import sys

import numpy

numpy.bool = bool  # Blender 3.4's glTF add-on still uses numpy.bool

import bpy  # noqa: E402


def import_gltf(path: str, fps: float):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = max(1, round(fps))
    scene.render.fps_base = scene.render.fps / fps
    result = bpy.ops.import_scene.gltf(filepath=path)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: import_scene.gltf returned {result}")
    armatures = [obj for obj in scene.objects if obj.type == "ARMATURE"]
    if len(armatures) != 1:
        raise RuntimeError(f"{path}: expected one armature, found {len(armatures)}")
    return armatures[0]


def key_frames(obj) -> list[float]:
    """The Blender frames of the clip's keys (every key of the first rotation curve)."""
    action = obj.animation_data.action
    curve = next(c for c in action.fcurves if c.data_path.endswith("rotation_quaternion"))
    return [k.co[0] for k in curve.keyframe_points]


def world_heads(path: str, fps: float, stride: int) -> tuple[dict, object]:
    obj = import_gltf(path, fps)
    frames = key_frames(obj)
    checked = list(range(0, len(frames), stride))
    scene = bpy.context.scene
    positions: dict[str, list[list[float]]] = {bone.name: [] for bone in obj.pose.bones}
    for k in checked:
        whole = int(frames[k] // 1)
        scene.frame_set(whole, subframe=frames[k] - whole)
        world = obj.matrix_world
        for bone in obj.pose.bones:
            x, y, z = world @ bone.head
            positions[bone.name].append([x, z, -y])
    data = {"blender": bpy.app.version_string, "file": path, "frames": checked, "positions": positions}
    return data, (frames[0], frames[-1])


def export_gltf(path: str, span: tuple[float, float]) -> None:
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = round(span[0]), round(span[1])
    result = bpy.ops.export_scene.gltf(filepath=path, export_format="GLB")
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: export_scene.gltf returned {result}")


def main(argv: list[str]) -> None:
    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    if not args or len(args) % 5:
        raise RuntimeError(
            "usage: blender -b --python blender_gltf_import.py -- IN.glb FPS STRIDE OUT.json EXPORT|- ..."
        )
    for at in range(0, len(args), 5):
        path, fps, stride, out, export = args[at : at + 5]
        data, span = world_heads(path, float(fps), int(stride))
        with open(out, "w") as f:
            json.dump(data, f)
        if export != "-":
            export_gltf(export, span)


if __name__ == "__main__":
    main(sys.argv)
