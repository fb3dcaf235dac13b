"""The web page (`web/` in the repository: posefield in WebAssembly, three.js, WebXR), served with
a pose database: `posefield demo --web`.

The page is a folder of static files (`index.html`, `main.js`, `posefield.wasm`, `chunks/`) built
by `make web` into `posefield/web/` beside this module; any static server serves it, with the
database beside it as `poses.pfdb` (or named by `?db=URL`). Everything runs in the browser: the
server only hands out files."""

from __future__ import annotations

import http.server
import threading
from functools import partial
from pathlib import Path
from typing import ClassVar

from posefield._core import PosefieldError

#: Where `make web` puts the built page.
PAGE = Path(__file__).resolve().parent / "web"
#: Content types a browser insists on: a module script must be JavaScript; WebAssembly streams
#: only as application/wasm.
TYPES = {".js": "text/javascript", ".wasm": "application/wasm", ".html": "text/html; charset=utf-8"}


class PageNotBuilt(PosefieldError):
    """The web page's files are not there: it is built with `make web` (which `make install` runs)."""


def page_folder(folder: Path = PAGE) -> Path:
    """The built page's folder, or PageNotBuilt saying how to build it."""
    if not (folder / "index.html").is_file() or not (folder / "posefield.wasm").is_file():
        raise PageNotBuilt(
            f"the web page is not built in {folder}: run `make web` in a clone of posefield (it needs the "
            "wasm32-unknown-unknown Rust target and npm)"
        )
    return folder


class _Handler(http.server.SimpleHTTPRequestHandler):
    """The page's files, and `/poses.pfdb` from wherever the database is."""

    extensions_map: ClassVar[dict[str, str]] = {**http.server.SimpleHTTPRequestHandler.extensions_map, **TYPES}

    def __init__(self, *args, database: Path, **kwargs) -> None:
        self.database = database
        super().__init__(*args, **kwargs)

    def translate_path(self, path: str) -> str:
        if path.split("?", 1)[0] == "/poses.pfdb":
            return str(self.database)
        return super().translate_path(path)

    def log_message(self, format: str, *args) -> None:
        pass


class WebServer:
    """The page and `database` on http://HOST:PORT/ (the next free port when PORT is taken), in
    a thread of its own after `start()`."""

    def __init__(self, database: Path, host: str = "127.0.0.1", port: int = 8080, folder: Path = PAGE) -> None:
        handler = partial(_Handler, directory=str(page_folder(folder)), database=Path(database).resolve())
        for candidate in range(port, port + 50) if port else [0]:
            try:
                self.httpd = http.server.ThreadingHTTPServer((host, candidate), handler)
                break
            except OSError:
                continue
        else:
            raise OSError(f"no free port from {port} to {port + 49} on {host}")
        self.thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}/"

    def start(self) -> WebServer:
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()
        return self

    def serve_forever(self) -> None:
        try:
            self.httpd.serve_forever()
        except KeyboardInterrupt:
            pass
        finally:
            self.httpd.server_close()

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
