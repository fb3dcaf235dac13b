"""posefield for Blender: an armature reaches for target Empties in natural poses, live while
they move, or baked over the frame range into an action.

This folder is the Blender add-on, shipped inside the posefield package and never imported by it
(it needs bpy). `posefield blender-addon -o posefield_blender.zip` writes it as an installable zip
(the package `posefield_blender`: not `posefield`, which it must be able to import), with
`_origin.json` naming the installation that wrote it (see locate.py for how it finds posefield).

Modules: locate (finding posefield), rig (armature <-> skeleton, no bpy), session (a solver on an
armature), live (the depsgraph handler), bake (the action), properties, operators, panel.
Scripting: `bpy.ops.posefield.bake(database=PATH, targets="right_hand=Empty", method="apf")`.
"""

import bpy

from . import live, operators, panel, properties

bl_info = {
    "name": "posefield",
    "author": "posefield",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "View3D > Sidebar > posefield",
    "description": "Characters reaching for targets in natural poses, guided by motion capture",
    "category": "Animation",
}

CLASSES = [*operators.CLASSES, *panel.CLASSES]


def register() -> None:
    properties.register()
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister() -> None:
    live.stop()
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
    properties.unregister()
