"""The three-point body on people the library never saw: leave one CMU subject out.

For each of the shared CMU subjects (1, 3, 5) a database of the head and both hands is built
from the Bandai training split and the other subjects' takes; the left-out subject's takes are
then solved by the three-point protocol (`posefield eval --protocol three-point`), with the
stepping legs (`motion_matching` off, the default) and with the match stage on, each with the
learned heading (`learned_heading`, the default) off and on (`+head`). Prints each
fold's figures, the pooled ones (every fold's clips together, pooled as the protocol pools) and
the Bandai validation clips' (the split's own held-out clips, on the fold of subject 5).

    python benchmarks/three_point_loso.py --json loso.json [--databases DIR]
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from splits import LIBRARY, training_clips, validation_clips, write_report

from posefield import build_database
from posefield.evaluate import evaluate
from posefield.figures import MISS_CM

CMU = LIBRARY.parent / "cmu-cc"
SUBJECTS = ("001", "003", "005")
SHOWN = 8
THREE = ["head", "right_hand", "left_hand"]
VARIANTS = {
    "stepping": {"learned_heading": False},
    "matching": {"motion_matching": True, "learned_heading": False},
    "step+head": {"learned_heading": True},
    "match+head": {"motion_matching": True, "learned_heading": True},
}
COLUMNS = (
    ("MPJPE", lambda m: m["three_point"]["mpjpe_cm"]),
    ("U-PE", lambda m: m["three_point"]["upper_pe_cm"]),
    ("L-PE", lambda m: m["three_point"]["lower_pe_cm"]),
    ("root", lambda m: m["three_point"]["root_pe_cm"]),
    ("head med", lambda m: m["heading_error_deg"]["median"]),
    ("head p95", lambda m: m["heading_error_deg"]["p95"]),
    ("trk p95", lambda m: m["effector_error_cm"]["p95"]),
    ("trk max", lambda m: m["effector_error_cm"]["max"]),
    ("MPJVE", lambda m: m["three_point"]["mpjve_cm_s"]),
    ("jitter", lambda m: m["three_point"]["jitter_1e2_m_s3"]),
    ("pops+", lambda m: m["pops_excess_per_1000"]),
    ("step us", lambda m: m["step_us"]["median"]),
)


def takes(subject: str) -> list[Path]:
    return sorted(CMU.glob(f"{subject}_*.bvh"))


def fold_database(left_out: str, folder: Path) -> Path:
    """The library without `left_out`: the Bandai training split and the other subjects."""
    others = [p for s in SUBJECTS if s != left_out for p in takes(s)]
    out = folder / f"without-{left_out}.pfdb"
    if out.exists():
        return out
    report = build_database([*training_clips(), *others], out, progress=False, effectors=THREE)
    print(f"fold {left_out}: {report['frames']} frames, {report['bytes']:,} bytes, {report['seconds']:.1f} s")
    return out


def run(db: Path, clips: list[Path], variants: list[str]) -> dict[str, dict]:
    """Each variant's apf summary on `clips`, with the takes whose trackers were missed by more
    than `MISS_CM` on some frame (`takes_missed`: take -> its largest miss, cm)."""
    out = {}
    for name in variants:
        settings = VARIANTS[name]
        report = evaluate(db, clips, methods=["apf"], protocol="three-point", settings={"apf": settings})
        out[name] = report["methods"]["apf"]
        detail = [(Path(c["file"]).stem, c["methods"]["apf"], c["frames"]) for c in report["clips_detail"]]
        worst = {take: d["effector_error_max_cm"] for take, d, _ in detail}
        out[name]["takes_missed"] = {take: cm for take, cm in worst.items() if cm > MISS_CM}
        out[name]["frames_missed"] = [sum(d["frames_missed_2cm"] for _, d, _ in detail), sum(f for *_, f in detail)]
    return out


def pooled(folds: dict[str, dict[str, dict]], clips: dict[str, int]) -> dict[str, dict[str, float]]:
    """The body figures over every fold's clips: each a mean over clips, so weighted by them."""
    total = sum(clips.values())
    out = {}
    for variant in next(iter(folds.values())):
        out[variant] = {
            c: sum(folds[f][variant]["three_point"][c] * n for f, n in clips.items()) / total
            for c in ("mpjpe_cm", "upper_pe_cm", "lower_pe_cm", "root_pe_cm", "mpjve_cm_s", "jitter_1e2_m_s3")
        }
    return out


def print_table(title: str, rows: dict[str, dict]) -> None:
    print(f"\n{title}")
    print(f"{'':10}" + "".join(f"{c:>10}" for c, _ in COLUMNS))
    for name, summary in rows.items():
        print(f"{name:10}" + "".join(f"{f(summary):10.2f}" for _, f in COLUMNS))
    for name, summary in rows.items():
        missed = sorted(summary["takes_missed"].items(), key=lambda kv: -kv[1])
        worst = ", ".join(f"{take} {cm:.1f}" for take, cm in missed[:SHOWN])
        more = f", {len(missed) - SHOWN} more" if len(missed) > SHOWN else ""
        frames, total = summary["frames_missed"]
        print(
            f"{name:10} trackers missed by more than {MISS_CM:g} cm on {frames} of {total} frames, "
            f"{len(missed)} takes: {worst or '-'}{more}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="write every fold's figures here")
    parser.add_argument("--databases", type=Path, help="keep the folds' databases here (and reuse them)")
    named = ", ".join(VARIANTS)
    parser.add_argument("--variants", default=",".join(VARIANTS), help=f"of {named} (+head: learned heading on)")
    parser.add_argument("--subjects", default=",".join(SUBJECTS), help="folds to run (default all)")
    args = parser.parse_args()
    variants = args.variants.split(",")
    report: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as scratch:
        folder = args.databases or Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        for subject in args.subjects.split(","):
            db = fold_database(subject, folder)
            report[f"cmu-{subject}"] = run(db, takes(subject), variants)
            print_table(f"subject {subject} left out ({len(takes(subject))} takes)", report[f"cmu-{subject}"])
            if subject == SUBJECTS[-1]:
                report["bandai-validation"] = run(db, validation_clips(), variants)
                print_table("Bandai validation clips", report["bandai-validation"])
    clips = {f"cmu-{s}": len(takes(s)) for s in args.subjects.split(",")}
    report["pooled"] = pooled(report, clips)
    print("\npooled over the left-out subjects' clips:")
    for variant, figures in report["pooled"].items():
        print(f"{variant:10}" + "  ".join(f"{k} {v:.2f}" for k, v in figures.items()))
    write_report(args.json, report)


if __name__ == "__main__":
    main()
