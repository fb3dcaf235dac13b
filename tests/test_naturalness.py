"""Naturalness on dragged targets: the distance of the solved upper body to the nearest real pose of
a reference set of clips, beside the reference's own floor; the root standing or following real
clips."""

from __future__ import annotations

import json

import numpy as np
import pytest

import posefield
from conftest import CMU, needs_library, run_cli, training_clips, validation_clips
from posefield.build import build_database
from posefield.drag import drag_paths, to_root_space
from posefield.evaluate import run_eval


@pytest.fixture(scope="module")
def db_path(tmp_path_factory):
    out = tmp_path_factory.mktemp("natural") / "db.pfdb"
    build_database(training_clips()[::4], out, progress=False)
    return out


def walking_clips():
    return [p for p in validation_clips() if "walk" in p.name][:4]


@needs_library
def test_naturalness_against_held_out_clips_with_moving_roots(db_path, tmp_path):
    reference = [str(p) for p in validation_clips()[::3]]
    out = tmp_path / "drag.json"
    result = run_cli(
        "eval", str(db_path), "--drag", "6", "--seed", "2", "--reference", *reference,
        "--drag-roots", *map(str, walking_clips()), "--json", str(out), "--plot", str(tmp_path / "drag.png"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    drag = json.loads(out.read_text())["drag"]
    assert drag["roots"] == "clips" and drag["reference_clips"] == reference
    floor = drag["reference"]["floor_cm"]
    natural = {m: f["naturalness_cm"] for m, f in drag["methods"].items()}
    print("naturalness (cm):", natural, "floor", floor)
    assert 0 < floor < min(natural.values())
    assert natural["apf"] < natural["dls"]
    assert "natural" in result.stdout and (tmp_path / "drag.png").stat().st_size > 0


@needs_library
def test_targets_ride_with_a_moving_root(db_path):
    db = posefield.PoseDatabase.load(db_path)
    roots = posefield.load_motions(walking_clips()[:1])
    paths, _, moving = drag_paths(db, ["right_hand"], 2, 5, roots)
    for path, root in zip(paths, moving, strict=True):
        assert len(path) == len(root) and np.linalg.norm(root[-1, :3] - root[0, :3]) > 50  # it walks
        local = to_root_space(root, path)[:, 0]
        # In the root's space the target stays in the reach volume's neighbourhood however far
        # the root walks.
        assert np.linalg.norm(local, axis=1).max() < 120


@needs_library
def test_the_default_reference_is_the_library_the_database_records(db_path, tmp_path):
    header = posefield.PoseDatabase.load(db_path).header
    assert header["library"] == sorted(str(p.resolve()) for p in training_clips()[::4])
    report = run_eval(db_path, [], methods=["apf"], drag=2, seed=0)
    assert report["drag"]["reference_clips"] == "library"
    assert report["drag"]["reference"]["poses"] == header["frames"]
    bare = tmp_path / "bare.pfdb"
    posefield.PoseDatabase.load(db_path).with_library([]).save(bare)
    with pytest.raises(posefield.InvalidInputError, match="give --reference"):
        run_eval(bare, [], methods=["apf"], drag=2, seed=0)


@needs_library
def test_a_reference_clip_is_its_own_nearest_pose():
    clips = posefield.load_motions(validation_clips()[:3])
    reference = posefield.PoseReference(clips, clips[0].skeleton)
    assert len(reference) == sum(c.num_frames for c in clips)
    assert np.abs(reference.distances(clips[1])).max() < 1e-9
    floor = reference.floor_cm()
    assert floor.shape == (len(reference),) and (floor > 0).all()
    # Poses are measured by their bones' directions alone: the clip retargeted onto the
    # Character Creator rig (other proportions, 100 joints) is its source again.
    cc = posefield.retarget(clips[1], CMU / "003_01.bvh")
    assert np.abs(reference.distances(cc)).max() < 1e-6
    on_cc = posefield.PoseReference(clips, CMU / "003_01.bvh")
    assert np.abs(on_cc.distances(cc)).max() < 1e-6
