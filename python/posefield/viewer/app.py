"""The viewer's server: a viser server, the shared ground and camera, one `ClientView` per browser."""

from __future__ import annotations

import contextlib
import io
import logging
import threading
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from posefield._core import InvalidInputError, Motion, PoseDatabase, Solver
from posefield.crowd import Crowd
from posefield.evaluate import THREE_POINT
from posefield.reach import frame_axes
from posefield.viewer.crowd import CrowdView
from posefield.viewer.panel import ClientView, Shown
from posefield.viewer.replay import Replay, replay_camera, replay_ground
from posefield.viewer.replay_view import ReplayView
from posefield.viewer.scene import Rig, add_ground
from posefield.viewer.session import Session

log = logging.getLogger("posefield.viewer")


class Viewer:
    """A browser viewer of `db`: each client that connects gets its own session (solver, target,
    path, recording) and its own copy of the character; the ground is shared. With `crowd=N`,
    N characters in a grid instead, each reaching for its own moving target, stepped together
    by a `SolverBatch` (on `threads` threads) and shared by every client. `full_body`: the
    whole body follows the target (full-body mode with a free root: dragged around or away, the
    character turns and steps). With `replay` (a clip, or a `Replay`), the clip's own trackers
    played back instead: the solved body beside the real one, the evaluation's figures as it
    plays (`effectors`: head and both hands for the three-point protocol; `full_body`: a free
    root; `clip_options`: units, up, mapping to read the clip with; `motion_matching`: a
    three-point replay's match stage on, and what it plays drawn).

    >>> viewer = Viewer(PoseDatabase.load("poses.pfdb"), port=0)  # doctest: +SKIP
    >>> print(viewer.url)  # doctest: +SKIP
    >>> viewer.serve_forever()  # doctest: +SKIP
    """

    def __init__(
        self,
        db: PoseDatabase | str | Path,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        method: str = "apf",
        effector: str | None = None,
        character: Motion | None = None,
        rate_hz: float = 120.0,
        draw_hz: float = 60.0,
        attribution: str | None = None,
        label: str = "posefield",
        crowd: int | None = None,
        threads: int | None = None,
        full_body: bool = False,
        replay: Replay | str | Path | None = None,
        effectors: Sequence[str] | None = None,
        clip_options: dict[str, Any] | None = None,
        motion_matching: bool = False,
    ) -> None:
        import viser

        self.db = db if isinstance(db, PoseDatabase) else PoseDatabase.load(Path(db))
        chosen = {"method": method, "effector": effector, "character": character}
        #: Replay mode: the clip solved once, played by every client on a clock of its own.
        asked = {"clip_options": clip_options, "motion_matching": motion_matching}
        self.replay = self._replay_of(replay, chosen, effectors, full_body, crowd, asked)
        if self.replay is None:
            # Fail here, not per client (nor with a server started), on bad settings.
            Session(self.db, full_body=full_body, **chosen)
        crowd_state = None if crowd is None else Crowd(self.db, crowd, threads=threads, **chosen)
        skeleton = character.skeleton if character is not None else self.db.skeleton
        self.rig = Rig(self.replay.skeleton if self.replay is not None else skeleton)
        self.shown = Shown(
            self.db, self.rig, rate_hz=rate_hz, draw_hz=draw_hz, attribution=attribution, full_body=full_body, **chosen
        )
        self._views: dict[int, ClientView | ReplayView] = {}
        self._lock = threading.Lock()
        self._closed = False
        # A session may draw once more after its browser left; viser warns about each such write.
        warnings.filterwarnings("ignore", message="Queued a .* on a closed connection", category=UserWarning)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's own banner: we print the URL ourselves
            self.server = viser.ViserServer(host=host, port=port, label=label, verbose=False)
        #: Crowd mode: the one crowd every client sees (None: one session per client).
        self.crowd = None if crowd_state is None else CrowdView(self.server, crowd_state, self.rig)
        self._add_ground()
        if self.crowd is not None:
            self.crowd.start()
        self._place_camera()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    def _replay_of(self, replay, chosen, effectors, full_body, crowd, asked) -> Replay | None:
        """The replay asked for (solved here, once, before any server starts), or None; a replay
        with what it cannot take (a crowd, another character) is refused in one line."""
        if replay is None:
            if effectors:
                raise InvalidInputError("several effectors are for a replay; the live viewer drags one at a time")
            if asked["motion_matching"]:
                raise InvalidInputError(
                    "--motion-matching plays the body below a headset and two controllers, which the viewer "
                    "does in a replay: add --replay CLIP --effectors " + ",".join(THREE_POINT)
                )
            return None
        if crowd is not None:
            raise InvalidInputError("a replay plays one clip: give a replay or a crowd, not both")
        if chosen["character"] is not None:
            raise InvalidInputError("a replay is drawn on the clip's own rig, as the evaluation's: give no character")
        if isinstance(replay, Replay):
            return replay
        effectors = effectors or ([chosen["effector"]] if chosen["effector"] else None)
        return Replay(
            self.db, replay, method=chosen["method"], effectors=effectors, full_body=full_body,
            overrides=asked["clip_options"], motion_matching=asked["motion_matching"],
        )  # fmt: skip

    @property
    def host(self) -> str:
        return self.server.get_host()

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        host = self.host
        shown = "localhost" if host in ("127.0.0.1", "0.0.0.0", "::", "") else host
        return f"http://{shown}:{self.port}"

    # ---- server-side state, for tests and tools ---------------------------------------------

    def sessions(self) -> dict[int, Session]:
        """The session of each connected client, by viser client id (none in a replay)."""
        with self._lock:
            return {cid: view.session for cid, view in self._views.items() if isinstance(view, ClientView)}

    def views(self) -> dict[int, ClientView | ReplayView]:
        with self._lock:
            return dict(self._views)

    def wait_for_views(self, count: int = 1, timeout: float = 30.0) -> list[ClientView | ReplayView]:
        """Blocks until `count` clients are connected; returns their views."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            views = self.views()
            if len(views) >= count:
                return list(views.values())
            time.sleep(0.05)
        raise TimeoutError(f"{len(self.views())} of {count} clients connected after {timeout:g} s")

    def wait_for_sessions(self, count: int = 1, timeout: float = 30.0) -> list[Session]:
        """Blocks until `count` clients are connected; returns their sessions."""
        return [v.session for v in self.wait_for_views(count, timeout) if isinstance(v, ClientView)]

    def hand_position_cm(self, client_id: int) -> np.ndarray:
        """The effector's world position of a client's session, in cm."""
        return self.sessions()[client_id].effector_position() * self.db.skeleton.cm_per_unit

    def target_cm(self, client_id: int) -> np.ndarray:
        return self.sessions()[client_id].target() * self.db.skeleton.cm_per_unit

    # ---- life cycle ------------------------------------------------------------------------

    def serve_forever(self) -> None:
        """Runs until interrupted (Ctrl-C), then stops cleanly."""
        try:
            while not self._closed:
                time.sleep(0.5)
        except KeyboardInterrupt:
            pass
        finally:
            self.stop()

    def stop(self) -> None:
        if self._closed:
            return
        self._closed = True
        with self._lock:
            views, self._views = list(self._views.values()), {}
        for view in views:
            view.close()
        if self.crowd is not None:
            self.crowd.stop()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.stop()

    # ---- internals -------------------------------------------------------------------------

    def _connect(self, client: Any) -> None:
        if self.crowd is not None:
            return  # the crowd, its status and its controls are the server's, shared by every client
        try:
            if self.replay is not None:
                view: ClientView | ReplayView = ReplayView(self.replay, self.rig, client, self.shown.attribution)
            else:
                view = ClientView(self.shown, client)
        except Exception:  # one client failing to set up must not stop the server
            log.exception("client %s: could not set up its session", client.client_id)
            return
        with self._lock:
            if self._closed:
                view.close()
                return
            self._views[client.client_id] = view

    def _disconnect(self, client: Any) -> None:
        with self._lock:
            view = self._views.pop(client.client_id, None)
        if view is not None:
            view.close()

    def _add_ground(self) -> None:
        """The ground: 8 m across under the character, wider under a crowd; a replay's at its
        clip's floor, under its path."""
        m, up, centre, ground_m = self.rig.metres_per_unit, self.db.skeleton.up, np.zeros(3), 8.0
        if self.crowd is not None:
            ground_m += float(np.ptp(self.crowd.crowd.places, axis=0).max()) * m
        if self.replay is not None:
            up, (centre, ground_m) = self.replay.skeleton.up, replay_ground(self.replay)
        add_ground(self.server.scene, up, m, ground_m, centre)

    def _place_camera(self) -> None:
        """Looking at the character from its front, on its right-hand side, from chest height (in
        crowd mode: at the middle of the crowd, from in front and above, back as far as it is wide;
        a replay: its clip's path, from its side)."""
        cam = self.server.initial_camera
        if self.replay is not None:
            look_at, position = replay_camera(self.replay)
            cam.look_at, cam.position = tuple(float(v) for v in look_at), tuple(float(v) for v in position)
            return
        solver = Solver(self.db, character=self.shown.character)
        side, up, forward = frame_axes(solver)
        hips = np.asarray(solver.root[:3]) * self.rig.metres_per_unit
        look_at, away = hips + 0.2 * up, 1.9 * forward - 0.8 * side + 0.3 * up
        if self.crowd is not None:
            places = self.crowd.crowd.places * self.rig.metres_per_unit
            width = float(np.ptp(places @ side)) + 1.0
            look_at = look_at + places.mean(axis=0)
            away = (0.7 * width + 1.5) * forward - 0.25 * width * side + (0.4 * width + 0.5) * up
        cam.look_at = tuple(float(v) for v in look_at)
        cam.position = tuple(float(v) for v in look_at + away)
