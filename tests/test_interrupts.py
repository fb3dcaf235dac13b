"""A build killed half-way (SIGINT, SIGKILL) leaves no partial database at the output path, and
a database that was there before stays intact."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from conftest import LIBRARY, needs_library


def start_build(out, library):
    # Many samples per cell make the k-means slow enough to be interrupted reliably.
    args = ["build", str(library), "-o", str(out), "--samples-per-cell", "20000", "--poses-per-cell", "64"]
    # A shell without job control starts background commands with SIGINT ignored, and Python then
    # installs no KeyboardInterrupt handler: give the build the default disposition, as a terminal would.
    return subprocess.Popen(
        [sys.executable, "-m", "posefield.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


@needs_library
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_killed_build_leaves_the_old_database_intact(tmp_path, sig):
    out = tmp_path / "poses.pfdb"
    before = b"an earlier database, to be kept whole"
    out.write_bytes(before)
    build = start_build(out, LIBRARY)
    time.sleep(3.0)
    assert build.poll() is None, "the build finished before it could be interrupted"
    build.send_signal(sig)
    _, stderr = build.communicate(timeout=60)
    assert build.returncode != 0
    assert out.read_bytes() == before
    if sig == signal.SIGINT:
        assert "interrupted" in stderr and "Traceback" not in stderr
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != out.name]
    assert all(name.endswith(".tmp") for name in leftovers), leftovers
