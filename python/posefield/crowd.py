"""A crowd: many characters standing in a grid, each reaching for its own target moving on a
Lissajous path, stepped together by one `SolverBatch` (what `posefield view --crowd N` shows).

    >>> import posefield
    >>> from posefield.crowd import Crowd
    >>> db = posefield.build_database(["tests/data/arm_yup_cm.bvh"], "/tmp/crowd.pfdb", progress=False)["database"]
    >>> crowd = Crowd(db, 6, threads=2)
    >>> for _ in range(3):
    ...     crowd.step()
    >>> crowd.positions().shape, crowd.targets().shape
    ((6, 20, 3), (6, 3))

Character k stands `spacing_cm` from its neighbours (rows of ceil(sqrt(count)), the rows one
behind the other, the grid centred where the database's character stands) turned as it stands;
its target circles the middle of its reach volume on a Lissajous figure of its own (one of a few
frequency ratios, its own phase) in its frontal plane, `size_cm` across. A crowd knows nothing
about drawing: the viewer reads `positions()` and `targets()` after each step.
"""

from __future__ import annotations

import math

import numpy as np

from posefield._core import Motion, PoseDatabase, Solver, SolverBatch
from posefield.reach import frame_axes, reach_centre

#: Frequency ratios (sideways, up) of the characters' Lissajous figures, taken in turn.
RATIOS = ((1, 2), (3, 2), (2, 3), (1, 3), (3, 4), (1, 1))
#: Turns of the figure's phase from one character to the next (the golden angle).
PHASE_STEP = math.pi * (3.0 - math.sqrt(5.0))


class Crowd:
    """`count` characters on `db` in a grid, each tracking its own moving target."""

    def __init__(
        self,
        db: PoseDatabase,
        count: int,
        *,
        method: str = "apf",
        effector: str | None = None,
        character: Motion | None = None,
        threads: int | None = None,
        spacing_cm: float = 120.0,
        size_cm: float = 30.0,
        period_s: float = 6.0,
        frame_time_s: float = 1.0 / 30.0,
    ) -> None:
        chosen = {} if effector is None else {"effector": effector}
        self.batch = SolverBatch(db, count, method, character, threads, frame_time_s=frame_time_s, **chosen)
        # Kept here: another thread reading the batch while it steps would find it borrowed.
        self.count, self.threads = count, self.batch.threads
        probe = Solver(db, character=character, **chosen)
        self.cm_per_unit = probe.character.cm_per_unit
        self.left, self.up, self.forward = frame_axes(probe)
        start = np.asarray(probe.root, dtype=float)
        self.places = self._grid(count, spacing_cm / self.cm_per_unit)
        self.roots = np.tile(start, (count, 1))
        self.roots[:, :3] += self.places
        self.centres = reach_centre(probe) + self.places
        self.half = size_cm / 2 / self.cm_per_unit
        self.omega = 2 * math.pi / period_s
        self.frame_time_s = frame_time_s
        ratios = np.array([RATIOS[k % len(RATIOS)] for k in range(count)], dtype=float)
        self.frequencies = ratios * self.omega
        self.phases = PHASE_STEP * np.arange(count)
        self.time_s = 0.0
        self.steps = 0

    def __len__(self) -> int:
        return self.count

    def _grid(self, count: int, spacing: float) -> np.ndarray:
        """World offsets of the characters' places: rows across the character's left, the rows
        one behind the other, the grid's middle where the database's character stands."""
        columns = math.ceil(math.sqrt(count))
        rows = math.ceil(count / columns)
        k = np.arange(count)
        across = (k % columns - (columns - 1) / 2) * spacing
        behind = (k // columns - (rows - 1) / 2) * spacing
        return np.outer(across, self.left) - np.outer(behind, self.forward)

    def targets(self, time_s: float | None = None) -> np.ndarray:
        """Every character's target at `time_s` (default: now), world, rig units, (count, 3)."""
        t = self.time_s if time_s is None else time_s
        side = np.sin(self.frequencies[:, 0] * t + self.phases)
        lift = np.sin(self.frequencies[:, 1] * t)
        return self.centres + self.half * (np.outer(side, self.left) + np.outer(lift, self.up))

    def step(self) -> None:
        """One frame: the targets move on, every character steps toward its own."""
        self.time_s += self.frame_time_s
        self.batch.step(self.targets(), self.roots)
        self.steps += 1

    def positions(self) -> np.ndarray:
        """Every character's joint positions now, world, rig units, (count, joints, 3)."""
        return self.batch.positions("world")

    def reset(self) -> None:
        """Every character back to its neutral pose, the targets to their start."""
        self.batch.reset()
        self.time_s = 0.0
