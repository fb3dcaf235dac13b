"""A synthetic large library from real clips, for tests and benchmarks of the build at scale.

    python -m posefield.synthetic SRC... -o DIR [--factor 10] [--seed 0]

Each source clip gives `factor` variants, written as BVH files of the same rig under DIR: every
other one mirrored left/right, each retimed to a seeded speed in 0.8x-1.25x and perturbed by
seeded noise of a fraction of a degree on every rotation, so that no two files (or frames)
are the same. The motion data's licence forbids committing such files: write them under a
temporary folder.

Mirroring is exact: with `M` the reflection of the world's lateral axis (x, for Y-up and Z-up
rigs alike) and `L_j` a reflection of joint `j`'s local space (the one that takes its children's
partners' rest offsets to its children's: rigs mirror their side chains' axes differently),
joint `j` takes its partner `j'`'s motion as world rotation `M Q_j' L_j`, i.e. local rotation
`L_p R_j' L_j` and local translation `L_p t_j'` (`p` the parent; `M` for top joints). World
positions are then `M` times the partner's, and mirroring twice gives back the clip.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import numpy.typing as npt

from posefield._core import Motion, PosefieldError, find_clips, load_motion
from posefield.quaternions import quat_multiply

#: Speed range of the retiming (a factor on the clip's speed).
SPEEDS = (0.8, 1.25)
#: Standard deviation of the rotation noise, degrees.
NOISE_DEG = 0.2

_SIDE = re.compile(r"LEFT|RIGHT|Left|Right|left|right|(?<![A-Za-z])[LR](?![A-Za-z])")
_SWAP = {"LEFT": "RIGHT", "Left": "Right", "left": "right", "L": "R"}
_SWAP.update({v: k for k, v in list(_SWAP.items())})


def mirror_partners(names: Sequence[str]) -> list[int]:
    """For each joint, its left/right partner (`Hand_L` <-> `Hand_R`, `LeftArm` <-> `RightArm`,
    `Bip01 L Thigh` <-> `Bip01 R Thigh`); joints of the middle are their own."""
    index = {name: j for j, name in enumerate(names)}
    swapped = (_SIDE.sub(lambda m: _SWAP[m.group(0)], name) for name in names)
    return [index.get(other, j) for j, other in enumerate(swapped)]


#: The reflections a joint's local space may be mirrored by: one axis negated, or all three.
_REFLECTIONS = np.array([[-1.0, 1, 1], [1, -1, 1], [1, 1, -1], [-1, -1, -1]])
#: The world's: its lateral axis, x, for Y-up and Z-up rigs alike.
WORLD_MIRROR = np.array([-1.0, 1, 1])


def local_mirrors(offsets: npt.NDArray[np.float64], parents: Sequence[int], partners: Sequence[int]) -> np.ndarray:
    """Per joint, the signs of the reflection `L` of its local space: the one that takes its
    children's partners' rest offsets to its children's (`o_c = L o_c'`); among equally good ones
    the parent's, else all three axes (rigs whose side chains mirror every axis), else the first.
    Partners get the same reflection, which makes mirroring an involution."""
    children: list[list[int]] = [[] for _ in parents]
    for j, p in enumerate(parents):
        if p >= 0:
            children[p].append(j)
    signs = np.zeros((len(parents), 3))
    for j, p in enumerate(parents):  # parents come before children
        kids = children[j]
        candidates = list(range(len(_REFLECTIONS)))
        if kids:
            mine, theirs = offsets[kids], offsets[[partners[k] for k in kids]]
            errors = [np.abs(mine - r * theirs).sum() for r in _REFLECTIONS]
            tolerance = 1e-3 * np.abs(mine).sum() + 1e-9
            candidates = [c for c in candidates if errors[c] <= min(errors) + tolerance]
        preferred = signs[p] if p >= 0 else WORLD_MIRROR
        good = [c for c in candidates if (_REFLECTIONS[c] == preferred).all()] or [c for c in candidates if c == 3]
        signs[j] = _REFLECTIONS[(good or candidates)[0]]
    return signs


def _reflect(q: npt.NDArray[np.float64], signs: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """`D R D` for a reflection `D = diag(signs)` (determinant -1), on quaternions `x, y, z, w`:
    the rotation axis reflected and the angle reversed, i.e. the vector part times `-signs`."""
    out = q.copy()
    out[..., :3] *= -signs
    return out


def _rotation_of(signs: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The quaternion of `diag(signs)` when that is a rotation: identity or a half turn."""
    q = np.zeros((len(signs), 4))
    for i, s in enumerate(signs):
        if (s > 0).all():
            q[i, 3] = 1.0
        else:
            q[i, int(np.flatnonzero(s > 0)[0])] = 1.0
    return q


def mirror(motion: Motion) -> Motion:
    """The clip mirrored left/right (see the module's docstring); the same rig and skeleton.
    World positions are exactly the mirror of the partners'; a joint without position channels
    keeps its rest offset (exact where the rig's offsets are symmetric)."""
    skeleton = motion.skeleton
    parents = [int(p) for p in skeleton.parents]
    partners = mirror_partners(skeleton.names)
    own = local_mirrors(skeleton.offsets, parents, partners)
    above = np.array([own[p] if p >= 0 else WORLD_MIRROR for p in parents])
    # Q'_j = M Q_j' L_j for every joint: locally R'_j = L_p R_j' L_j = (L_p R_j' L_p)(L_p L_j),
    # and t'_j = L_p t_j', with L_p the parent's reflection (M, the world's, for top joints).
    rotations = quat_multiply(_reflect(motion.rotations[:, partners], above), _rotation_of(above * own))
    translations = motion.translations[:, partners] * above
    return Motion(skeleton, rotations, translations, motion.frame_time)


def retime(motion: Motion, speed: float) -> Motion:
    """The clip played `speed` times as fast, resampled at its own frame rate (slerp)."""
    n = motion.num_frames
    frames = max(1, round((n - 1) / speed) + 1)
    at = np.minimum(np.arange(frames) * speed, n - 1)
    i0 = np.minimum(np.floor(at).astype(int), n - 1)
    i1 = np.minimum(i0 + 1, n - 1)
    w = (at - i0)[:, None, None]
    q0, q1 = motion.rotations[i0], motion.rotations[i1]
    q1 = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -q1, q1)
    angle = np.arccos(np.clip(np.sum(q0 * q1, axis=-1, keepdims=True), -1.0, 1.0))
    sin = np.sin(angle)
    small = sin < 1e-9
    safe = np.where(small, 1.0, sin)
    a = np.where(small, 1 - w, np.sin((1 - w) * angle) / safe)
    b = np.where(small, w, np.sin(w * angle) / safe)
    q = a * q0 + b * q1
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    t = (1 - w) * motion.translations[i0] + w * motion.translations[i1]
    return Motion(motion.skeleton, q, t, motion.frame_time)


def perturb(motion: Motion, rng: np.random.Generator, degrees: float = NOISE_DEG) -> Motion:
    """Every local rotation turned by a seeded random rotation of about `degrees` (normal)."""
    shape = motion.rotations.shape[:-1]
    axis = rng.normal(size=(*shape, 3))
    axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    half = np.radians(rng.normal(scale=degrees, size=shape))[..., None] / 2
    delta = np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)
    return Motion(motion.skeleton, quat_multiply(motion.rotations, delta), motion.translations, motion.frame_time)


def variant(motion: Motion, k: int, rng: np.random.Generator) -> Motion:
    """Variant `k` of a clip: mirrored when `k` is odd, retimed, perturbed."""
    if k % 2:
        motion = mirror(motion)
    speed = float(np.exp(rng.uniform(np.log(SPEEDS[0]), np.log(SPEEDS[1]))))
    return perturb(retime(motion, speed), rng)


def _write_variants(job: tuple[int, str, str, Path, int, int]) -> list[Path]:
    index, label, path, out_dir, factor, seed = job
    motion = load_motion(path)
    stem = Path(label).with_suffix("")
    written = []
    for k in range(factor):
        rng = np.random.default_rng([seed, index, k])
        target = out_dir / f"{stem}_v{k:02d}{'_mirror' if k % 2 else ''}.bvh"
        target.parent.mkdir(parents=True, exist_ok=True)
        variant(motion, k, rng).save_bvh(target)
        written.append(target)
    return written


def make_library(
    source_clips: Sequence[str | Path], out_dir: str | Path, factor: int = 10, seed: int = 0, workers: int | None = None
) -> list[Path]:
    """Writes `factor` variants of every clip under `source_clips` (files or folders) into
    `out_dir`, in the sources' folder layout. Returns the files written, sorted. Deterministic
    for a given seed."""
    if factor < 1:
        raise PosefieldError(f"factor must be at least 1, got {factor}")
    out = Path(out_dir)
    clips = find_clips([Path(p) for p in source_clips])
    jobs = [(i, label, str(path), out, factor, seed) for i, (label, path) in enumerate(clips)]
    if workers == 1 or len(jobs) < 8:
        results = map(_write_variants, jobs)
        return sorted(p for r in results for p in r)
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return sorted(p for r in pool.map(_write_variants, jobs, chunksize=8) for p in r)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m posefield.synthetic", description=__doc__.splitlines()[0])
    ap.add_argument("sources", nargs="+", type=Path, metavar="SRC", help="BVH files or folders")
    ap.add_argument("-o", "--output", type=Path, required=True, help="folder to write the variants into")
    ap.add_argument("--factor", type=int, default=10, help="variants per clip (default 10)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    try:
        written = make_library(args.sources, args.output, factor=args.factor, seed=args.seed)
    except PosefieldError as e:
        print(f"posefield synthetic: {e}", file=sys.stderr)
        return 1
    print(f"{args.output}: {len(written)} clips")
    return 0


if __name__ == "__main__":
    sys.exit(main())
