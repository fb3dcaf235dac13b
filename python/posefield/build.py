"""Offline: a motion library becomes a pose database file (`posefield build`).

    >>> from posefield.build import build_database
    >>> report = build_database(["tests/data/arm_yup_cm.bvh"], "/tmp/tiny.pfdb", progress=False)
    >>> report["poses"] > 0
    True

Python only orchestrates: it finds the clips, picks the rig, feeds the Rust builder in batches
(parsing, alignment, cell assignment and k-means all run in the core, in parallel) and reports.
Memory stays bounded by the core's per-cell reservoirs, whatever the library size.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from posefield._core import (
    Builder,
    InvalidInputError,
    PoseDatabase,
    PosefieldError,
    find_clips,
    load_motion,
    survey_rigs,
)
from posefield._engines import check_failures, progress_bar
from posefield._text import plural

#: Clips parsed per batch: enough for both cores, small enough to report progress often.
BATCH = 16
#: Where a build runs: this process, or a dask cluster (the same file byte for byte).
ENGINES = ("local", "dask")


def choose_rig(clips: list[tuple[str, str]], skip_bad: bool) -> tuple[list[tuple[str, str]], list[dict[str, str]], str]:
    """The clips whose hierarchy reads, their main rig first: the rig of the most clips (the
    first seen of those on a tie) sets up the build and becomes the database's default character.
    Clips of other rigs build into the same database (poses are stored rig-independently); an
    unreadable clip is an error or, with `skip_bad`, reported as skipped."""
    survey = survey_rigs([path for _, path in clips])
    skipped: list[dict[str, str]] = []
    readable: list[tuple[tuple[str, str], str]] = []
    for clip, (rig, error) in zip(clips, survey, strict=True):
        if rig is None:
            if not skip_bad:
                raise PosefieldError(f"{error} (pass --skip-bad to build from the other clips)")
            skipped.append({"file": str(clip[1]), "reason": str(error)})
        else:
            readable.append((clip, rig))
    if not readable:
        raise InvalidInputError("no readable clip in the library")
    counts = Counter(rig for _, rig in readable)
    first_seen = {rig: at for at, (_, rig) in reversed(list(enumerate(readable)))}
    main_rig = max(counts, key=lambda r: (counts[r], -first_seen[r]))
    # The main rig's clips first, so that the first readable clip sets up the build.
    ordered = [c for c, rig in readable if rig == main_rig] + [c for c, rig in readable if rig != main_rig]
    return ordered, skipped, main_rig


def build_database(
    inputs: Sequence[str | Path],
    output: str | Path | None,
    *,
    skip_bad: bool = False,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
    progress: bool = True,
    engine: str = "local",
    scheduler: str | None = None,
    n_workers: int = 2,
    timeout_s: float = 30.0,
    **settings: Any,
) -> dict[str, Any]:
    """Builds a pose database from BVH files and folders; writes it to `output` (atomically)
    unless that is None. `settings` are the build settings by name (`effectors`,
    `cell_size_cm`, ...: `posefield._core.build_settings_info()` lists them with their defaults;
    unknown names are rejected). Returns a summary (clips, frames, cells, poses, bytes, seconds,
    skipped) with the database under "database".

    `engine="dask"` builds on a dask cluster instead, the same file byte for byte
    (`posefield.distributed`): the scheduler at `scheduler`, or a local cluster of `n_workers`
    processes; `timeout_s` bounds the wait for it. Its summary adds "workers"."""
    start = time.perf_counter()
    if engine not in ENGINES:
        raise InvalidInputError(f"engine '{engine}' unknown; engines are: {', '.join(ENGINES)}")
    if engine == "local" and scheduler is not None:
        raise InvalidInputError("a scheduler needs the dask engine (--engine dask)")
    accepted, skipped, overrides, first = prepare(inputs, skip_bad, units, up, mapping)
    extra: dict[str, Any] = {}
    if engine == "dask":
        from posefield.distributed import build_on_cluster

        cluster = {"scheduler": scheduler, "n_workers": n_workers, "timeout_s": timeout_s}
        db, failed, extra = build_on_cluster(accepted, overrides, first, settings, cluster, skip_bad, progress)
    else:
        builder = Builder(first.skeleton, **settings)
        failed = _feed(builder, accepted, overrides, skip_bad, progress)
        db = builder.finish()
    report = write_and_summarize(db, output, start, skipped + failed, inputs)
    report.update(extra)
    return report


def prepare(inputs: Sequence[str | Path], skip_bad: bool, units: str | None, up: str | None, mapping):
    """The start every build shares (local or distributed): the readable clips as (label,
    path), the clips skipped, the rig overrides and the first readable clip of the main rig
    (whose skeleton sets up the build: the default character, and the body size every pose is
    normalised to)."""
    clips = find_clips([Path(p) for p in inputs])
    if not clips:
        raise InvalidInputError(f"no motion files (.bvh, .glb, .gltf) found in {', '.join(map(str, inputs))}")
    ordered, skipped, _ = choose_rig(clips, skip_bad)
    overrides = {"units": units, "up": up, "mapping": None if mapping is None else Path(mapping)}
    first = _first_readable(ordered, overrides, skip_bad)
    # Clip indices follow the sorted file list whatever the rigs (the database's sources order).
    position = {clip: at for at, clip in enumerate(clips)}
    accepted = sorted(ordered, key=position.__getitem__)
    return accepted, skipped, overrides, first


def write_and_summarize(
    db: PoseDatabase,
    output: str | Path | None,
    start: float,
    skipped: list[dict[str, str]],
    inputs: Sequence[str | Path],
) -> dict[str, Any]:
    """Writes `db` to `output` (atomically) unless that is None, recording the library's
    `inputs` (absolute, sorted: the same library in another order is the same database) in its
    header; the build's summary."""
    db = db.with_library(sorted({str(Path(p).resolve()) for p in inputs}))
    size = 0
    if output is not None:
        db.save(Path(output))
        size = Path(output).stat().st_size
    return {
        "output": None if output is None else str(output),
        "clips": db.num_clips,
        "frames": db.library_frames,
        "cells": db.num_cells,
        "poses": len(db),
        "bytes": size,
        "seconds": round(time.perf_counter() - start, 3),
        "effectors": db.effectors,
        "rigs": db.header["rigs"],
        "skipped": skipped,
        "database": db,
    }


def _first_readable(accepted, overrides, skip_bad: bool):
    """The first clip that parses: its skeleton sets up the builder (the others are checked
    against it). With `skip_bad`, broken clips before it are left to the feed to report."""
    for _, path in accepted:
        try:
            return load_motion(path, **overrides)
        except PosefieldError as e:
            if not skip_bad:
                raise type(e)(f"{e} (pass --skip-bad to build from the other clips)") from None
    raise InvalidInputError("no readable clip in the library")


def _feed(builder: Builder, accepted, overrides, skip_bad: bool, progress: bool) -> list[dict[str, str]]:
    skipped: list[dict[str, str]] = []
    bar = progress_bar(len(accepted)) if progress else None
    try:
        for at in range(0, len(accepted), BATCH):
            batch = accepted[at : at + BATCH]
            labels = [label for label, _ in batch]
            paths = [path for _, path in batch]
            failures = builder.add_files(paths, labels, list(range(at, at + len(batch))), **overrides)
            skipped += check_failures(failures, dict(zip(labels, paths, strict=True)), skip_bad)
            if bar is not None:
                bar[0].update(bar[1], advance=len(batch))
    finally:
        if bar is not None:
            bar[0].stop()
    return skipped


def format_build(report: dict[str, Any]) -> str:
    """The build's one-line summary for people."""
    rigs = report.get("rigs", [])
    kinds = f", {plural(len(rigs), 'rig')}" if len(rigs) > 1 else ""
    skipped = f" ({plural(len(report['skipped']), 'clip')} skipped)" if report["skipped"] else ""
    return (
        f"{report['output']}: {plural(report['clips'], 'clip')}{kinds}, {plural(report['frames'], 'frame')} -> "
        f"{plural(report['cells'], 'cell')}, {plural(report['poses'], 'pose')}, {report['bytes']:,} bytes "
        f"in {report['seconds']:.2f} s{skipped}"
    )


def load_database(path: str | Path) -> PoseDatabase:
    """Reads a pose database file."""
    return PoseDatabase.load(Path(path))
