"""Every broken file of tests/bad_inputs, through the CLI and through the Python API: a non-zero
exit (or a PosefieldError subclass), one clear line naming the file (and the line where it
applies), no traceback, nothing written."""

from __future__ import annotations

import json

import pytest

import posefield
from conftest import REPO, run_cli

BAD = REPO / "tests" / "bad_inputs"
EXPECTED = json.loads((BAD / "expected.json").read_text())


def where(name: str) -> str:
    line = EXPECTED[name]["line"]
    return f"{BAD / name}:{line}:" if line else f"{BAD / name}:"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_cli_reports_one_clear_line(name, tmp_path):
    result = run_cli("info", str(BAD / name))
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert where(name) in lines[0] and EXPECTED[name]["message"] in lines[0], lines[0]
    assert "Traceback" not in result.stderr
    if name.endswith((".bvh", ".glb")):
        out = tmp_path / "out.pfdb"
        built = run_cli("build", str(BAD / name), "-o", str(out))
        assert built.returncode != 0 and EXPECTED[name]["message"] in built.stderr
        assert "Traceback" not in built.stderr
        assert list(tmp_path.iterdir()) == [], "nothing written"


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_python_api_raises_a_posefield_error(name):
    load = posefield.load_motion if name.endswith((".bvh", ".glb")) else posefield.PoseDatabase.load
    with pytest.raises(posefield.PosefieldError) as info:
        load(BAD / name)
    message = str(info.value)
    assert where(name) in message and EXPECTED[name]["message"] in message
    assert "\n" not in message
