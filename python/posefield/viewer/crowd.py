"""The viewer's crowd mode (`posefield view DB --crowd N`): one `Crowd` shared by every client,
stepped by a background loop and drawn in the server's scene.

Drawing scales with the crowd, not with its joints: every bone of every character is one segment
of a single line-segments node, and the hands and the targets are one point cloud each, so a
frame is four array updates whatever the count (about 50 KB a frame for 100 characters).
"""

from __future__ import annotations

import threading
import time
from typing import Any

import numpy as np

from posefield.crowd import Crowd
from posefield.viewer.paced_loop import PacedLoop
from posefield.viewer.scene import BODY_COLOUR, EFFECTOR_COLOUR, OUT_OF_REACH_COLOUR, REACHED_COLOUR, Rig

#: Line width of the bones, pixels.
BONE_PIXELS = 2.5
STATUS_HZ = 2.0


class CrowdFigure:
    """Every character's bones as line segments, their hands and targets as point clouds."""

    def __init__(self, scene: Any, rig: Rig, effector: int, positions: np.ndarray, targets: np.ndarray) -> None:
        self.rig = rig
        self.m = rig.metres_per_unit
        self.effector = effector
        size = rig.size * 0.04
        self.bones = scene.add_line_segments(
            "/crowd/bones", self._segments(positions), BODY_COLOUR, thickness=BONE_PIXELS, thickness_units="screen"
        )
        self.hands = scene.add_point_cloud(
            "/crowd/hands", self._points(positions[:, effector]), EFFECTOR_COLOUR,
            point_size=size, point_shape="circle", precision="float32",
        )  # fmt: skip
        self.targets = scene.add_point_cloud(
            "/crowd/targets", self._points(targets), REACHED_COLOUR,
            point_size=size * 1.3, point_shape="diamond", precision="float32",
        )  # fmt: skip

    def _segments(self, positions: np.ndarray) -> np.ndarray:
        """(characters × bones, 2, 3) segment ends in metres, float32."""
        ends = positions[:, self.rig.bones]  # (characters, bones, 2, 3)
        return (ends.reshape(-1, 2, 3) * self.m).astype(np.float32)

    def _points(self, points: np.ndarray) -> np.ndarray:
        return (np.asarray(points).reshape(-1, 3) * self.m).astype(np.float32)

    def draw(self, positions: np.ndarray, targets: np.ndarray, reached: np.ndarray) -> None:
        """Every character at world `positions` (characters, joints, 3), the targets coloured by
        whether each was reached (rig units)."""
        self.bones.points = self._segments(positions)
        self.hands.points = self._points(positions[:, self.effector])
        self.targets.points = self._points(targets)
        colours = np.where(reached[:, None], REACHED_COLOUR, OUT_OF_REACH_COLOUR).astype(np.uint8)
        self.targets.colors = colours


class CrowdView(PacedLoop):
    """The crowd, its loop (stepping and drawing at `rate_hz`) and its status in the shared GUI."""

    name = "crowd"

    def __init__(self, server: Any, crowd: Crowd, rig: Rig, rate_hz: float = 30.0) -> None:
        PacedLoop.__init__(self)
        self.server = server
        self.crowd = crowd
        self.rate_hz = float(rate_hz)
        self.frames_drawn = 0
        skeleton = crowd.batch.character
        effector = skeleton.joint(crowd.batch.effectors[0])
        self.figure = CrowdFigure(server.scene, rig, effector, crowd.positions(), crowd.targets())
        self.status = server.gui.add_markdown(self._status_text(0.0))
        self.reset_button = server.gui.add_button("Reset crowd")
        self.reset_button.on_click(lambda _: self.reset())
        self._lock = threading.Lock()
        self._rate = (time.perf_counter(), 0, 0.0)

    @property
    def steps(self) -> int:
        return self.crowd.steps

    def positions(self) -> np.ndarray:
        """Every character's joint positions after the last step (world, rig units)."""
        with self._lock:
            return self.crowd.positions()

    def residuals_cm(self) -> np.ndarray:
        """Every character's effector residuals after the last step, cm."""
        with self._lock:
            return np.asarray(self.crowd.batch.residuals_cm)

    def reset(self) -> None:
        with self._lock:
            self.crowd.reset()

    def _hz(self) -> float:
        return self.rate_hz

    def _tick(self) -> None:
        with self._lock:
            self.crowd.step()
            positions, targets = self.crowd.positions(), self.crowd.targets()
            reached = np.asarray(self.crowd.batch.reached)
        with self.server.atomic():  # one window: bones, hands and targets move together
            self.figure.draw(positions, targets, reached)
        self.frames_drawn += 1
        now = time.perf_counter()
        t0, steps0, rate = self._rate
        if now - t0 >= 1.0 / STATUS_HZ:
            rate = (self.steps - steps0) / (now - t0)
            self._rate = (now, self.steps, rate)
            self.status.content = self._status_text(rate, float(reached.mean()))

    def _status_text(self, rate: float, reached: float = 1.0) -> str:
        n = len(self.crowd)
        threads = self.crowd.threads
        return (
            f"**posefield crowd**: {n} characters, each reaching for its own target  \n"
            f"{rate:.0f} steps/s on {threads} thread{'s' if threads > 1 else ''}; "
            f"{reached:.0%} of the targets reached"
        )

    def _doing(self) -> str:
        return f"step {self.steps}"
