"""One browser client: its session, its figure in its own scene, its GUI panel and the wiring.

Every GUI and gizmo callback goes through `guarded`: a value the session rejects is logged and the
control is put back to the session's state; any other error is logged too. No callback can take the
server or the session's loop down.
"""

from __future__ import annotations

import functools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from posefield.viewer.inputs import guarded_callback
from posefield.viewer.scene import Figure
from posefield.viewer.session import METHODS, PATHS, Frame, Session

if TYPE_CHECKING:
    import viser

    from posefield._core import Motion, PoseDatabase
    from posefield.viewer.scene import Rig

log = logging.getLogger("posefield.viewer")

#: The recording's download, per format: file name and how the motion is written.
DOWNLOADS = {
    "BVH": ("posefield-recording.bvh", lambda motion: motion.to_bvh().encode()),
    "glTF": ("posefield-recording.glb", lambda motion: motion.to_glb()),
}
STATUS_HZ = 8.0


@dataclass(frozen=True)
class Shown:
    """What every client's panel shows and starts from (the server's choices, shared)."""

    db: PoseDatabase
    rig: Rig
    #: The character animated (None: the database's own).
    character: Motion | None = None
    method: str = "apf"
    effector: str | None = None
    rate_hz: float = 120.0
    draw_hz: float = 60.0
    attribution: str | None = None
    #: Full body with a free root (the body turns and steps after the target).
    full_body: bool = False


def intro_text(full_body: bool) -> str:
    """The panel's first line: what dragging the gizmo does (in full-body mode, to the whole body)."""
    if full_body:
        return (
            "**posefield**, full body: drag the gizmo; the whole body follows it in a natural pose, "
            "turning and stepping after the target, the effector (orange) on it."
        )
    return "**posefield**: drag the gizmo; the hand follows in a natural pose."


class ClientView:
    """The per-client part of the viewer; `session` is the solver state tests read."""

    def __init__(self, shown: Shown, client: viser.ClientHandle) -> None:
        self.shown = shown
        self.client = client
        self.skeleton = shown.db.skeleton if shown.character is None else shown.character.skeleton
        self.session = Session(
            shown.db,
            method=shown.method,
            effector=shown.effector,
            character=shown.character,
            full_body=shown.full_body,
            rate_hz=shown.rate_hz,
            draw_hz=shown.draw_hz,
            on_frame=self._on_frame,
            name=f"client {client.client_id}",
        )
        self.m = shown.rig.metres_per_unit
        self._local = threading.local()  # .syncing: we are setting controls ourselves, on this thread
        self._callback_lock = threading.RLock()  # one callback of this client at a time
        self._status_at = 0.0
        self.frames_drawn = 0
        self._rate = (time.perf_counter(), 0, 0.0)
        first = self.session.step()
        self.figure = Figure(client.scene, shown.rig, first.positions, self.skeleton.joint(first.effector))
        self.gizmo = client.scene.add_transform_controls(
            "/posefield/target",
            scale=0.22,
            depth_test=False,
            position=tuple(self.session.target_centre() * self.m),
        )
        self.gizmo.on_update(self.guarded(self._on_gizmo))
        gaze = self.session.gaze_point()
        # The look-at point's gizmo: hidden until "Look at" is on.
        self.look_gizmo = client.scene.add_transform_controls(
            "/posefield/look_at",
            scale=0.15,
            disable_rotations=True,
            depth_test=False,
            visible=False,
            position=tuple((gaze if gaze is not None else self.session.target_centre()) * self.m),
        )
        self.look_gizmo.on_update(self.guarded(self._on_look_gizmo))
        self._build_gui(client.gui)
        self.session.start()

    # ---- GUI -------------------------------------------------------------------------------

    def _build_gui(self, gui: Any) -> None:
        s, shown = self.session, self.session.controls()
        self.intro = gui.add_markdown(intro_text(self.shown.full_body))
        self.method = gui.add_dropdown("Method", METHODS, initial_value=shown.method)
        self.method.on_update(self.guarded(lambda e: s.set_method(self.method.value)))
        labels = list(s.effectors)
        self.effector = gui.add_dropdown("Effector", labels, initial_value=shown.effector, disabled=len(labels) < 2)
        self.effector.on_update(self.guarded(lambda e: s.set_effector(self.effector.value)))
        self.ghosts = gui.add_checkbox("Show candidate poses", initial_value=True)
        self.ghosts.on_update(self.guarded(lambda e: self.figure.show_ghosts(self.ghosts.value is True)))
        self.orient = gui.add_checkbox("Hand turns with the gizmo", initial_value=False)
        self.orient.on_update(self.guarded(self._on_orient))
        self.looking = gui.add_checkbox("Look at the small gizmo", initial_value=False, disabled=s.gaze_point() is None)
        self.looking.on_update(self.guarded(self._on_looking))
        with gui.add_folder("Target (cm: x its left, y up, z forward, from the hips)"):
            centre = s.in_character_cm(s.target_centre())
            self.target_boxes = [
                gui.add_number(f"Target {axis}", initial_value=round(float(v), 1), step=0.5)
                for axis, v in zip("xyz", centre, strict=True)
            ]
        for axis, box in enumerate(self.target_boxes):
            box.on_update(self.guarded(functools.partial(self._on_target_box, axis)))
        with gui.add_folder("Path"):
            self.path = gui.add_dropdown("Path", PATHS, initial_value="off")
            self.period = gui.add_slider("Period (s)", min=1.0, max=20.0, step=0.5, initial_value=4.0)
            self.size = gui.add_slider("Size (cm)", min=5.0, max=100.0, step=1.0, initial_value=30.0)
        self.path.on_update(self.guarded(lambda e: s.set_path(self.path.value)))
        self.period.on_update(self.guarded(lambda e: s.set_path_period(self.period.value)))
        self.size.on_update(self.guarded(lambda e: s.set_path_size(self.size.value)))
        self.status = gui.add_markdown("")
        with gui.add_folder("Recording"):
            self.record = gui.add_button("Record", color="red")
            self.recorded = gui.add_markdown("nothing recorded")
            self.downloads = [gui.add_button(f"Download {kind}", disabled=True) for kind in DOWNLOADS]
        self.record.on_click(self.guarded(self._on_record))
        for kind, button in zip(DOWNLOADS, self.downloads, strict=True):
            button.on_click(self.guarded(functools.partial(self._on_download, kind)))
        self.reset = gui.add_button("Reset")
        self.reset.on_click(self.guarded(self._on_reset))
        if self.shown.attribution:
            gui.add_markdown(self.shown.attribution)

    def guarded(self, fn: Callable[[Any], Any]) -> Callable[[Any], None]:
        """A callback that never raises: rejected values are logged and the GUI restored."""

        def rejected() -> None:
            self.session.rejected += 1

        syncing = lambda: getattr(self._local, "syncing", False)  # noqa: E731
        return guarded_callback(fn, self.client.client_id, self._callback_lock, syncing, self._restore, rejected)

    def _restore(self) -> None:
        """Puts every control back to the session's state (after a rejected or clamped value)."""
        self._local.syncing = True
        try:
            c = self.session.controls()
            self.method.value = c.method
            self.effector.value = c.effector
            self.path.value = c.path
            self.period.value = float(np.clip(c.path_period_s, self.period.min, self.period.max))
            self.size.value = float(np.clip(c.path_size_cm, self.size.min, self.size.max))
            self._show_target(self.session.target_centre(), gizmo=True)
            self.orient.value = c.orienting
            self.looking.value = c.look_at is not None
            self.look_gizmo.visible = c.look_at is not None
        except Exception:
            log.exception("client %s: could not restore the GUI", self.client.client_id)
        finally:
            self._local.syncing = False

    def _show_target(self, point: np.ndarray, gizmo: bool) -> None:
        was, self._local.syncing = getattr(self._local, "syncing", False), True
        try:
            for box, v in zip(self.target_boxes, self.session.in_character_cm(point), strict=True):
                box.value = round(float(v), 1)
            if gizmo:
                self.gizmo.position = tuple(float(v) for v in point * self.m)
        finally:
            self._local.syncing = was

    # ---- callbacks -------------------------------------------------------------------------

    def _on_gizmo(self, event: Any) -> None:
        raw = self.gizmo.position
        if self.session.controls().orienting:
            self.session.set_orientation(self.gizmo.wxyz)
        point = self.session.set_target(raw, unit="m")
        clamped = not np.allclose(point * self.m, np.asarray(raw, dtype=float), atol=1e-6)
        self._show_target(point, gizmo=clamped)

    def _on_orient(self, event: Any) -> None:
        """On: the gizmo takes the hand's rotation, and the hand turns with it from there."""
        if self.orient.value is True:
            self._local.syncing, was = True, getattr(self._local, "syncing", False)
            try:
                self.gizmo.wxyz = tuple(float(v) for v in self.session.effector_rotation_wxyz())
            finally:
                self._local.syncing = was
            self.session.set_orientation(self.gizmo.wxyz)
        else:
            self.session.set_orientation(None)

    def _on_looking(self, event: Any) -> None:
        on = self.looking.value is True
        self.look_gizmo.visible = on
        self.session.set_look_at(self.look_gizmo.position if on else None, unit="m")

    def _on_look_gizmo(self, event: Any) -> None:
        if self.session.controls().look_at is None:
            return
        raw = self.look_gizmo.position
        point = self.session.set_look_at(raw, unit="m")
        if point is not None and not np.allclose(point * self.m, np.asarray(raw, dtype=float), atol=1e-6):
            self.look_gizmo.position = tuple(float(v) for v in point * self.m)

    def _on_target_box(self, axis: int, event: Any) -> None:
        point = self.session.set_target_axis(axis, self.target_boxes[axis].value)
        self._show_target(point, gizmo=True)

    def _on_record(self, event: Any) -> None:
        s = self.session
        if s.recording:
            s.stop_recording()
        else:
            s.start_recording()
        self.record.label = "Stop recording" if s.recording else "Record"

    def _on_download(self, kind: str, event: Any) -> None:
        motion = self.session.recording_motion()
        if motion is None:
            self.client.add_notification("Nothing recorded", "Press Record first.", auto_close_seconds=4.0)
            return
        name, write = DOWNLOADS[kind]
        self.client.send_file_download(name, write(motion), save_immediately=True)

    def _on_reset(self, event: Any) -> None:
        self.session.reset()
        self._restore()

    # ---- drawing (from the session's loop thread) -----------------------------------------

    def _on_frame(self, frame: Frame) -> None:
        """Called by the session's loop for every drawn step (never two at once)."""
        with self.client.atomic():  # one window: bones, joints and ghosts move together
            self._draw(frame)
        self.frames_drawn += 1
        now = time.perf_counter()
        if now - self._status_at >= 1.0 / STATUS_HZ:
            self._status_at = now
            self._update_status(frame, now)

    def _draw(self, frame: Frame) -> None:
        effector = self.skeleton.joint(frame.effector)
        self.figure.draw(frame.positions, frame.target, frame.reached, effector)
        _, weights = frame.candidates
        self.figure.draw_ghosts(frame.ghosts, np.asarray(weights))

    def _update_status(self, frame: Frame, now: float) -> None:
        t0, steps0, rate = self._rate
        if now - t0 >= 1.0:
            rate = (self.session.steps - steps0) / (now - t0)
            self._rate = (now, self.session.steps, rate)
        reach = (
            f"**Effector error** {frame.residual_cm:.2f} cm: within reach"
            if frame.reached
            else f"**OUT OF REACH**: {frame.residual_cm:.1f} cm short"
        )
        indices, weights = frame.candidates
        order = np.argsort(-np.asarray(weights))[:4]
        candidates = ", ".join(f"#{indices[i]} ({weights[i]:.2f})" for i in order) or "none"
        controls = self.session.controls()
        solver = f"Solver: {rate:.0f} steps/s, {controls.method}"
        aims = "".join(
            f"  \n**{what}** within {angle:.2f}°"
            for what, angle, on in (
                ("Hand orientation", frame.orientation_error_deg, controls.orienting),
                ("Gaze", frame.look_at_error_deg, controls.look_at is not None),
            )
            if on
        )
        self.status.content = f"{reach}{aims}  \nCandidate poses (importance): {candidates}  \n{solver}"
        s = self.session
        seconds = s.recorded_frames * s.record_frame_time
        text = (
            f"{'recording: ' if s.recording else ''}{seconds:.1f} s recorded"
            if s.recorded_frames
            else "nothing recorded"
        )
        if self.recorded.content != text:
            self.recorded.content = text
        for button in self.downloads:
            if button.disabled != (s.recorded_frames == 0):
                button.disabled = s.recorded_frames == 0
        if not s.recording and self.record.label != "Record":
            self.record.label = "Record"

    def close(self) -> None:
        self.session.stop()
