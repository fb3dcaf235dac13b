"""Target paths and the reach animation of `posefield reach`.

>>> import posefield
>>> from posefield.reach import shape_path, reach
>>> db = posefield.PoseDatabase.load("poses.pfdb")  # doctest: +SKIP
>>> motion, summary = reach(db, shape_path(db, "figure8"))  # doctest: +SKIP
>>> motion.save_bvh("reach.bvh")  # doctest: +SKIP
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from posefield._core import InvalidInputError, Motion, PoseDatabase, Solver

SHAPES = ("circle", "line", "figure8")
CM_PER = {"cm": 1.0, "m": 100.0, "inches": 2.54, "mm": 0.1}


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    """The 3x3 matrix of the unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def frame_axes(db: PoseDatabase) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World axes of the character standing at its default root: (left, up, forward), from its
    character frame (an upright body's up is the world's)."""
    frame = rotation_matrix(np.asarray(Solver(db).character_frame[3:]))
    up = np.array([0.0, 1.0, 0.0]) if db.skeleton.up == "y" else np.array([0.0, 0.0, 1.0])
    forward = frame[:, 2] - up * (frame[:, 2] @ up)
    forward /= np.linalg.norm(forward)
    return np.cross(up, forward), up, forward


def reach_centre(db: PoseDatabase) -> np.ndarray:
    """World position of the middle of the effector's reach volume, character at its default root."""
    return np.asarray(Solver(db).reach_volume)[:, 0].mean(axis=0)


def shape_path(
    db: PoseDatabase,
    shape: str,
    *,
    centre: np.ndarray | None = None,
    size_cm: float = 25.0,
    seconds: float = 4.0,
    fps: float = 30.0,
    cycles: float = 1.0,
) -> np.ndarray:
    """World targets (frames, 3) in rig units: a circle, a line (there and back) or a figure-8
    of `size_cm` in the character's frontal plane, around `centre` (default the middle of the
    reach volume)."""
    if shape not in SHAPES:
        raise InvalidInputError(f"shape '{shape}' unknown; shapes are: {', '.join(SHAPES)}")
    if not (seconds > 0 and fps > 0 and size_cm > 0):
        raise InvalidInputError("seconds, fps and size must be positive")
    frames = max(round(seconds * fps), 2)
    phase = 2 * np.pi * cycles * np.arange(frames) / frames
    side, up, _ = frame_axes(db)
    half = size_cm / 2 / db.skeleton.cm_per_unit
    centre = reach_centre(db) if centre is None else np.asarray(centre, dtype=float)
    if shape == "circle":
        a, b = np.cos(phase), np.sin(phase)
    elif shape == "line":
        a, b = np.sin(phase), np.zeros_like(phase)
    else:
        a, b = np.sin(phase), np.sin(2 * phase) / 2
    return centre + half * (a[:, None] * side + b[:, None] * up)


def read_path(path: str | Path, units: str = "cm", db: PoseDatabase | None = None) -> np.ndarray:
    """World targets from a CSV file of x, y, z per row (a header row is allowed), in `units`,
    converted to the rig's units."""
    rows: list[list[float]] = []
    with open(path, newline="") as f:
        for n, row in enumerate(csv.reader(f), start=1):
            if not row or all(not c.strip() for c in row):
                continue
            try:
                values = [float(c) for c in row[:3]]
            except ValueError:
                if n == 1:
                    continue  # a header
                raise InvalidInputError(f"{path}:{n}: expected three numbers x, y, z, found {row}") from None
            if len(values) != 3 or not np.all(np.isfinite(values)):
                raise InvalidInputError(f"{path}:{n}: expected three finite numbers x, y, z, found {row}")
            rows.append(values)
    if not rows:
        raise InvalidInputError(f"{path}: no targets found; expected rows of x, y, z")
    if units not in CM_PER:
        raise InvalidInputError(f"units '{units}' unknown; units are: {', '.join(CM_PER)}")
    scale = CM_PER[units] / (db.skeleton.cm_per_unit if db is not None else 1.0)
    return np.asarray(rows) * scale


def reach(
    db: PoseDatabase,
    targets: np.ndarray,
    *,
    method: str = "apf",
    fps: float = 30.0,
    **settings: Any,
) -> tuple[Motion, dict[str, Any]]:
    """The character following `targets` (world, rig units) at `fps`; returns the motion and
    a summary (frames, residual statistics in cm, frames out of reach)."""
    solver = Solver(db, method, frame_time_s=1.0 / fps, **settings)
    motion = solver.follow(np.asarray(targets, dtype=float), frame_time=1.0 / fps)
    effector = db.skeleton.joint(solver.effector)
    reached = motion.world_positions()[:, effector]
    residual = np.linalg.norm(reached - targets, axis=1) * db.skeleton.cm_per_unit
    return motion, {
        "frames": motion.num_frames,
        "fps": fps,
        "effector": solver.effector,
        "residual_cm": {"median": float(np.median(residual)), "max": float(residual.max())},
        "out_of_reach_frames": int((residual > 0.5).sum()),
    }
