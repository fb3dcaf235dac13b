"""The dragged-target evaluation (`posefield eval --drag N --seed S`).

A user dragging a target does not move it like motion capture does: N seeded random smooth paths
(300 frames at 30 fps each) wander through the effectors' reach volume seen in the library, in
the character's root space, with about a tenth of the frames slightly beyond it. The root stands
still at an upright pose, or (`roots`) follows real clips, walking and turning, the targets
moving with it. The report says how well each method meets the targets in reach and out of
reach, how smooth it stays (pops, acceleration) and, against a `reference` of real clips, how
natural its upper body is (`naturalness_cm`: the mean distance of its joints, in the root's
space, to the nearest real pose; the reference's own floor beside it). The loop over frames runs
in the core (``_core.track_path``).

A target is *in reach* when it lies within `IN_REACH_CM` of an effector position the library
shows (a stored pose's), else out of reach.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from posefield._core import InvalidInputError, Motion, PoseDatabase, PoseReference, Solver, retarget, track_path
from posefield.clips import read_clips
from posefield.figures import drag_summary
from posefield.quaternions import matrix_from_quat_xyzw

FRAMES = 300
FPS = 30.0
#: Control points of a path, one every this many frames.
KNOT_FRAMES = 15
#: A path's next control point lies within this of the previous (keeps drags under ~0.7 m/s).
KNOT_STEP_CM = 35.0
#: How far beyond the reach volume the "slightly beyond" stretches go.
BEYOND_CM = (8.0, 18.0)
IN_REACH_CM = 5.0
#: Circling drags (a free root): how far a stretch of the path leaves the body, along the floor.
STEP_OUT_CM = (20.0, 45.0)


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


def random_path(volume: np.ndarray, rng: np.random.Generator, cm_per_unit: float, frames: int = FRAMES) -> np.ndarray:
    """Targets (frames, effectors, 3), in `volume`'s space: a random walk over stored effector
    sets, smoothed, with one stretch of about a tenth of the frames pushed beyond the volume."""
    knots = max(frames // KNOT_FRAMES, 4) + 1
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
    return _catmull_rom(points, frames)


def to_root_space(roots: np.ndarray, points: np.ndarray) -> np.ndarray:
    """World points (frames, n, 3) seen from roots (frames, 7): x, y, z, qx, qy, qz, qw."""
    return np.einsum("fji,fnj->fni", matrix_from_quat_xyzw(roots[:, 3:]), points - roots[:, None, :3])


def to_world(roots: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Root-space points (frames, n, 3) in the world, the root at roots (frames, 7)."""
    return roots[:, None, :3] + np.einsum("fij,fnj->fni", matrix_from_quat_xyzw(roots[:, 3:]), points)


def root_paths(character, motions: Sequence[Motion], n: int, rng: np.random.Generator) -> list[np.ndarray]:
    """`n` root paths (frames, 7) at `FPS`: stretches of up to `FRAMES` frames of `motions`' roots,
    each clip retargeted onto `character` first (so that its size and rig are the character's)."""
    roots = []
    for motion in motions:
        on = retarget(motion, character)
        root = on.skeleton.root
        times = np.arange(0.0, on.num_frames * on.frame_time, 1.0 / FPS)
        frames = np.minimum(np.round(times / on.frame_time).astype(int), on.num_frames - 1)
        seven = np.concatenate([on.positions("world")[:, root], on.orientations("world")[:, root]], axis=1)
        roots.append(seven[frames])
    chosen = []
    for _ in range(n):
        clip = roots[rng.integers(len(roots))]
        start = rng.integers(max(len(clip) - FRAMES, 0) + 1)
        chosen.append(clip[start : start + FRAMES])
    return chosen


def drag_paths(
    db: PoseDatabase,
    effectors: Sequence[str],
    n: int,
    seed: int,
    roots: Sequence[Motion] = (),
    circling: bool = False,
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    """`n` world-space paths (frames, effectors, 3), their in-reach masks (frames,), and the roots
    they are seen from (frames, 7): the solver's standing root, or stretches of `roots`' clips.
    `circling` (a free root): the paths also turn about the character and leave its reach by up
    to a step (`circle_about`); a frame is in reach where a body turned and moved with them would
    reach it."""
    if circling:
        return _circling_paths(db, effectors, n, seed)
    solver = Solver(db, effectors=list(effectors))
    standing = np.asarray(solver.root, dtype=float)[None]
    volume = to_root_space(standing, np.asarray(solver.reach_volume).transpose(1, 0, 2)).transpose(1, 0, 2)
    cm = db.skeleton.cm_per_unit
    rng = np.random.default_rng(seed)
    moving = root_paths(solver.character, roots, n, rng) if roots else [np.repeat(standing, FRAMES, axis=0)] * n
    paths, masks = [], []
    for root in moving:
        local = random_path(volume, rng, cm, len(root))
        masks.append(_gap_to(volume, local) * cm <= IN_REACH_CM)
        paths.append(to_world(root, local))
    return paths, masks, moving


def circle_about(
    local: np.ndarray, up: np.ndarray, rng: np.random.Generator, cm_per_unit: float
) -> tuple[np.ndarray, np.ndarray]:
    """Root-space targets (frames, effectors, 3) carried about the root: turned about `up` by a
    smooth angle that goes once around (either way) and wanders, and, over a stretch of about a
    tenth of the frames, shifted along the floor by up to a step. Returns the carried targets
    and each frame's shift (cm)."""
    frames = len(local)
    knots = max(frames // KNOT_FRAMES, 4) + 1
    way = rng.choice([-1.0, 1.0])
    angles = way * np.linspace(0.0, 2 * np.pi, knots) + rng.normal(0, 0.15, knots)
    angles[0] = 0.0
    shifts = np.zeros((knots, 3))
    k = rng.integers(2, knots - 3)
    out = local[min(k * KNOT_FRAMES, frames - 1)].mean(axis=0)
    out = out - up * (out @ up)
    out = out / max(np.linalg.norm(out), 1e-9)
    shifts[k : k + 2] = out * rng.uniform(*STEP_OUT_CM) / cm_per_unit
    angle = _catmull_rom(angles, frames)
    shift = _catmull_rom(shifts, frames)
    c, s, u = np.cos(angle)[:, None, None], np.sin(angle)[:, None, None], up[None, None]
    along = local @ up
    flat = local - along[..., None] * u + shift[:, None]
    turned = flat * c + np.cross(u, flat) * s + along[..., None] * u
    return turned, np.linalg.norm(shift, axis=1) * cm_per_unit


def _circling_paths(
    db: PoseDatabase, effectors: Sequence[str], n: int, seed: int
) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    solver = Solver(db, effectors=list(effectors))
    standing = np.asarray(solver.root, dtype=float)[None]
    volume = to_root_space(standing, np.asarray(solver.reach_volume).transpose(1, 0, 2)).transpose(1, 0, 2)
    cm = db.skeleton.cm_per_unit
    up_world = np.eye(3)[{"y": 1, "z": 2}[db.skeleton.up]]
    up = to_root_space(standing, standing[:, None, :3] + up_world)[0, 0]
    rng = np.random.default_rng(seed)
    paths, masks = [], []
    for _ in range(n):
        local = random_path(volume, rng, cm)
        carried, shift_cm = circle_about(local, up, rng, cm)
        masks.append((_gap_to(volume, local) * cm <= IN_REACH_CM) & (shift_cm < 1.0))
        paths.append(to_world(np.repeat(standing, len(local), axis=0), carried))
    return paths, masks, [standing[0]] * n


def _gap_to(volume: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Per frame of `path` (frames, effectors, 3), the distance to the nearest effector set of
    `volume` (poses, effectors, 3): the worst effector's (in chunks, to bound memory)."""
    chunks = np.array_split(path, 10)
    return np.concatenate([np.linalg.norm(c[:, None] - volume[None], axis=3).max(axis=2).min(axis=1) for c in chunks])


def reference_of(db: PoseDatabase, clips: Sequence[str | Path] | None, overrides: dict[str, Any]) -> PoseReference:
    """The real poses naturalness is measured against: `clips` (files or folders), else the
    database's own library (as its header records it)."""
    inputs = list(clips) if clips else db.header.get("library", [])
    if not inputs:
        raise InvalidInputError(
            "the database records no library to measure naturalness against: give --reference CLIPS"
        )
    return PoseReference(read_clips(inputs, overrides), db.skeleton)


def evaluate_drag(
    db: PoseDatabase,
    methods: Sequence[str],
    effectors: Sequence[str],
    n: int,
    seed: int,
    settings: dict[str, dict[str, Any]] | None = None,
    reference: PoseReference | None = None,
    roots: Sequence[Motion] = (),
    full_body: bool = False,
    free_root: bool = False,
) -> dict[str, Any]:
    """The drag report: per method, effector error in reach and out of reach (cm), pops per
    1,000 frames, rotation speed p99 (degrees per frame), acceleration, solve time and, with a
    `reference`, naturalness (cm) beside the reference's own floor. `full_body` solves the root
    but for its ground point and heading; `free_root` those too, on paths circling the character
    (root flips and planted feet's slide added)."""
    paths, masks, moving = drag_paths(db, effectors, n, seed, roots, circling=free_root)
    mask = np.concatenate(masks)
    methods_out = {}
    body = {"full_body": full_body or free_root, "free_root": free_root}
    for method in methods:
        kwargs = {"effectors": list(effectors), "frame_time_s": 1.0 / FPS, **body, **(settings or {}).get(method, {})}
        tracks = [
            track_path(db, path, root, method, reference=reference, **kwargs)
            for path, root in zip(paths, moving, strict=True)
        ]
        methods_out[method] = drag_summary(tracks, mask)
    report = {
        "paths": n,
        "frames": len(mask),
        "fps": FPS,
        "seed": seed,
        "roots": "free" if free_root else "clips" if roots else "standing",
        "full_body": full_body or free_root,
        "out_of_reach_fraction": float(1 - mask.mean()),
        "in_reach_cm": IN_REACH_CM,
        "methods": methods_out,
    }
    if reference is not None:
        report["reference"] = {"poses": len(reference), "floor_cm": float(np.mean(reference.floor_cm()))}
    return report
