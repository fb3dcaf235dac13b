"""Build a pose database from the shared library minus the validation clips.

    python benchmarks/build_database.py [--repeat 3] [-o poses.pfdb]

Prints clips, frames, cells, poses, bytes and the median wall seconds (the first run, with a
cold page cache, reported apart). Targets (issue 3): under 5 s on this 2-core machine and a file
under 2 MB. Checks too that two builds give byte-identical files.
"""

from __future__ import annotations

import argparse
import hashlib
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from splits import training_clips

from posefield.build import build_database


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args()
    clips = training_clips()
    out = args.output or Path(tempfile.mkdtemp()) / "train.pfdb"
    digests, times, report = [], [], {}
    for i in range(args.repeat + 1):
        start = time.perf_counter()
        report = build_database(clips, out, progress=False)
        elapsed = time.perf_counter() - start
        digests.append(hashlib.sha256(out.read_bytes()).hexdigest())
        if i:
            times.append(elapsed)
        else:
            print(f"first run  {elapsed:.3f} s")
    print(f"clips {report['clips']}  frames {report['frames']}  cells {report['cells']}  poses {report['poses']}")
    print(f"bytes {report['bytes']:,}  ({report['bytes'] / 1e6:.2f} MB)  -> {out}")
    print(f"median     {statistics.median(times):.3f} s over {len(times)} builds (min {min(times):.3f})")
    print(f"identical  {len(set(digests)) == 1} ({digests[0][:16]})")


if __name__ == "__main__":
    main()
