"""Finding a motion library for `posefield demo`, or downloading the public one.

The order: `--library DIR`, else `$POSEFIELD_LIBRARY`, else a copy downloaded earlier into the user
cache (`$XDG_CACHE_HOME/posefield`, or `~/.cache/posefield`), else a download of the
Bandai-Namco-Research-Motiondataset-1 (Bandai Namco Research Inc., CC BY-NC 4.0) from GitHub.

    >>> from posefield.library import locate
    >>> library = locate(None)  # doctest: +SKIP
    >>> library.path, library.source  # doctest: +SKIP

The download takes `$POSEFIELD_DATASET_URL` as its base URL (default: the dataset's folder on
raw.githubusercontent.com) and `$POSEFIELD_DATASET_FILES` as its file list (a text file, one path
relative to the base URL a line; default: the dataset's 174 BVH clips, its LICENSE and README).
Every file is written to a temporary name, checked (length, and that a BVH starts with HIERARCHY)
and only then renamed, and the copy counts as cached only once a manifest listing every file has
been written last: an interrupted download is never taken for a complete one, and the next run
fetches only the files still missing.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import urllib.error
import urllib.request
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from posefield._core import PosefieldError

DATASET_NAME = "Bandai-Namco-Research-Motiondataset-1"
DATASET_URL = (
    "https://raw.githubusercontent.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset/master/dataset/"
    + DATASET_NAME
)
DATASET_PAGE = "https://github.com/BandaiNamcoResearchInc/Bandai-Namco-Research-Motiondataset"
AUTHOR = "Bandai Namco Research Inc."
LICENCE = "CC BY-NC 4.0"
CACHE_FOLDER = "bandai-namco-research-motiondataset-1"
MANIFEST = ".posefield-complete.json"
TIMEOUT_S = 30.0
WORKERS = 8
HINT = "point posefield at a folder of BVH files with --library DIR or POSEFIELD_LIBRARY=DIR"

#: The dataset's clips: contents recorded in all 15 styles (clips per style), and in normal only.
_STYLES = ("active", "angry", "childish", "chimpira", "feminine", "giant", "happy", "masculinity", "musical")
_STYLES += ("normal", "not-confident", "old", "proud", "sad", "tired")
_STYLED = {"bow": 1, "bye": 1, "byebye": 1, "dash": 1, "guide": 1, "run": 1, "walk": 2}
_STYLED |= {"walk-back": 1, "walk-left": 1, "walk-right": 1}
_NORMAL_ONLY = {"call": 2, "dance-short": 1, "kick": 1, "punch": 2, "respond": 1, "slash": 2}
# dance-long (over 4 MiB) is left out: it adds little to a reaching database.


class LibraryUnavailable(PosefieldError):
    """No motion library was given and none could be downloaded."""


@dataclass(frozen=True)
class Library:
    """A motion library folder, where it came from, and the credit to show for it (if known)."""

    path: Path
    source: str
    attribution: str | None = None


def dataset_files() -> list[str]:
    """The files to download, relative to the base URL ($POSEFIELD_DATASET_FILES overrides)."""
    listing = os.environ.get("POSEFIELD_DATASET_FILES")
    if listing:
        try:
            lines = Path(listing).read_text().splitlines()
        except OSError as e:
            raise LibraryUnavailable(f"POSEFIELD_DATASET_FILES={listing}: {e.strerror}") from None
        files = [line.strip() for line in lines if line.strip() and not line.lstrip().startswith("#")]
        for name in files:
            if name.startswith("/") or ".." in Path(name).parts:
                raise LibraryUnavailable(f"POSEFIELD_DATASET_FILES: '{name}' is not a relative path")
        return files
    clips = [
        f"dataset-1_{content}_{style}_{n:03d}"
        for content, count in _STYLED.items()
        for style in _STYLES
        for n in range(1, count + 1)
    ]
    clips += [
        f"dataset-1_{content}_normal_{n:03d}" for content, count in _NORMAL_ONLY.items() for n in range(1, count + 1)
    ]
    return ["LICENSE", "README.md", *(f"data/{clip}.bvh" for clip in sorted(clips))]


def dataset_url() -> str:
    return os.environ.get("POSEFIELD_DATASET_URL", DATASET_URL).rstrip("/")


def cache_dir() -> Path:
    """posefield's user cache: $XDG_CACHE_HOME/posefield, else ~/.cache/posefield."""
    base = os.environ.get("XDG_CACHE_HOME")
    return (Path(base) if base else Path.home() / ".cache") / "posefield"


def attribution_text(licence: str = LICENCE, name: str = DATASET_NAME) -> str:
    return f"Motion data: {name} by {AUTHOR}, licence {licence} (non-commercial use), {DATASET_PAGE}"


def locate(explicit: str | Path | None, *, download: bool = True, say: Callable[[str], None] = print) -> Library:
    """The motion library to use (see the module's docstring for the order)."""
    for value, source in ((explicit, "--library"), (os.environ.get("POSEFIELD_LIBRARY") or None, "POSEFIELD_LIBRARY")):
        if value is not None:
            path = Path(value).expanduser()
            if not path.exists():
                raise LibraryUnavailable(f"{source} {path}: no such file or folder; {HINT}")
            return Library(path, source, _attribution_of(path))
    cached = cached_copy()
    if cached is not None:
        return Library(cached, "cache", _attribution_of(cached))
    if not download:
        raise LibraryUnavailable(f"no motion library: {HINT}")
    path = download_dataset(say=say)
    return Library(path, "download", _attribution_of(path))


def example_library() -> Path:
    """The motion library an example script runs on, found the way `posefield demo` finds one:
    the script's first argument, else $POSEFIELD_LIBRARY, else the copy downloaded earlier, else a
    download. Where there is none, one line on stderr and exit status 1."""
    import sys

    try:
        return locate(sys.argv[1] if len(sys.argv) > 1 else None, say=lambda m: print(m, file=sys.stderr)).path
    except LibraryUnavailable as e:
        print(f"{Path(sys.argv[0]).name}: {e}", file=sys.stderr)
        raise SystemExit(1) from None


def cached_copy() -> Path | None:
    """The downloaded copy in the user cache, if a complete one is there."""
    folder = cache_dir() / CACHE_FOLDER
    try:
        manifest = json.loads((folder / MANIFEST).read_text())
        files = manifest["files"]
        if all((folder / name).stat().st_size == size for name, size in files.items()):
            return folder
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        pass
    return None


def download_dataset(
    url: str | None = None, files: list[str] | None = None, *, say: Callable[[str], None] = print
) -> Path:
    """Downloads the dataset into the user cache (only the files still missing); returns the folder."""
    url = dataset_url() if url is None else url.rstrip("/")
    files = dataset_files() if files is None else files
    folder = cache_dir() / CACHE_FOLDER
    say(f"No motion library given: downloading {DATASET_NAME} ({len(files)} files) into {folder}")
    say(attribution_text())
    say(f"from {url}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for stale in folder.rglob("*.part"):
            stale.unlink()
        missing = [name for name in files if not (folder / name).is_file()]
        _fetch_all(url, folder, missing)
        sizes = {name: (folder / name).stat().st_size for name in files}
        _write_atomic(folder / MANIFEST, json.dumps({"url": url, "files": sizes}, indent=1).encode())
    except (urllib.error.URLError, OSError, ValueError) as e:
        raise LibraryUnavailable(
            f"no motion library found, and downloading {DATASET_NAME} failed ({_reason(e)}); {HINT}"
        ) from None
    say(f"downloaded {len(missing)} files ({sum(sizes.values()) / 1e6:.1f} MB)")
    return folder


def _fetch_all(url: str, folder: Path, names: list[str]) -> None:
    """The first file alone (a dead network fails fast), then the rest in parallel; the first
    failure cancels what has not started."""
    if not names:
        return
    _fetch(f"{url}/{names[0]}", folder / names[0])
    bar = _progress(len(names))
    pool = ThreadPoolExecutor(WORKERS)
    try:
        futures = [pool.submit(_fetch, f"{url}/{name}", folder / name) for name in names[1:]]
        for future in as_completed(futures):
            future.result()
            if bar is not None:
                bar[0].update(bar[1], advance=1)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        if bar is not None:
            bar[0].stop()


def _progress(total: int):
    if not sys.stderr.isatty():
        return None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    bar = Progress(TextColumn("downloading"), BarColumn(), MofNCompleteColumn(), transient=True)
    bar.start()
    return bar, bar.add_task("download", total=total, completed=1)


def _reason(e: BaseException) -> str:
    if isinstance(e, urllib.error.HTTPError):
        return f"HTTP {e.code} {e.reason} for {e.url}"
    if isinstance(e, urllib.error.URLError):
        return str(e.reason)
    return str(e) or type(e).__name__


def _fetch(url: str, path: Path) -> None:
    """One file: to a temporary name, checked, then renamed into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        with urllib.request.urlopen(url, timeout=TIMEOUT_S) as response, open(tmp, "wb") as out:
            expected = response.headers.get("Content-Length")
            size = 0
            while chunk := response.read(1 << 16):
                out.write(chunk)
                size += len(chunk)
        if expected is not None and size != int(expected):
            raise ValueError(f"{url}: got {size} of {expected} bytes")
        if path.suffix.lower() == ".bvh":
            head = tmp.read_bytes()[:64].lstrip(b"\xef\xbb\xbf \t\r\n")
            if not head.startswith(b"HIERARCHY"):
                raise ValueError(f"{url} is not a BVH file (it starts {head[:24]!r})")
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def _attribution_of(path: Path) -> str | None:
    """The credit line for a copy of the Bandai-Namco data (recognised by its README or manifest)."""
    folder = path if path.is_dir() else path.parent
    readme = folder / "README.md"
    try:
        known = (folder / MANIFEST).exists() or "Bandai Namco" in readme.read_text(errors="replace")[:4000]
    except OSError:
        known = False
    if not known:
        return None
    name = DATASET_NAME if (folder / MANIFEST).exists() else "Bandai-Namco-Research-Motiondataset"
    return attribution_text(_licence_of(folder / "LICENSE"), name)


def _licence_of(path: Path) -> str:
    """The short name of the licence a LICENSE file states (the dataset's default otherwise)."""
    try:
        title = path.read_text(errors="replace").lstrip().splitlines()[0]
    except (OSError, IndexError):
        return LICENCE
    names = {
        "Attribution-NonCommercial-NoDerivatives 4.0": "CC BY-NC-ND 4.0",
        "Attribution-NonCommercial-ShareAlike 4.0": "CC BY-NC-SA 4.0",
        "Attribution-NonCommercial 4.0": "CC BY-NC 4.0",
    }
    return next((short for long, short in names.items() if title.startswith(long)), LICENCE)
