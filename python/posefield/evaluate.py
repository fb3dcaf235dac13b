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

import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from posefield import _core
from posefield._core import InvalidInputError, PoseDatabase, read_library_clips, track_clip
from posefield.clips import read_clips, sample_clips
from posefield.figures import body_summary, clip_detail, full_body_summary, reference_summary, summarize

PROTOCOL_VERSION = 1
METHODS = tuple(_core.METHODS)
#: Clips loaded (in parallel, in the core) at a time.
BATCH = 16
#: Clips the printed report names as the worst of each method.
WORST = 3
#: The protocols: the shared one (the root given; the effectors, full body and aims as asked), and
#: the three-point one of VR (a headset and two controllers: the head and both hands, position and
#: rotation; the whole body solved, only the first frame's root given, the floor the clip's).
PROTOCOLS = ("posefield", "three-point")
#: What the three-point protocol tracks.
THREE_POINT = ("right_hand", "left_hand", "head")


def solver_effectors(db: PoseDatabase, effectors: Sequence[str] | None) -> list[str]:
    """The body joints (role names) a run tracks: the database's first effector by default; joint
    names of its default character are accepted too."""
    return [db.effector_name(n) for n in (effectors or [db.effectors[0]])]


def database_sources(db: PoseDatabase, names: Sequence[str], hashes: Sequence[str]) -> list[str]:
    """The evaluated clips that are sources of the database (by content hash)."""
    sources = {s["blake3"] for s in db.header["sources"]}
    return [name for name, h in zip(names, hashes, strict=True) if h in sources]


def protocol_modes(protocol: str, effectors, full_body: bool, free_root: bool, orientation: bool):
    """The effectors and modes a protocol runs with: as given for the shared protocol; for the
    three-point one its own (the three trackers, full body, free root, orientations)."""
    if protocol not in PROTOCOLS:
        raise InvalidInputError(f"protocol '{protocol}' unknown; protocols are: {', '.join(PROTOCOLS)}")
    if protocol == "posefield":
        return effectors, full_body or free_root, free_root, orientation
    if effectors and list(effectors) != list(THREE_POINT):
        raise InvalidInputError(f"the three-point protocol tracks {', '.join(THREE_POINT)}: give no other effectors")
    return list(THREE_POINT), True, True, True


def check_three_point(db: PoseDatabase, name: str, motion) -> None:
    """One line naming what the three-point protocol misses: an effector of the database, or a
    role of the clip's rig."""
    missing = [e for e in THREE_POINT if e not in db.effectors]
    if missing:
        raise InvalidInputError(
            f"the three-point protocol tracks {', '.join(THREE_POINT)}, and this database has no "
            f"{', '.join(missing)} effector (build it with " + " ".join(f"--effector {e}" for e in THREE_POINT) + ")"
        )
    roles = motion.skeleton.roles
    missing = [e for e in THREE_POINT if roles.get(e) is None]
    if missing:
        raise InvalidInputError(
            f"{name}: the three-point protocol tracks {', '.join(THREE_POINT)}, and this clip's rig has "
            f"no {' and no '.join(missing)} (name its joint in a --mapping file)"
        )


def motion_index_notice(db: PoseDatabase) -> str | None:
    """The line a three-point run prints on a database without a motion index (one built before
    the index existed, or with `--index-hz 0`): its legs step as they did then."""
    if db.header.get("motion_index") is not None:
        return None
    return (
        "three-point mode: this database has no motion index (rebuild it with the head and both hands "
        "as effectors for the legs, heading and stride from its clips); its legs step procedurally"
    )


def announce_motion_index(db: PoseDatabase, protocol: str, matching: bool = False) -> None:
    """Prints the notice of a three-point run (or one with motion matching asked for) on a
    database without a motion index."""
    notice = motion_index_notice(db) if protocol == "three-point" or matching else None
    if notice:
        print(notice, file=sys.stderr)


def matching_asked(settings: dict[str, dict[str, Any]] | None) -> bool:
    """Whether any method's settings turn the match stage on (`motion_matching`)."""
    return any(s.get("motion_matching") for s in (settings or {}).values())


def check_motion_matching(protocol: str, effectors, full_body: bool, free_root: bool) -> None:
    """Refuses motion matching where it cannot apply, naming what to add: the match stage plays
    the body below a headset and two controllers, so it needs the head and both hands as the
    effectors, the full body and a free root (the three-point protocol has them all)."""
    effectors, full_body, free_root, _ = protocol_modes(protocol, effectors, full_body, free_root, False)
    missing = []
    if set(effectors or ()) != set(THREE_POINT):
        missing.append("--effectors " + ",".join(THREE_POINT))
    if not (full_body and free_root):
        missing.append("--free-root")
    if missing:
        raise InvalidInputError(
            "--motion-matching plays the body below a headset and two controllers (the head and both "
            "hands, the full body, a free root): add --protocol three-point (or " + " ".join(missing) + ")"
        )


def evaluate(
    database: str | Path,
    clips: Sequence[str | Path],
    *,
    methods: Sequence[str] = METHODS,
    protocol: str = "posefield",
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
    mapping) say how to read the clips' rigs. `protocol="three-point"` runs the three-point
    protocol instead (its own effectors and modes: `protocol_modes`)."""
    check_methods(methods)
    effectors, full_body, free_root, orientation = protocol_modes(
        protocol, effectors, full_body, free_root, orientation
    )
    if matching := matching_asked(settings):
        check_motion_matching(protocol, effectors, full_body, free_root)
    announce_motion_index(db := PoseDatabase.load(Path(database)), protocol, matching)
    paths = sample_clips(clips, max_clips, seed)
    names = solver_effectors(db, effectors)
    common = {"effectors": names, "full_body": full_body, "free_root": free_root}
    per_method: dict[str, list[dict[str, np.ndarray]]] = {m: [] for m in methods}
    detail = []
    hashes = []
    for at in range(0, len(paths), BATCH):
        batch = paths[at : at + BATCH]
        for (name, _), (motion, blake3) in zip(batch, read_library_clips(batch, **overrides), strict=True):
            if protocol == "three-point":
                check_three_point(db, name, motion)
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
    modes = {"protocol": protocol, "full_body": full_body, "free_root": free_root, "orientation": orientation}
    modes |= {"look_at": look_at, "motion_matching": matching}
    return _report(database, db, [name for name, _ in paths], names, modes, per_method, detail, seed, sources)


def _report(database, db, paths, names, modes, per_method, detail, seed, sources) -> dict[str, Any]:
    methods = list(per_method)
    summaries = {m: summarize(per_method[m], names) for m in methods}
    if modes["full_body"]:
        for m in methods:
            summaries[m].update(full_body_summary(per_method[m]))
            summaries[m]["three_point"] = body_summary(per_method[m])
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
    if matching_asked(options.get("settings")):
        modes = [options.get(k, False) for k in ("full_body", "free_root")]
        check_motion_matching(options.get("protocol", "posefield"), effectors, *modes)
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


def check_methods(methods: Sequence[str]) -> None:
    """Rejects unknown method names."""
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InvalidInputError(f"methods {unknown or '[]'} unknown; methods are: {', '.join(METHODS)}")


def warn_about_sources(report: dict[str, Any], file=sys.stderr) -> None:
    """A warning when evaluated clips are sources of the database (its figures then flatter it),
    and one when some clips are too short for the jitter (it needs four frames)."""
    bodies = [m["three_point"] for m in report.get("methods", {}).values() if "three_point" in m]
    short = max((b["clips_without_jitter"] for b in bodies), default=0)
    if short:
        print(
            f"note: {short} of the {report['clips']} clips are shorter than 4 frames: they have no jitter "
            "(left out of its mean)",
            file=file,
        )
    sources = report.get("database_sources_evaluated", [])
    if sources:
        print(
            f"warning: {len(sources)} of the {report['clips']} evaluated clips are sources of the database "
            f"(e.g. {sources[0]}); its figures on them are not held-out figures",
            file=file,
        )
