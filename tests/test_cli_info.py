"""`posefield info` on real and broken files."""

from __future__ import annotations

import json

import pytest

from conftest import DATA, library_clips, needs_library, run_cli


@needs_library
def test_info_on_every_clip_of_the_library():
    clips = library_clips()
    assert len(clips) == 874
    result = run_cli("info", "--json", *map(str, clips))
    assert result.returncode == 0, result.stderr
    described = json.loads(result.stdout)
    assert len(described) == len(clips)
    for d in described:
        assert d["roles"]["right_hand"] == "Hand_R", d["file"]
        assert d["roles"]["root"] == "Hips", d["file"]
        assert 150 <= d["height_cm"] <= 200, (d["file"], d["height_cm"])
        assert (d["up"], d["units"], d["frame_rate"]) == ("y", "cm", pytest.approx(30, abs=0.01))


def test_info_prints_a_readable_summary():
    result = run_cli("info", str(DATA / "arm_zup_m.bvh"))
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "right_hand=hand_r" in out and "up z" in out and "units m" in out
    assert "helpers  upperarm_twist_01_r" in out
    assert "height   175.8 cm" in out


BAD = {
    "empty": ("", 1, "empty"),
    "truncated": ("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0", 4, "file ends"),
    "no_motion": (
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n",
        7,
        "expected 'MOTION'",
    ),
    "bad_channel": (
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Qrotation\n}\n",
        5,
        "unknown channel 'Qrotation'",
    ),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_is_one_line_without_traceback(tmp_path, name):
    text, line, expected = BAD[name]
    path = tmp_path / f"{name}.bvh"
    path.write_text(text)
    result = run_cli("info", str(path))
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert f"{path}:{line}:" in lines[0] and expected in lines[0], lines[0]
    assert "Traceback" not in result.stderr
