"""`posefield build` and the pose database file: determinism, retrieval, failure modes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import CMU, DATA, library_clips, needs_library, run_cli, training_clips
from posefield.build import build_database

TINY = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
Frames: 1
Frame Time: 0.033333
0 90 0 0 0 0 0 0 0
"""


def copied(clips: list[Path], folder: Path) -> Path:
    """`folder`, made, holding a copy of each of `clips`."""
    folder.mkdir()
    for p in clips:
        shutil.copy(p, folder / p.name)
    return folder


@pytest.fixture(scope="module")
def subset():
    """Every 12th training clip: about 60 clips of both datasets."""
    return training_clips()[::12]


@pytest.fixture(scope="module")
def subset_db(subset, tmp_path_factory):
    out = tmp_path_factory.mktemp("db") / "subset.pfdb"
    build_database(subset, out, progress=False)
    return out


@needs_library
def test_builds_are_byte_identical_whatever_the_order(subset, subset_db, tmp_path):
    again = tmp_path / "again.pfdb"
    build_database(list(reversed(subset)), again, progress=False)
    assert again.read_bytes() == subset_db.read_bytes()
    # Copies of the clips under other names and another folder: the same poses and hashes.
    other = tmp_path / "elsewhere"
    copied(subset, other)
    moved = tmp_path / "moved.pfdb"
    build_database([other], moved, progress=False)
    a, b = posefield.PoseDatabase.load(subset_db), posefield.PoseDatabase.load(moved)
    np.testing.assert_array_equal(a.effector_positions, b.effector_positions)
    assert [s["blake3"] for s in a.header["sources"]] == [s["blake3"] for s in b.header["sources"]]


@needs_library
def test_database_contents(subset, subset_db):
    db = posefield.PoseDatabase.load(subset_db)
    header = db.header
    assert header["format_version"] == posefield._core.FORMAT_VERSION
    assert header["settings"]["cell_size_cm"] == 10 and header["settings"]["poses_per_cell"] == 32
    assert len(header["sources"]) == len(subset)
    assert all(len(s["blake3"]) == 64 for s in header["sources"])
    assert db.effectors == ["right_hand"]
    assert db.cell_counts.max() <= header["settings"]["poses_per_cell"] and db.cell_counts.sum() == len(db)
    # The neutral pose is the stored pose nearest the mean (of root-space body joint positions).
    skeleton = db.skeleton
    body = [j for j in skeleton.body_joints if j != skeleton.root]
    features = db.model_positions[:, body].reshape(len(db), -1)
    d = np.linalg.norm(features - features.mean(axis=0), axis=1)
    assert d[db.neutral] <= np.quantile(d, 0.02)


@needs_library
def test_candidates_match_brute_force(subset_db):
    db = posefield.PoseDatabase.load(subset_db)
    hands = db.effector_positions[:, 0]
    rng = np.random.default_rng(3)
    for _ in range(50):
        target = hands[rng.integers(len(hands))] + rng.normal(0, 5, 3)
        radius = float(rng.uniform(2, 25))
        idx, dist = db.candidates(target, radius)
        want = np.flatnonzero(np.linalg.norm(hands - target, axis=1) <= radius)
        assert sorted(idx) == list(want)
        np.testing.assert_allclose(dist, np.linalg.norm(hands[idx] - target, axis=1), atol=1e-9)
    with pytest.raises(posefield.InvalidInputError):
        db.candidates([np.nan, 0, 0], 10)


@needs_library
def test_cli_summary_json_info_and_plot(subset, tmp_path):
    out, plot = tmp_path / "db.pfdb", tmp_path / "coverage.png"
    result = run_cli("build", *map(str, subset[:20]), "-o", str(out), "--json", "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert {"clips", "frames", "cells", "poses", "bytes", "seconds"} <= set(report)
    assert report["clips"] == 20 and report["bytes"] == out.stat().st_size
    assert plot.stat().st_size > 10_000
    info = run_cli("info", str(out))
    assert info.returncode == 0, info.stderr
    assert f"pose database, format {posefield._core.FORMAT_VERSION}," in info.stdout
    assert "effectors right_hand" in info.stdout


@needs_library
def test_clips_of_several_rigs_build_into_one_database(tmp_path):
    library = copied(library_clips()[:3], tmp_path / "mixed")
    shutil.copy(DATA / "mixamo_inches.bvh", library / "other_rig.bvh")
    result = run_cli("build", str(library), "-o", str(tmp_path / "x.pfdb"), "--json")
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["clips"] == 4 and report["skipped"] == []
    rigs = report["rigs"]
    assert [r["clips"] for r in rigs] == [3, 1], rigs  # the main rig first: the default character
    db = posefield.PoseDatabase.load(tmp_path / "x.pfdb")
    assert db.skeleton.names[1] == "Hips"  # Bandai-Namco's rig, the library's main one


def stored_frames(db: posefield.PoseDatabase) -> list[tuple[str, int]]:
    """Each stored pose as (its clip's file name, its frame)."""
    names = [Path(s["path"]).name for s in db.header["sources"]]
    return [(names[clip], int(frame)) for clip, frame in np.asarray(db.origins)]


@needs_library
@pytest.mark.skipif(not CMU.exists(), reason="../shared/motion/cmu-cc not found")
def test_another_rig_adds_poses_and_takes_none_away(subset, subset_db, tmp_path):
    """A regression: mixed with CMU takes (another rig, other bodies), the Bandai clips kept a
    seventh fewer poses of their own (the cells' k-means shared between both) and the neutral pose
    moved; one hand on the Bandai validation clips was 3.7% worse for it."""
    alone = posefield.PoseDatabase.load(subset_db)
    mixed_path = tmp_path / "mixed.pfdb"
    build_database([*subset, *sorted(CMU.glob("005_0*.bvh"))], mixed_path, progress=False)
    mixed = posefield.PoseDatabase.load(mixed_path)
    own, all_mixed = stored_frames(alone), stored_frames(mixed)
    assert sorted(f for f in all_mixed if not f[0].startswith("005_")) == sorted(own)
    assert len(all_mixed) > len(own)
    assert stored_frames(mixed)[mixed.neutral] == own[alone.neutral]


@needs_library
def test_unreadable_clip_is_an_error_or_skipped(tmp_path):
    library = copied(library_clips()[:2], tmp_path / "lib")
    text = library_clips()[2].read_text()
    (library / "broken.bvh").write_text(text[: len(text) // 2])
    result = run_cli("build", str(library), "-o", str(tmp_path / "x.pfdb"))
    assert result.returncode != 0 and "broken.bvh:182: expected 132 values" in result.stderr
    assert "--skip-bad" in result.stderr
    result = run_cli("build", str(library), "-o", str(tmp_path / "x.pfdb"), "--skip-bad", "--json")
    assert result.returncode == 0, result.stderr
    skipped = json.loads(result.stdout)["skipped"]
    assert len(skipped) == 1 and "broken.bvh" in skipped[0]["file"]


def test_empty_library_and_missing_effector_are_clear_errors(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    result = run_cli("build", str(empty), "-o", str(tmp_path / "x.pfdb"))
    assert result.returncode != 0 and "no motion files (.bvh, .glb, .gltf) found" in result.stderr
    (empty / "tiny.bvh").write_text(TINY)
    result = run_cli("build", str(empty), "-o", str(tmp_path / "x.pfdb"))
    assert result.returncode != 0
    assert "no spine, neck or head above its root 'Hips'" in result.stderr and "--mapping" in result.stderr
    result = run_cli("build", str(DATA / "arm_yup_cm.bvh"), "-o", str(tmp_path / "x.pfdb"), "--effector", "Hnad_R")
    assert "effector 'Hnad_R'" in result.stderr and "RightHand" in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_left_hand_and_several_effectors(tmp_path):
    out = tmp_path / "x.pfdb"
    result = run_cli(
        "build", str(DATA / "arm_yup_cm.bvh"), "-o", str(out), "--effector", "left_hand", "--effector", "head"
    )
    assert result.returncode == 0, result.stderr
    db = posefield.PoseDatabase.load(out)
    assert db.effectors == ["left_hand", "head"]
    assert db.effector_positions.shape == (len(db), 2, 3)


@needs_library
def test_broken_database_files_fail_clearly(subset_db, tmp_path):
    data = subset_db.read_bytes()
    version = b'format_version\\":%d' % posefield._core.FORMAT_VERSION
    cases = {
        "truncated.pfdb": (data[: len(data) // 2], "truncated"),
        "flipped.pfdb": (data[:-50] + bytes([data[-50] ^ 1]) + data[-49:], "checksum"),
        "newer.pfdb": (data.replace(version, b'format_version\\":9', 1), "newer posefield"),
        "older.pfdb": (data.replace(version, b'format_version\\":1', 1), "older posefield"),
        "garbage.pfdb": (b"\x00garbage" * 10, "not a pose database"),
    }
    for name, (content, expected) in cases.items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(posefield.DatabaseError, match=expected) as info:
            posefield.PoseDatabase.load(path)
        assert str(path) in str(info.value)
