"""Every evaluation figure pooled over clips (the protocol) or paths (drags), defined once; the
per-frame figures they pool are the core's (``posefield-core/src/eval``). docs/evaluation.md
says what each one means.

    >>> import numpy as np
    >>> stats(np.array([1.0, 2.0, 3.0]))["median"]
    2.0
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from posefield import _core

#: Frames at each clip's start left out of the acceleration figures (the solver leaves the
#: neutral pose there): the core's.
ACCEL_SKIP = _core.ACCEL_SKIP_FRAMES
# A joint farther than this outside its learned limits (degrees) violates them: rounding aside.
LIMIT_VIOLATION_DEG = _core.LIMIT_VIOLATION_DEG

#: A tracker farther than this from its target (cm) is missed: the three-point body's bound,
#: every frame of every take (each clip's `frames_missed_2cm`).
MISS_CM = 2.0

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


def per_1000(flags: np.ndarray) -> float:
    """How many of `flags` are set, per 1,000 (0 for none)."""
    return float(1000 * flags.sum() / max(len(flags), 1))


def frames_of(tracks: list[dict[str, np.ndarray]], key: str, skip_first: bool = False) -> np.ndarray:
    """`key`'s per-frame values of every track, one after another (`skip_first`: each track's
    first frame left out: it has no previous frame to move from)."""
    return np.concatenate([t[key][1:] if skip_first else t[key] for t in tracks])


def motion_summary(tracks: list[dict[str, np.ndarray]], prefix: str = "") -> dict[str, Any]:
    """How a motion moves (the solved one's, or with `prefix="reference_"` the clips' own):
    rotation speed p99, pops per 1,000 frames, acceleration, frames outside the learned limits."""
    speed = frames_of(tracks, f"{prefix}rot_speed_deg", True)
    return {
        "rot_speed_p99_deg": float(np.percentile(speed, 99)) if len(speed) else 0.0,
        "pops_per_1000": per_1000(frames_of(tracks, f"{prefix}pops", True)),
        "accel_deg": accel_stats(tracks, f"{prefix}accel_deg"),
        "limit_violations_per_1000": violations_per_1000(tracks, f"{prefix}limit_excess_deg"),
    }


def solve_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Whether the limits were on (and learned for the rig), and the step's time."""
    steps = frames_of(tracks, "step_us")
    return {
        "limits_on": all(bool(t["limits_on"]) for t in tracks),
        "limits_learned": all(bool(t["limits_learned"]) for t in tracks),
        "step_us": {"median": float(np.median(steps)), "p99": float(np.percentile(steps, 99))},
    }


def summarize(tracks: list[dict[str, np.ndarray]], effectors: Sequence[str] = ()) -> dict[str, Any]:
    """The protocol's metrics of one method, pooled over the clips' per-frame arrays. With
    several effectors, every effector's error of every frame is pooled, and each effector's own
    statistics are added under `effector_error_by_effector_cm`."""
    pops, reference_pops = frames_of(tracks, "pops", True), frames_of(tracks, "reference_pops", True)
    errors = frames_of(tracks, "effector_error_cm")
    errors = errors.reshape(len(errors), -1)
    out: dict[str, Any] = {
        "effector_error_cm": stats(errors.reshape(-1)),
        "mpjpe_cm": float(frames_of(tracks, "mpjpe_cm").mean()),
        "mpjpe_upper_cm": float(frames_of(tracks, "mpjpe_upper_cm").mean()),
        **motion_summary(tracks),
        "pops_excess_per_1000": per_1000(pops & ~reference_pops),
        **solve_summary(tracks),
    }
    for key in ASKED:
        if key in tracks[0]:
            out[key] = stats(frames_of(tracks, key))
    if len(effectors) > 1:
        out["effector_error_by_effector_cm"] = {name: stats(errors[:, k]) for k, name in enumerate(effectors)}
    return out


def full_body_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Full-body extras: foot slide while the true foot is planted, root error, root flips, the
    body below the floor."""
    root = frames_of(tracks, "root_error_cm")
    return {
        **skate_summary(tracks),
        "root_error_cm": float(root.mean()),
        "root_error_max_cm": float(root.max()),
        "heading_error_deg": stats(frames_of(tracks, "heading_error_deg")),
        "below_floor_max_cm": float(frames_of(tracks, "below_floor_cm").max()),
    }


#: The body figures of the learned trackers' papers (per-frame keys of a clip's track, as the core
#: names them) under the names the report gives them, and each one's scale (jitter: 10² m/s³).
BODY_FIGURES = {
    "mpjpe_cm": ("body_mpjpe_cm", 1.0),
    "hand_pe_cm": ("body_hand_cm", 1.0),
    "upper_pe_cm": ("body_upper_cm", 1.0),
    "lower_pe_cm": ("body_lower_cm", 1.0),
    "root_pe_cm": ("body_root_cm", 1.0),
    "mpjve_cm_s": ("body_velocity_cm_s", 1.0),
    "jitter_1e2_m_s3": ("body_jitter_m_s3", 0.01),
    "reference_jitter_1e2_m_s3": ("reference_body_jitter_m_s3", 0.01),
}


def body_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """The three-point protocol's figures, as AGRoL's test.py pools them: each clip's mean over
    its frames (those that have the figure: velocities from the second, jitter from the fourth),
    then the mean over clips. A clip shorter than four frames has no jitter: it is left out of
    the jitter's mean and counted under `clips_without_jitter`."""
    out: dict[str, Any] = {}
    clips = [clip_body(t) for t in tracks]
    for name in BODY_FIGURES:
        per_clip = [c[name] for c in clips if c[name] is not None]
        out[name] = float(np.mean(per_clip)) if per_clip else None
    out["clips_without_jitter"] = sum(1 for c in clips if c["jitter_1e2_m_s3"] is None)
    if out["jitter_1e2_m_s3"] is not None and out["reference_jitter_1e2_m_s3"]:
        out["jitter_ratio"] = out["jitter_1e2_m_s3"] / out["reference_jitter_1e2_m_s3"]
    return out


def clip_body(track: dict[str, np.ndarray]) -> dict[str, float | None]:
    """One clip's body figures: each the mean over the frames that have it (None for none)."""
    out: dict[str, float | None] = {}
    for name, (key, scale) in BODY_FIGURES.items():
        values = track[key][~np.isnan(track[key])]
        out[name] = scale * float(values.mean()) if values.size else None
    return out


def skate_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """How far feet slid where they should stand (mean and largest, cm), and the root flips."""
    skate = np.concatenate([t["foot_skate_cm"].reshape(-1) for t in tracks])
    planted = skate[~np.isnan(skate)]
    return {
        "foot_skate_cm": float(planted.mean()) if planted.size else 0.0,
        "foot_skate_max_cm": float(planted.max()) if planted.size else 0.0,
        "root_flips": int(sum(int(t["root_flips"].sum()) for t in tracks)),
    }


def reference_summary(tracks: list[dict[str, np.ndarray]]) -> dict[str, Any]:
    """Smoothness of the clips themselves."""
    return motion_summary(tracks, "reference_")


def frames_missed(errors: np.ndarray) -> int:
    """Frames where some effector is more than `MISS_CM` from its target (`errors`: per frame,
    one column per effector, or one effector's)."""
    over = np.asarray(errors) > MISS_CM
    return int((over if over.ndim == 1 else over.any(axis=1)).sum())


def clip_detail(path: str, frames: int, per_method: dict[str, dict[str, np.ndarray]]) -> dict[str, Any]:
    """One clip's main figures per method (`clips_detail` in the report)."""
    methods = {}
    for name, t in per_method.items():
        figures = {
            "effector_error_p95_cm": float(np.percentile(t["effector_error_cm"], 95)),
            "effector_error_max_cm": float(np.max(t["effector_error_cm"], initial=0.0)),
            "frames_missed_2cm": frames_missed(t["effector_error_cm"]),
            "mpjpe_cm": float(t["mpjpe_cm"].mean()),
            "mpjpe_upper_cm": float(t["mpjpe_upper_cm"].mean()),
            "pops_excess_per_1000": per_1000(t["pops"][1:] & ~t["reference_pops"][1:]),
        }
        if t["root_error_cm"].any():
            figures["root_error_cm"] = float(t["root_error_cm"].mean())
            figures["root_flips"] = int(t["root_flips"].sum())
            figures["three_point"] = clip_body(t)
        methods[name] = figures
    return {"file": str(path), "frames": frames, "methods": methods}


def drag_summary(tracks: list[dict[str, np.ndarray]], mask: np.ndarray) -> dict[str, Any]:
    """The drag figures of one method over its paths; `mask` marks the frames in reach."""
    errors = np.concatenate([t["effector_error_cm"].max(axis=1) for t in tracks])
    motion = motion_summary(tracks)
    figures = {
        "effector_error_cm": stats(errors[mask]),
        "effector_error_out_of_reach_cm": stats(errors[~mask]),
        **motion,
        **solve_summary(tracks),
    }
    if np.concatenate([t["foot_skate_cm"].reshape(-1) for t in tracks]).size:
        figures.update(skate_summary(tracks))
    if "naturalness_cm" in tracks[0]:
        figures["naturalness_cm"] = float(frames_of(tracks, "naturalness_cm").mean())
    return figures
