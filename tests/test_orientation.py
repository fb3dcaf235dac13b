"""Orientation goals and look-at: met with the targets, honoured by every method, bad input
refused clearly; and the protocol's --orientation and --look-at figures on held-out clips."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import CMU, needs_library, training_clips, validation_clips
from posefield import InvalidInputError
from posefield.build import build_database
from posefield.evaluate import evaluate


@pytest.fixture(scope="module")
def db_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("orientation") / "db.pfdb"
    build_database(training_clips()[::10], out, effectors=["right_hand", "left_hand"], progress=False)
    return out


@pytest.fixture(scope="module")
def db(db_path):
    return posefield.PoseDatabase.load(db_path)


def rotation_about(axis, degrees) -> np.ndarray:
    """A quaternion (x, y, z, w)."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    half = np.radians(degrees) / 2
    return np.array([*(axis * np.sin(half)), np.cos(half)])


def times(a, b) -> np.ndarray:
    """The quaternion product a b (x, y, z, w)."""
    (ax, ay, az, aw), (bx, by, bz, bw) = a, b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def matrix_of(q) -> np.ndarray:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def angle_deg(a, b) -> float:
    return float(np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(a, b)))))))


@needs_library
@pytest.mark.parametrize("method", ["apf", "dls"])
@pytest.mark.parametrize("as_matrix", [False, True])
def test_an_orientation_goal_is_met_with_the_target(db, method, as_matrix):
    solver = posefield.Solver(db, method, effector="right_hand")
    start = np.array(solver.effector_position)
    rest = np.array(solver.effector_rotations[0])
    hand = db.skeleton.joint("right_hand")
    for f in range(60):
        target = start + [6 * np.sin(f / 10), 4 * np.sin(f / 7), 3]
        goal = times(rotation_about([1, 0.5, 0.2], 25 * min(1.0, f / 20)), rest)
        pose = solver.step(target, orientation=matrix_of(goal) if as_matrix else goal)
    step = solver.last_step
    assert step.residual_cm < 0.05 and step.orientation_error_deg < 0.5, step
    np.testing.assert_allclose(pose.positions("world")[hand], target, atol=0.05)
    assert angle_deg(solver.effector_rotations[0], goal) < 0.5
    assert np.all(np.isfinite(pose.rotations))


@needs_library
def test_several_effectors_take_one_orientation_each_or_none_and_the_full_body_looks(db):
    solver = posefield.Solver(db, effectors=["right_hand", "left_hand"], full_body=True)
    start = np.array(solver.effector_positions)
    left = np.array(solver.effector_rotations[1])
    goal = times(rotation_about([0, 1, 0], 30), left)
    eye = solver.pose.positions("world")[db.skeleton.joint("head")]
    for f in range(45):
        solver.step(start + [0, 0, f * 0.2], orientation=[None, goal], look_at=eye + [-50, 10, 100])
    step = solver.last_step
    assert step.residual_cm < 0.05 and step.orientation_error_deg < 0.5, step
    assert step.look_at_error_deg < 1.0, step
    assert angle_deg(solver.effector_rotations[1], goal) < 0.5


@needs_library
@pytest.mark.parametrize("method", ["apf", "dls", "nearest"])
def test_the_head_looks_at_a_point_and_saturates_smoothly_beyond_its_reach(db, method):
    solver = posefield.Solver(db, method)
    joint, _ = solver.gaze
    assert joint == db.skeleton.names[db.skeleton.joint("head")]
    target = np.array(solver.effector_position)
    head = db.skeleton.joint("head")
    eye = solver.pose.positions("world")[head]
    # The body's forward is +z (the rig's reference): a point ahead, up and to the side.
    ahead = eye + [40, 30, 100]
    for _ in range(30):
        solver.step(target, look_at=ahead)
    assert solver.last_step.look_at_error_deg < 1.0, solver.last_step
    # Behind the body: the gaze turns as far as the limits let it, nothing turns inside out.
    errors = []
    for f in range(60):
        behind = eye + 100 * np.array([np.sin(np.radians(3 * f)), 0, np.cos(np.radians(3 * f))])
        pose = solver.step(target, look_at=behind)
        errors.append(solver.last_step.look_at_error_deg)
        assert np.all(np.isfinite(pose.rotations))
    assert max(np.diff(errors)) < 10, errors
    assert errors[-1] > 10


@needs_library
def test_bad_orientations_and_look_at_points_are_refused_clearly(db):
    solver = posefield.Solver(db)
    target = solver.effector_position
    eye = solver.pose.positions("world")[db.skeleton.joint("head")]
    cases = [
        ({"orientation": [0, 0, 0, 2]}, "unit quaternion"),
        ({"orientation": [np.nan, 0, 0, 1]}, "unit quaternion"),
        ({"orientation": [1, 0, 0]}, "quaternion (x, y, z, w) or a 3x3 matrix"),
        ({"orientation": np.eye(3) * 2}, "rotation matrix"),
        ({"orientation": np.diag([1.0, 1.0, -1.0])}, "rotation matrix"),
        ({"look_at": eye}, "no direction"),
        ({"look_at": [np.nan, 0, 0]}, "finite"),
        ({"orientation": [0, 0, 0, 1], "orientation_weight": -1}, "non-negative"),
        # A weight that cannot be used is refused whether or not an orientation comes with it.
        ({"orientation_weight": np.nan}, "orientation_weight must be finite and non-negative, got NaN"),
        ({"orientation_weight": np.inf}, "orientation_weight must be finite and non-negative, got inf"),
        ({"orientation": [0, 0, 0, 0]}, "unit quaternion"),
    ]
    for kwargs, says in cases:
        with pytest.raises(InvalidInputError, match=says.replace("(", r"\(").replace(")", r"\)")):
            solver.step(target, **kwargs)
    two = posefield.Solver(db, effectors=["right_hand", "left_hand"])
    with pytest.raises(InvalidInputError, match="one entry per effector"):
        two.step(two.effector_positions, orientation=[[0, 0, 0, 1]])
    assert np.all(np.isfinite(solver.step(target).rotations))


@needs_library
def test_the_protocol_with_orientations_and_a_look_at_meets_both(db_path):
    clips = validation_clips()[::40]
    report = evaluate(db_path, clips, methods=["apf", "dls"], orientation=True, look_at=True)
    apf, dls = report["methods"]["apf"], report["methods"]["dls"]
    assert report["orientation"] and report["look_at"]
    assert apf["orientation_error_deg"]["p95"] <= 1.0, apf["orientation_error_deg"]
    assert apf["effector_error_cm"]["p95"] <= 0.05
    assert apf["look_at_error_deg"]["p95"] <= 2.0, apf["look_at_error_deg"]
    assert apf["limit_violations_per_1000"] == 0 and dls["limit_violations_per_1000"] == 0
    assert apf["mpjpe_upper_cm"] < dls["mpjpe_upper_cm"]


@needs_library
@pytest.mark.skipif(not CMU.exists(), reason="../shared/motion/cmu-cc not found")
def test_on_a_rig_the_library_never_showed_the_limits_stay_off_and_the_aims_are_met(db_path):
    """Regression: a Bandai-Namco database on a CMU character held it in Bandai's limits, whose
    canonical twists differ from CMU's (every CMU frame lay outside them): gaze p95 17 degrees,
    orientation p95 2 degrees, 17.5 excess pops per 1,000 frames on 8 clips."""
    clip = sorted(CMU.glob("005_*.bvh"))[0]
    db = posefield.PoseDatabase.load(db_path)
    assert posefield.Solver(db).limits_on
    assert not posefield.Solver(db, character=posefield.load_motion(clip)).limits_on
    assert not posefield.Solver(db, limits=False).limits_on
    report = evaluate(db_path, [clip], methods=["apf"], orientation=True, look_at=True)
    apf = report["methods"]["apf"]
    assert not apf["limits_on"]
    assert apf["look_at_error_deg"]["p95"] < 1.0 and apf["orientation_error_deg"]["p95"] < 1.0
    assert apf["effector_error_cm"]["p95"] < 0.05
