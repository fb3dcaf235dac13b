"""`posefield demo` and the library download, against a local HTTP server serving shared clips."""

from __future__ import annotations

import http.server
import shutil
import threading
from pathlib import Path

import pytest

import posefield
from conftest import LIBRARY, needs_library, run_cli
from posefield import demo, library
from posefield.library import LibraryUnavailable

#: A few clips of dataset-1, served under the upstream layout (data/NAME.bvh).
CLIPS = [
    "dataset-1_bye_normal_001.bvh",
    "dataset-1_byebye_happy_001.bvh",
    "dataset-1_guide_normal_001.bvh",
    "dataset-1_bow_normal_001.bvh",
    "dataset-1_respond_normal_001.bvh",
    "dataset-1_call_normal_001.bvh",
]
FILES = ["LICENSE", *(f"data/{c}" for c in CLIPS)]


class Server:
    """http.server on 127.0.0.1 in a thread; `requests` lists the paths asked for; `truncate` names
    files whose body is cut short; `html` names files answered with a web page."""

    def __init__(self, root: Path) -> None:
        self.requests: list[str] = []
        self.truncate: set[str] = set()
        self.html: set[str] = set()
        server = self

        class Handler(http.server.SimpleHTTPRequestHandler):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, directory=str(root), **kwargs)

            def do_GET(self):
                name = self.path.lstrip("/").split("/", 1)[1]  # drop the base folder
                server.requests.append(name)
                if name in server.truncate or name in server.html:
                    body = (root / "dataset" / name).read_bytes()
                    if name in server.html:
                        body = b"<!doctype html><html>rate limited</html>"
                    self.send_response(200)
                    self.send_header("Content-Length", str(len(body)))
                    self.end_headers()
                    self.wfile.write(body[: len(body) // 2] if name in server.truncate else body)
                    return
                super().do_GET()

            def log_message(self, *args):
                pass

        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/dataset"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()


@pytest.fixture()
def served(tmp_path, monkeypatch):
    """The server, its file list in $POSEFIELD_DATASET_FILES, an empty user cache, no library."""
    root = tmp_path / "www"
    for name in FILES:
        source = LIBRARY / name if name == "LICENSE" else LIBRARY / "dataset-1" / Path(name).name
        (root / "dataset" / name).parent.mkdir(parents=True, exist_ok=True)
        (root / "dataset" / name).symlink_to(source)
    listing = tmp_path / "files.txt"
    listing.write_text("# the test's files\n" + "\n".join(FILES) + "\n")
    server = Server(root)
    monkeypatch.setenv("POSEFIELD_DATASET_URL", server.url)
    monkeypatch.setenv("POSEFIELD_DATASET_FILES", str(listing))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("POSEFIELD_LIBRARY", raising=False)
    yield server
    server.close()


@needs_library
def test_download_lands_in_the_cache_and_is_reused(served, tmp_path):
    said: list[str] = []
    found = library.locate(None, say=said.append)
    assert found.source == "download" and found.path == tmp_path / "cache" / "posefield" / library.CACHE_FOLDER
    assert sorted(served.requests) == sorted(FILES)
    for name in FILES:
        original = LIBRARY / name if name == "LICENSE" else LIBRARY / "dataset-1" / Path(name).name
        assert (found.path / name).read_bytes() == original.read_bytes()
    assert not list(found.path.rglob("*.part"))
    text = "\n".join(said)
    assert "CC BY-NC 4.0" in text and "Bandai Namco Research Inc." in text
    assert found.attribution is not None and "CC BY-NC 4.0" in found.attribution

    again = library.locate(None, say=said.append)
    assert again.source == "cache" and again.path == found.path
    assert len(served.requests) == len(FILES)  # nothing fetched the second time


@needs_library
def test_a_partial_download_never_counts_and_the_next_run_fetches_only_the_rest(served):
    served.truncate.add(FILES[3])
    with pytest.raises(LibraryUnavailable, match=r"got \d+ of \d+ bytes.*--library DIR or POSEFIELD_LIBRARY"):
        library.locate(None, say=lambda _: None)
    folder = library.cache_dir() / library.CACHE_FOLDER
    assert library.cached_copy() is None and not (folder / library.MANIFEST).exists()
    assert not (folder / FILES[3]).exists() and not list(folder.rglob("*.part"))
    fetched = set(served.requests)

    served.truncate.clear()
    served.requests.clear()
    found = library.locate(None, say=lambda _: None)
    assert found.source == "download" and library.cached_copy() == folder
    assert FILES[3] in served.requests and set(served.requests).isdisjoint(fetched - {FILES[3]})


@needs_library
def test_a_web_page_instead_of_a_clip_is_refused(served):
    served.html.add(FILES[1])
    with pytest.raises(LibraryUnavailable, match="not a BVH file"):
        library.locate(None, say=lambda _: None)
    assert library.cached_copy() is None


@needs_library
def test_demo_builds_once_then_reuses_the_cached_database(tmp_path, monkeypatch):
    clips = tmp_path / "clips"
    clips.mkdir()
    for name in CLIPS:
        (clips / name).symlink_to(LIBRARY / "dataset-1" / name)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    said: list[str] = []
    assert demo.run_demo(clips, view=False, output=tmp_path / "a.bvh", say=said.append) == 0
    assert any("building the pose database" in line for line in said)
    databases = list((tmp_path / "cache" / "posefield" / "databases").glob("*.pfdb"))
    assert len(databases) == 1
    stamp = databases[0].stat().st_mtime_ns

    def no_build(*args, **kwargs):
        raise AssertionError("the second run must not build")

    monkeypatch.setattr("posefield.build.build_database", no_build)
    said.clear()
    assert demo.run_demo(clips, view=False, output=tmp_path / "b.bvh", say=said.append) == 0
    assert any("(cached:" in line for line in said) and databases[0].stat().st_mtime_ns == stamp
    motion = posefield.load_motion(tmp_path / "b.bvh")
    assert motion.num_frames == 120 and (tmp_path / "a.bvh").read_bytes() == (tmp_path / "b.bvh").read_bytes()


@needs_library
def test_the_cache_key_follows_the_files_and_the_settings(tmp_path):
    clips = tmp_path / "clips"
    clips.mkdir()
    for name in CLIPS[:2]:
        shutil.copy(LIBRARY / "dataset-1" / name, clips / name)
    key, count = demo.library_key(clips, demo.BUILD_SETTINGS)
    assert count == 2
    assert demo.library_key(clips, {**demo.BUILD_SETTINGS, "stride": 2})[0] != key
    moved = tmp_path / "elsewhere"
    shutil.copytree(clips, moved)
    assert demo.library_key(moved, demo.BUILD_SETTINGS)[0] == key  # the content counts, not the place
    with open(clips / CLIPS[0], "a") as f:
        f.write("\n")
    assert demo.library_key(clips, demo.BUILD_SETTINGS)[0] != key


@needs_library
def test_demo_from_a_fresh_machine_downloads_builds_and_animates(served, tmp_path):
    env_run = run_cli("demo", "--no-view", "--output", str(tmp_path / "reach.bvh"), cwd=tmp_path, timeout=120)
    assert env_run.returncode == 0, env_run.stderr
    out = env_run.stdout
    assert "CC BY-NC 4.0" in out and "Bandai Namco Research Inc." in out
    assert "building the pose database from 6 clips" in out and "reach animation:" in out
    assert posefield.load_motion(tmp_path / "reach.bvh").num_frames == 120


def test_no_network_and_no_library_says_what_to_do_in_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setenv("POSEFIELD_DATASET_URL", "http://127.0.0.1:9/nothing-listens-here")
    monkeypatch.delenv("POSEFIELD_LIBRARY", raising=False)
    monkeypatch.delenv("POSEFIELD_DATASET_FILES", raising=False)
    result = run_cli("demo", "--no-view", cwd=tmp_path, timeout=60)
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert "--library DIR" in lines[0] and "POSEFIELD_LIBRARY" in lines[0] and "BVH" in lines[0]
    assert library.cached_copy() is None


def test_a_missing_library_folder_is_one_line(tmp_path):
    result = run_cli("demo", "--no-view", "--library", str(tmp_path / "nope"), cwd=tmp_path)
    assert result.returncode != 0 and len(result.stderr.strip().splitlines()) == 1
    assert "no such file or folder" in result.stderr and "Traceback" not in result.stderr


@needs_library
def test_the_built_in_file_list_is_the_shared_copy_of_dataset_1(monkeypatch):
    monkeypatch.delenv("POSEFIELD_DATASET_FILES", raising=False)
    monkeypatch.delenv("POSEFIELD_DATASET_URL", raising=False)
    files = library.dataset_files()
    clips = sorted(f[len("data/") :] for f in files if f.startswith("data/"))
    assert clips == sorted(p.name for p in (LIBRARY / "dataset-1").glob("*.bvh"))
    assert "LICENSE" in files and library.dataset_url().startswith("https://raw.githubusercontent.com/")
