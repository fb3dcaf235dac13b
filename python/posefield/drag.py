"""The dragged-target evaluation (`posefield eval --drag N --seed S`).

A user dragging a target does not move it like motion capture does: N seeded random smooth paths
(300 frames at 30 fps each) wander through the effectors' reach volume seen in the library, with
about a tenth of the frames slightly beyond it, the root fixed at an upright standing pose. The
report says how well each method meets the targets in reach and out of reach and how smooth it
stays (pops, rotation speed); the loop over frames runs in the core (``_core.track_path``).

A target is *in reach* when it lies within `IN_REACH_CM` of an effector position the library
shows (a stored pose's), else out of reach.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from posefield._core import PoseDatabase, Solver, track_path
from posefield.evaluate import accel_stats, stats

FRAMES = 300
FPS = 30.0
#: Control points of a path, one every this many frames.
KNOT_FRAMES = 15
#: A path's next control point lies within this of the previous (keeps drags under ~0.7 m/s).
KNOT_STEP_CM = 35.0
#: How far beyond the reach volume the "slightly beyond" stretches go.
BEYOND_CM = (8.0, 18.0)
IN_REACH_CM = 5.0


def _catmull_rom(knots: np.ndarray, frames: int) -> np.ndarray:
    """A C1 curve through `knots` (k, ...) sampled at `frames` points."""
    padded = np.concatenate([knots[:1], knots, knots[-1:]])
    t = np.linspace(0, len(knots) - 1, frames)
    i = np.minimum(t.astype(int), len(knots) - 2)
    u = (t - i)[(...,) + (None,) * (knots.ndim - 1)]
    p0, p1, p2, p3 = padded[i], padded[i + 1], padded[i + 2], padded[i + 3]
    return 0.5 * (
        2 * p1 + (-p0 + p2) * u + (2 * p0 - 5 * p1 + 4 * p2 - p3) * u**2 + (-p0 + 3 * p1 - 3 * p2 + p3) * u**3
    )


def random_path(volume: np.ndarray, rng: np.random.Generator, cm_per_unit: float) -> np.ndarray:
    """Targets (frames, effectors, 3), in `volume`'s space: a random walk over stored effector
    sets, smoothed, with one stretch of about a tenth of the frames pushed beyond the volume."""
    knots = FRAMES // KNOT_FRAMES + 1
    step = KNOT_STEP_CM / cm_per_unit
    centre = volume.mean(axis=0)
    chosen = [rng.integers(len(volume))]
    for _ in range(knots - 1):
        near = np.flatnonzero(np.linalg.norm(volume - volume[chosen[-1]], axis=2).max(axis=1) <= step)
        chosen.append(rng.choice(near))
    points = volume[chosen] + rng.normal(0, 1.0 / cm_per_unit, (knots, *volume.shape[1:]))
    # Three neighbouring knots pushed outward from the volume's centre: ~10% of the path.
    k = rng.integers(1, knots - 3)
    for j in (k, k + 1, k + 2):
        out = points[j] - centre
        points[j] += out / np.linalg.norm(out, axis=-1, keepdims=True) * rng.uniform(*BEYOND_CM) / cm_per_unit
    return _catmull_rom(points, FRAMES)


def drag_paths(
    db: PoseDatabase, effectors: Sequence[str], n: int, seed: int
) -> tuple[list[np.ndarray], list[np.ndarray], list[float]]:
    """`n` world-space paths (frames, effectors, 3), their in-reach masks (frames,), and the root
    they are seen from (x, y, z, qx, qy, qz, qw: the solver's standing root)."""
    solver = Solver(db, effectors=list(effectors))
    volume = np.asarray(solver.reach_volume)  # world, with the root standing where it starts
    cm = db.skeleton.cm_per_unit
    rng = np.random.default_rng(seed)
    paths, masks = [], []
    for _ in range(n):
        path = random_path(volume, rng, cm)
        gap = np.concatenate(
            [np.linalg.norm(c[:, None] - volume[None], axis=3).max(axis=2).min(axis=1) for c in np.split(path, 10)]
        )
        masks.append(gap * cm <= IN_REACH_CM)
        paths.append(path)
    return paths, masks, list(solver.root)


def evaluate_drag(
    db: PoseDatabase,
    methods: Sequence[str],
    effectors: Sequence[str],
    n: int,
    seed: int,
    settings: dict[str, dict[str, Any]] | None = None,
) -> dict[str, Any]:
    """The drag report: per method, effector error in reach and out of reach (cm), pops per
    1,000 frames, rotation speed p99 (degrees per frame) and solve time."""
    paths, masks, root = drag_paths(db, effectors, n, seed)
    mask = np.concatenate(masks)
    methods_out = {}
    for method in methods:
        kwargs = {"effectors": list(effectors), "frame_time_s": 1.0 / FPS, **(settings or {}).get(method, {})}
        tracks = [track_path(db, path, root, method, **kwargs) for path in paths]
        errors = np.concatenate([t["effector_error_cm"].max(axis=1) for t in tracks])
        pops = np.concatenate([t["pops"][1:] for t in tracks])
        speed = np.concatenate([t["rot_speed_deg"][1:] for t in tracks])
        steps = np.concatenate([t["step_us"] for t in tracks])
        methods_out[method] = {
            "effector_error_cm": stats(errors[mask]),
            "effector_error_out_of_reach_cm": stats(errors[~mask]),
            "accel_deg": accel_stats(tracks),
            "rot_speed_p99_deg": float(np.percentile(speed, 99)),
            "pops_per_1000": float(1000 * pops.mean()),
            "step_us": {"median": float(np.median(steps)), "p99": float(np.percentile(steps, 99))},
        }
    return {
        "paths": n,
        "frames": len(mask),
        "fps": FPS,
        "seed": seed,
        "out_of_reach_fraction": float(1 - mask.mean()),
        "in_reach_cm": IN_REACH_CM,
        "methods": methods_out,
    }
