"""One browser client's solver state: a `Session`.

A `Session` owns a solver, the target (a point the user drags, or a path around it), an optional
recording, and a background loop (a `PacedLoop`) that steps the solver at `rate_hz` and hands every
`draw_every`-th step to a draw callback. It knows nothing about viser: the app wires GUI callbacks
to its setters and draws what it reports, and tests drive it directly.

Every setter validates its input first (`inputs.as_position`, `as_number`, `as_choice`): wrong
types and non-finite numbers raise `InvalidMessage` and change nothing; finite numbers out of range
are clamped. The loop catches and logs any error of a step and keeps running.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from posefield import _core
from posefield._core import Motion, PoseDatabase, PosefieldError, Skeleton, Solver
from posefield.quaternions import matrix_from_quat_xyzw
from posefield.reach import frame_axes
from posefield.viewer.inputs import InvalidMessage, as_choice, as_number, as_position, as_quaternion_wxyz, as_vector3
from posefield.viewer.paced_loop import PacedLoop

METHODS = tuple(_core.METHODS)
PATHS = ("off", "circle", "figure8")
#: Targets are clamped to a box of this half-size (cm) around the character root.
TARGET_BOX_CM = 300.0
PERIOD_RANGE_S = (0.5, 60.0)
SIZE_RANGE_CM = (2.0, 200.0)
#: Recording stops by itself after this long.
MAX_RECORD_S = 300.0


def effector_labels(db: PoseDatabase, skeleton: Skeleton | None = None) -> dict[str, str]:
    """Dropdown label (the role) -> joint name of the character (the database's own by default),
    for each effector of the database."""
    roles = (skeleton or db.skeleton).roles
    return {role: str(roles.get(role, role)) for role in db.effectors}


@dataclass
class Frame:
    """What a draw callback gets: world positions (joints, 3) and the step's outcome, rig units."""

    positions: np.ndarray
    root: np.ndarray
    #: The character frame's world transform (x, y, z, qx, qy, qz, qw): what the candidates'
    #: character-frame positions are placed by.
    character: np.ndarray
    target: np.ndarray
    effector: str
    residual_cm: float
    reached: bool
    #: The hand's angle to its orientation goal and the gaze's to the look-at point, degrees
    #: (0 without them).
    orientation_error_deg: float
    look_at_error_deg: float
    candidates: tuple[np.ndarray, np.ndarray]
    #: The candidates' poses where the character stands, (candidates, joints, 3), world.
    ghosts: np.ndarray
    step: int


@dataclass(frozen=True)
class Controls:
    """A session's settings that the panel shows: what it restores its controls from."""

    method: str
    #: The effector's dropdown label (a role such as right_hand, or a joint name).
    effector: str
    path: str
    path_period_s: float
    path_size_cm: float
    #: The hand follows the gizmo's rotation.
    orienting: bool
    #: The look-at point (world, rig units), if any.
    look_at: tuple[float, ...] | None


class Session(PacedLoop):
    """The solver state of one client, stepped by a background loop at `rate_hz`."""

    def __init__(
        self,
        db: PoseDatabase,
        *,
        method: str = "apf",
        effector: str | None = None,
        character: Motion | None = None,
        rate_hz: float = 120.0,
        draw_hz: float = 60.0,
        on_frame: Callable[[Frame], None] | None = None,
        name: str = "session",
        full_body: bool = False,
    ) -> None:
        self.db = db
        #: Full body with a free root: the whole body follows the target, turning and stepping.
        self.full_body = full_body
        self.character = character
        self.name = name
        skeleton = db.skeleton if character is None else character.skeleton
        self.cm_per_unit = skeleton.cm_per_unit
        self.rate_hz = float(rate_hz)
        self.draw_every = max(1, round(rate_hz / draw_hz))
        self.on_frame = on_frame
        self.effectors = effector_labels(db, skeleton)
        self._lock = threading.RLock()
        self._method = as_choice(method, METHODS)
        label = next(iter(self.effectors)) if effector is None else self._effector_label(effector)
        self._effector = label
        self._solver = self._new_solver()
        root = np.asarray(self._solver.root[:3])
        half = TARGET_BOX_CM / self.cm_per_unit
        self.box = (root - half, root + half)
        self._side, self._up, _ = frame_axes(self._solver)
        #: Where the character frame stands (the viewer's root does not move): what the target's
        #: numbers are measured in.
        self._frame = np.asarray(self._solver.character_frame, dtype=float)
        self._centre = self._default_centre()
        self._target = self._centre.copy()
        self._path = "off"
        self._period_s = 4.0
        self._size_cm = 30.0
        self._phase = 0.0
        #: The hand's orientation goal (x, y, z, w) and the look-at point (world, rig units);
        #: None: the field chooses.
        self._orientation: np.ndarray | None = None
        self._look_at: np.ndarray | None = None
        self._recording = False
        self._rotations: list[np.ndarray] = []
        self._translations: list[np.ndarray] = []
        self.steps = 0
        self.rejected = 0
        self._last: Frame | None = None
        PacedLoop.__init__(self)

    # ---- validated setters (called from GUI callbacks) -------------------------------------

    def set_target(self, value: Any, unit: str = "rig") -> np.ndarray:
        """Moves the target (the path centre in path mode); `unit` is rig, cm or m. Returns the
        accepted point in rig units (clamped to the box around the character)."""
        point = self._world_point(value, unit)
        with self._lock:
            self._centre = point
            if self._path == "off":
                self._target = point.copy()
        return point

    def _world_point(self, value: Any, unit: str) -> np.ndarray:
        """A world point given in `unit` (rig, cm or m) in rig units, clamped to the box around
        the character."""
        scale = {"rig": 1.0, "cm": 1.0 / self.cm_per_unit, "m": 100.0 / self.cm_per_unit}[unit]
        finite = np.clip(as_vector3(value), -1e12, 1e12)  # so that scaling cannot overflow
        point, _ = as_position(finite * scale, *self.box)
        return point

    def set_target_axis(self, axis: int, value_cm: Any) -> np.ndarray:
        """Moves one coordinate of the target in the character's frame, cm (the GUI's number
        boxes: x its left, y up, z forward, from its hips)."""
        if axis not in (0, 1, 2):
            raise InvalidMessage(f"axis {axis!r} is not 0, 1 or 2")
        v = as_number(value_cm, -1e9, 1e9)
        with self._lock:
            point = self.in_character_cm(self._centre)
            point[axis] = v
        return self.set_target(self.from_character_cm(point), unit="rig")

    def set_orientation(self, value: Any) -> np.ndarray | None:
        """The hand's orientation goal from the rotation gizmo, a quaternion (w, x, y, z) in the
        world; None leaves the orientation to the field. Returns the goal (x, y, z, w)."""
        q = None if value is None else as_quaternion_wxyz(value)
        with self._lock:
            self._orientation = q
        return q

    def set_look_at(self, value: Any, unit: str = "rig") -> np.ndarray | None:
        """The point the head faces (world; `unit` rig, cm or m), clamped to the box around the
        character; None: no look-at. Returns the accepted point in rig units."""
        point = None if value is None else self._world_point(value, unit)
        with self._lock:
            self._look_at = point
        return point

    def effector_rotation_wxyz(self) -> np.ndarray:
        """The effector's world rotation now, (w, x, y, z) as viser's gizmo takes it."""
        with self._lock:
            x, y, z, w = self._solver.effector_rotations[0]
        return np.array([w, x, y, z])

    def gaze_point(self) -> np.ndarray | None:
        """A point 1 m along the head's gaze now (world, rig units); None without a head."""
        with self._lock:
            gaze = self._solver.gaze
            if gaze is None:
                return None
            joint, axis = gaze
            j = self._solver.character.joint(joint)
            pose = self._solver.pose
            at, q = pose.positions("world")[j], pose.orientations("world")[j]
        return at + matrix_from_quat_xyzw(q) @ np.asarray(axis) * (100.0 / self.cm_per_unit)

    def in_character_cm(self, world: np.ndarray) -> np.ndarray:
        """A world point (rig units) in the character's frame as it stood at the start, cm."""
        t, r = self._frame[:3], matrix_from_quat_xyzw(self._frame[3:])
        return (np.asarray(world, dtype=float) - t) @ r * self.cm_per_unit

    def from_character_cm(self, point_cm: np.ndarray) -> np.ndarray:
        """A point of the character's frame (cm) in the world (rig units)."""
        t, r = self._frame[:3], matrix_from_quat_xyzw(self._frame[3:])
        return t + r @ (np.clip(np.asarray(point_cm, dtype=float), -1e12, 1e12) / self.cm_per_unit)

    def set_method(self, value: Any) -> str:
        return self._remake("_method", as_choice(value, METHODS))

    def set_effector(self, value: Any) -> str:
        return self._remake("_effector", as_choice(value, list(self.effectors)))

    def _remake(self, attribute: str, choice: str) -> str:
        """Sets a choice the solver is made from (method, effector): a new one makes a new solver."""
        with self._lock:
            if choice != getattr(self, attribute):
                setattr(self, attribute, choice)
                self._swap_solver()
        return choice

    def set_path(self, value: Any) -> str:
        path = as_choice(value, PATHS)
        with self._lock:
            self._path = path
            self._phase = 0.0
            if path == "off":
                self._target = self._centre.copy()
        return path

    def set_path_period(self, value: Any) -> float:
        with self._lock:
            self._period_s = as_number(value, *PERIOD_RANGE_S)
            return self._period_s

    def set_path_size(self, value: Any) -> float:
        with self._lock:
            self._size_cm = as_number(value, *SIZE_RANGE_CM)
            return self._size_cm

    def reset(self) -> None:
        """Back to the start: default pose, target at the middle of the reach volume, no path."""
        with self._lock:
            self._solver.reset()
            self._orientation = self._look_at = None
            self._path = "off"
            self._centre = self._default_centre()
            self._target = self._centre.copy()

    # ---- recording ------------------------------------------------------------------------

    def start_recording(self) -> None:
        with self._lock:
            self._rotations, self._translations = [], []
            self._recording = True

    def stop_recording(self) -> None:
        with self._lock:
            self._recording = False

    @property
    def recording(self) -> bool:
        return self._recording

    @property
    def recorded_frames(self) -> int:
        return len(self._rotations)

    @property
    def record_frame_time(self) -> float:
        return self.draw_every / self.rate_hz

    def recording_motion(self) -> Motion | None:
        """The frames recorded so far as a motion (None when there are none)."""
        with self._lock:
            if not self._rotations:
                return None
            rotations, translations = np.stack(self._rotations), np.stack(self._translations)
        return Motion(self.db.skeleton, rotations, translations, self.record_frame_time)

    # ---- state (for the GUI and for tests) --------------------------------------------------

    def controls(self) -> Controls:
        """What the controls show now, read at one moment (one lock for all of it)."""
        with self._lock:
            return Controls(
                method=self._method,
                effector=self._effector,
                path=self._path,
                path_period_s=self._period_s,
                path_size_cm=self._size_cm,
                orienting=self._orientation is not None,
                look_at=None if self._look_at is None else tuple(float(v) for v in self._look_at),
            )

    @property
    def effector_joint(self) -> str:
        return self.effectors[self._effector]

    def target(self) -> np.ndarray:
        """The target of the last step (world, rig units)."""
        with self._lock:
            return self._target.copy()

    def target_centre(self) -> np.ndarray:
        """Where the user put the target (the path centre in path mode), world, rig units."""
        with self._lock:
            return self._centre.copy()

    def effector_position(self) -> np.ndarray:
        """The effector's world position after the last step, rig units."""
        with self._lock:
            return np.asarray(self._solver.effector_position, dtype=float)

    def last_frame(self) -> Frame | None:
        return self._last

    # ---- stepping -------------------------------------------------------------------------

    def step(self) -> Frame:
        """One solver step at the current target; records and returns the frame."""
        dt = 1.0 / self.rate_hz
        with self._lock:
            if self._path != "off":
                self._phase = (self._phase + 2 * math.pi * dt / self._period_s) % (2 * math.pi)
                self._target = np.clip(self._path_point(self._phase), *self.box)
            pose = self._solver.step(self._target, orientation=self._orientation, look_at=self._look_at)
            report = self._solver.last_step
            assert report is not None  # a step was just made
            self.steps += 1
            if self._recording and self.steps % self.draw_every == 0:
                self._rotations.append(pose.rotations)
                self._translations.append(pose.translations)
                if len(self._rotations) * self.record_frame_time >= MAX_RECORD_S:
                    self._recording = False
            frame = Frame(
                positions=pose.positions("world"),
                root=np.asarray(self._solver.root, dtype=float),
                character=np.asarray(self._solver.character_frame, dtype=float),
                target=self._target.copy(),
                effector=self.effector_joint,
                residual_cm=report.residual_cm,
                reached=report.reached,
                orientation_error_deg=report.orientation_error_deg,
                look_at_error_deg=report.look_at_error_deg,
                candidates=self._solver.candidates,
                ghosts=np.asarray(self._solver.candidate_positions),
                step=self.steps,
            )
        self._last = frame
        return frame

    def _hz(self) -> float:
        return self.rate_hz

    def _tick(self) -> None:
        frame = self.step()
        if self.on_frame is not None and frame.step % self.draw_every == 0:
            self.on_frame(frame)

    def _doing(self) -> str:
        return f"step {self.steps}"

    # ---- internals ------------------------------------------------------------------------

    def _effector_label(self, effector: str) -> str:
        if effector in self.effectors:
            return effector
        for label, joint in self.effectors.items():
            if joint == effector:
                return label
        raise PosefieldError(f"effector '{effector}' is not one of the database's: {', '.join(self.effectors)}")

    def _new_solver(self) -> Solver:
        return Solver(
            self.db,
            self._method,
            character=self.character,
            effector=self._effector,
            frame_time_s=1.0 / self.rate_hz,
            **({"full_body": True, "free_root": True} if self.full_body else {}),
        )

    def _swap_solver(self) -> None:
        """A new solver for the new method or effector, continuing from the current pose."""
        pose = self._solver.pose
        self._solver = self._new_solver()
        self._solver.reset(pose)

    def _default_centre(self) -> np.ndarray:
        """The middle of the effector's reach volume (what `posefield reach` centres its shapes on)."""
        mean = np.asarray(self._solver.reach_volume)[:, 0].mean(axis=0)
        return np.clip(mean, *self.box)

    def _path_point(self, phase: float) -> np.ndarray:
        half = self._size_cm / 2 / self.cm_per_unit
        if self._path == "circle":
            a, b = math.cos(phase), math.sin(phase)
        else:
            a, b = math.sin(phase), math.sin(2 * phase) / 2
        return self._centre + half * (a * self._side + b * self._up)
