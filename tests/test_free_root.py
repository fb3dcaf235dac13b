"""Full body with a free root: nothing of the root given after the character is placed. Targets
carried around the character turn it (never flipping), targets carried away make it step (planted
feet never sliding), and on real clips the solved root follows the true one."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import needs_library, training_clips, validation_clips
from posefield._core import track_path
from posefield.build import build_database
from posefield.drag import evaluate_drag
from posefield.evaluate import evaluate
from posefield.quaternions import matrix_from_quat_xyzw

EFFECTORS = ["right_hand", "left_hand", "head"]
FPS = 30.0


@pytest.fixture(scope="module")
def db_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("free_root") / "hands_head.pfdb"
    build_database(training_clips(), out, effectors=EFFECTORS, progress=False)
    return out


def _carried(db, solver: posefield.Solver, turn_deg: np.ndarray, shift_cm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The standing effector positions turned about the root's vertical by `turn_deg` (frames,)
    and moved along the floor by `shift_cm` (frames, 3; world axes), and the standing root."""
    root = np.asarray(solver.root, dtype=float)
    up = np.eye(3)[{"y": 1, "z": 2}[db.skeleton.up]]
    start = np.asarray(solver.effector_positions) - root[:3]
    cm = db.skeleton.cm_per_unit
    frames = []
    for angle, shift in zip(np.radians(turn_deg), shift_cm, strict=True):
        axis = up * np.sin(angle / 2)
        turn = matrix_from_quat_xyzw(np.array([[*axis, np.cos(angle / 2)]]))[0]
        frames.append(root[:3] + start @ turn.T + shift / cm)
    return np.array(frames), root


def _headings(roots: np.ndarray, up: str) -> np.ndarray:
    """Each root's forward (its rotation's z) turned about up, as an angle (degrees, unwrapped)."""
    forward = matrix_from_quat_xyzw(roots[:, 3:])[:, :, 2]
    a, b = (0, 2) if up == "y" else (1, 0)
    return np.degrees(np.unwrap(np.arctan2(forward[:, a], forward[:, b])))


@needs_library
def test_free_root_without_full_body_is_an_error(db_path):
    db = posefield.PoseDatabase.load(db_path)
    with pytest.raises(posefield.InvalidInputError, match="free_root needs full_body"):
        posefield.Solver(db, effectors=EFFECTORS, free_root=True)


def _free_track(db, targets, root) -> dict:
    """The targets followed with a free root in full-body mode, rotations kept."""
    return track_path(
        db,
        targets,
        root,
        "apf",
        keep_rotations=True,
        effectors=EFFECTORS,
        full_body=True,
        free_root=True,
        frame_time_s=1 / FPS,
    )


@needs_library
@pytest.mark.parametrize("way", [1.0, -1.0])
def test_targets_carried_behind_turn_the_body_smoothly(db_path, way):
    db = posefield.PoseDatabase.load(db_path)
    solver = posefield.Solver(db, effectors=EFFECTORS, full_body=True, free_root=True, frame_time_s=1 / FPS)
    # A half turn over 2 s, then held: the targets end up behind where the body faced.
    turn = way * 180.0 * np.clip(np.arange(120) / 60.0, 0, 1)
    targets, root = _carried(db, solver, turn, np.zeros((120, 3)))
    track = _free_track(db, targets, root)
    headings = _headings(np.asarray(track["roots"]), db.skeleton.up)
    turned = headings - headings[0]
    assert abs(turned[-1] - turn[-1]) <= 15.0, turned[-1]
    assert np.abs(np.diff(turned)).max() <= 12.0, "the heading turns at a body's speed"
    assert not track["root_flips"].any()
    assert np.percentile(track["effector_error_cm"][-20:], 95) <= 0.1
    skate = track["foot_skate_cm"][~np.isnan(track["foot_skate_cm"])]
    assert skate.size > 0 and skate.max() <= 0.05, "planted feet never slide"


@needs_library
def test_targets_carried_away_make_the_body_step_after_them(db_path):
    db = posefield.PoseDatabase.load(db_path)
    solver = posefield.Solver(db, effectors=EFFECTORS, full_body=True, free_root=True, frame_time_s=1 / FPS)
    cm = db.skeleton.cm_per_unit
    side = np.eye(3)[0]  # along the floor whether the rig is Y-up or Z-up
    # 80 cm along the floor over 2 s, then held for 1.5 s: beyond the arms' reach, a few steps.
    shift = side[None] * (80.0 * np.clip(np.arange(105) / 60.0, 0, 1))[:, None]
    targets, root = _carried(db, solver, np.zeros(105), shift)
    track = _free_track(db, targets, root)
    roots = np.asarray(track["roots"])
    moved_cm = (roots[-1, :3] - roots[0, :3]) @ side * cm
    assert moved_cm >= 60.0, moved_cm
    assert np.percentile(track["effector_error_cm"][-15:], 95) <= 0.1
    skate = track["foot_skate_cm"]
    planted = skate[~np.isnan(skate)]
    assert planted.max() <= 0.05, "planted feet never slide"
    stepping = np.isnan(skate[1:])
    assert stepping.any(axis=0).all(), "both feet stepped"
    assert not track["root_flips"].any()


@needs_library
def test_free_root_follows_real_clips(db_path):
    kinds = ("walk_", "walk-turn-left", "wave-both", "raise-up-right")
    clips = [next(p for p in validation_clips() if k in p.name) for k in kinds]
    report = evaluate(db_path, clips, methods=["apf"], effectors=EFFECTORS, full_body=True, free_root=True)
    assert report["free_root"] and report["full_body"]
    apf = report["methods"]["apf"]
    assert apf["root_flips"] == 0
    assert apf["root_error_cm"] <= 5.0
    assert apf["heading_error_deg"]["median"] <= 10.0
    assert apf["effector_error_cm"]["p95"] <= 0.1
    given = evaluate(db_path, clips, methods=["apf"], effectors=EFFECTORS, full_body=True)
    assert given["methods"]["apf"]["heading_error_deg"]["p95"] <= 1.0, "the given heading is the true one"


@needs_library
def test_drags_around_a_free_root_report_flips_and_planted_feet(db_path):
    db = posefield.PoseDatabase.load(db_path)
    report = evaluate_drag(db, ["apf"], EFFECTORS, 2, 3, full_body=True, free_root=True)
    assert report["roots"] == "free" and report["full_body"]
    apf = report["methods"]["apf"]
    assert apf["root_flips"] == 0
    assert apf["foot_skate_cm"] <= 0.05
    assert apf["effector_error_cm"]["p95"] <= 0.25, "two paths: the 40-path figure is in docs/evaluation.md"


@needs_library
def test_the_viewers_full_body_session_turns_to_a_target_behind(db_path):
    from posefield.viewer.session import Session

    db = posefield.PoseDatabase.load(db_path)
    session = Session(db, rate_hz=30.0, full_body=True)
    first = session.step()
    session.set_target(session.from_character_cm(np.array([-10.0, 10.0, -45.0])))
    frames = [session.step() for _ in range(120)]
    roots = np.array([first.root, *(f.root for f in frames)])
    turned = _headings(roots, db.skeleton.up)
    assert abs(turned[-1] - turned[0]) >= 90.0, turned[-1] - turned[0]
    assert np.abs(np.diff(turned)).max() <= 12.0
    assert frames[-1].residual_cm <= 0.5
