"""The evaluation protocol of ../shared/docs/evaluation-protocol.md (`posefield eval`).

    >>> from posefield.evaluate import evaluate
    >>> report = evaluate("poses.pfdb", ["held_out_clips/"], methods=["apf", "dls"])  # doctest: +SKIP
    >>> report["methods"]["apf"]["mpjpe_upper_cm"]  # doctest: +SKIP

For every clip and frame the root is set from the clip, the target is the clip's own effector
position, and each method's solver carries its state over from the previous frame, starting at the
database's neutral pose. The per-frame loop runs in the core (``_core.track_clip``); this module
samples clips, pools frames over clips and writes the protocol's JSON.

Pooling: effector errors, MPJPE and solve times are pooled over every frame of every clip;
rotation speeds and pops over every frame that has a previous frame (each clip's first frame has
none). Rotation speed is measured on the local rotations of the body joints below the root (the
root's own motion is given, not solved); the reference is the clip itself, measured the same way.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from posefield import _core
from posefield._core import InvalidInputError, PoseDatabase, find_clips, load_motions, track_clip

PROTOCOL_VERSION = 1
METHODS = tuple(_core.METHODS)
#: Clips loaded (in parallel, in the core) at a time.
BATCH = 16


def sample_clips(inputs: Sequence[str | Path], max_clips: int | None = None, seed: int = 0) -> list[Path]:
    """The clips under `inputs` (folders recursively), sorted; `max_clips` of them drawn with
    `seed` when given (the same draw for the same inputs, whatever the file system order)."""
    clips = [Path(path) for _, path in find_clips([Path(p) for p in inputs])]
    if not clips:
        raise InvalidInputError(f"no .bvh files found in {', '.join(map(str, inputs))}")
    if max_clips is not None and max_clips < len(clips):
        clips = sorted(random.Random(seed).sample(clips, max_clips))
    return clips


def _stats(values: np.ndarray) -> dict[str, float]:
    return {
        "median": float(np.median(values)),
        "p95": float(np.percentile(values, 95)),
        "max": float(np.max(values)),
    }


def summarize(tracks: list[dict[str, np.ndarray]], effectors: Sequence[str] = ()) -> dict[str, Any]:
    """The protocol's metrics of one method, pooled over the clips' per-frame arrays. With
    several effectors, every effector's error of every frame is pooled, and each effector's own
    statistics are added under `effector_error_by_effector_cm`."""

    def cat(key: str, skip_first: bool = False) -> np.ndarray:
        return np.concatenate([t[key][1:] if skip_first else t[key] for t in tracks])

    pops, reference_pops = cat("pops", True), cat("reference_pops", True)
    steps = cat("step_us")
    moving = max(len(pops), 1)
    errors = cat("effector_error_cm")
    errors = errors.reshape(len(errors), -1)
    out: dict[str, Any] = {
        "effector_error_cm": _stats(errors.reshape(-1)),
        "mpjpe_cm": float(cat("mpjpe_cm").mean()),
        "mpjpe_upper_cm": float(cat("mpjpe_upper_cm").mean()),
        "rot_speed_p99_deg": float(np.percentile(cat("rot_speed_deg", True), 99)) if len(pops) else 0.0,
        "pops_per_1000": float(1000 * pops.sum() / moving),
        "pops_excess_per_1000": float(1000 * (pops & ~reference_pops).sum() / moving),
        "step_us": {"median": float(np.median(steps)), "p99": float(np.percentile(steps, 99))},
    }
    if len(effectors) > 1:
        out["effector_error_by_effector_cm"] = {name: _stats(errors[:, k]) for k, name in enumerate(effectors)}
    return out


def full_body_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Full-body extras: foot slide while the true foot is planted, root error, root flips."""
    skate = np.concatenate([t["foot_skate_cm"].reshape(-1) for t in tracks])
    skate = skate[~np.isnan(skate)]
    root = np.concatenate([t["root_error_cm"] for t in tracks])
    return {
        "foot_skate_cm": float(skate.mean()) if len(skate) else 0.0,
        "root_error_cm": float(root.mean()),
        "root_error_max_cm": float(root.max()),
        "root_flips": int(sum(int(t["root_flips"].sum()) for t in tracks)),
    }


def reference_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """Smoothness of the clips themselves."""
    speed = np.concatenate([t["reference_rot_speed_deg"][1:] for t in tracks])
    pops = np.concatenate([t["reference_pops"][1:] for t in tracks])
    return {
        "rot_speed_p99_deg": float(np.percentile(speed, 99)) if len(speed) else 0.0,
        "pops_per_1000": float(1000 * pops.sum() / max(len(pops), 1)),
    }


def solver_effectors(db: PoseDatabase, effectors: Sequence[str] | None) -> list[str]:
    """Joint names of the effectors a run uses (the database's first by default)."""
    skeleton = db.skeleton
    names = list(effectors) if effectors else [db.effectors[0]]
    return [skeleton.names[skeleton.joint(n)] for n in names]


def evaluate(
    database: str | Path,
    clips: Sequence[str | Path],
    *,
    methods: Sequence[str] = METHODS,
    max_clips: int | None = None,
    seed: int = 0,
    effectors: Sequence[str] | None = None,
    full_body: bool = False,
    settings: dict[str, dict[str, Any]] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Runs the protocol; returns the JSON-ready report. `effectors` (joint or role names, the
    database's first by default) are tracked together; `full_body` gives the solver only the
    root's point on the floor and heading. `settings` maps a method to solver settings (keyword
    arguments of `posefield.Solver`)."""
    check_methods(methods)
    db = PoseDatabase.load(Path(database))
    paths = sample_clips(clips, max_clips, seed)
    names = solver_effectors(db, effectors)
    common = {"effectors": names, "full_body": full_body}
    per_method: dict[str, list[dict[str, np.ndarray]]] = {m: [] for m in methods}
    frames = 0
    for at in range(0, len(paths), BATCH):
        batch = paths[at : at + BATCH]
        for path, motion in zip(batch, load_motions(batch), strict=True):
            frames += motion.num_frames
            for method in methods:
                kwargs = {**common, **(settings or {}).get(method, {})}
                per_method[method].append(track_clip(db, motion, method, label=str(path), **kwargs))
        if progress is not None:
            progress(min(at + BATCH, len(paths)), len(paths))
    summaries = {m: summarize(per_method[m], names) for m in methods}
    if full_body:
        for m in methods:
            summaries[m].update(full_body_summary(per_method[m]))
    return {
        "version": PROTOCOL_VERSION,
        "database": str(database),
        "clips": len(paths),
        "frames": frames,
        "effectors": names,
        "full_body": full_body,
        "methods": summaries,
        "reference": reference_summary(per_method[methods[0]]),
        "clip_files": [str(p) for p in paths],
        "seed": seed,
    }


def run_eval(
    database: str | Path,
    clips: Sequence[str | Path],
    *,
    methods: Sequence[str] = METHODS,
    drag: int | None = None,
    seed: int = 0,
    effectors: Sequence[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """`posefield eval`: the protocol on `clips` (if any) and, with `drag`, that many dragged
    paths, whose report goes under the `drag` key."""
    check_methods(methods)
    if clips:
        report = evaluate(
            database, clips, methods=methods, seed=seed, effectors=effectors, progress=progress, **options
        )
    else:
        db = PoseDatabase.load(Path(database))
        report = {"version": PROTOCOL_VERSION, "database": str(database), "effectors": solver_effectors(db, effectors)}
    if drag:
        from posefield.drag import evaluate_drag

        db = PoseDatabase.load(Path(database))
        report["drag"] = evaluate_drag(db, methods, report["effectors"], drag, seed)
    return report


def check_methods(methods: Sequence[str]) -> None:
    """Rejects unknown method names."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InvalidInputError(f"methods {unknown or '[]'} unknown; methods are: {', '.join(METHODS)}")


def format_report(report: dict[str, Any]) -> str:
    """Tables of the report for people."""
    rows = []
    if "methods" in report:
        rows.append(
            f"{report['clips']} clips, {report['frames']:,} frames, effectors {', '.join(report['effectors'])}"
            + (", full body" if report.get("full_body") else "")
        )
        rows.append(
            f"{'method':8} {'err med':>8} {'err p95':>8} {'err max':>8} {'mpjpe':>7} {'upper':>7} "
            f"{'rot p99':>8} {'pops':>6} {'excess':>7} {'step med':>9} {'step p99':>9}"
        )
        for name, m in report["methods"].items():
            e = m["effector_error_cm"]
            rows.append(
                f"{name:8} {e['median']:8.4f} {e['p95']:8.4f} {e['max']:8.3f} {m['mpjpe_cm']:7.3f} "
                f"{m['mpjpe_upper_cm']:7.3f} {m['rot_speed_p99_deg']:8.2f} {m['pops_per_1000']:6.2f} "
                f"{m['pops_excess_per_1000']:7.2f} {m['step_us']['median']:8.2f}µs {m['step_us']['p99']:8.2f}µs"
            )
            if "foot_skate_cm" in m:
                rows.append(
                    f"{'':8} foot skate {m['foot_skate_cm']:.3f} cm, root error {m['root_error_cm']:.2f} cm "
                    f"(max {m['root_error_max_cm']:.2f}), root flips {m['root_flips']}"
                )
        r = report["reference"]
        blank = " " * 44
        rows.append(f"{'truth':8} {blank} {r['rot_speed_p99_deg']:8.2f} {r['pops_per_1000']:6.2f}")
    if "drag" in report:
        d = report["drag"]
        rows.append(
            f"dragged targets: {d['paths']} paths, {d['frames']:,} frames, {100 * d['out_of_reach_fraction']:.1f}% "
            f"beyond the reach volume"
        )
        rows.append(
            f"{'method':8} {'in p95':>8} {'in max':>8} {'out med':>8} {'rot p99':>8} {'pops':>6} {'step med':>9}"
        )
        for name, m in d["methods"].items():
            i, o = m["effector_error_cm"], m["effector_error_out_of_reach_cm"]
            rows.append(
                f"{name:8} {i['p95']:8.4f} {i['max']:8.3f} {o['median']:8.3f} {m['rot_speed_p99_deg']:8.2f} "
                f"{m['pops_per_1000']:6.2f} {m['step_us']['median']:8.2f}µs"
            )
    rows.append("(errors and MPJPE in cm, rotation speed in degrees per frame, pops per 1,000 frames)")
    return "\n".join(rows)


def plot_report(report: dict[str, Any], path: str | Path) -> None:
    """Bars comparing the methods on accuracy, naturalness, smoothness and speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from posefield._files import atomic_output

    if "methods" not in report:
        return
    methods = list(report["methods"])
    m = report["methods"]
    panels = [
        ("effector error p95 (cm)", [m[k]["effector_error_cm"]["p95"] for k in methods], True),
        ("upper-body MPJPE (cm)", [m[k]["mpjpe_upper_cm"] for k in methods], False),
        ("body MPJPE (cm)", [m[k]["mpjpe_cm"] for k in methods], False),
        ("pops beyond the truth's (per 1,000 frames)", [m[k]["pops_excess_per_1000"] for k in methods], False),
        ("rotation speed p99 (deg/frame)", [m[k]["rot_speed_p99_deg"] for k in methods], False),
        ("solve time median (µs)", [m[k]["step_us"]["median"] for k in methods], False),
    ]
    colours = {"apf": "tab:green", "dls": "tab:orange", "nearest": "tab:blue"}
    fig, axes = plt.subplots(2, 3, figsize=(12, 7))
    for ax, (title, values, log) in zip(axes.flat, panels, strict=True):
        ax.bar(methods, values, color=[colours.get(k, "grey") for k in methods])
        ax.set_title(title, fontsize=10)
        if log:
            ax.set_yscale("log")
        for i, v in enumerate(values):
            ax.annotate(f"{v:.3g}", (i, v), ha="center", va="bottom", fontsize=9)
    if "rot_speed_p99_deg" in report["reference"]:
        axes.flat[4].axhline(report["reference"]["rot_speed_p99_deg"], color="k", ls="--", lw=1, label="truth")
        axes.flat[4].legend()
    effectors = ", ".join(report["effectors"])
    fig.suptitle(f"posefield eval: {report['clips']} clips, {report['frames']:,} frames, {effectors}")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
