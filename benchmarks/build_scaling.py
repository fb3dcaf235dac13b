"""How the build scales: peak memory with library size, throughput local vs dask.

    python benchmarks/build_scaling.py [--factor 10] [--synthetic DIR] [--workers 2]
        [--samples-per-cell 512] [--skip-memory | --skip-throughput]

1. Peak resident set of the local build (`build_database`, each in a fresh process) on the
   shared library and on a synthetic library `--factor` times larger (`posefield.synthetic`:
   mirrored, retimed, perturbed copies, written under a temporary folder and deleted afterwards
   unless `--synthetic DIR` names one to reuse). Target (issue 8): the larger's peak at most
   1.5 times the smaller's. The resident set of a process that only imports posefield is
   printed too, to tell the interpreter from the build.
2. Throughput in frames per second on the shared library: the local build and the dask build on
   a local cluster of `--workers` single-threaded worker processes (timed on a running cluster,
   and once with the cluster's start and stop), checking that both write the same bytes; and
   the workers' peak resident set.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from splits import LIBRARY

#: Run in a fresh interpreter: builds (or only imports) and prints its own peak resident set.
CHILD = """
import json, resource, sys, time
from posefield.build import build_database
inputs = sys.argv[1][1:] and open(sys.argv[1][1:]).read().split("\\n")
start = time.perf_counter()
report = None if not inputs else build_database(inputs, sys.argv[2], progress=False,
                                               samples_per_cell=int(sys.argv[3]))
seconds = time.perf_counter() - start
peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # Linux: kilobytes
print(json.dumps({"peak_mb": peak_kb / 1024, "seconds": seconds,
                  "frames": report and report["frames"], "clips": report and report["clips"],
                  "cells": report and report["cells"]}))
"""


def peak_of(inputs: list[Path], out: Path, samples_per_cell: int) -> dict:
    """Builds from `inputs` (files or folders; none: only imports) in a fresh process."""
    listing = out.with_suffix(".txt")
    listing.write_text("\n".join(map(str, inputs)))
    args = [sys.executable, "-c", CHILD, f"@{listing}" if inputs else "@", str(out), str(samples_per_cell)]
    done = subprocess.run(args, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def memory(args: argparse.Namespace, work: Path) -> None:
    from posefield.synthetic import make_library

    synthetic = args.synthetic or work / "synthetic"
    if not any(synthetic.rglob("*.bvh")) if synthetic.exists() else True:
        start = time.perf_counter()
        written = make_library([LIBRARY], synthetic, factor=args.factor, seed=0)
        size = sum(p.stat().st_size for p in written)
        print(f"synthetic library: {len(written)} clips, {size / 1e9:.2f} GB in {time.perf_counter() - start:.0f} s")
    half = [p for p in sorted(synthetic.rglob("*.bvh")) if int(re.findall(r"_v(\d+)", p.name)[-1]) < args.factor // 2]
    k = args.samples_per_cell
    idle = peak_of([], work / "none.pfdb", k)
    small = peak_of([LIBRARY], work / "small.pfdb", k)
    middle = peak_of(half, work / "middle.pfdb", k)
    large = peak_of([synthetic], work / "large.pfdb", k)
    print(f"import only          peak RSS {idle['peak_mb']:7.1f} MB")
    runs = (("shared library", small), (f"synthetic x{args.factor // 2}", middle), (f"synthetic x{args.factor}", large))
    for name, r in runs:
        print(
            f"{name:<20} peak RSS {r['peak_mb']:7.1f} MB   {r['clips']:6,} clips {r['frames']:10,} frames "
            f"{r['cells']:5} cells   {r['seconds']:6.1f} s  {r['frames'] / r['seconds']:9,.0f} frames/s"
        )
    ratio = large["peak_mb"] / small["peak_mb"]
    above = (large["peak_mb"] - idle["peak_mb"]) / (small["peak_mb"] - idle["peak_mb"])
    verdict = "ok" if ratio <= 1.5 else "ABOVE TARGET"
    print(f"peak ratio           {ratio:.2f} (target <= 1.5: {verdict}); above the import-only process: {above:.2f}")
    print(
        f"bound                {large['cells']} cells x {k} samples per cell: the reservoirs' size, whatever the "
        f"frames (x{args.factor} / x{args.factor // 2}: {large['peak_mb'] / middle['peak_mb']:.2f})"
    )


def throughput(args: argparse.Namespace, work: Path) -> None:
    import dask
    from distributed import Client, LocalCluster

    from posefield.build import build_database
    from posefield.distributed import ALLOWED_FAILURES, WORKER_ENV

    local_times, dask_times = [], []
    report = {}
    for _ in range(args.repeat):
        start = time.perf_counter()
        report = build_database([LIBRARY], work / "local.pfdb", progress=False)
        local_times.append(time.perf_counter() - start)
    frames = report["frames"]
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}):
        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=50,
            env=WORKER_ENV,
        )
    with cluster, Client(cluster) as client:
        for _ in range(args.repeat):
            start = time.perf_counter()
            build_database(
                [LIBRARY], work / "dask.pfdb", scheduler=cluster.scheduler_address, engine="dask", progress=False
            )
            dask_times.append(time.perf_counter() - start)
        worker_peaks = client.run(_peak_mb)
    start = time.perf_counter()
    build_database([LIBRARY], work / "dask2.pfdb", n_workers=args.workers, engine="dask", progress=False)
    with_start = time.perf_counter() - start
    same = (work / "local.pfdb").read_bytes() == (work / "dask.pfdb").read_bytes() == (work / "dask2.pfdb").read_bytes()
    local_s, dask_s = statistics.median(local_times), statistics.median(dask_times)
    print(f"throughput on the shared library ({frames:,} frames, median of {args.repeat}):")
    print(f"  local (rayon, 2 cores)         {local_s:6.2f} s  {frames / local_s:9,.0f} frames/s")
    print(
        f"  dask, {args.workers} workers x 1 thread     {dask_s:6.2f} s  {frames / dask_s:9,.0f} frames/s"
        f"  ({frames / dask_s / args.workers:,.0f} per worker)"
    )
    print(f"  dask with cluster start/stop   {with_start:6.2f} s  {frames / with_start:9,.0f} frames/s")
    print(f"  dask workers' peak RSS         {', '.join(f'{v:.0f} MB' for v in worker_peaks.values())}")
    print(f"  byte-identical files           {same}")


def _peak_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factor", type=int, default=10, help="size of the synthetic library (default 10x)")
    ap.add_argument("--synthetic", type=Path, help="reuse (or keep) the synthetic library in this folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--samples-per-cell", type=int, default=512, help="the build's reservoir size per cell")
    ap.add_argument("--skip-memory", action="store_true", help="only the throughput part")
    ap.add_argument("--skip-throughput", action="store_true", help="only the memory part")
    args = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="posefield-scaling-"))
    try:
        if not args.skip_memory:
            memory(args, work)
        if not args.skip_throughput:
            throughput(args, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
