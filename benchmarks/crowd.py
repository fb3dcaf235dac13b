"""A crowd stepped by SolverBatch beside the same characters stepped through Solver in a Python loop.

    python benchmarks/crowd.py [--database train.pfdb] [--counts 1000,10000] [--frames 60] [--json out.json]

Every character tracks a real held-out hand path with real roots: character k follows clip
k mod C of the validation split (dataset-2 clip ids 009 and 010, C = 140 clips), starting its own
number of frames in (clips shorter than the run play back and forth, so no target jumps), its
right hand's path the target and its hips the root, as the evaluation protocol gives them. apf,
one effector (right_hand), default settings, database built from training_clips().

For each count: `SolverBatch.step` on 1 and on 2 threads (a pool of the batch's own), timed per
frame with perf_counter_ns over `--frames` frames after `--warmup` untimed ones; `step` plus
reading `.rotations` (every character's pose as one array) beside it; and the same characters as
`Solver`s stepped in a Python loop (`solver.step(target, root)`, which returns each pose), over
fewer frames (`--loop-frames`) and at most `--loop-characters` of them (the first ones): each
Solver derives its own copy of the field data (15 ms and about 6 MB each on the default
database), so 10,000 of them would not fit in memory; a lone solver's step does not depend on
how many others there are. The loop's characters step the same frames as the batch's, and their
poses are checked against the batch's bit for bit. Memory: the allocator's bytes in use
(glibc mallinfo2) after a batch of one character and after the batch of `count`, both stepped;
their difference over the extra characters is one character's state, the field's cost cancelling.

Targets (the batch issue): 10,000 characters a frame within 33 ms and 1,000 within 3.3 ms (2
threads), SolverBatch at least 3x faster per character than the Python loop, 10,000 characters'
state within 50 MB beside the database.
"""

from __future__ import annotations

import argparse
import ctypes
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from splits import training_database, validation_clips, write_report

import posefield

TARGET_MS = {1000: 3.3, 10000: 33.0}
TARGET_RATIO = 3.0
TARGET_STATE_MB = 50.0


def main() -> None:
    args = parse_args()
    started = time.perf_counter()
    db = posefield.PoseDatabase.load(args.database or training_database())
    clips = [posefield.load_motion(p) for p in validation_clips()]
    report = {"database": str(args.database or "built from training_clips()"), "poses": len(db), "runs": []}
    report["machine"] = machine()
    print(f"database: {len(db)} poses; {len(clips)} held-out clips; {report['machine']['cores']} cores")
    for count in args.counts:
        targets, roots = crowd_paths(db, clips, count, args.warmup + args.frames)
        run = {"characters": count, "frames": args.frames}
        run["memory"] = measure_memory(db, count, targets, roots)
        for threads in (1, 2):
            run[f"batch_{threads}_thread"] = time_batch(db, targets, roots, threads, args)
        run["python_loop"] = time_loop(db, targets, roots, args, run["batch_2_thread"].pop("check"))
        run["batch_1_thread"].pop("check")
        report["runs"].append(run)
        print_run(run)
    report["acceptance"] = acceptance(report["runs"])
    report["total_s"] = time.perf_counter() - started
    print(f"\ntotal run {report['total_s']:.1f} s")
    write_report(args.json, report)


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--database", type=Path, help="a pose database (default: build one from training_clips())")
    ap.add_argument("--counts", type=lambda s: [int(v) for v in s.split(",")], default=[1000, 10000])
    ap.add_argument("--frames", type=int, default=60, help="timed frames of each batch")
    ap.add_argument("--warmup", type=int, default=10, help="untimed frames before them")
    ap.add_argument("--loop-frames", type=int, default=5, help="timed frames of the Python loop")
    ap.add_argument("--loop-characters", type=int, default=1000, help="characters of the Python loop at most")
    ap.add_argument("--json", type=Path, help="write every number here")
    return ap.parse_args()


def machine() -> dict:
    return {"cores": os.cpu_count(), "load_average_at_start": list(os.getloadavg())}


def crowd_paths(db: posefield.PoseDatabase, clips: list, count: int, frames: int) -> tuple[np.ndarray, np.ndarray]:
    """Every character's targets (frames, count, 3) and roots (frames, count, 7): character k on
    clip k mod len(clips), from its own start frame, played back and forth."""
    skeleton = db.skeleton
    hand, root = skeleton.joint(str(skeleton.roles["right_hand"])), skeleton.root
    per_clip = []
    for clip in clips:
        world = clip.positions("world")
        per_clip.append((world[:, hand], np.hstack([world[:, root], clip.orientations("world")[:, root]])))
    targets = np.empty((frames, count, 3))
    roots = np.empty((frames, count, 7))
    for k in range(count):
        hands, hips = per_clip[k % len(per_clip)]
        order = back_and_forth(len(hands), start=7 * (k // len(per_clip)), frames=frames)
        targets[:, k], roots[:, k] = hands[order], hips[order]
    return targets, roots


def back_and_forth(length: int, start: int, frames: int) -> np.ndarray:
    """Frame indices `start, start + 1, ...` reflected at both ends of a clip of `length` frames."""
    if length == 1:
        return np.zeros(frames, dtype=int)
    period = 2 * (length - 1)
    phase = (start + np.arange(frames)) % period
    return np.where(phase < length, phase, period - phase)


def time_batch(db, targets: np.ndarray, roots: np.ndarray, threads: int, args: argparse.Namespace) -> dict:
    """Per-frame times of step, and of step then .rotations, on a batch of `threads` threads."""
    count = targets.shape[1]
    batch = posefield.SolverBatch(db, count, threads=threads)
    steps, with_poses, check = [], [], None
    for f in range(len(targets)):
        begin = time.perf_counter_ns()
        batch.step(targets[f], roots[f])
        stepped = time.perf_counter_ns()
        rotations = batch.rotations
        done = time.perf_counter_ns()
        if f >= args.warmup:
            steps.append(stepped - begin)
            with_poses.append(done - begin)
        if f == args.loop_frames - 1:
            check = rotations
    return {
        "threads": batch.threads,
        "median_ms": float(np.median(steps)) / 1e6,
        "median_ms_with_rotations": float(np.median(with_poses)) / 1e6,
        "per_character_us": float(np.median(steps)) / 1e3 / count,
        "reached": float(np.mean(batch.reached)),
        "check": check,
    }


def time_loop(db, targets: np.ndarray, roots: np.ndarray, args: argparse.Namespace, check: np.ndarray) -> dict:
    """The first --loop-characters characters as Solvers stepped in a Python loop over the first
    --loop-frames frames; their poses must equal the batch's after those frames, bit for bit.
    Each Solver derives its own field data (what the API offers one Solver at a time)."""
    count = min(targets.shape[1], args.loop_characters)
    solvers = [posefield.Solver(db) for _ in range(count)]
    times = []
    for f in range(args.loop_frames):
        begin = time.perf_counter_ns()
        poses = [s.step(targets[f, k], roots[f, k]) for k, s in enumerate(solvers)]
        times.append(time.perf_counter_ns() - begin)
    identical = bool(np.array_equal(np.stack([p.rotations for p in poses]), check[:count]))
    return {
        "characters": count,
        "frames": args.loop_frames,
        "median_ms": float(np.median(times)) / 1e6,
        "per_character_us": float(np.median(times)) / 1e3 / count,
        "identical_to_batch": identical,
    }


class _Mallinfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks")
    ] + [("keepcost", ctypes.c_size_t)]


def heap_in_use() -> int | None:
    """Bytes the C allocator has handed out and not taken back (glibc), or None elsewhere."""
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallinfo2.restype = _Mallinfo2
    except (OSError, AttributeError):
        return None
    info = libc.mallinfo2()
    return int(info.uordblks + info.hblkhd)


def measure_memory(db, count: int, targets: np.ndarray, roots: np.ndarray) -> dict:
    """One character's state: the heap a batch of `count` holds beyond a batch of one, both after
    stepping 20 frames (a character's target history is full by then), per extra character."""
    sizes = []
    for n in (1, count):
        before = heap_in_use()
        batch = posefield.SolverBatch(db, n, threads=2)
        for f in range(min(20, len(targets))):
            batch.step(targets[f, :n], roots[f, :n])
        after = heap_in_use()
        if before is None or after is None:
            return {"measured": False}
        sizes.append(after - before)
        del batch
    per_character = (sizes[1] - sizes[0]) / max(1, count - 1)
    return {
        "measured": True,
        "one_character_batch_mb": sizes[0] / 1e6,
        "per_character_bytes": per_character,
        "state_mb": per_character * count / 1e6,
        "state_mb_per_10000": per_character * 10000 / 1e6,
    }


def print_run(run: dict) -> None:
    n = run["characters"]
    print(f"\n{n} characters, apf, one effector, {run['frames']} timed frames")
    print(f"  {'':28s} {'ms/frame':>9s} {'+rotations':>11s} {'µs/character':>13s} {'x loop':>7s}")
    loop = run["python_loop"]
    for threads in (1, 2):
        b = run[f"batch_{threads}_thread"]
        ratio = loop["per_character_us"] / b["per_character_us"]
        print(
            f"  SolverBatch, {threads} thread{'s' if threads > 1 else ' '}       {b['median_ms']:9.2f} "
            f"{b['median_ms_with_rotations']:11.2f} {b['per_character_us']:13.2f} {ratio:7.1f}"
        )
    print(
        f"  Solver in a Python loop     {loop['median_ms']:9.2f} {'':11s} {loop['per_character_us']:13.2f} "
        f"{1.0:7.1f}   ({loop['characters']} characters, {loop['frames']} frames; poses identical to the "
        f"batch's: {loop['identical_to_batch']})"
    )
    memory = run["memory"]
    if memory["measured"]:
        print(
            f"  memory: {memory['per_character_bytes']:.0f} bytes a character, {memory['state_mb']:.1f} MB for {n} "
            f"(a batch of one, the shared field included: {memory['one_character_batch_mb']:.1f} MB)"
        )


def acceptance(runs: list[dict]) -> dict:
    result = {}
    checks = []
    for run in runs:
        n, two, loop = run["characters"], run["batch_2_thread"], run["python_loop"]
        if n in TARGET_MS:
            checks.append((f"{n} characters, 2 threads, ms/frame", two["median_ms"], TARGET_MS[n], "<="))
        ratio = loop["per_character_us"] / two["per_character_us"]
        checks.append((f"{n}: loop/batch per character", ratio, TARGET_RATIO, ">="))
        if run["memory"]["measured"]:
            per_10000 = run["memory"]["state_mb_per_10000"]
            checks.append((f"{n}: MB per 10,000 characters", per_10000, TARGET_STATE_MB, "<="))
        checks.append((f"{n}: identical to the loop", float(loop["identical_to_batch"]), 1.0, ">="))
    print()
    for label, value, target, how in checks:
        passed = value <= target if how == "<=" else value >= target
        print(f"  {label:40s} {value:10.2f}  (target {how} {target:g})  {'PASS' if passed else 'FAIL'}")
        result[label] = {"value": value, "target": target, "passed": passed}
    return result


if __name__ == "__main__":
    main()
