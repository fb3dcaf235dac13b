"""The suggested split of ../shared/motion/bandai-namco: dataset-2 clip ids 009-010 held out;
the training split's database and the JSON reports the benchmarks write."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

LIBRARY = Path(__file__).resolve().parents[2] / "shared" / "motion" / "bandai-namco"


def is_validation(path: Path) -> bool:
    return path.name.startswith("dataset-2_") and path.stem[-3:] in ("009", "010")


def training_clips(library: Path = LIBRARY) -> list[Path]:
    return [p for p in sorted(library.rglob("*.bvh")) if not is_validation(p)]


def validation_clips(library: Path = LIBRARY) -> list[Path]:
    return [p for p in sorted(library.rglob("*.bvh")) if is_validation(p)]


def training_database() -> Path:
    """A pose database of the training split (default settings) in a fresh temporary folder."""
    from posefield.build import build_database

    out = Path(tempfile.mkdtemp()) / "train.pfdb"
    build_database(training_clips(), out, progress=False)
    return out


def write_report(path: Path | None, report: dict) -> None:
    """Writes `report` as JSON to `path` (nothing when None) and says so."""
    if path is not None:
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path}")
