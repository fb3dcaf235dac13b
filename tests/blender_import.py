"""Run by Blender, not by pytest: imports BVH files with Blender's own importer and writes, for every
pose bone and every frame, the bone's world head position in the file's axes to a JSON file.

    blender -b --factory-startup --python-exit-code 1 --python tests/blender_import.py -- IN.bvh OUT.json [...]

Import options and mappings (see ../shared/docs/real-clients.md): axis_forward='-Z', axis_up='Y',
rotate_mode='NATIVE', use_fps_scale=False; the file's frame f is Blender's frame f + 1; axes map as
(x, y, z)_file = (x, z, -y)_blender. Blender has no bone for an End Site. Any error raises, so that
`--python-exit-code 1` makes Blender exit with status 1.

The JSON holds {"blender": version, "file": path, "frames": n, "positions": {bone: [[x, y, z], ...]}}.
"""

from __future__ import annotations

import builtins
import json
import re
import sys

import bpy


def _open_without_u(file, mode="r", *args, **kwargs):
    """Blender 3.4's importer opens with mode 'rU', which Python 3.11 rejects."""
    if isinstance(mode, str):
        mode = mode.replace("U", "")
    return _builtin_open(file, mode, *args, **kwargs)


_builtin_open = builtins.open


def frame_count(path: str) -> int:
    with _builtin_open(path) as f:
        match = re.search(r"^\s*Frames:\s*(\d+)", f.read(), re.MULTILINE)
    if match is None:
        raise RuntimeError(f"{path}: no 'Frames:' line")
    return int(match.group(1))


def import_bvh(path: str):
    """The one armature of `path`, in an empty scene (Blender's factory settings)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return import_armature(path)


def import_armature(path: str, global_scale: float = 1.0):
    """`path` imported into the current scene (with the file's frame f at Blender frame f + 1)."""
    builtins.open = _open_without_u
    try:
        result = bpy.ops.import_anim.bvh(
            filepath=path,
            axis_forward="-Z",
            axis_up="Y",
            rotate_mode="NATIVE",
            use_fps_scale=False,
            frame_start=1,
            global_scale=global_scale,
        )
    finally:
        builtins.open = _builtin_open
    if result != {"FINISHED"}:
        raise RuntimeError(f"{path}: import_anim.bvh returned {result}")
    armatures = [obj for obj in bpy.context.scene.objects if obj.type == "ARMATURE"]
    if len(armatures) != 1:
        raise RuntimeError(f"{path}: expected one armature, found {len(armatures)}")
    return armatures[0]


def world_heads(path: str) -> dict:
    obj = import_bvh(path)
    frames = frame_count(path)
    scene = bpy.context.scene
    positions: dict[str, list[list[float]]] = {bone.name: [] for bone in obj.pose.bones}
    for f in range(frames):
        scene.frame_set(f + 1)
        world = obj.matrix_world
        for bone in obj.pose.bones:
            x, y, z = world @ bone.head
            positions[bone.name].append([x, z, -y])
    return {"blender": bpy.app.version_string, "file": path, "frames": frames, "positions": positions}


def main(argv: list[str]) -> None:
    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    if not args or len(args) % 2:
        raise RuntimeError("usage: blender -b --python blender_import.py -- IN.bvh OUT.json [IN.bvh OUT.json ...]")
    for bvh, out in zip(args[::2], args[1::2], strict=True):
        data = world_heads(bvh)
        with _builtin_open(out, "w") as f:
            json.dump(data, f)


if __name__ == "__main__":
    main(sys.argv)
