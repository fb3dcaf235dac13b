"""A headless viser client over a plain websocket, for tests and benchmarks.

It connects the way the browser does (subprotocol `viser-v<version>`, then a camera message, which
is when viser counts a client as connected), reads and discards whatever the server sends, and can
send any client message, malformed ones included:

    >>> client = WireClient("ws://127.0.0.1:8080")  # doctest: +SKIP
    >>> client.send_gui_value(uuid, float("nan"))  # doctest: +SKIP
    >>> client.close()  # doctest: +SKIP
"""

from __future__ import annotations

import threading
from typing import Any

import msgspec
import viser
from viser import _messages
from websockets.sync.client import connect

#: What Debian's chromium needs to run headless here, driven by Playwright (tests and benchmarks
#: of the viewer in a real browser; see ../shared/docs/real-clients.md).
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--no-first-run",
    "--disable-sync",
]


class WireClient:
    """One websocket client; counts the messages and bytes it received."""

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        self._ws = connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None, open_timeout=timeout)
        self.messages = 0
        self.bytes = 0
        self._closed = threading.Event()
        self._reader = threading.Thread(target=self._read, name="posefield-wire-client", daemon=True)
        self._reader.start()
        self.send(
            _messages.ViewerCameraMessage(
                wxyz=(1.0, 0.0, 0.0, 0.0),
                position=(0.0, 1.5, 3.0),
                fov=1.0,
                near=0.01,
                far=100.0,
                image_height=480,
                image_width=640,
                look_at=(0.0, 1.0, 0.0),
                up_direction=(0.0, 1.0, 0.0),
            )
        )

    def send(self, message: _messages.Message) -> None:
        self.send_raw(message.as_serializable_dict())

    def send_raw(self, payload: dict[str, Any]) -> None:
        """Sends a message dict as is (`type` names the message class)."""
        self._ws.send(msgspec.msgpack.encode(payload))

    def send_gui_value(self, uuid: str, value: Any) -> None:
        """What the browser sends when a GUI input changes."""
        self.send_raw({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    def send_gizmo(self, name: str, position: Any, wxyz: Any = (1.0, 0.0, 0.0, 0.0), owner: str = "") -> None:
        """What the browser sends while a transform gizmo is dragged."""
        self.send_raw(
            {"type": "TransformControlsUpdateMessage", "name": name, "wxyz": wxyz, "position": position, "owner": owner}
        )

    def close(self) -> None:
        self._closed.set()
        self._ws.close()
        self._reader.join(5.0)

    def _read(self) -> None:
        try:
            while not self._closed.is_set():
                data = self._ws.recv()
                self.messages += 1
                self.bytes += len(data)
        except Exception:  # closed: by us or by the server
            return

    def __enter__(self) -> WireClient:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
