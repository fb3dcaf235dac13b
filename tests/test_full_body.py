"""Full-body mode that holds up: on locomotion (the regression of feet left behind dragging the
root to the floor), and against the floor (no joint below it, planted soles that stay put)."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import needs_library, training_clips, validation_clips
from posefield.build import build_database
from posefield.evaluate import evaluate

HANDS = ["right_hand", "left_hand"]
#: Locomotion and turning clips first: where full-body mode used to fail (feet planted for good,
#: the root dragged down to them, flips), then standing ones.
KINDS = ("walk_", "walk-turn-left", "walk-turn-right", "run_", "wave-both", "raise-up-both")


@pytest.fixture(scope="module")
def hands_db(tmp_path_factory):
    out = tmp_path_factory.mktemp("full_body") / "hands.pfdb"
    build_database(training_clips(), out, effectors=HANDS, progress=False)
    return out


def locomotion_clips() -> list:
    clips = validation_clips()
    return [next(p for p in clips if kind in p.name and p.stem.endswith(end)) for kind in KINDS for end in ("9", "0")]


@needs_library
def test_two_hands_in_full_body_mode_hold_up_on_walking_running_and_turning(hands_db):
    clips = locomotion_clips()
    assert sum("walk" in p.name or "run" in p.name for p in clips) >= 8
    report = evaluate(hands_db, clips, methods=["apf", "dls"], effectors=HANDS, full_body=True)
    apf, dls = report["methods"]["apf"], report["methods"]["dls"]
    assert apf["root_flips"] == 0
    assert apf["root_error_cm"] <= 3.0
    assert apf["effector_error_cm"]["p95"] <= 0.05
    assert apf["pops_excess_per_1000"] <= 1.0
    assert apf["mpjpe_upper_cm"] <= 0.8 * dls["mpjpe_upper_cm"]
    assert apf["below_floor_max_cm"] <= 0.5
    # The free legs are placed on their footings, exempt from the limits' projection; the thigh
    # turns about its bone so that the knee bends within its limits (345 frames in 1,000 outside
    # the limits here before that, 302 after), and a running body's feet step fast enough to keep
    # up with it (the regression: at the step speed alone its planted foot was left behind, the
    # hip stretched up to 38 degrees beyond its limits; 76 in 1,000 after, ankles the most).
    assert apf["limit_violations_per_1000"] <= 100
    for clip in report["clips_detail"]:
        assert clip["methods"]["apf"]["root_error_cm"] < 5.0, clip["file"]


def _body_and_toes(skeleton) -> list[int]:
    roles = skeleton.roles
    names = [*skeleton.roles["spine"], *(roles[r] for r in roles if r != "spine")]
    return sorted({skeleton.joint(n) for n in names})


def _planted_toe_turns(world: np.ndarray, ankle: int, toe: int) -> float:
    """The largest turn (degrees) of the ankle-to-toe direction while the ankle stays put, from
    where it was when it last planted."""
    worst, since = 0.0, 0
    direction = world[:, toe] - world[:, ankle]
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    for f in range(1, len(world)):
        if np.linalg.norm(world[f, ankle] - world[f - 1, ankle]) > 1e-3:
            since = f
            continue
        cos = float(np.clip(direction[f] @ direction[since], -1, 1))
        worst = max(worst, np.degrees(np.arccos(cos)))
    return worst


@needs_library
@pytest.mark.parametrize("height_cm", [2.0, 15.0, 40.0])
def test_low_and_far_targets_keep_every_joint_above_the_floor_and_soles_planted(hands_db, height_cm):
    db = posefield.PoseDatabase.load(hands_db)
    skeleton = db.skeleton
    roles = skeleton.roles
    checked = _body_and_toes(skeleton)
    feet = [(skeleton.joint(roles[f"{s}_foot"]), skeleton.joint(roles[f"{s}_toe"])) for s in ("left", "right")]
    for forward_cm in (20.0, 45.0, 70.0):
        for side_cm in (-40.0, 0.0, 40.0):
            solver = posefield.Solver(db, effectors=HANDS, full_body=True)
            start = np.array(solver.effector_positions)
            # Both hands to a point low in front (the character faces +z; its right is -x).
            goal = np.array([[side_cm - 12, height_cm, forward_cm], [side_cm + 12, height_cm, forward_cm]])
            frames = []
            for i in range(90):
                pose = solver.step(start + (goal - start) * min(1.0, i / 45))
                frames.append(pose.positions("world"))
            world = np.asarray(frames)
            lowest = world[:, checked, 1].min()
            assert lowest >= -0.5, f"target ({side_cm}, {height_cm}, {forward_cm}): a joint {lowest:.2f} cm low"
            for ankle, toe in feet:
                turn = _planted_toe_turns(world, ankle, toe)
                assert turn <= 10.0, f"target ({side_cm}, {height_cm}, {forward_cm}): a planted foot turned {turn:.1f}°"
