"""What both build engines share (the local one in build.py, the dask one in distributed.py):
a batch's failed clips checked, and the progress bar."""

from __future__ import annotations

from pathlib import Path

from posefield import _core
from posefield._core import PosefieldError


def check_failures(
    failures: list[tuple[str, str, str]], paths: dict[str, Path], skip_bad: bool
) -> list[dict[str, str]]:
    """Clips that failed to map, as (label, error class name, message): the first one raised
    unless `skip_bad`, else all of them reported as skipped."""
    if failures and not skip_bad:
        _, kind, message = failures[0]
        error = getattr(_core, kind, PosefieldError)
        raise error(f"{message} (pass --skip-bad to build from the other clips)")
    return [{"file": str(paths[label]), "reason": message} for label, _, message in failures]


def progress_bar(total: int):
    """A rich progress bar over `total` clips, started: (bar, task)."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("building"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("clips"),
        TimeElapsedColumn(),
        transient=True,
    )
    bar.start()
    return bar, bar.add_task("build", total=total)
