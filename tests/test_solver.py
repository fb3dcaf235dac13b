"""The Python solver API and `posefield reach`."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import DATA, needs_library, run_cli, training_clips
from posefield.build import build_database
from posefield.reach import reach, read_path, shape_path


@pytest.fixture(scope="module")
def db(tmp_path_factory):
    out = tmp_path_factory.mktemp("solver") / "db.pfdb"
    build_database(training_clips()[::10], out, effectors=["right_hand", "left_hand"], progress=False)
    return posefield.PoseDatabase.load(out)


@needs_library
def test_step_meets_targets_and_reports(db):
    solver = posefield.Solver(db)
    start = np.array(solver.effector_position)
    hand = db.skeleton.joint("right_hand")
    for f in range(60):
        target = start + [8 * np.sin(f / 10), 5 * np.sin(f / 5), 0]
        pose = solver.step(target)
        np.testing.assert_allclose(pose.positions("world")[hand], target, atol=0.01)
        step = solver.last_step
        assert step.reached and step.residual_cm < 0.01
    indices, weights = solver.candidates
    assert len(indices) == len(weights) > 0
    assert weights.sum() == pytest.approx(1.0)
    assert np.all(np.linalg.norm(pose.rotations, axis=1) == pytest.approx(1.0))


@needs_library
def test_root_moves_the_character(db):
    solver = posefield.Solver(db, "dls")
    root = np.array(solver.root)
    target = np.array(solver.effector_position) + [100, 0, 0]
    moved = root.copy()
    moved[0] += 100
    pose = solver.step(target, root=moved)
    assert solver.last_step.reached
    np.testing.assert_allclose(pose.positions("world")[db.skeleton.root], moved[:3], atol=1e-9)
    matrix = np.eye(4)
    matrix[:3, 3] = moved[:3] + [0, 0, 50]
    solver.step(target + [0, 0, 50], root=matrix)
    assert np.allclose(solver.root[:3], moved[:3] + [0, 0, 50])


@needs_library
def test_follow_other_effector_and_reset(db):
    solver = posefield.Solver(db, effector="left_hand")
    assert solver.effector == "Hand_L"
    targets = shape_path(posefield.Solver(db), "circle", seconds=1.0) + [40, 0, 0]
    motion = solver.follow(targets)
    assert motion.num_frames == len(targets)
    hand = db.skeleton.joint("left_hand")
    error = np.linalg.norm(motion.world_positions()[:, hand] - targets, axis=1)
    assert np.median(error) < 0.01
    neutral = db.pose(db.neutral)
    solver.reset(neutral)
    np.testing.assert_allclose(np.abs(solver.pose.rotations[2:]), np.abs(neutral.rotations[2:]), atol=1e-6)


@needs_library
@pytest.mark.parametrize("full_body", [False, True])
def test_reset_at_a_pose_and_its_root_puts_the_body_where_the_pose_is(db, full_body):
    """Regression: reset(pose) alone leaves the default root, so the effectors it reports lie
    where the pose's body would at that root (the Blender add-on's hand was 5.4 degrees off)."""
    clip = posefield.load_motion(training_clips()[3]).slice(0, 1)
    pose = clip.pose(0)
    r = clip.skeleton.root
    root = [*pose.positions("world")[r], *pose.orientations("world")[r]]
    solver = posefield.Solver(db, character=clip, effectors=["right_hand", "left_hand"], full_body=full_body)
    hands = [clip.skeleton.joint(name) for name in solver.effectors]
    solver.reset(pose, root=root)
    np.testing.assert_allclose(solver.effector_positions, pose.positions("world")[hands], atol=1e-3)
    same = np.abs(np.sum(solver.effector_rotations * pose.orientations("world")[hands], axis=1))
    np.testing.assert_allclose(same, 1.0, atol=1e-9)
    np.testing.assert_allclose(solver.root, root, atol=1e-9)
    # A step that keeps the root keeps this one (full body: its point on the floor; the height and
    # tilt above it are solved). The clip is Y-up.
    solver.step(pose.positions("world")[hands])
    moved = np.array(solver.root[:3]) - root[:3]
    assert np.hypot(moved[0], moved[2]) < (0.5 if full_body else 1e-9), moved
    before = solver.pose.rotations.copy()
    with pytest.raises(posefield.InvalidInputError, match="root"):
        solver.reset(None, root=[0, 0, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(solver.pose.rotations, before)


@needs_library
def test_bad_input_is_rejected_clearly(db):
    solver = posefield.Solver(db)
    for bad in ([np.nan, 0, 0], [np.inf, 0, 0], [1e9, 0, 0], [1, 2]):
        with pytest.raises(posefield.InvalidInputError):
            solver.step(bad)
    with pytest.raises(posefield.InvalidInputError, match="root"):
        solver.step([0, 100, 0], root=[0, 0, np.nan, 0, 0, 0, 1])
    with pytest.raises(posefield.InvalidInputError, match="'Hnad'"):
        posefield.Solver(db, effector="Hnad")
    with pytest.raises(posefield.InvalidInputError, match="unknown solver setting 'radius'"):
        posefield.Solver(db, radius=3)
    with pytest.raises(posefield.InvalidInputError, match="method 'ik' unknown"):
        posefield.Solver(db, "ik")
    with pytest.raises(posefield.InvalidInputError, match="radius_cm must be a positive"):
        posefield.Solver(db, radius_cm=-1)


@needs_library
def test_never_nan_out_of_reach_and_through_the_body(db):
    solver = posefield.Solver(db)
    root = np.array(solver.root[:3])
    for target in ([root + [0, 0, 0]] * 10) + ([root + [-900, 50, 0]] * 30) + ([root + [0, -200, 300]] * 30):
        pose = solver.step(target)
        assert np.all(np.isfinite(pose.rotations)) and np.all(np.isfinite(pose.translations))
    assert not solver.last_step.reached


@needs_library
def test_reach_cli_writes_a_bvh_our_reader_loads(db, tmp_path):
    path = tmp_path / "db.pfdb"
    db.save(path)
    out = tmp_path / "reach.bvh"
    result = run_cli("reach", str(path), "--shape", "figure8", "--seconds", "2", "-o", str(out))
    assert result.returncode == 0, result.stderr
    assert "0 frames out of reach" in result.stdout
    motion = posefield.load_motion(out)
    assert motion.num_frames == 60 and motion.skeleton.names == db.skeleton.names
    csv = tmp_path / "path.csv"
    line = shape_path(posefield.Solver(db), "line", seconds=1)
    csv.write_text("x,y,z\n" + "\n".join(f"{x},{y},{z}" for x, y, z in line))
    result = run_cli("reach", str(path), "--path", str(csv), "-o", str(tmp_path / "line.bvh"))
    assert result.returncode == 0, result.stderr
    csv.write_text("x,y,z\n1,2,three\n")
    result = run_cli("reach", str(path), "--path", str(csv), "-o", str(tmp_path / "bad.bvh"))
    assert result.returncode != 0 and f"{csv}:2: 'three' is not a number; expected three numbers" in result.stderr
    assert not (tmp_path / "bad.bvh").exists()


def test_reach_on_a_tiny_rig(tmp_path):
    out = tmp_path / "tiny.pfdb"
    build_database([DATA / "arm_yup_cm.bvh"], out, progress=False)
    db = posefield.PoseDatabase.load(out)
    solver = posefield.Solver(db)
    motion, summary = reach(solver, shape_path(solver, "circle", size_cm=4, seconds=1))
    assert summary["frames"] == 30 and motion.num_frames == 30


def test_path_files_name_the_line_and_token_that_do_not_parse(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("1,2,3\n4,5,6\n")
    np.testing.assert_allclose(read_path(csv, "m", 1.0), [[100, 200, 300], [400, 500, 600]])
    csv.write_text("x,y,z\n1,2,3\n")  # a header of names
    assert read_path(csv).shape == (1, 3)
    csv.write_text("1,2,oops\n1,2,3\n")  # a first row that does not parse is no header
    with pytest.raises(posefield.InvalidInputError, match=r"p.csv:1: 'oops' is not a number"):
        read_path(csv)
    csv.write_text("1,2\n")
    with pytest.raises(posefield.InvalidInputError, match=r"p.csv:1: 2 values; expected three numbers"):
        read_path(csv)
    csv.write_text("x,y,z\n")
    with pytest.raises(posefield.InvalidInputError, match="no targets found"):
        read_path(csv)
