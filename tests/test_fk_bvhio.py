"""Forward kinematics against an independent BVH library (bvhio) on real motion capture."""

from __future__ import annotations

import bvhio
import numpy as np
import pytest

import posefield
from conftest import library_clips, needs_library

# Every 40th clip of the sorted library: 22 clips across both datasets and all contents.
CLIPS = library_clips()[::40]


def bvhio_world_positions(path, names):
    """World positions of every joint and frame as bvhio computes them, in our joint order."""
    root = bvhio.readAsHierarchy(str(path))
    layout = root.layout()
    index = {joint.Name: names.index(joint.Name) for joint, _, _ in layout}
    out = np.zeros((len(root.Keyframes), len(names), 3))
    for f in range(len(out)):
        root.loadPose(f)
        for joint, _, _ in layout:
            out[f, index[joint.Name]] = list(joint.PositionWorld)
    return out


@needs_library
def test_at_least_twenty_clips():
    assert len(CLIPS) >= 20


@needs_library
@pytest.mark.parametrize("path", CLIPS, ids=[p.stem for p in CLIPS])
def test_world_positions_agree_with_bvhio(path):
    m = posefield.load_motion(path)
    ours = m.world_positions()
    theirs = bvhio_world_positions(path, m.skeleton.names)
    assert theirs.shape == ours.shape
    worst_cm = np.abs(ours - theirs).max() * m.skeleton.cm_per_unit
    assert worst_cm < 1e-3, f"{path.name}: {worst_cm:.2e} cm"
