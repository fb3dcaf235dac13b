"""One rig, many characters: a `Rig` retargets a database onto a character once; every `Solver`
and `SolverBatch` made on it shares it and steps exactly as one made on the database would."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import needs_library, training_clips
from posefield import build_database


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> posefield.PoseDatabase:
    """Every 20th training clip of the shared library, the right hand."""
    out = tmp_path_factory.mktemp("rig") / "db.pfdb"
    return build_database(training_clips()[::20], out, progress=False)["database"]


def figure_eight(start: np.ndarray, frames: int = 40) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, frames)
    return start + np.stack([8 * np.sin(t), 6 * np.sin(2 * t), 4 * np.cos(t) - 4], axis=1)


@needs_library
def test_a_solver_on_a_rig_steps_as_one_on_the_database(db):
    rig = posefield.Rig(db)
    on_rig = posefield.Solver(rig, "apf", max_iterations=12)
    on_db = posefield.Solver(db, "apf", max_iterations=12)
    for target in figure_eight(np.asarray(on_db.effector_position)):
        a, b = on_rig.step(target), on_db.step(target)
        assert np.array_equal(a.rotations, b.rotations)
    assert on_rig.settings == on_db.settings
    assert rig.effectors == on_db.effectors


@needs_library
def test_a_batch_on_a_rig_steps_as_solvers_on_it(db):
    rig = posefield.Rig(db)
    batch = posefield.SolverBatch(rig, 3, threads=1)
    lone = posefield.Solver(rig)
    targets = figure_eight(np.asarray(lone.effector_position), 20)
    for target in targets:
        batch.step(np.repeat(target[None], 3, axis=0))
        pose = lone.step(target)
    assert np.array_equal(batch.rotations[2], pose.rotations)


@needs_library
def test_each_setting_goes_to_its_owner(db):
    with pytest.raises(posefield.InvalidInputError, match="setting max_iterations is each character's own"):
        posefield.Rig(db, max_iterations=3)
    rig = posefield.Rig(db)
    with pytest.raises(posefield.InvalidInputError, match="full_body cannot change per character"):
        posefield.Solver(rig, full_body=True)
    with pytest.raises(posefield.InvalidInputError, match="full_body cannot change per character"):
        posefield.SolverBatch(rig, 2, full_body=True)
    with pytest.raises(posefield.InvalidInputError, match="give character to the Rig"):
        posefield.Solver(rig, character=db.skeleton)
    with pytest.raises(posefield.InvalidInputError, match="db must be a PoseDatabase or a Rig, got str"):
        posefield.Solver("db.pfdb")
    with pytest.raises(posefield.InvalidInputError, match="unknown solver setting 'radius'"):
        posefield.Rig(db, radius=3)


@needs_library
def test_the_rig_keeps_its_settings_and_character(db):
    rig = posefield.Rig(db, effectors=["right_hand"], clavicle_weight=0.5)
    assert rig.settings["clavicle_weight"] == 0.5
    assert rig.character.names == db.skeleton.names
    solver = posefield.Solver(rig, "dls", free_root=False)
    assert solver.settings["clavicle_weight"] == 0.5
    assert solver.settings["method"] == "dls"
    assert "Rig(" in repr(rig)
