"""The examples are the tutorial: each one runs."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import LIBRARY, REPO

EXAMPLES = sorted((REPO / "examples").glob("[0-9][0-9]_*.py"))


def test_there_are_examples():
    assert EXAMPLES


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path, tmp_path):
    if "shared/motion" in path.read_text() and not LIBRARY.exists():
        pytest.skip("needs ../shared/motion/bandai-namco")
    result = subprocess.run([sys.executable, str(path)], capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip()
