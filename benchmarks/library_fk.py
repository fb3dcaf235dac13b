"""Parse every clip of a motion library and run forward kinematics on every frame.

    python benchmarks/library_fk.py [LIBRARY] [--repeat 5]

Prints clips, frames, megabytes and the median wall time over the repeats (the first, cold-cache
run is reported separately). Target (issue 2): the whole ../shared/motion/bandai-namco library in
under 3 s on a 2-core machine.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import posefield

DEFAULT = Path(__file__).resolve().parents[2] / "shared" / "motion" / "bandai-namco"


def run_once(paths: list[Path]) -> tuple[float, int]:
    start = time.perf_counter()
    motions = posefield.load_motions(paths)
    frames = 0
    for m in motions:
        m.world_positions()
        frames += m.num_frames
    return time.perf_counter() - start, frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("library", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    paths = sorted(args.library.rglob("*.bvh"))
    megabytes = sum(p.stat().st_size for p in paths) / 1e6
    first, frames = run_once(paths)
    times = [run_once(paths)[0] for _ in range(args.repeat)]
    median = statistics.median(times)
    print(f"library   {args.library}")
    print(f"clips     {len(paths)}   frames {frames}   {megabytes:.1f} MB")
    print(f"first run {first:.3f} s")
    print(f"median    {median:.3f} s over {args.repeat} runs (min {min(times):.3f}, max {max(times):.3f})")
    print(f"throughput {frames / median:,.0f} frames/s, {megabytes / median:.0f} MB/s")


if __name__ == "__main__":
    main()
