"""The evaluation protocol (`posefield eval`; docs/evaluation.md says what every figure means).

    >>> from posefield.evaluate import evaluate
    >>> report = evaluate("poses.pfdb", ["held_out_clips/"], methods=["apf", "dls"])  # doctest: +SKIP
    >>> report["methods"]["apf"]["mpjpe_upper_cm"]  # doctest: +SKIP

For every clip and frame the root is set from the clip, the target is the clip's own effector
position, and each method's solver carries its state over from the previous frame, starting at the
database's neutral pose. Each clip's own rig is the character: the database is retargeted onto it,
so a database of one library is measured on another library's rig. The per-frame loop runs in the
core (``_core.track_clip``); this module samples clips, pools frames over clips and writes the
protocol's JSON, with a breakdown per clip.
"""

from __future__ import annotations

import random
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from posefield import _core
from posefield._core import InvalidInputError, Motion, PoseDatabase, find_clips, read_library_clips, track_clip

PROTOCOL_VERSION = 1
METHODS = tuple(_core.METHODS)
#: Clips loaded (in parallel, in the core) at a time.
BATCH = 16
#: Frames at each clip's start left out of the acceleration figures (the solver leaves the
#: neutral pose there): the core's.
ACCEL_SKIP = _core.ACCEL_SKIP_FRAMES
# A joint farther than this outside its learned limits (degrees) violates them: rounding aside.
LIMIT_VIOLATION_DEG = _core.LIMIT_VIOLATION_DEG
#: Clips the printed report names as the worst of each method.
WORST = 3


def sample_clips(inputs: Sequence[str | Path], max_clips: int | None = None, seed: int = 0) -> list[tuple[str, str]]:
    """The clips under `inputs` (folders recursively), sorted, as (name, path): the name is the
    path, with `#k` after it for animation k of a glTF file of several; `max_clips` of them drawn
    with `seed` when given (the same draw for the same inputs, whatever the file system order)."""
    clips = [(_clip_name(label, path), path) for label, path in find_clips([Path(p) for p in inputs])]
    if not clips:
        raise InvalidInputError(f"no motion files found in {', '.join(map(str, inputs))}")
    if max_clips is not None and max_clips < len(clips):
        clips = sorted(random.Random(seed).sample(clips, max_clips))
    return clips


def _clip_name(label: str, path: str) -> str:
    """The path, with the label's `#k` when it names one animation of several."""
    _, hash_mark, k = label.rpartition("#")
    return f"{path}#{k}" if hash_mark and k.isdigit() and not path.endswith(f"#{k}") else path


#: The per-frame figures a run adds when it asks for orientations or a look-at.
ASKED = ("orientation_error_deg", "look_at_error_deg")


def stats(values: np.ndarray) -> dict[str, float]:
    """Median, 95th percentile and maximum (zeros for no values)."""
    if len(values) == 0:
        return {"median": 0.0, "p95": 0.0, "max": 0.0}
    return {"median": float(np.median(values)), "p95": float(np.percentile(values, 95)), "max": float(np.max(values))}


def accel_stats(tracks: list[dict[str, np.ndarray]], key: str = "accel_deg") -> dict[str, float]:
    """Median and 99th percentile of the per-frame acceleration, frames after each clip's first
    `ACCEL_SKIP`."""
    values = np.concatenate([t[key][ACCEL_SKIP:] for t in tracks]) if tracks else np.zeros(0)
    if len(values) == 0:
        return {"median": 0.0, "p99": 0.0}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99))}


def violations_per_1000(tracks: list[dict[str, np.ndarray]], key: str = "limit_excess_deg") -> float:
    """Frames per 1,000 with a body joint outside the learned joint limits (by more than
    `LIMIT_VIOLATION_DEG`)."""
    excess = np.concatenate([t[key] for t in tracks]) if tracks else np.zeros(0)
    return float(1000 * (excess > LIMIT_VIOLATION_DEG).sum() / max(len(excess), 1))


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
        "effector_error_cm": stats(errors.reshape(-1)),
        "mpjpe_cm": float(cat("mpjpe_cm").mean()),
        "mpjpe_upper_cm": float(cat("mpjpe_upper_cm").mean()),
        "rot_speed_p99_deg": float(np.percentile(cat("rot_speed_deg", True), 99)) if len(pops) else 0.0,
        "pops_per_1000": float(1000 * pops.sum() / moving),
        "pops_excess_per_1000": float(1000 * (pops & ~reference_pops).sum() / moving),
        "accel_deg": accel_stats(tracks),
        "limit_violations_per_1000": violations_per_1000(tracks),
        "limits_on": all(bool(t["limits_on"]) for t in tracks),
        "step_us": {"median": float(np.median(steps)), "p99": float(np.percentile(steps, 99))},
    }
    for key in ASKED:
        if key in tracks[0]:
            out[key] = stats(cat(key))
    if len(effectors) > 1:
        out["effector_error_by_effector_cm"] = {name: stats(errors[:, k]) for k, name in enumerate(effectors)}
    return out


def full_body_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Full-body extras: foot slide while the true foot is planted, root error, root flips, the
    body below the floor."""
    skate = np.concatenate([t["foot_skate_cm"].reshape(-1) for t in tracks])
    skate = skate[~np.isnan(skate)]
    root = np.concatenate([t["root_error_cm"] for t in tracks])
    heading = np.concatenate([t["heading_error_deg"] for t in tracks])
    below = np.concatenate([t["below_floor_cm"] for t in tracks])
    return {
        "foot_skate_cm": float(skate.mean()) if len(skate) else 0.0,
        "root_error_cm": float(root.mean()),
        "root_error_max_cm": float(root.max()),
        "heading_error_deg": stats(heading),
        "root_flips": int(sum(int(t["root_flips"].sum()) for t in tracks)),
        "below_floor_max_cm": float(below.max()),
    }


def reference_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Smoothness of the clips themselves."""
    speed = np.concatenate([t["reference_rot_speed_deg"][1:] for t in tracks])
    pops = np.concatenate([t["reference_pops"][1:] for t in tracks])
    return {
        "rot_speed_p99_deg": float(np.percentile(speed, 99)) if len(speed) else 0.0,
        "pops_per_1000": float(1000 * pops.sum() / max(len(pops), 1)),
        "accel_deg": accel_stats(tracks, "reference_accel_deg"),
        "limit_violations_per_1000": violations_per_1000(tracks, "reference_limit_excess_deg"),
    }


def clip_detail(path: str, frames: int, per_method: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    """One clip's main figures per method (`clips_detail` in the report)."""
    methods = {}
    for name, t in per_method.items():
        pops = t["pops"][1:] & ~t["reference_pops"][1:]
        figures = {
            "effector_error_p95_cm": float(np.percentile(t["effector_error_cm"], 95)),
            "mpjpe_cm": float(t["mpjpe_cm"].mean()),
            "mpjpe_upper_cm": float(t["mpjpe_upper_cm"].mean()),
            "pops_excess_per_1000": float(1000 * pops.sum() / max(len(pops), 1)),
        }
        if t["root_error_cm"].any():
            figures["root_error_cm"] = float(t["root_error_cm"].mean())
            figures["root_flips"] = int(t["root_flips"].sum())
        methods[name] = figures
    return {"file": str(path), "frames": frames, "methods": methods}


def solver_effectors(db: PoseDatabase, effectors: Sequence[str] | None) -> list[str]:
    """The body joints (role names) a run tracks: the database's first effector by default; joint
    names of its default character are accepted too."""
    return [db.effector_name(n) for n in (effectors or [db.effectors[0]])]


def database_sources(db: PoseDatabase, names: Sequence[str], hashes: Sequence[str]) -> list[str]:
    """The evaluated clips that are sources of the database (by content hash)."""
    sources = {s["blake3"] for s in db.header["sources"]}
    return [name for name, h in zip(names, hashes, strict=True) if h in sources]


def evaluate(
    database: str | Path,
    clips: Sequence[str | Path],
    *,
    methods: Sequence[str] = METHODS,
    max_clips: int | None = None,
    seed: int = 0,
    effectors: Sequence[str] | None = None,
    full_body: bool = False,
    free_root: bool = False,
    settings: dict[str, dict[str, Any]] | None = None,
    orientation: bool = False,
    look_at: bool = False,
    progress: Callable[[int, int], None] | None = None,
    **overrides: Any,
) -> dict[str, Any]:
    """Runs the protocol; returns the JSON-ready report. `effectors` (role names, or joint names
    of the database's default character; the database's first by default) are tracked together;
    `full_body` gives the solver only the root's point on the floor and heading (`free_root`: on the
    first frame only, the rest solved); `orientation` makes the targets carry the clips' effector
    orientations, `look_at` the head look 1 m along the clip's own gaze. `settings` maps a
    method to solver settings (keyword arguments of `posefield.Solver`); `overrides` (units, up,
    mapping) say how to read the clips' rigs."""
    check_methods(methods)
    db = PoseDatabase.load(Path(database))
    paths = sample_clips(clips, max_clips, seed)
    names = solver_effectors(db, effectors)
    common = {"effectors": names, "full_body": full_body or free_root, "free_root": free_root}
    per_method: dict[str, list[dict[str, np.ndarray]]] = {m: [] for m in methods}
    detail = []
    hashes = []
    for at in range(0, len(paths), BATCH):
        batch = paths[at : at + BATCH]
        for (name, _), (motion, blake3) in zip(batch, read_library_clips(batch, **overrides), strict=True):
            tracked = {}
            for method in methods:
                kwargs = {**common, **(settings or {}).get(method, {})}
                asks = {"orientation": orientation, "look_at": look_at}
                tracked[method] = track_clip(db, motion, method, label=name, **asks, **kwargs)
                per_method[method].append(tracked[method])
            detail.append(clip_detail(name, motion.num_frames, tracked))
            hashes.append(blake3)
        if progress is not None:
            progress(min(at + BATCH, len(paths)), len(paths))
    sources = database_sources(db, [name for name, _ in paths], hashes)
    modes = {
        "full_body": full_body or free_root,
        "free_root": free_root,
        "orientation": orientation,
        "look_at": look_at,
    }
    return _report(database, db, [name for name, _ in paths], names, modes, per_method, detail, seed, sources)


def _report(database, db, paths, names, modes, per_method, detail, seed, sources) -> dict[str, Any]:
    methods = list(per_method)
    summaries = {m: summarize(per_method[m], names) for m in methods}
    if modes["full_body"]:
        for m in methods:
            summaries[m].update(full_body_summary(per_method[m]))
    return {
        "version": PROTOCOL_VERSION,
        "database": str(database),
        "clips": len(paths),
        "frames": sum(d["frames"] for d in detail),
        "effectors": names,
        **modes,
        "methods": summaries,
        "reference": reference_summary(per_method[methods[0]]),
        "clip_files": [str(p) for p in paths],
        "clips_detail": detail,
        "database_sources_evaluated": sources,
        "seed": seed,
    }


def run_eval(
    database: str | Path,
    clips: Sequence[str | Path],
    *,
    methods: Sequence[str] = METHODS,
    drag: int | None = None,
    reference: Sequence[str | Path] | None = None,
    drag_roots: Sequence[str | Path] | None = None,
    seed: int = 0,
    effectors: Sequence[str] | None = None,
    progress: Callable[[int, int], None] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """`posefield eval`: the protocol on `clips` (if any) and, with `drag`, that many dragged
    paths, whose report goes under the `drag` key: naturalness against `reference` (clips; the
    database's own library by default), the root following `drag_roots` clips if given."""
    check_methods(methods)
    if clips:
        report = evaluate(
            database, clips, methods=methods, seed=seed, effectors=effectors, progress=progress, **options
        )
    else:
        db = PoseDatabase.load(Path(database))
        report = {"version": PROTOCOL_VERSION, "database": str(database), "effectors": solver_effectors(db, effectors)}
    if drag:
        from posefield.drag import evaluate_drag, reference_of

        db = PoseDatabase.load(Path(database))
        overrides = {k: options.get(k) for k in ("units", "up", "mapping")}
        poses = reference_of(db, reference, overrides)
        roots = read_clips(drag_roots, overrides) if drag_roots else []
        body = {"full_body": options.get("full_body", False), "free_root": options.get("free_root", False)}
        report["drag"] = evaluate_drag(
            db, methods, report["effectors"], drag, seed, options.get("settings"), reference=poses, roots=roots, **body
        )
        report["drag"]["reference_clips"] = [str(p) for p in reference] if reference else "library"
    return report


def read_clips(inputs: Sequence[str | Path], overrides: dict[str, Any]) -> list[Motion]:
    """Every clip under `inputs` (files or folders), read in parallel."""
    return [motion for motion, _ in read_library_clips(sample_clips(inputs), **overrides)]


def check_methods(methods: Sequence[str]) -> None:
    """Rejects unknown method names."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InvalidInputError(f"methods {unknown or '[]'} unknown; methods are: {', '.join(METHODS)}")


def warn_about_sources(report: dict[str, Any], file=sys.stderr) -> None:
    """A warning when evaluated clips are sources of the database: its figures then flatter it."""
    sources = report.get("database_sources_evaluated", [])
    if sources:
        print(
            f"warning: {len(sources)} of the {report['clips']} evaluated clips are sources of the database "
            f"(e.g. {sources[0]}); its figures on them are not held-out figures",
            file=file,
        )
