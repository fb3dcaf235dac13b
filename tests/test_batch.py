"""The batch solver: every character steps as a lone `Solver` does (bit for bit), on any number of
threads; shapes, resets, per-character settings and bad input (property tests with hypothesis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import posefield
from conftest import library_clips, needs_library, validation_clips
from posefield.build import build_database


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> posefield.PoseDatabase:
    """Every 12th clip of the shared library, both hands."""
    out = tmp_path_factory.mktemp("batch") / "poses.pfdb"
    return build_database(library_clips()[::12], out, effectors=["right_hand", "left_hand"], progress=False)["database"]


@pytest.fixture(scope="module")
def clips() -> list[posefield.Motion]:
    """Held-out clips: their hand paths are the targets, their hips the roots."""
    motions = (posefield.load_motion(p) for p in validation_clips()[::5])
    return [m.slice(0, 80) for m in motions if m.num_frames >= 80][:6]


def paths(clips: list[posefield.Motion], count: int, db: posefield.PoseDatabase, effectors: int) -> tuple:
    """Character k's targets and roots: clip k's hands and hips, each character a few frames
    further along (frames, count, effectors, 3) and (frames, count, 7)."""
    skeleton = db.skeleton
    hands = [skeleton.joint(str(skeleton.roles[h])) for h in ("right_hand", "left_hand")[:effectors]]
    targets, roots = [], []
    for k in range(count):
        clip = clips[k % len(clips)].slice(k // len(clips) * 3, 45 + k // len(clips) * 3)
        world = clip.positions("world")
        targets.append(world[:, hands])
        roots.append(np.hstack([world[:, skeleton.root], clip.orientations("world")[:, skeleton.root]]))
    return np.stack(targets, axis=1), np.stack(roots, axis=1)


def lone_solvers(db, count, **kwargs) -> list[posefield.Solver]:
    return [posefield.Solver(db, **kwargs) for _ in range(count)]


@needs_library
@pytest.mark.parametrize(
    ("kwargs", "effectors", "with_roots"),
    [
        ({}, 1, True),
        ({}, 1, False),
        ({"method": "dls"}, 1, True),
        ({"effectors": ["right_hand", "left_hand"]}, 2, True),
        ({"effectors": ["right_hand", "left_hand"], "full_body": True}, 2, False),
    ],
)
def test_a_batch_steps_each_character_as_a_lone_solver(db, clips, kwargs, effectors, with_roots):
    count = 9
    targets, roots = paths(clips, count, db, effectors)
    batch = posefield.SolverBatch(db, count, threads=2, **kwargs)
    lone = lone_solvers(db, count, **kwargs)
    for f in range(len(targets)):
        given = targets[f] if effectors > 1 else targets[f][:, 0]
        batch.step(given, roots[f] if with_roots else None)
        poses = [s.step(given[k], roots[f][k] if with_roots else None) for k, s in enumerate(lone)]
    assert np.array_equal(batch.rotations, np.stack([p.rotations for p in poses]))
    assert np.array_equal(batch.translations, np.stack([p.translations for p in poses]))
    assert np.array_equal(batch.positions("world"), np.stack([p.positions("world") for p in poses]))
    assert np.array_equal(batch.positions("model"), np.stack([p.positions("model") for p in poses]))
    assert np.array_equal(batch.roots, np.array([s.root for s in lone]))
    assert np.array_equal(batch.residuals_cm, np.array([s.residuals_cm for s in lone]))
    assert np.array_equal(batch.reached, np.array([s.last_step.reached for s in lone]))
    # Nine characters on six clips went nine ways.
    assert len({batch.rotations[k].tobytes() for k in range(count)}) == count


@needs_library
def test_aimed_batch_steps_each_character_as_a_lone_solver(db, clips):
    """Orientations and look-at points, one per character, as lone solvers take them."""
    count, kwargs = 5, {"effectors": ["right_hand", "left_hand"]}
    targets, roots = paths(clips, count, db, 2)
    batch = posefield.SolverBatch(db, count, **kwargs)
    lone = lone_solvers(db, count, **kwargs)
    heads = roots[:, :, :3] + [0, 160, 60]
    turn = np.array([0.0, 0.0, np.sin(0.3), np.cos(0.3)])
    for f in range(len(targets)):
        orientation = np.tile(turn, (count, 2, 1))
        batch.step(targets[f], roots[f], orientation=orientation, look_at=heads[f], orientation_weight=0.5)
        for k, s in enumerate(lone):
            s.step(
                targets[f][k],
                roots[f][k],
                orientation=list(orientation[k]),
                look_at=heads[f][k],
                orientation_weight=0.5,
            )
    assert np.array_equal(batch.rotations, np.stack([s.pose.rotations for s in lone]))
    # The aims steer: the same steps without them end elsewhere. (How well a lone solver meets
    # them is test_orientation's; a point behind a character is met only within its limits.)
    plain = posefield.SolverBatch(db, count, **kwargs)
    for f in range(len(targets)):
        plain.step(targets[f], roots[f])
    assert not np.allclose(plain.rotations, batch.rotations, atol=1e-3)
    assert min(s.last_step.look_at_error_deg for s in lone) < 1.0


@needs_library
def test_bad_aims_name_the_character_and_move_nobody(db):
    batch = posefield.SolverBatch(db, 3, effectors=["right_hand", "left_hand"])
    before = batch.rotations.copy()
    good = np.tile(posefield.Solver(db, effectors=["right_hand", "left_hand"]).effector_positions, (3, 1, 1))
    unit = np.tile([0.0, 0.0, 0.0, 1.0], (3, 2, 1))
    head = batch.positions("world")[1, batch.character.joint(str(batch.character.roles["head"]))]
    cases = [
        ({"orientation": unit[:, 0]}, r"orientation must have shape \(3, 2, 4\)"),
        ({"orientation": unit * [1, 1, 1, 2]}, "character 0: orientation 0 must be a finite unit quaternion"),
        ({"look_at": np.zeros((2, 3))}, r"look_at must have shape \(3, 3\) or \(3,\)"),
        ({"look_at": np.array([[0, 0, 500.0], head, [0, 0, 500.0]])}, "character 1: the look-at point"),
        ({"orientation": unit, "orientation_weight": -1.0}, "orientation_weight must be finite and non-negative"),
        ({"orientation_weight": float("nan")}, "orientation_weight must be finite and non-negative, got NaN"),
        ({"orientation_weight": float("inf")}, "orientation_weight must be finite and non-negative, got inf"),
    ]
    for aims, message in cases:
        with pytest.raises(posefield.InvalidInputError, match=message):
            batch.step(good, **aims)
    assert np.array_equal(batch.rotations, before)


@needs_library
def test_threads_do_not_change_a_step(db, clips):
    targets, roots = paths(clips, 40, db, 1)
    batches = [posefield.SolverBatch(db, 40, threads=t) for t in (1, 2, 3)] + [posefield.SolverBatch(db, 40)]
    assert [b.threads for b in batches[:3]] == [1, 2, 3]
    for f in range(len(targets)):
        for b in batches:
            b.step(targets[f][:, 0], roots[f])
    for b in batches[1:]:
        assert np.array_equal(b.rotations, batches[0].rotations)


@needs_library
def test_reset_one_or_all(db, clips):
    targets, _ = paths(clips, 4, db, 1)
    batch = posefield.SolverBatch(db, 4)
    neutral = batch.rotations.copy()
    for f in range(10):
        batch.step(targets[f][:, 0])
    batch.reset(2)
    after = batch.rotations
    assert np.array_equal(after[2], neutral[2]) and not np.array_equal(after[1], neutral[1])
    batch.reset()
    assert np.array_equal(batch.rotations, neutral)


@needs_library
def test_settings_per_character(db, clips):
    batch = posefield.SolverBatch(db, 3, effectors=["right_hand"], radius_cm=10.0)
    batch.set_settings(1, method="dls", max_iterations=5)
    assert batch.settings(1)["method"] == "dls" and batch.settings(1)["max_iterations"] == 5
    assert batch.settings(0)["method"] == "apf" and batch.settings(1)["radius_cm"] == 10.0
    # Character 1 now steps as a lone dls solver does.
    targets, _ = paths(clips, 3, db, 1)
    lone = posefield.Solver(db, "dls", effectors=["right_hand"], radius_cm=10.0, max_iterations=5)
    for f in range(20):
        batch.step(targets[f][:, 0])
        pose = lone.step(targets[f][1, 0])
    assert np.array_equal(batch.rotations[1], pose.rotations)
    for name in posefield.SolverBatch.SHARED_SETTINGS:
        with pytest.raises(posefield.InvalidInputError, match=f"{name} cannot change per character"):
            batch.set_settings(0, **changed(name))
    with pytest.raises(posefield.InvalidInputError, match="unknown solver setting 'radius'"):
        batch.set_settings(0, radius=3)
    with pytest.raises(posefield.InvalidInputError, match="radius_cm"):
        batch.set_settings(0, radius_cm=-1)


def changed(name: str) -> dict:
    """A value of a shared setting other than its default."""
    values = {
        "effector": "left_hand",
        "effectors": ["left_hand"],
        "effector_weights": [2.0],
        "full_body": True,
        "motion_matching": True,
        "learned_heading": False,
        "clavicle_weight": 0.5,
        "spine_ik_weight": 0.5,
        "floor_cm": 3.0,
        "frame_time_s": 0.01,
        "limit_margin_deg": 10.0,
        "look_at_joint": "neck",
        "look_at_axis": [0.0, 0.0, 1.0],
    }
    return {name: values[name]}


@needs_library
def test_bad_input_names_the_expected_shape_and_moves_nobody(db):
    batch = posefield.SolverBatch(db, 3, effectors=["right_hand", "left_hand"])
    before = batch.rotations.copy()
    start = posefield.Solver(db, effectors=["right_hand", "left_hand"]).effector_positions
    good = np.tile(start, (3, 1, 1))
    cases = [
        (good[:2], None, r"targets must have shape \(3, 2, 3\) \(characters, effectors, xyz\), got \(2, 2, 3\)"),
        (good[:, 0], None, r"shape \(3, 2, 3\).*got \(3, 3\)"),
        ("nope", None, "targets must be numbers"),
        (np.where(np.arange(3)[:, None, None] == 1, np.nan, good), None, "character 1: target must be finite"),
        (good + [[[0, 0, 0]], [[0, 0, 0]], [[1e9, 0, 0]]], None, "character 2: target is too far"),
        (good, np.zeros((3, 6)), r"roots must have shape \(3, 7\).*got \(3, 6\)"),
        (good, np.zeros((3, 7)), "character 0: root rotation must be a finite non-zero quaternion"),
        (good, np.full((3, 7), np.inf), "character 0: root translation must be finite"),
    ]
    for targets, roots, message in cases:
        with pytest.raises(posefield.InvalidInputError, match=message):
            batch.step(targets, roots)
    assert np.array_equal(batch.rotations, before)
    for kwargs, message in [
        ({"count": 0}, "count must be 1 to 1000000, got 0"),
        ({"count": -5}, "count must be 1 to 1000000, got -5"),
        ({"count": 2, "threads": 0}, "threads must be 1 to 1024, got 0"),
        ({"count": 2, "method": "nope"}, "method 'nope' unknown"),
        ({"count": 2, "bogus": 1}, "unknown solver setting 'bogus'"),
    ]:
        with pytest.raises(posefield.InvalidInputError, match=message):
            posefield.SolverBatch(db, **kwargs)
    for index in (3, -1):
        with pytest.raises(posefield.InvalidInputError, match=f"character {index} out of range"):
            batch.reset(index)
    with pytest.raises(posefield.InvalidInputError, match="space 'nowhere'"):
        batch.positions("nowhere")


@needs_library
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    count=st.integers(1, 12),
    two=st.booleans(),
    steps=st.integers(0, 3),
    reset=st.none() | st.integers(0, 11),
    seed=st.integers(0, 2**32 - 1),
)
def test_shapes_and_reset_properties(db, count, two, steps, reset, seed):
    effectors = ["right_hand", "left_hand"] if two else ["right_hand"]
    e, joints = len(effectors), len(db.skeleton)
    batch = posefield.SolverBatch(db, count, effectors=effectors)
    neutral = batch.rotations.copy()
    rng = np.random.default_rng(seed)
    start = np.asarray(posefield.Solver(db, effectors=effectors).effector_positions)
    for _ in range(steps):
        batch.step(start + rng.normal(0.0, 20.0, (count, e, 3)), None)
    assert batch.rotations.shape == (count, joints, 4) and batch.translations.shape == (count, joints, 3)
    assert batch.positions("world").shape == batch.positions("model").shape == (count, joints, 3)
    assert batch.roots.shape == (count, 7) and batch.residuals_cm.shape == (count, e)
    assert batch.reached.shape == (count,) and batch.reached.dtype == bool
    assert np.allclose(np.linalg.norm(batch.rotations, axis=-1), 1.0)
    if reset is not None and reset < count:
        moved = batch.rotations.copy()
        batch.reset(reset)
        others = np.arange(count) != reset
        assert np.array_equal(batch.rotations[reset], neutral[reset])
        assert np.array_equal(batch.rotations[others], moved[others])
    batch.reset()
    assert np.array_equal(batch.rotations, neutral)
