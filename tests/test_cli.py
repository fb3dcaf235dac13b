"""The command line as a new user meets it: one clear line for every mistake, help on every
option, a suggestion for a typo, and the retargeting commands (any character)."""

from __future__ import annotations

import argparse
import json
import os
import stat

import numpy as np
import pytest

import posefield
from conftest import CMU, DATA, REPO, library_clips, needs_library, run_cli, training_clips
from posefield.build import build_database
from posefield.cli import build_parser


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_of_every_command_has_help():
    for name, command in _subparsers(build_parser()).items():
        for action in command._actions:
            if not isinstance(action, argparse._HelpAction):
                assert action.help, f"posefield {name} {'/'.join(action.option_strings) or action.dest}"


def test_version():
    result = run_cli("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"posefield {posefield.__version__}"


def test_a_mistyped_option_shows_the_commands_usage_and_a_suggestion():
    result = run_cli("build", str(DATA), "-o", "x.pfdb", "--efector", "right_hand")
    assert result.returncode == 2
    assert "usage: posefield build" in result.stderr
    assert "--efector (did you mean --effector?)" in result.stderr
    result = run_cli("bild", str(DATA))
    assert result.returncode == 2 and "did you mean 'build'?" in result.stderr


def test_a_missing_path_file_is_one_line(tmp_path):
    db = tmp_path / "db.pfdb"
    build_database([DATA / "arm_yup_cm.bvh"], db, progress=False)
    result = run_cli("reach", str(db), "--path", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "o.bvh"))
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines() == [
        f"posefield reach: {tmp_path / 'missing.csv'}: No such file or directory"
    ]
    assert not (tmp_path / "o.bvh").exists()


def test_one_frame_is_one_frame(tmp_path):
    db = tmp_path / "db.pfdb"
    build_database([DATA / "arm_yup_cm.bvh"], db, progress=False)
    csv = tmp_path / "one.csv"
    csv.write_text("-20,100,10\n")
    result = run_cli("reach", str(db), "--path", str(csv), "-o", str(tmp_path / "o.bvh"))
    assert result.returncode == 0, result.stderr
    assert " 1 frame at " in result.stdout and "1 frames" not in result.stdout


def test_databases_are_written_with_the_users_umask(tmp_path):
    old = os.umask(0o022)
    try:
        out = tmp_path / "db.pfdb"
        result = run_cli("build", str(DATA / "arm_yup_cm.bvh"), "-o", str(out))
        assert result.returncode == 0, result.stderr
        assert stat.S_IMODE(out.stat().st_mode) == 0o644
    finally:
        os.umask(old)


def test_the_docs_are_self_contained():
    for page in [*(REPO / "docs").glob("*.md"), REPO / "README.md", REPO / "ARCHITECTURE.md"]:
        text = page.read_text()
        assert "../shared" not in text and "../../" not in text, page.name


# ---- any character --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def bandai_db(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "bandai.pfdb"
    build_database(training_clips()[::6], out, progress=False)
    return out


@needs_library
def test_retarget_to_another_rig_and_back_returns_the_rotations(tmp_path):
    clip = next(p for p in library_clips() if "wave-right-hand" in p.name)
    there, back = tmp_path / "on_cc.bvh", tmp_path / "back.bvh"
    result = run_cli("retarget", str(clip), "--character", str(CMU / "005_02.bvh"), "-o", str(there))
    assert result.returncode == 0, result.stderr
    on_cc = posefield.load_motion(there)
    assert on_cc.skeleton.names == posefield.load_motion(CMU / "005_02.bvh").skeleton.names
    result = run_cli("retarget", str(there), "--character", str(clip), "-o", str(back))
    assert result.returncode == 0, result.stderr
    original, again = posefield.load_motion(clip), posefield.load_motion(back)
    body = [j for j in original.skeleton.body_joints if j != original.skeleton.root]
    a, b = original.rotations[:, body], again.rotations[:, body]
    angle = 2 * np.arccos(np.clip(np.abs((a * b).sum(axis=-1)), 0, 1))
    assert angle.max() < 1e-6, angle.max()
    np.testing.assert_allclose(
        original.world_positions()[:, original.skeleton.root],
        again.world_positions()[:, original.skeleton.root],
        atol=0.5,
    )


@needs_library
def test_reach_and_eval_on_another_character(bandai_db, tmp_path):
    out = tmp_path / "cc.bvh"
    result = run_cli(
        "reach", str(bandai_db), "--shape", "circle", "--character", str(CMU / "003_01.bvh"), "-o", str(out)
    )
    assert result.returncode == 0, result.stderr
    assert "0 frames out of reach" in result.stdout
    motion = posefield.load_motion(out)
    assert len(motion.skeleton.names) == 100 and motion.num_frames == 120
    report = tmp_path / "e.json"
    result = run_cli("eval", str(bandai_db), str(CMU / "003_01.bvh"), "--methods", "apf,dls", "--json", str(report))
    assert result.returncode == 0, result.stderr
    apf = json.loads(report.read_text())["methods"]["apf"]
    assert apf["effector_error_cm"]["p95"] <= 0.05


def test_write_mapping_then_edit_it(tmp_path):
    mapping = tmp_path / "map.json"
    result = run_cli("info", str(DATA / "mixamo_inches.bvh"), "--write-mapping", str(mapping))
    assert result.returncode == 0, result.stderr
    written = json.loads(mapping.read_text())
    assert written["units"] == "inches" and written["roles"]["right_hand"] == "mixamorig:RightHand"
    written["roles"]["right_hand"] = "mixamorig:RightForeArm"
    mapping.write_text(json.dumps(written))
    motion = posefield.load_motion(DATA / "mixamo_inches.bvh", mapping=mapping)
    assert motion.skeleton.roles["right_hand"] == "mixamorig:RightForeArm"
    written["roles"]["right_hand"] = "Nowhere"
    mapping.write_text(json.dumps(written))
    result = run_cli("info", str(DATA / "mixamo_inches.bvh"), "--mapping", str(mapping))
    assert result.returncode == 1 and "joint 'Nowhere', which is not in the skeleton" in result.stderr


def test_characters_that_cannot_be_animated_are_one_clear_line(tmp_path):
    db = tmp_path / "db.pfdb"
    build_database([DATA / "arm_yup_cm.bvh"], db, progress=False)
    handless = tmp_path / "handless.bvh"
    handless.write_text((DATA / "mixamo_inches.bvh").read_text().replace("RightHand", "RightPalm"))
    out = tmp_path / "o.bvh"
    result = run_cli("reach", str(db), "--shape", "line", "--character", str(handless), "-o", str(out))
    assert result.returncode == 1 and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "right_hand" in result.stderr and "mapping" in result.stderr
    assert not out.exists()
    stick = tmp_path / "stick.bvh"
    stick.write_text(
        "HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n JOINT B\n {\n"
        "  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
        "MOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0 0 0 0\n"
    )
    result = run_cli("reach", str(db), "--shape", "line", "--character", str(stick), "-o", str(out))
    assert result.returncode == 1 and "mapping" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists()
