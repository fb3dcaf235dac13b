"""`posefield demo`: from nothing to a character reaching in the browser.

    >>> from posefield.demo import run_demo
    >>> run_demo(view=False)  # doctest: +SKIP

It finds a motion library (`posefield.library.locate`: --library, $POSEFIELD_LIBRARY, the cached
download, else a download of the public Bandai-Namco data), builds the pose database once (cached
in the user cache under a content hash of the library's files and the build settings), writes a
short reach animation (a figure-8 traced by the right hand, as BVH) and starts the viewer.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from posefield._core import PoseDatabase, PosefieldError, __version__, build_settings_info, find_clips, hash_file
from posefield.library import Library, cache_dir, locate


def _say(message: str) -> None:
    print(message, flush=True)


#: The demo's database: both hands, the build's defaults otherwise.
BUILD_SETTINGS: dict[str, Any] = {"effectors": ["right_hand", "left_hand"]}
#: The web page's (`--web`): both hands and the head, for its three-point body.
WEB_BUILD_SETTINGS: dict[str, Any] = {"effectors": ["right_hand", "left_hand", "head"]}
ANIMATION = {"shape": "figure8", "size_cm": 30.0, "seconds": 4.0, "fps": 30.0}


def library_key(folder: Path, settings: dict[str, Any]) -> tuple[str, int]:
    """A content hash of the library's clips (relative path and blake3 of each) and the build
    settings; and the number of clips."""
    folder = Path(folder)
    full = {info["name"]: info["default"] for info in build_settings_info()} | settings
    digest = hashlib.sha256(json.dumps({"posefield": __version__, "settings": full}, sort_keys=True).encode())
    clips = find_clips([folder])
    base = folder if folder.is_dir() else folder.parent
    for label, path in clips:
        try:
            name = Path(os.path.abspath(path)).relative_to(os.path.abspath(base)).as_posix()
        except ValueError:
            name = label
        digest.update(f"{name}\0{hash_file(path)}\n".encode())
    return digest.hexdigest()[:24], len(clips)


def cached_database(
    folder: Path, settings: dict[str, Any] | None = None, *, say: Callable[[str], None] = _say
) -> tuple[Path, PoseDatabase, bool]:
    """The library's pose database from the user cache, built first if it is not there yet.
    Returns (path, database, whether it was built now)."""
    from posefield.build import build_database

    settings = dict(BUILD_SETTINGS if settings is None else settings)
    key, clips = library_key(folder, settings)
    path = cache_dir() / "databases" / f"{key}.pfdb"
    if path.is_file():
        try:
            db = PoseDatabase.load(path)
        except PosefieldError as e:
            say(f"cached database {path} is unreadable ({e}); building it again")
        else:
            say(f"database: {path} (cached: {len(db):,} poses from {clips} clips)")
            return path, db, False
    path.parent.mkdir(parents=True, exist_ok=True)
    say(f"building the pose database from {clips} clips (once; it is cached for the next run)")
    report = build_database([folder], path, skip_bad=True, progress=sys.stderr.isatty(), **settings)
    skipped = f", {len(report['skipped'])} clips skipped" if report["skipped"] else ""
    say(
        f"database: {path} ({report['poses']:,} poses in {report['cells']} cells from {report['clips']} clips, "
        f"{report['frames']:,} frames, in {report['seconds']:.1f} s{skipped})"
    )
    return path, report["database"], True


def write_animation(db: PoseDatabase, output: Path, *, say: Callable[[str], None] = _say) -> dict[str, Any]:
    """The right hand tracing a figure-8 in front of the character, as BVH."""
    from posefield._core import Solver
    from posefield.reach import reach, shape_path

    fps = ANIMATION["fps"]
    solver = Solver(db, frame_time_s=1.0 / fps)
    targets = shape_path(
        solver, ANIMATION["shape"], size_cm=ANIMATION["size_cm"], seconds=ANIMATION["seconds"], fps=fps
    )
    motion, summary = reach(solver, targets, fps=fps)
    output.parent.mkdir(parents=True, exist_ok=True)
    motion.save(output)
    r = summary["residual_cm"]
    say(
        f"reach animation: {output} ({summary['frames']} frames at {fps:g} fps, {summary['effector']} tracing a "
        f"{ANIMATION['size_cm']:g} cm figure-8, within {r['median']:.2f} cm median)"
    )
    return summary


def run_demo(
    library: str | Path | None = None,
    *,
    view: bool = True,
    host: str = "127.0.0.1",
    port: int = 8080,
    output: str | Path | None = None,
    browser: bool = True,
    web: bool = False,
    say: Callable[[str], None] = _say,
) -> int:
    """The whole demo; returns the exit status. With `view`, serves the viewer until Ctrl-C and,
    with `browser`, opens it in the user's web browser where there is one (a desktop session).
    With `web`, serves the web page instead (see `serve_web`)."""
    start = time.perf_counter()
    found: Library = locate(library, say=say)
    say(f"motion library: {found.path} (from {_SOURCES[found.source]})")
    if found.attribution:
        say(found.attribution)
    if web:
        return serve_web(found.path, host=host, port=port, browser=browser, view=view, say=say, start=start)
    _, db, _ = cached_database(found.path, say=say)
    output = Path(output) if output is not None else cache_dir() / "demo" / "reach-figure8.bvh"
    write_animation(db, output, say=say)
    if not view:
        say(f"done in {time.perf_counter() - start:.1f} s")
        return 0
    from posefield.viewer import Viewer

    viewer = Viewer(db, host=host, port=port, attribution=found.attribution)
    opened = browser and open_browser(viewer.url)
    how = "opened in your browser" if opened else "open it in a browser"
    say(f"posefield viewer: {viewer.url}  ({how}; ready in {time.perf_counter() - start:.1f} s; Ctrl-C to stop)")
    viewer.serve_forever()
    return 0


def serve_web(
    library: Path,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    browser: bool = True,
    view: bool = True,
    say: Callable[[str], None] = _say,
    start: float | None = None,
) -> int:
    """The web page (posefield in WebAssembly, solving in the browser) with the library's
    three-effector database as its `poses.pfdb`, until Ctrl-C; the server only hands out files."""
    from posefield.webpage import PageNotBuilt, WebServer

    path, _, _ = cached_database(library, WEB_BUILD_SETTINGS, say=say)
    try:
        server = WebServer(path, host=host, port=port)
    except PageNotBuilt as e:
        say(str(e))
        return 1
    if not view:
        server.stop()
        return 0
    opened = browser and open_browser(server.url)
    how = "opened in your browser" if opened else "open it in a browser"
    ready = f"; ready in {time.perf_counter() - start:.1f} s" if start is not None else ""
    say(f"posefield web page: {server.url}  ({how}: the solver runs in the page{ready}; Ctrl-C to stop)")
    server.serve_forever()
    return 0


def open_browser(url: str) -> bool:
    """Opens `url` in the user's browser where there is a desktop to show it on (a display on
    Linux; always on macOS and Windows); False where it did not."""
    import os
    import webbrowser

    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return False
    try:
        return webbrowser.open(url, new=2)
    except webbrowser.Error:
        return False


_SOURCES = {
    "--library": "--library",
    "POSEFIELD_LIBRARY": "$POSEFIELD_LIBRARY",
    "cache": "the copy downloaded earlier",
    "download": "the download",
}
