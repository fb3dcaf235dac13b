"""Beyond the paper: several effectors, full-body mode, dragged targets, crouching."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest

import posefield
from conftest import SHARED, needs_library, run_cli, training_clips, validation_clips
from posefield.build import build_database
from posefield.evaluate import run_eval

FIVE = ["right_hand", "left_hand", "right_foot", "left_foot", "head"]
SCHEMA = json.loads((SHARED / "docs" / "eval.schema.json").read_text()) if SHARED.exists() else None


@pytest.fixture(scope="module")
def five_db(tmp_path_factory):
    out = tmp_path_factory.mktemp("beyond") / "five.pfdb"
    build_database(training_clips(), out, effectors=FIVE, progress=False)
    return out


@needs_library
def test_both_hands(five_db):
    report = run_eval(five_db, validation_clips()[::3], methods=["apf", "dls"], effectors=["right_hand", "left_hand"])
    jsonschema.validate(report, SCHEMA)
    apf, dls = report["methods"]["apf"], report["methods"]["dls"]
    assert report["effectors"] == ["right_hand", "left_hand"]
    assert apf["mpjpe_cm"] <= 0.6 * dls["mpjpe_cm"]
    for hand in ("right_hand", "left_hand"):
        assert apf["effector_error_by_effector_cm"][hand]["p95"] <= 0.1


@needs_library
def test_five_points_full_body(five_db):
    report = run_eval(five_db, validation_clips()[::3], methods=["apf"], effectors=FIVE, full_body=True)
    jsonschema.validate(report, SCHEMA)
    apf = report["methods"]["apf"]
    assert apf["mpjpe_cm"] < 4
    assert apf["foot_skate_cm"] < 0.5
    assert apf["root_flips"] == 0
    assert apf["pops_excess_per_1000"] <= 0.5
    assert apf["root_error_cm"] < 2


@needs_library
def test_dragged_targets(tmp_path):
    db = tmp_path / "db.pfdb"
    build_database(training_clips(), db, progress=False)
    out = tmp_path / "drag.json"
    result = run_cli("eval", str(db), "--drag", "10", "--seed", "3", "--methods", "apf,dls", "--json", str(out))
    assert result.returncode == 0, result.stderr
    drag = json.loads(out.read_text())["drag"]
    assert drag["paths"] == 10 and drag["frames"] == 3000
    assert 0.05 <= drag["out_of_reach_fraction"] <= 0.2
    apf, dls = drag["methods"]["apf"], drag["methods"]["dls"]
    assert apf["effector_error_cm"]["p95"] <= 0.1
    assert apf["pops_per_1000"] <= 1
    assert dls["pops_per_1000"] > apf["pops_per_1000"]
    again = run_cli("eval", str(db), "--drag", "10", "--seed", "3", "--methods", "apf,dls", "--json", str(out))
    assert json.loads(out.read_text())["drag"]["methods"]["apf"]["effector_error_cm"] == apf["effector_error_cm"]
    assert again.returncode == 0


@needs_library
def test_a_low_target_makes_the_character_crouch(five_db):
    db = posefield.PoseDatabase.load(five_db)
    solver = posefield.Solver(db, full_body=True)
    skeleton = db.skeleton
    hips_standing = solver.root[1]
    hand = np.array(solver.effector_position)
    # In front of the character (its forward is +z at the default root), 20 cm above the floor.
    target = np.array([hand[0], 20.0, solver.root[2] + 30.0])
    for i in range(150):
        pose = solver.step(hand + (target - hand) * min(1.0, i / 60))
    positions = pose.positions("world")
    assert solver.last_step.reached
    assert solver.root[1] < hips_standing - 20, "the hips come down"
    shoulder, hand_now = positions[skeleton.joint("right_upper_arm")], positions[skeleton.joint("right_hand")]
    reach = np.linalg.norm(skeleton.offsets[skeleton.joint("right_forearm")]) + np.linalg.norm(
        skeleton.offsets[skeleton.joint("right_hand")]
    )
    assert np.linalg.norm(hand_now - shoulder) < 0.995 * reach, "the arm is not overstretched"
    for foot in ("left_foot", "right_foot"):
        assert positions[skeleton.joint(foot)][1] > -1, "feet stay on or above the floor"


@needs_library
def test_several_targets_api(five_db):
    db = posefield.PoseDatabase.load(five_db)
    solver = posefield.Solver(db, effectors=["right_hand", "left_hand"], effector_weights=[1.0, 0.5])
    start = np.array(solver.effector_positions)
    assert start.shape == (2, 3)
    for f in range(30):
        solver.step(start + [[0, f * 0.3, 0], [0, 0, f * 0.2]])
    assert max(solver.residuals_cm) < 0.01
    motion = solver.follow(np.repeat(start[None], 5, axis=0))
    assert motion.num_frames == 5
    with pytest.raises(posefield.InvalidInputError, match=r"targets: 3 given, 6 \(x, y, z for each of 2"):
        solver.step([0, 100, 0])
    with pytest.raises(posefield.InvalidInputError, match="not in this database"):
        posefield.Solver(db, effectors=["right_hand", "left_shin"])
