"""The suggested split of ../shared/motion/bandai-namco: dataset-2 clip ids 009-010 held out."""

from __future__ import annotations

from pathlib import Path

LIBRARY = Path(__file__).resolve().parents[2] / "shared" / "motion" / "bandai-namco"


def is_validation(path: Path) -> bool:
    return path.name.startswith("dataset-2_") and path.stem[-3:] in ("009", "010")


def training_clips(library: Path = LIBRARY) -> list[Path]:
    return [p for p in sorted(library.rglob("*.bvh")) if not is_validation(p)]


def validation_clips(library: Path = LIBRARY) -> list[Path]:
    return [p for p in sorted(library.rglob("*.bvh")) if is_validation(p)]
