"""The examples are the tutorial: each one runs, finding a motion library the way the demo does
($POSEFIELD_LIBRARY here), from any folder; without one it says so in one line."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import LIBRARY, REPO, needs_library

EXAMPLES = sorted((REPO / "examples").glob("[0-9][0-9]_*.py"))


def _run(path, cwd, **env):
    full = {**os.environ, "XDG_CACHE_HOME": str(cwd / "cache"), **env}
    return subprocess.run([sys.executable, str(path)], capture_output=True, text=True, cwd=cwd, timeout=300, env=full)


def test_there_are_examples():
    assert EXAMPLES


@needs_library
@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path, tmp_path):
    result = _run(path, tmp_path, POSEFIELD_LIBRARY=str(LIBRARY))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip()


@pytest.mark.parametrize("path", [p for p in EXAMPLES if "example_library" in p.read_text()], ids=lambda p: p.stem)
def test_an_example_without_a_library_says_so_in_one_line(path, tmp_path):
    result = _run(path, tmp_path, POSEFIELD_LIBRARY=str(tmp_path / "nowhere"))
    assert result.returncode == 1
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "nowhere" in result.stderr
