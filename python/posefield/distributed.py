"""Offline, distributed: `posefield build --engine dask`, the build of `build.py` on a dask cluster.

    >>> from posefield.build import build_database
    >>> report = build_database(["library/"], "poses.pfdb", engine="dask", n_workers=2)  # doctest: +SKIP

The same map, shuffle, reduce and assemble steps as the local build, run by the same core
functions on dask workers, so the file is byte-identical to `build_database`'s for the same
inputs and settings. ARCHITECTURE.md ("Distributed build") tells how and why; this module only
orchestrates: `_core.map_clips`, `_core.merge_cells`, `_core.reduce_cell`,
`_core.complete_clips`, `_core.assemble`.

Workers that die are replaced (nanny) and their tasks rerun (up to
`distributed.scheduler.allowed-failures` times each); a build that cannot finish raises
`DistributedBuildError` and writes nothing.
"""

from __future__ import annotations

import logging
import math
import operator
import uuid
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from posefield._core import (
    Builder,
    PoseDatabase,
    PosefieldError,
    assemble,
    chosen_frames,
    complete_clips,
    map_clips,
    merge_cells,
    reduce_cell,
    skeleton_to_json,
)
from posefield._engines import check_failures, progress_bar

#: Times a task may be on a worker that dies before the build gives up (our own cluster's
#: scheduler; a scheduler given by address keeps its own setting).
ALLOWED_FAILURES = 3
#: Clips per map task at most (fewer on small libraries, so that every worker gets several): a
#: task's memory is bounded by its reservoir whatever its size, but a lost task is redone whole.
CLIPS_PER_TASK = 1024
#: Parts merged per shuffle task.
SPLIT_EVERY = 8
#: The environment of our own cluster's workers: one task at a time on one core each, so the
#: core's own thread pool stays at one thread too (two would only contend; dask parallelises).
WORKER_ENV = {"RAYON_NUM_THREADS": "1"}

Cell = tuple[int, int, int]


class DistributedBuildError(PosefieldError):
    """A distributed build that could not finish (no scheduler, workers dying, a failed task)."""


def build_on_cluster(
    accepted: list[tuple[str, str]],
    overrides: dict[str, Any],
    first: Any,
    settings: dict[str, Any],
    cluster: dict[str, Any],
    skip_bad: bool,
    progress: bool,
) -> tuple[PoseDatabase, list[dict[str, str]], dict[str, Any]]:
    """`build_database(..., engine="dask")`'s build of the prepared library (`accepted` clips
    read with `overrides`, the `first` readable clip setting it up): on the scheduler at
    `cluster["scheduler"]` (whose workers can read the clips at the same paths and import
    posefield; run them with RAYON_NUM_THREADS set to their threads), or a local cluster of
    `cluster["n_workers"]` single-threaded processes started and closed here (a script that
    builds so must do it under `if __name__ == "__main__":`, as the workers re-import it).
    `cluster["timeout_s"]` bounds the wait for the scheduler and its first worker. Returns the
    database, the clips skipped and the summary's extra figures ("workers")."""
    # Checks settings and effectors before a cluster starts; every setting spelt out for the workers.
    settings = Builder(first.skeleton, **settings).settings
    rig = skeleton_to_json(first.skeleton)
    clips = [(index, label, str(path)) for index, (label, path) in enumerate(accepted)]
    with _client(cluster["scheduler"], cluster["n_workers"], cluster["timeout_s"]) as client:
        workers = len(client.scheduler_info()["workers"])
        metas, reduced = _run(client, clips, rig, settings, overrides, workers, progress)
        sources, offsets, failures = [], [], []
        for index, label, source, result in sorted(clip for task in metas for clip in task):
            if source is None:
                failures.append((label, *result))
            else:
                sources.append((index, *source))
                offsets.append(result)
        skipped = check_failures(failures, {label: Path(path) for _, label, path in clips}, skip_bad)
        cells = {key: samples for part in reduced for key, samples in part.items()}
        completed = _read_back(client, clips, sources, cells, rig, settings, overrides, workers)
    db = assemble(first.skeleton, sources, offsets, cells, completed, settings=settings)
    return db, skipped, {"workers": workers}


def _read_back(client, clips, sources, cells, rig, settings, overrides, workers) -> list[bytes]:
    """The workers read back, in full, the frames k-means chose (the map kept only keys, cells and
    features)."""
    chosen = chosen_frames(cells)
    where = {index: (label, path) for index, label, path in clips}
    hashes = {index: blake3 for index, _, blake3, *_ in sources}
    wanted = [(i, *where[i], frames, hashes[i]) for i, frames in sorted(chosen.items())]
    per_task = max(1, math.ceil(len(wanted) / (4 * workers)))
    tasks = [
        client.submit(complete_clips, rig, wanted[at : at + per_task], settings=settings, **overrides, pure=False)
        for at in range(0, len(wanted), per_task)
    ]
    try:
        return client.gather(tasks)
    except PosefieldError:
        raise
    except Exception as e:
        message = f"the distributed build failed reading back chosen frames: {_one_line(e)}"
        raise DistributedBuildError(message) from None


@contextmanager
def _client(scheduler: str | None, n_workers: int, timeout_s: float) -> Iterator[Any]:
    """A dask client: of the scheduler at `scheduler`, or of a local cluster made here."""
    try:
        import dask
        from distributed import Client, LocalCluster
    except ImportError:
        raise DistributedBuildError(
            "the dask engine needs dask.distributed: pip install 'posefield[distributed]'"
        ) from None
    if scheduler is None:
        if n_workers < 1:
            raise DistributedBuildError(f"n_workers must be at least 1, got {n_workers}")
        try:
            with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
                cluster = LocalCluster(
                    n_workers=n_workers,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.CRITICAL,
                    env=WORKER_ENV,
                )
        except Exception as e:
            raise DistributedBuildError(
                f"cannot start a local dask cluster of {n_workers} workers ({_one_line(e) or type(e).__name__}; "
                "a script must start it under `if __name__ == '__main__':`)"
            ) from None
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as e:
        timed_out = isinstance(e, TimeoutError) or "timed out" in str(e).lower()
        reason = "" if timed_out else f" ({_one_line(e)})"
        raise DistributedBuildError(
            f"cannot reach the dask scheduler at {scheduler} within {timeout_s:g} s{reason}"
        ) from None
    with client:
        try:
            client.wait_for_workers(1, timeout=timeout_s)
        except (OSError, TimeoutError):
            raise DistributedBuildError(
                f"no dask worker joined the scheduler at {scheduler} within {timeout_s:g} s"
            ) from None
        yield client


def _run(client, clips, rig: str, settings: dict, overrides: dict, workers: int, progress: bool):
    """Submits map, shuffle and reduce; waits. Returns the clips' (index, label, source or None,
    offsets or error) and per partition the reduced cells."""
    from distributed import as_completed

    token = uuid.uuid4().hex[:12]

    def key(step: str, *where: int) -> str:  # e.g. posefield-map-<token>-3: names in dask's logs
        return "-".join(["posefield", step, token, *map(str, where)])

    per_task = max(1, min(CLIPS_PER_TASK, math.ceil(len(clips) / (4 * workers))))
    chunks = [clips[at : at + per_task] for at in range(0, len(clips), per_task)]
    parts = 2 * workers
    capacity = settings["samples_per_cell"]
    maps = [
        client.submit(_map_chunk, chunk, rig, settings, overrides, parts, key=key("map", i))
        for i, chunk in enumerate(chunks)
    ]
    metas = [client.submit(operator.getitem, m, 0, key=key("clips", i)) for i, m in enumerate(maps)]
    reduced = []
    for p in range(parts):
        level = [client.submit(operator.getitem, m, p + 1, key=key("part", p, i)) for i, m in enumerate(maps)]
        depth = 0
        while len(level) > SPLIT_EVERY:
            groups = [level[at : at + SPLIT_EVERY] for at in range(0, len(level), SPLIT_EVERY)]
            level = [
                client.submit(_merge_parts, capacity, *g, key=key("merge", p, depth, i)) for i, g in enumerate(groups)
            ]
            depth += 1
        reduced.append(client.submit(_reduce_part, settings, *level, key=key("reduce", p)))
    # Only the scheduler holds the map and shuffle steps now: each result is released as soon as
    # the next step has taken it, so that no process ever holds the library's samples.
    done = as_completed(maps)
    del maps, level
    try:
        _wait_maps(done, len(clips), chunks, progress)
        return client.gather(metas), client.gather(reduced)
    except PosefieldError:
        raise
    except Exception as e:
        raise DistributedBuildError(_describe_failure(e, chunks)) from None


def _wait_maps(done: Iterable[Any], total: int, chunks: list, progress: bool) -> None:
    bar = progress_bar(total) if progress else None
    try:
        for future in done:
            if bar is not None:
                index = int(str(future.key).rsplit("-", 1)[1])
                bar[0].update(bar[1], advance=len(chunks[index]))
    finally:
        if bar is not None:
            bar[0].stop()


def _describe_failure(e: Exception, chunks: list) -> str:
    """One line saying which step failed and why."""
    from distributed import KilledWorker

    if isinstance(e, KilledWorker):
        task = str(e.task)
        what = task
        if task.startswith("posefield-map-"):
            chunk = chunks[int(task.rsplit("-", 1)[1])]
            what = f"the map of {len(chunk)} clips from {chunk[0][1]}"
        return (
            f"the distributed build failed: workers died running {what} "
            f"more often than allowed (distributed.scheduler.allowed-failures = {e.allowed_failures})"
        )
    return f"the distributed build failed: {type(e).__name__}: {_one_line(e)}"


def _one_line(e: BaseException) -> str:
    text = " ".join(str(e).split())
    return text if len(text) <= 300 else text[:297] + "..."


def _partition(key: Cell, parts: int) -> int:
    """The shuffle partition of a cell (the same in every process)."""
    x, y, z = key
    return ((x * 73856093) ^ (y * 19349663) ^ (z * 83492791)) % parts


# ---- the tasks (run on the workers) -----------------------------------------------------------


def _map_chunk(clips, rig: str, settings: dict, overrides: dict, parts: int) -> tuple:
    """Maps a few clips. Returns (the clips' results, then one {cell: samples} per partition)."""
    results, cells = map_clips(rig, clips, settings=settings, **overrides)
    metas = [
        (index, label, None, error) if source is None else (index, label, source, offsets)
        for index, label, source, offsets, error in results
    ]
    pieces: list[dict[Cell, bytes]] = [{} for _ in range(parts)]
    for key, samples in cells.items():
        pieces[_partition(key, parts)][key] = samples
    return (metas, *pieces)


def _merge(samples: list[bytes], capacity: int) -> bytes:
    return samples[0] if len(samples) == 1 else merge_cells(samples, capacity)


def _gather_cells(pieces: Sequence[dict[Cell, bytes]]) -> dict[Cell, list[bytes]]:
    cells: dict[Cell, list[bytes]] = {}
    for piece in pieces:
        for key, samples in piece.items():
            cells.setdefault(key, []).append(samples)
    return cells


def _merge_parts(capacity: int, *pieces: dict[Cell, bytes]) -> dict[Cell, bytes]:
    """One shuffle step: several parts of a partition become one."""
    return {key: _merge(samples, capacity) for key, samples in _gather_cells(pieces).items()}


def _reduce_part(settings: dict, *pieces: dict[Cell, bytes]) -> dict[Cell, bytes]:
    """The last shuffle step and the reduce: per cell of the partition, its representatives."""
    capacity = settings["samples_per_cell"]
    return {
        key: reduce_cell(key, _merge(samples, capacity), settings=settings)
        for key, samples in _gather_cells(pieces).items()
    }
