"""The Python face of motions: arrays, spaces, round trips, overrides, errors."""

from __future__ import annotations

import numpy as np
import pytest

import posefield
from conftest import DATA


def test_world_positions_match_hand_computed_values():
    m = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    s = m.skeleton
    p = m.world_positions()
    assert p.shape == (3, len(s), 3)
    hand = s.joint("RightHand")
    # See crates/posefield-core/tests/fk_synthetic.rs for how these were worked out.
    np.testing.assert_allclose(p[0, hand], [-75, 135, 0], atol=1e-9)
    np.testing.assert_allclose(p[1, hand], [10, 190, 25], atol=1e-9)
    np.testing.assert_allclose(p[2, hand], [-50, 110, 0], atol=1e-9)
    np.testing.assert_allclose(m.model_positions()[1, hand], [-20, 100, 0], atol=1e-9)


def test_zup_metres():
    m = posefield.load_motion(DATA / "arm_zup_m.bvh")
    assert (m.skeleton.units, m.skeleton.up) == ("m", "z")
    assert m.skeleton.cm_per_unit == 100
    hand = m.skeleton.joint("right_hand")
    np.testing.assert_allclose(m.world_positions()[2, hand], [-0.2, 0, 0.8], atol=1e-12)


def test_rotations_are_unit_quaternions_and_fk_agrees_with_them():
    m = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    q = m.rotations
    assert q.shape == (3, len(m.skeleton), 4)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1, atol=1e-12)
    w = m.world_rotations()
    # Frame 1: the hips turned +90 about Y: quaternion (0, sin 45, 0, cos 45).
    root = m.skeleton.root
    np.testing.assert_allclose(np.abs(w[1, root]), [0, np.sqrt(0.5), 0, np.sqrt(0.5)], atol=1e-12)


def test_save_and_reload(tmp_path):
    m = posefield.load_motion(DATA / "arm_zup_m.bvh")
    out = tmp_path / "copy.bvh"
    m.save_bvh(out)
    back = posefield.load_motion(out)
    np.testing.assert_array_equal(back.skeleton.offsets, m.skeleton.offsets)
    np.testing.assert_allclose(back.world_positions(), m.world_positions(), atol=1e-9)
    assert not list(tmp_path.glob(".*.tmp")), "no temporary file left behind"


def test_motion_from_arrays():
    m = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    copy = posefield.Motion(m.skeleton, m.rotations, m.translations, m.frame_time)
    np.testing.assert_allclose(copy.world_positions(), m.world_positions())
    with pytest.raises(posefield.InvalidInputError, match="NaN"):
        bad = m.rotations.copy()
        bad[0, 0, 0] = np.nan
        posefield.Motion(m.skeleton, bad, m.translations)


def test_overrides_and_mapping_file(tmp_path):
    mapping = tmp_path / "map.json"
    mapping.write_text('{"roles": {"right_hand": "RightForeArm"}, "up": "z"}')
    m = posefield.load_motion(DATA / "arm_yup_cm.bvh", units="inches", mapping=mapping)
    assert m.skeleton.roles["right_hand"] == "RightForeArm"
    assert (m.skeleton.units, m.skeleton.up) == ("inches", "z")
    with pytest.raises(posefield.InvalidInputError, match="furlongs"):
        posefield.load_motion(DATA / "arm_yup_cm.bvh", units="furlongs")


def test_errors_are_posefield_errors_naming_file_and_line(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text((DATA / "arm_yup_cm.bvh").read_text().replace("Frames: 3", "Frames: 4"))
    with pytest.raises(posefield.BvhError) as info:
        posefield.load_motion(bad)
    assert isinstance(info.value, posefield.PosefieldError)
    assert str(bad) in str(info.value) and "declares 4" in str(info.value)
    with pytest.raises(posefield.FileError, match=r"missing\.bvh"):
        posefield.load_motion(tmp_path / "missing.bvh")


def test_public_api_resolves():
    for name in posefield.__all__:
        assert getattr(posefield, name) is not None, name
