"""Target paths and the reach animation of `posefield reach`.

>>> import posefield
>>> from posefield.reach import shape_path, reach
>>> db = posefield.PoseDatabase.load("poses.pfdb")  # doctest: +SKIP
>>> motion, summary = reach(db, shape_path(posefield.Solver(db), "figure8"))  # doctest: +SKIP
>>> motion.save_bvh("reach.bvh")  # doctest: +SKIP

Paths are in the world (the character's file's space) or, with `space="model"`, in the
character's frame at its starting root: x its left, y up, z forward, from its hips.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np

from posefield._core import InvalidInputError, Motion, PoseDatabase, Solver
from posefield.quaternions import matrix_from_quat_xyzw

SHAPES = ("circle", "line", "figure8")
CM_PER = {"cm": 1.0, "m": 100.0, "inches": 2.54, "mm": 0.1}


def model_to_world(solver: Solver, points: np.ndarray) -> np.ndarray:
    """Points in the solver's character frame (rig units) in the world, where it stands now."""
    frame = np.asarray(solver.character_frame)
    return frame[:3] + np.asarray(points, dtype=float) @ matrix_from_quat_xyzw(frame[3:]).T


def frame_axes(solver: Solver) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World axes of the solver's character as it stands now: (left, up, forward), from its
    character frame (an upright body's up is the world's)."""
    frame = matrix_from_quat_xyzw(np.asarray(solver.character_frame[3:]))
    up = np.array([0.0, 1.0, 0.0]) if solver.character.up == "y" else np.array([0.0, 0.0, 1.0])
    forward = frame[:, 2] - up * (frame[:, 2] @ up)
    forward /= np.linalg.norm(forward)
    return np.cross(up, forward), up, forward


def reach_centre(solver: Solver) -> np.ndarray:
    """World position of the middle of the first effector's reach volume (the stored poses'),
    the character where it stands now."""
    return np.asarray(solver.reach_volume)[:, 0].mean(axis=0)


def shape_path(
    solver: Solver,
    shape: str,
    *,
    centre: np.ndarray | None = None,
    size_cm: float = 25.0,
    seconds: float = 4.0,
    fps: float = 30.0,
    cycles: float = 1.0,
) -> np.ndarray:
    """World targets (frames, 3) in the character's rig units: a circle, a line (there and back)
    or a figure-8 of `size_cm` in the character's frontal plane, around `centre` (default the
    middle of the reach volume)."""
    if shape not in SHAPES:
        raise InvalidInputError(f"shape '{shape}' unknown; shapes are: {', '.join(SHAPES)}")
    if not (seconds > 0 and fps > 0 and size_cm > 0):
        raise InvalidInputError("seconds, fps and size must be positive")
    frames = max(round(seconds * fps), 2)
    phase = 2 * np.pi * cycles * np.arange(frames) / frames
    side, up, _ = frame_axes(solver)
    half = size_cm / 2 / solver.character.cm_per_unit
    centre = reach_centre(solver) if centre is None else np.asarray(centre, dtype=float)
    if shape == "circle":
        a, b = np.cos(phase), np.sin(phase)
    elif shape == "line":
        a, b = np.sin(phase), np.zeros_like(phase)
    else:
        a, b = np.sin(phase), np.sin(2 * phase) / 2
    return centre + half * (a[:, None] * side + b[:, None] * up)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def read_path(path: str | Path, units: str = "cm", cm_per_unit: float = 1.0) -> np.ndarray:
    """Targets from a CSV file of x, y, z per row, in `units`, converted to rig units (of
    `cm_per_unit` cm). A first row of names only (no number in it) is a header; anything else
    that is not three finite numbers is an error naming the line and the token."""
    if units not in CM_PER:
        raise InvalidInputError(f"units '{units}' unknown; units are: {', '.join(CM_PER)}")
    rows: list[list[float]] = []
    with open(path, newline="") as f:
        for n, row in enumerate(csv.reader(f), start=1):
            cells = [c.strip() for c in row]
            if not any(cells):
                continue
            if n == 1 and not any(_is_number(c) for c in cells):
                continue  # a header: names, no numbers
            bad = next((c for c in cells[:3] if not _is_number(c)), None)
            if bad is not None or len(cells) < 3:
                token = f"'{bad}' is not a number" if bad is not None else f"{len(cells)} values"
                raise InvalidInputError(f"{path}:{n}: {token}; expected three numbers x, y, z")
            values = [float(c) for c in cells[:3]]
            if not np.all(np.isfinite(values)):
                raise InvalidInputError(f"{path}:{n}: expected three finite numbers x, y, z, found {row}")
            rows.append(values)
    if not rows:
        raise InvalidInputError(f"{path}: no targets found; expected rows of x, y, z")
    return np.asarray(rows) * (CM_PER[units] / cm_per_unit)


def reach(
    solver: Solver, targets: np.ndarray, *, fps: float = 30.0, look_at: np.ndarray | None = None
) -> tuple[Motion, dict[str, Any]]:
    """`solver`'s character following `targets` (world, rig units) at `fps`, the head looking at
    `look_at` (a world point) if given; returns the motion and a summary (frames, residual
    statistics in cm, frames out of reach, and the gaze's angle to the point in degrees)."""
    targets = np.asarray(targets, dtype=float)
    motion = solver.follow(targets, frame_time=1.0 / fps, look_at=look_at)
    effector = solver.character.joint(solver.effector)
    reached = motion.world_positions()[:, effector]
    residual = np.linalg.norm(reached - targets, axis=1) * solver.character.cm_per_unit
    summary = {
        "frames": motion.num_frames,
        "fps": fps,
        "effector": solver.effector,
        "residual_cm": {"median": float(np.median(residual)), "max": float(residual.max())},
        "out_of_reach_frames": int((residual > 0.5).sum()),
    }
    if look_at is not None:
        gaze = gaze_error_deg(solver, motion, np.asarray(look_at, dtype=float))
        summary["look_at_error_deg"] = {"median": float(np.median(gaze)), "max": float(gaze.max())}
    return motion, summary


def gaze_error_deg(solver: Solver, motion: Motion, point: np.ndarray) -> np.ndarray:
    """Per frame, the angle between the look-at joint's forward axis and the direction to
    `point` (world), degrees."""
    joint, axis = solver.gaze
    j = solver.character.joint(joint)
    at = motion.world_positions()[:, j]
    forward = matrix_from_quat_xyzw(motion.world_rotations()[:, j]) @ np.asarray(axis, dtype=float)
    to = point - at
    cos = np.sum(forward * to, axis=1) / np.linalg.norm(to, axis=1)
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def reach_command(database: Path, output: Path, **options: Any) -> dict[str, Any]:
    """`posefield reach`: a path (CSV or shape) for the database's character (or `character`),
    written to `output`; returns the summary."""
    db = PoseDatabase.load(database)
    fps = options["fps"]
    settings = {} if options["effector"] is None else {"effector": options["effector"]}
    solver = Solver(db, options["method"], character=options["character"], frame_time_s=1.0 / fps, **settings)
    cm = solver.character.cm_per_unit
    to_world = (lambda p: model_to_world(solver, p)) if options["path_space"] == "model" else (lambda p: p)
    if options["path"] is not None:
        targets = to_world(read_path(options["path"], options["path_units"], cm))
    else:
        centre = options["centre"]
        if centre is not None:
            centre = to_world(np.asarray(centre, dtype=float) * CM_PER[options["path_units"]] / cm)
        shape = {k: options[k] for k in ("size_cm", "seconds", "fps", "cycles")}
        targets = shape_path(solver, options["shape"], centre=centre, **shape)
    look_at = options.get("look_at")
    if look_at is not None:
        look_at = to_world(np.asarray(look_at, dtype=float) * CM_PER[options["path_units"]] / cm)
    if look_at is not None and solver.gaze is None:
        raise InvalidInputError("--look-at: this character has no head to look with")
    motion, summary = reach(solver, targets, fps=fps, look_at=look_at)
    motion.save(output)
    return summary
