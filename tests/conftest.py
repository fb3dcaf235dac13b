"""Shared fixtures: where the repository, its test data and ../shared are."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"
SHARED = REPO.parent / "shared"
LIBRARY = SHARED / "motion" / "bandai-namco"
CMU = SHARED / "motion" / "cmu-cc"


def library_clips() -> list[Path]:
    """Every clip of the shared library, sorted (empty when ../shared is absent)."""
    return sorted(LIBRARY.glob("dataset-*/*.bvh")) if LIBRARY.exists() else []


def validation_clips() -> list[Path]:
    """The suggested validation split: dataset-2 clip ids 009 and 010."""
    return [p for p in library_clips() if p.parent.name == "dataset-2" and p.stem[-3:] in ("009", "010")]


def training_clips() -> list[Path]:
    held_out = set(validation_clips())
    return [p for p in library_clips() if p not in held_out]


# CI sets POSEFIELD_REQUIRE_SHARED=1: there a missing library fails the run instead of skipping.
if os.environ.get("POSEFIELD_REQUIRE_SHARED") == "1":
    for _library in (LIBRARY, CMU):
        if not _library.exists():
            raise RuntimeError(f"POSEFIELD_REQUIRE_SHARED=1 but {_library} does not exist")

needs_library = pytest.mark.skipif(not LIBRARY.exists(), reason="../shared/motion/bandai-namco not found")


def run_cli(
    *args: str, cwd: Path | None = None, timeout: float = 600, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """Runs `posefield ARGS` in a fresh interpreter, as a user would."""
    return subprocess.run(
        [sys.executable, "-m", "posefield.cli", *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=timeout,
        env=env,
    )


def tool_or_skip(name: str, packages: str, required_by: str) -> str:
    """`name` on PATH; without it the test skips (Debian: apt-get install -y PACKAGES), unless the
    environment variable `required_by` is 1 (CI), where it fails."""
    path = shutil.which(name)
    if path is None:
        message = f"{name} not on PATH (Debian: apt-get install -y {packages})"
        if os.environ.get(required_by) == "1":
            pytest.fail(f"{required_by}=1 but {message}")
        pytest.skip(message)
    return path


def blender_or_skip(packages: str = "blender") -> str:
    """`blender` on PATH (Debian's: Blender 3.4), or the test skips (fails under
    POSEFIELD_REQUIRE_BLENDER=1)."""
    return tool_or_skip("blender", packages, "POSEFIELD_REQUIRE_BLENDER")


def glb_parts(data: bytes) -> tuple[dict, bytes]:
    """The JSON and the BIN chunk of a GLB file (for tests that edit files posefield wrote)."""
    json_length = int.from_bytes(data[12:16], "little")
    document = json.loads(data[20 : 20 + json_length])
    rest = data[20 + json_length :]
    return document, rest[8 : 8 + int.from_bytes(rest[:4], "little")] if rest else b""


def glb_pack(document: dict, binary: bytes) -> bytes:
    """A GLB file of a JSON document and a BIN chunk, each padded to 4 bytes."""
    text = json.dumps(document).encode()
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = len(text).to_bytes(4, "little") + b"JSON" + text
    if binary:
        chunks += len(binary).to_bytes(4, "little") + b"BIN\0" + binary
    return b"glTF" + (2).to_bytes(4, "little") + (12 + len(chunks)).to_bytes(4, "little") + chunks
