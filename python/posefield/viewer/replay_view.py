"""One browser client of a replay: its clock (`Playback`), the solved body, the real one seen
through and the trackers in its own scene, and a panel with the figures as the clip plays; with
motion matching, what the match stage plays (the clip, its time, the planted feet, the heading).

Every GUI callback goes through `guarded`, as the reaching panel's do: a value the clock rejects
is logged and the control put back; nothing a browser sends can take the server or the loop down.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from posefield.viewer.inputs import guarded_callback
from posefield.viewer.replay import Playback, Replay, match_switches, root_on_floor
from posefield.viewer.scene import REAL_COLOUR, REAL_OPACITY, Body, MatchMarks, Trackers, joint_colours

if TYPE_CHECKING:
    import viser

    from posefield.viewer.scene import Rig

log = logging.getLogger("posefield.viewer")

#: How often the figures and the frame slider follow the playback.
STATUS_HZ = 8.0


class ReplayView:
    """The per-client part of a replay; `playback` is the clock tests drive."""

    def __init__(self, replay: Replay, rig: Rig, client: viser.ClientHandle, attribution: str | None = None) -> None:
        self.replay = replay
        self.client = client
        self._syncing = threading.local()  # .on: we are setting controls ourselves, on this thread
        self._callback_lock = threading.RLock()
        self._status_at = -math.inf
        self.frames_drawn = 0
        self.rejected = 0
        self.shown_frame = 0
        self._slider_written = 0.0  # the frame slider's value as the view last set it
        self._floor_path = root_on_floor(replay)
        self._followed = self._floor_path[0]
        self._camera_at_connect = client.camera.update_timestamp
        self.playback = Playback(replay.frames, replay.frame_time, self._on_frame, name=f"replay {client.client_id}")
        scene = client.scene
        self.real = Body(
            scene,
            rig,
            replay.real[0],
            "/replay/real",
            colour=REAL_COLOUR,
            joint_colours=REAL_COLOUR,
            opacity=REAL_OPACITY,
        )
        effectors = [replay.skeleton.joint(e) for e in replay.effectors]
        self.solved = Body(scene, rig, replay.solved[0], "/replay/solved", joint_colours=joint_colours(rig, effectors))
        self.trackers = Trackers(scene, rig, replay.targets[0], replay.target_rotations[0], "/replay/trackers")
        self.match = match_marks(scene, rig, replay) if replay.motion_matching else None
        self._build_gui(client.gui, attribution)
        self.playback.start()

    # ---- GUI -------------------------------------------------------------------------------

    def _build_gui(self, gui: Any, attribution: str | None) -> None:
        r, p = self.replay, self.playback
        gui.add_markdown(intro_text(r))
        self.play = gui.add_button("Pause")
        self.play.on_click(self.guarded(lambda e: self._set_playing(not p.playing)))
        # A float slider, so that whatever a browser sends reaches the clock's validation.
        self.slider = gui.add_slider("Frame", min=0.0, max=float(max(r.frames - 1, 1)), step=1.0, initial_value=0.0)
        self.slider.on_update(self.guarded(self._on_slider))
        self.loop = gui.add_checkbox("Loop", initial_value=True)
        self.loop.on_update(self.guarded(lambda e: p.set_looping(self.loop.value is True)))
        self.follow = gui.add_checkbox("The view follows the body", initial_value=True)
        self.figures = gui.add_markdown(figures_text(r, 0))
        self.matched = gui.add_markdown(match_text(r, 0)) if r.motion_matching else None
        gui.add_markdown(clip_text(r))
        if attribution:
            gui.add_markdown(attribution)

    def guarded(self, fn: Callable[[Any], Any]) -> Callable[[Any], None]:
        """A callback that never raises: rejected values are logged and the controls restored."""

        def rejected() -> None:
            self.rejected += 1

        syncing = lambda: getattr(self._syncing, "on", False)  # noqa: E731
        restore = lambda: self._sync_controls(restore=True)  # noqa: E731
        return guarded_callback(fn, self.client.client_id, self._callback_lock, syncing, restore, rejected)

    def _sync_controls(self, restore: bool = False) -> None:
        """Puts the controls where the clock is (playing or not, the frame, looping). The frame
        slider only where no client moved it since the view last set it (its callback, about to
        run, shows the frame asked for: overwritten here, the view stayed at the old frame), or
        to `restore` it after a rejected value."""
        self._syncing.on = True
        try:
            p = self.playback
            self.play.label = "Pause" if p.playing else "Play"
            if restore or self.slider.value == self._slider_written:
                self.slider.value = self._slider_written = float(p.frame)
            self.loop.value = p.looping
        except Exception:
            log.exception("client %s: could not restore the GUI", self.client.client_id)
        finally:
            self._syncing.on = False

    def _set_playing(self, on: bool) -> None:
        self.playback.set_playing(on)
        self._sync_controls()

    def _on_slider(self, event: Any) -> None:
        """Looking at a moment: the slider's frame is shown (playing on from it, if playing)."""
        asked = self.slider.value
        self.playback.set_frame(asked)
        self._slider_written = asked

    # ---- drawing (from the playback's loop thread) ----------------------------------------

    def _on_frame(self, frame: int) -> None:
        """Called by the playback's loop for every new frame (never two at once)."""
        r = self.replay
        with self.client.atomic():  # one window: both bodies and the trackers move together
            self.real.draw(r.real[frame])
            self.solved.draw(r.solved[frame])
            self.trackers.draw(r.targets[frame], r.target_rotations[frame])
            if self.match is not None:
                self.match.draw(r.match_at(frame), r.real_forward(frame), r.solved[frame], r.real[frame])
        if self.follow.value is True:
            self._follow(frame)
        self.shown_frame = frame
        self.frames_drawn += 1
        now = time.perf_counter()
        if now - self._status_at >= 1.0 / STATUS_HZ or not self.playback.playing:
            self._status_at = now
            self.figures.content = figures_text(r, frame)
            if self.matched is not None:
                self.matched.content = match_text(r, frame)
            self._sync_controls()

    def _follow(self, frame: int) -> None:
        """Moves this client's view with the real body along the floor (turned and zoomed as
        the user left it), so that a walk stays in view."""
        camera = self.client.camera
        if camera.update_timestamp <= self._camera_at_connect:
            return  # the browser has not yet said where its view is (it may not have the initial one yet)
        delta = self._floor_path[frame] - self._followed
        if float(np.abs(delta).max()) > 1e-6:
            self._followed = self._floor_path[frame]
            camera.position = np.asarray(camera.position) + delta  # the look-at moves with it

    def close(self) -> None:
        self.playback.stop()


def match_marks(scene: Any, rig: Rig, replay: Replay) -> MatchMarks:
    """The scene's marks of what the match stage plays (see `MatchMarks`)."""
    skeleton = replay.skeleton
    roles = skeleton.roles
    feet = [skeleton.joint(roles[r]) if r in roles else skeleton.root for r in ("left_foot", "right_foot")]
    marks = MatchMarks(scene, rig, replay.floor, (skeleton.root, feet), "/replay/match")
    marks.draw(replay.match_at(0), replay.real_forward(0), replay.solved[0], replay.real[0])
    return marks


def match_text(replay: Replay, frame: int) -> str:
    """What the match stage plays at `frame`, for the panel: the clip and where in it, the feet
    it plants, the heading it gives against the real body's."""
    m = replay.match_at(frame)
    if m is None:
        return "**Match**: nothing played at this frame (no match yet)"
    foot = lambda planted: "planted (locked)" if planted else "lifted"  # noqa: E731
    return (
        f"**Match**: `{m.name}` at {m.time_s:.2f} s (the motion index's clip {m.clip}, frame {m.frame:.1f})  \n"
        f"Feet: left {foot(m.planted[0])}, right {foot(m.planted[1])}  \n"
        f"Heading (magenta arrow): {m.heading_deg:+.1f}° from the real body's (green)"
    )


def intro_text(replay: Replay) -> str:
    """What the scene shows, for the panel's top."""
    trackers = "head and hands" if replay.protocol == "three-point" else ", ".join(replay.effectors)
    root = "only the first frame's root is given" if replay.free_root else "the root is given every frame"
    return (
        f"**posefield replay**: the solved body (blue) follows the clip's own trackers ({trackers}: "
        f"orange, with their axes); {root}. The real body is the green ghost."
    )


def clip_text(replay: Replay) -> str:
    """The clip and how it was solved, and its figures over the whole clip: what `posefield eval`
    reports for it."""
    whole = replay.figures_until(replay.frames - 1)
    figures = ", ".join(
        f"{m.label} {'p95 ' if m.statistic == 'p95' else ''}{so_far:.2f} {m.unit}"
        for m, _, so_far in whole
        if not math.isnan(so_far)
    )
    matching = ""
    if replay.motion_matching:
        seconds = replay.frames * replay.frame_time
        switches = match_switches(replay.matches, replay.frame_time)
        matching = f"  \n**Motion matching**: {switches} new matches over the clip's {seconds:.1f} s"
    return (
        f"{replay.describe()}  \n**Whole clip** (as `posefield eval` reports it): {figures}{matching}  \n"
        "*So far*: the frames up to this one, as the evaluation takes a clip's: the mean, or p95."
    )


def figures_text(replay: Replay, frame: int) -> str:
    """The figures at `frame` and over the frames up to it, each by the statistic the evaluation
    takes of it over a clip (the mean, or the 95th percentile where marked): at the last frame,
    the clip's own figure."""
    rows = [
        f"| {m.label} ({m.unit}) | {_number(now)} | {'p95 ' if m.statistic == 'p95' else ''}{_number(so_far)} |"
        for m, now, so_far in replay.figures_until(frame)
    ]
    seconds, total = frame * replay.frame_time, replay.frames * replay.frame_time
    head = f"**Frame {frame}** of 0–{replay.frames - 1} ({seconds:.2f} s of {total:.2f} s)"
    return "\n".join([head, "", "| | now | so far |", "|---|---:|---:|", *rows])


def _number(value: float) -> str:
    return "–" if math.isnan(value) else f"{value:.2f}"
