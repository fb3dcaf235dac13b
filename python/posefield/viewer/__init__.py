"""The browser viewer (`posefield view`): drag a target, watch the character reach for it.

    >>> from posefield.viewer import Viewer
    >>> viewer = Viewer("poses.pfdb", port=8080)  # doctest: +SKIP
    >>> print(viewer.url)  # doctest: +SKIP
    >>> viewer.serve_forever()  # doctest: +SKIP

Design:

- **One session per browser client.** Each client that connects gets its own `Session` (solver,
  target, path mode, recording) and its own copy of the character and GUI panel, so two people
  dragging at once do not fight over one hand. Only the ground grid and the initial camera are
  shared. A client that reloads the page starts a fresh session.
- **A loop per session.** A background thread steps the solver at `rate_hz` (120 by default,
  drift-free) and draws every second step (60 Hz); a frame that is still being sent when the next
  one is due is skipped, never queued.
- **Every browser value is validated** (`inputs.as_position`, `as_number`, `as_choice`) before it
  reaches the solver: wrong types and non-finite numbers are rejected and the control is put back;
  finite values out of range are clamped. Exceptions in callbacks and in the loop are logged and
  the server and the loop keep running.

- **Crowd mode** (`Viewer(db, crowd=N)`, `posefield view DB --crowd N`): one `posefield.crowd.Crowd`
  of N characters in a grid, each reaching for its own target on a Lissajous path, stepped by a
  `SolverBatch` in one background loop (30 Hz) and drawn in the server's scene, which every client
  shares: all bones as one line-segments node, hands and targets as two point clouds.

- **Replay mode** (`Viewer(db, replay="clip.bvh", effectors=[...])`, `posefield view DB --replay
  CLIP`): a clip's own trackers played back. The clip is solved once, up front, by the
  evaluation's own per-frame loop in the core (`_core.track_clip`, called as `posefield eval`
  calls it: head and both hands are the three-point protocol), so the figures shown are the
  evaluation's; each client plays the recorded solve on a clock of its own (`replay.Playback`:
  play, pause, a frame to look at, looping), the solved body beside the real one seen through,
  the figures of the frame and of the frames so far in its panel.

Modules: `inputs` (validating a browser's values, the GUI callbacks' guard), `paced_loop` (the
drift-free background loop that sessions, replays and the crowd run on), `session` (one client's
solver state, no viser), `scene` (the solid figure, ghosts, ground, a replay's real body and
trackers), `panel` (one client's GUI and wiring), `crowd` (crowd mode's loop and drawing),
`replay` (a replay's solve, figures and clock, no viser), `replay_view` (one replaying client's
scene and panel), `app` (the server), `wire` (a raw websocket client, for tests and benchmarks).
"""

from posefield.viewer.app import Viewer
from posefield.viewer.inputs import InvalidMessage, as_choice, as_number, as_position, as_vector3
from posefield.viewer.session import Session

__all__ = ["InvalidMessage", "Session", "Viewer", "as_choice", "as_number", "as_position", "as_vector3"]
