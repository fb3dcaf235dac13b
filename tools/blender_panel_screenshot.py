"""Makes docs/blender-panel.png: Blender's UI with the posefield panel, a character reaching for
its target in live mode, the hand turning with it and the head facing a look-at Empty. Run once
by hand (Blender cannot draw its UI under -b; a virtual X server can), with the add-on installed
into a Blender configuration (`posefield blender-addon --install`):

    xvfb-run -s "-screen 0 1400x1100x24" blender --enable-event-simulate --window-geometry 0 0 1400 1100 \
        --python tools/blender_panel_screenshot.py -- CLIP.bvh DB.pfdb docs/blender-panel.png

Blender 3.4 has no API for the sidebar's active tab (nor its width): a simulated click on the
posefield tab opens it. The steps run from a timer, once the window is up. The committed PNG was
then reduced to 256 colours with Pillow (`Image.quantize`), a third of the size.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import bpy
from mathutils import Euler

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from blender_import import import_armature

CLIP, DATABASE, OUT = sys.argv[sys.argv.index("--") + 1 :]
#: Where the target goes from the hand (x, y, z in m): 25 cm forward (the character faces -y) and
#: 30 cm up, so that the arm visibly reaches.
REACH = (0.0, -0.25, 0.30)


def view3d():
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type == "VIEW_3D")
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


def scene() -> None:
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    arm = import_armature(CLIP, global_scale=0.01)
    bpy.context.scene.frame_set(1)
    # Blender's BVH importer gives the static joint_Root a tail metres away: hide it from view.
    arm.data.bones["joint_Root"].hide = True
    bpy.context.view_layer.objects.active = arm
    arm.select_set(True)
    settings = arm.posefield
    settings.database = DATABASE
    settings.show_roles = True
    bpy.ops.posefield.detect_roles()
    bpy.ops.posefield.create_targets()
    target = settings.targets[0].target
    settings.targets[0].turns = True  # the hand turns with its target
    # The head faces an Empty ahead of the character and a little to its right (it faces -y).
    look = bpy.data.objects.new("look-at", None)
    look.empty_display_type = "SPHERE"
    look.empty_display_size = 0.06
    look.location = (-0.35, -0.8, 1.45)
    bpy.context.scene.collection.objects.link(look)
    settings.look_at = look
    bpy.ops.posefield.live()
    start = target.location.copy()
    for i in range(1, 31):  # the target moves there over a second, as a drag would
        target.location = [s + r * i / 30 for s, r in zip(start, REACH, strict=True)]
        bpy.context.view_layer.update()
    bpy.context.view_layer.update()


def frame_view() -> None:
    _, area, _ = view3d()
    space = area.spaces.active
    space.show_region_ui = True
    space.shading.type = "SOLID"
    space.overlay.show_floor = True
    r3d = space.region_3d
    r3d.view_perspective = "PERSP"
    r3d.view_location = (-0.1, 0.0, 0.95)
    r3d.view_distance = 2.6
    # From the character's front (it faces -y) and its right, a little above.
    r3d.view_rotation = Euler((math.radians(78), 0.0, math.radians(-60))).to_quaternion()


def close_splash() -> None:
    window, area, _ = view3d()
    x, y = area.x + 40, area.y + 40
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="ESC", value="PRESS", x=x, y=y)
    window.event_simulate(type="ESC", value="RELEASE", x=x, y=y)


def to_posefield_tab() -> None:
    window, area, _ = view3d()
    sidebar = next(r for r in area.regions if r.type == "UI")
    # The tabs stand at the sidebar's right edge, top down: Item, Tool, View, posefield (at
    # Blender's default UI scale, posefield's is about 170 px below the top).
    x, y = sidebar.x + sidebar.width - 12, sidebar.y + sidebar.height - 170
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="PRESS", x=x, y=y)
    window.event_simulate(type="LEFTMOUSE", value="RELEASE", x=x, y=y)
    x, y = area.x + area.width // 3, area.y + 40  # away again: a hovered tab is drawn highlighted
    window.event_simulate(type="MOUSEMOVE", value="NOTHING", x=x, y=y)


def shoot() -> None:
    window, area, region = view3d()
    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screenshot_area(filepath=OUT)
    print(f"wrote {OUT}")
    bpy.ops.wm.quit_blender()


STEPS = [close_splash, scene, frame_view, to_posefield_tab, lambda: None, shoot]


def run_steps():
    STEPS.pop(0)()
    return 1.0 if STEPS else None


bpy.app.timers.register(run_steps, first_interval=2.0)
