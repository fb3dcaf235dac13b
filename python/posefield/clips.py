"""The clips an evaluation reads: found under files and folders, drawn reproducibly, read in
parallel in the core.

    >>> from posefield.clips import sample_clips
    >>> sample_clips(["tests/data/arm_yup_cm.bvh"])[0][1].endswith("arm_yup_cm.bvh")
    True
"""

from __future__ import annotations

import random
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from posefield._core import InvalidInputError, Motion, find_clips, read_library_clips


def sample_clips(inputs: Sequence[str | Path], max_clips: int | None = None, seed: int = 0) -> list[tuple[str, str]]:
    """The clips under `inputs` (folders recursively), sorted, as (name, path): the name is the
    path, with `#k` after it for animation k of a glTF file of several; `max_clips` of them drawn
    with `seed` when given (the same draw for the same inputs, whatever the file system order)."""
    clips = [(_clip_name(label, path), path) for label, path in find_clips([Path(p) for p in inputs])]
    if not clips:
        raise InvalidInputError(f"no motion files found in {', '.join(map(str, inputs))}")
    if max_clips is not None and max_clips < len(clips):
        clips = sorted(random.Random(seed).sample(clips, max_clips))
    return clips


def _clip_name(label: str, path: str) -> str:
    """The path, with the label's `#k` when it names one animation of several."""
    _, hash_mark, k = label.rpartition("#")
    return f"{path}#{k}" if hash_mark and k.isdigit() and not path.endswith(f"#{k}") else path


def read_clips(inputs: Sequence[str | Path], overrides: dict[str, Any]) -> list[Motion]:
    """Every clip under `inputs` (files or folders), read in parallel."""
    return [motion for motion, _ in read_library_clips(sample_clips(inputs), **overrides)]
