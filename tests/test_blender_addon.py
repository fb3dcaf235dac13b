"""The Blender add-on as a user gets it: the zip `posefield blender-addon` writes, installed by
`posefield blender-addon --install` into a throw-away Blender user configuration, driven headless
(tests/blender_addon_check.py) on a Bandai-Namco character: a target circling through the right
hand is baked over 120 frames and then followed live.

Checked: the hand bone on the target on every baked frame (0.05 cm), the baked action equal to
posefield's own solution outside Blender (a Solver stepped over the same targets, 1e-6 rad per
joint), live mode's handler cheap enough for interactive use (median 2 ms), and every failure a
user can cause reported by Blender in one line, never a traceback.

Needs `blender` (POSEFIELD_REQUIRE_BLENDER=1 fails without it) and the shared library (skips
without it unless POSEFIELD_REQUIRE_SHARED=1).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import LIBRARY, blender_or_skip, library_clips, run_cli, training_clips

SCRIPT = Path(__file__).with_name("blender_addon_check.py")
HAND_TOLERANCE_CM = 0.05
ACTION_TOLERANCE_RAD = 1e-6
LIVE_BUDGET_S = 2e-3


def _own_blender(folder: Path) -> dict[str, str]:
    """The environment with Blender's user scripts, configuration and home in `folder` (Blender
    writes its preferences into the home's configuration while one exists, whatever
    BLENDER_USER_CONFIG says): the real home's Blender is never touched."""
    own = {"BLENDER_USER_SCRIPTS": str(folder / "scripts"), "BLENDER_USER_CONFIG": str(folder / "config")}
    return {**os.environ, **own, "HOME": str(folder / "home")}


@pytest.fixture(scope="module")
def setup(tmp_path_factory) -> dict:
    """The zip, its installation and one Blender run of the check script."""
    blender = blender_or_skip()
    if not LIBRARY.exists():
        pytest.skip("../shared/motion/bandai-namco not found")
    folder = tmp_path_factory.mktemp("addon")
    database = folder / "poses.pfdb"
    # Enough clips that the joint limits they teach leave the arm its range (8 clips do not).
    posefield.build_database(training_clips()[::20], database, progress=False)
    archive = folder / "posefield_blender.zip"
    written = run_cli("blender-addon", "-o", str(archive))
    assert written.returncode == 0, written.stderr
    env = _own_blender(folder)
    installed = run_cli("blender-addon", "--install", "--blender", blender, env=env)
    assert installed.returncode == 0, installed.stderr
    clip = library_clips()[0]  # a bow: the character stands, hands at its sides
    out = folder / "report.json"
    run = subprocess.run(
        [blender, "-b", "--python-exit-code", "1", "--python", str(SCRIPT), "--", str(clip), str(database), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
    )
    assert run.returncode == 0, f"blender failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return {
        "archive": archive,
        "folder": folder,
        "database": database,
        "installed": installed.stdout,
        "output": run.stdout + run.stderr,
        "report": json.loads(out.read_text()),
    }


def test_the_zip_is_an_addon_that_knows_its_installation(setup):
    with zipfile.ZipFile(setup["archive"]) as archive:
        names = set(archive.namelist())
        origin = json.loads(archive.read("posefield_blender/_origin.json"))
        init = archive.read("posefield_blender/__init__.py").decode()
    assert {"posefield_blender/__init__.py", "posefield_blender/rig.py", "posefield_blender/locate.py"} <= names
    assert "bl_info" in init and '"blender": (3, 4, 0)' in init
    assert Path(origin["package_root"], "posefield", "__init__.py").exists()
    assert Path(origin["package_root"]).resolve() == Path(posefield.__file__).resolve().parents[1]


def test_install_goes_into_the_given_user_configuration(setup):
    addons = setup["folder"] / "scripts" / "addons"
    assert (addons / "posefield_blender" / "__init__.py").exists()
    assert (setup["folder"] / "config" / "userpref.blend").exists()  # enabled and saved
    assert str(addons) in setup["installed"]


def test_install_says_where_blender_saved_the_preferences_when_it_ignored_the_given_configuration(setup, tmp_path):
    # The regression: with a Blender configuration in the home folder, Blender 3.4 saved the
    # preferences there, the install said nothing, and the given configuration had none.
    version = re.search(r"Blender (\d+\.\d+)", setup["installed"])
    assert version is not None, setup["installed"]
    home_config = tmp_path / "home" / ".config" / "blender" / version.group(1) / "config"
    home_config.mkdir(parents=True)
    installed = run_cli("blender-addon", "--install", "--blender", blender_or_skip(), env=_own_blender(tmp_path))
    assert installed.returncode == 0, installed.stderr
    assert (home_config / "userpref.blend").exists() and not (tmp_path / "config" / "userpref.blend").exists()
    assert f"in {home_config / 'userpref.blend'}, not in BLENDER_USER_CONFIG" in installed.stderr


def test_bake_puts_the_hand_on_the_target_on_every_frame(setup):
    report = setup["report"]
    assert report["bake_result"] == ["FINISHED"]
    assert report["bake_options"] == ["REGISTER", "UNDO"]  # undoable (undo itself needs a window)
    errors = np.array(report["hand_error_cm"])
    assert len(errors) == 120
    travel = np.ptp(np.array(report["targets"]), axis=0).max()
    print(
        f"Blender {report['blender']}: bake of {len(errors)} frames in {report['bake_s']:.2f} s into "
        f"'{report['action']}'; hand to target max {errors.max():.5f} cm, median {np.median(errors):.5f} cm; "
        f"the target travels {100 * travel:.1f} cm"
    )
    assert travel > 0.15  # the circle's 20 cm diameter, in metres: the hand really moved
    assert errors.max() < HAND_TOLERANCE_CM


def test_the_start_pose_is_read_as_blender_shows_it(setup):
    report = setup["report"]
    motion = start_motion(report)
    error_cm = 100 * np.linalg.norm(motion.world_positions()[0] - np.array(report["start_heads"]), axis=-1)
    print(f"start pose: posefield's joints vs Blender's bone heads, max {error_cm.max():.2e} cm")
    assert error_cm.max() < 1e-4


def start_motion(report: dict) -> posefield.Motion:
    """The armature at the bake's start as a one-frame posefield motion (what the add-on read)."""
    skeleton = posefield.parse_bvh(report["skeleton_bvh"], up="z").skeleton
    rotations, translations = np.array(report["start_rotations"]), np.array(report["start_translations"])
    return posefield.Motion(skeleton, rotations[None], translations[None], report["frame_time"])


def posefield_solution(report: dict, database: Path) -> np.ndarray:
    """(frames, joints, 4): posefield's own Solver, outside Blender, stepped over the bake's
    targets from the armature's start pose, with the hips held where they stood."""
    start = start_motion(report)
    db = posefield.PoseDatabase.load(database)
    solver = posefield.Solver(db, "apf", character=start, effectors=["right_hand"], frame_time_s=report["frame_time"])
    first = start.pose(0)
    solver.reset(first)
    r = start.skeleton.root
    root = [*first.positions("world")[r], *first.orientations("world")[r]]
    return np.array([solver.step(target, root=root).rotations for target in report["targets"]])


def test_the_baked_action_is_posefields_own_solution(setup):
    report = setup["report"]
    ours = posefield_solution(report, setup["database"])
    baked = np.array(report["baked_rotations"])
    assert baked.shape == ours.shape
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(baked * ours, axis=-1)), 0, 1))
    f, j = np.unravel_index(angle.argmax(), angle.shape)
    moved = 2 * np.arccos(np.clip(np.abs(np.sum(ours * ours[:1], axis=-1)), 0, 1)).max()
    print(
        f"baked action vs posefield: max {angle.max():.2e} rad (frame {f + 1}, joint {j}); "
        f"joints turn up to {moved:.2f} rad"
    )
    assert moved > 0.05  # the arm really moved over the bake
    assert angle.max() <= ACTION_TOLERANCE_RAD


def test_live_mode_follows_at_interactive_rates(setup):
    live = setup["report"]["live"]
    handler_ms = 1e3 * np.array(live["handler_s"])
    update_ms = 1e3 * np.array(live["update_s"])
    errors = np.array(live["hand_error_cm"])
    print(
        f"live: {len(handler_ms)} updates; handler median {np.median(handler_ms):.3f} ms (max {handler_ms.max():.2f}); "
        f"whole depsgraph update median {np.median(update_ms):.3f} ms; hand to target max {errors.max():.5f} cm"
    )
    assert live["status"] == ""
    # One step on the first update after live mode starts (where the targets are), then one per move
    # of the target, none for the handler's own writes to the armature.
    assert len(handler_ms) == 1 + len(errors)
    assert np.median(handler_ms) <= 1e3 * LIVE_BUDGET_S
    assert errors.max() < HAND_TOLERANCE_CM


def test_an_aimed_bake_turns_the_hand_with_its_target_and_faces_the_look_at(setup):
    aimed = setup["report"]["aimed"]
    strays = np.array(aimed["hand_turn_error_deg"])
    gaze = np.array(aimed["last"]["look_at_error_deg"])
    residual = np.array(aimed["last"]["residual_cm"])
    print(
        f"aimed bake: the hand's rotation relative to its turning target strays up to {strays.max():.3f}°; "
        f"gaze error median {np.median(gaze):.3f}°, under 0.5° on {np.mean(gaze < 0.5):.0%} of frames, "
        f"max {gaze.max():.2f}°; hand to target up to {residual.max():.4f} cm"
    )
    assert aimed["result"] == ["FINISHED"]
    assert strays.max() < 1.0
    # Where the reach at the circle's top bends the chest, the neck's learned limits hold the gaze
    # a few degrees off for a while (3.5° at most in this run); elsewhere it is met.
    assert np.median(gaze) < 0.1 and np.mean(gaze < 0.5) > 0.8 and gaze.max() < 6.0
    assert residual.max() < HAND_TOLERANCE_CM


@pytest.mark.parametrize(
    ("case", "words"),
    [
        ("posefield not importable", "posefield is not importable"),
        ("missing database", "/nonexistent/poses.pfdb"),
        ("unknown role", "right_hnad"),
        ("missing empty", "no object named 'Nowhere'"),
        ("bad method", "apff"),
        ("wrong object", "select an armature"),
        ("wrong armature", "is it a human?"),
    ],
)
def test_failures_are_reported_in_one_line(setup, case, words):
    message = setup["report"]["errors"][case]
    assert message.startswith("Error: ") and words in message
    assert "\n" not in message.strip()


def test_no_traceback_in_blenders_output(setup):
    assert "Traceback" not in setup["output"]


def test_the_command_says_what_it_needs():
    run = run_cli("blender-addon")
    assert run.returncode == 1
    assert run.stderr.strip().count("\n") == 0 and "-o ZIP" in run.stderr
    missing = run_cli("blender-addon", "--install", "--blender", "/nonexistent/blender")
    assert missing.returncode == 1 and "'/nonexistent/blender' not found" in missing.stderr
