"""Mixing never hurts? Two libraries of other rigs and bodies together against each alone.

For each of the shared CMU subjects (1, 3, 5) left out, three pose databases are built: the
Bandai training split alone, the other two CMU subjects alone, and both together (the mix). Each
is evaluated on the Bandai validation clips (the people of the Bandai library) and on the
left-out subject's takes (people of neither), for one hand (`posefield eval`, the right hand,
`mpjpe_upper_cm`) and for three points (`--protocol three-point`, its MPJPE). A row gives each
library's figure and the mix's ratio to the better single library (1.02 at most is asked).

    python benchmarks/mixing.py [--databases DIR] [--json F] [--modes hand,three-point]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from splits import LIBRARY, training_clips, validation_clips, write_report

from posefield import build_database
from posefield.evaluate import evaluate

CMU = LIBRARY.parent / "cmu-cc"
SUBJECTS = ("001", "003", "005")
MODES = {
    "hand": {"effectors": None, "protocol": None, "figure": lambda m: m["mpjpe_upper_cm"]},
    "three-point": {
        "effectors": ["head", "right_hand", "left_hand"],
        "protocol": "three-point",
        "figure": lambda m: m["three_point"]["mpjpe_cm"],
    },
}
LIBRARIES = ("bandai", "cmu", "mix")


def takes(subject: str) -> list[Path]:
    return sorted(CMU.glob(f"{subject}_*.bvh"))


def library(name: str, left_out: str) -> list[Path]:
    others = [p for s in SUBJECTS if s != left_out for p in takes(s)]
    return {"bandai": training_clips(), "cmu": others, "mix": [*training_clips(), *others]}[name]


def database(name: str, left_out: str, mode: str, folder: Path) -> Path:
    """The library's database for `mode`, built once into `folder` (the Bandai one for every fold)."""
    fold = "" if name == "bandai" else f"-without-{left_out}"
    out = folder / f"{name}{fold}-{mode}.pfdb"
    if not out.exists():
        effectors = MODES[mode]["effectors"]
        extra = {"effectors": effectors} if effectors else {}
        report = build_database(library(name, left_out), out, progress=False, **extra)
        print(f"built {out.name}: {report['frames']} frames, {report['bytes']:,} bytes, {report['seconds']:.1f} s")
    return out


def figure(db: Path, clips: list[Path], mode: str) -> float:
    protocol = MODES[mode]["protocol"]
    extra = {"protocol": protocol} if protocol else {}
    report = evaluate(db, clips, methods=["apf"], **extra)
    return MODES[mode]["figure"](report["methods"]["apf"])


def fold(left_out: str, mode: str, folder: Path) -> dict[str, dict[str, float]]:
    """Per test set (the Bandai validation clips, the left-out subject), each library's figure and
    the mix's ratio to the better single one."""
    dbs = {name: database(name, left_out, mode, folder) for name in LIBRARIES}
    out = {}
    for test, clips in (("bandai-validation", validation_clips()), (f"cmu-{left_out}", takes(left_out))):
        row = {name: figure(db, clips, mode) for name, db in dbs.items()}
        row["ratio"] = row["mix"] / min(row["bandai"], row["cmu"])
        out[test] = row
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures here")
    parser.add_argument("--databases", type=Path, help="keep the databases here (and reuse them)")
    parser.add_argument("--modes", default=",".join(MODES), help=f"of {', '.join(MODES)}")
    parser.add_argument("--subjects", default=",".join(SUBJECTS), help="folds to run (default all)")
    args = parser.parse_args()
    report: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.databases or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for mode in args.modes.split(","):
            print(f"\n{mode} ({'upper-body MPJPE' if mode == 'hand' else 'MPJPE'}, cm)")
            print(f"{'fold':>6} {'test':>18}" + "".join(f"{c:>9}" for c in (*LIBRARIES, "ratio")))
            for subject in args.subjects.split(","):
                report.setdefault(mode, {})[f"without-{subject}"] = rows = fold(subject, mode, folder)
                for test, row in rows.items():
                    cells = "".join(f"{row[c]:9.3f}" for c in (*LIBRARIES, "ratio"))
                    print(f"{subject:>6} {test:>18}{cells}", flush=True)
    write_report(args.json, report)


if __name__ == "__main__":
    main()
