"""A `posefield eval` report for people: tables (with the worst clips named) and a plot.

>>> from posefield.report import format_report
>>> print(format_report(report))  # doctest: +SKIP
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from posefield.evaluate import WORST

UNITS = "errors, MPJPE and root error in cm; rotation speed in degrees per frame; pops per 1,000 frames"
DRAG_COLUMNS = (
    "in p95/in max: effector error where the target lies within the reach the library shows (cm); "
    "out med: median error where it lies beyond it (how close the body gets); rot p99: 99th percentile "
    "of the largest joint rotation per frame (deg); pops: frames turning a joint faster than 600 deg/s, "
    "per 1,000; limits: frames with a body joint outside the learned joint limits, per 1,000; accel: "
    "median and 99th percentile of the largest upper-body angular acceleration "
    "(deg/frame^2); natural: mean distance of the upper body's joints (root space) to the nearest real "
    "reference pose (cm), the reference's own floor on the 'real' row"
)


def _method_rows(report: dict[str, Any]) -> list[str]:
    rows = [
        f"{'method':8} {'err med':>8} {'err p95':>8} {'err max':>8} {'mpjpe':>7} {'upper':>7} "
        f"{'rot p99':>8} {'pops':>6} {'excess':>7} {'accel':>11} {'step med':>9} {'step p99':>9}"
    ]
    for name, m in report["methods"].items():
        e, a = m["effector_error_cm"], m["accel_deg"]
        rows.append(
            f"{name:8} {e['median']:8.4f} {e['p95']:8.4f} {e['max']:8.3f} {m['mpjpe_cm']:7.3f} "
            f"{m['mpjpe_upper_cm']:7.3f} {m['rot_speed_p99_deg']:8.2f} {m['pops_per_1000']:6.2f} "
            f"{m['pops_excess_per_1000']:7.2f} {a['median']:5.2f}/{a['p99']:5.1f} "
            f"{m['step_us']['median']:7.2f}µs {m['step_us']['p99']:7.2f}µs"
        )
        rows.append(f"{'':8} " + _aims_text(m))
        if "foot_skate_cm" in m:
            rows.append(
                f"{'':8} foot skate {m['foot_skate_cm']:.3f} cm, root error {m['root_error_cm']:.2f} cm "
                f"(max {m['root_error_max_cm']:.2f}), root flips {m['root_flips']}, lowest joint "
                f"{m['below_floor_max_cm']:.2f} cm below the floor"
            )
        if report.get("free_root") and "heading_error_deg" in m:
            h = m["heading_error_deg"]
            rows.append(
                f"{'':8} heading error {h['median']:.2f} median, {h['p95']:.2f} p95, {h['max']:.2f} max (degrees)"
            )
        if "three_point" in m:
            rows.append(f"{'':8} " + _body_text(m["three_point"]))
    r = report["reference"]
    blank = " " * 44
    rows.append(
        f"{'truth':8} {blank} {r['rot_speed_p99_deg']:8.2f} {r['pops_per_1000']:6.2f} {'':7} "
        f"{r['accel_deg']['median']:5.2f}/{r['accel_deg']['p99']:5.1f}"
    )
    return rows


def _body_text(b: dict[str, Any]) -> str:
    """The learned trackers' figures of the body in the world, as their papers give them."""

    def cm(v) -> str:
        return "-" if v is None else f"{v:.2f}"

    jitter = "no jitter (every clip shorter than 4 frames)"
    if b["jitter_1e2_m_s3"] is not None:
        jitter = f"jitter {b['jitter_1e2_m_s3']:.2f} (real {b['reference_jitter_1e2_m_s3']:.2f}, 10^2 m/s^3)"
    return (
        f"body in the world: MPJPE {cm(b['mpjpe_cm'])}, H-PE {cm(b['hand_pe_cm'])}, U-PE {cm(b['upper_pe_cm'])}, "
        f"L-PE {cm(b['lower_pe_cm'])}, root {cm(b['root_pe_cm'])} cm; MPJVE {cm(b['mpjve_cm_s'])} cm/s; {jitter}"
    )


def _aims_text(m: dict[str, Any]) -> str:
    """The limits' figure, and the orientation and gaze errors of a run that asked for them."""
    parts = [f"outside the joint limits {m['limit_violations_per_1000']:.2f} per 1,000 frames"]
    if not m.get("limits_on", True):
        why = "asked for (--no-limits)" if m.get("limits_learned") else "the library holds no clip of this rig"
        parts[0] += f" (limits off: {why})"
    for key, what in (("orientation_error_deg", "orientation error"), ("look_at_error_deg", "gaze error")):
        if key in m:
            v = m[key]
            parts.append(f"{what} {v['median']:.3f} median, {v['p95']:.3f} p95, {v['max']:.2f} max (deg)")
    return "; ".join(parts)


def _worst_rows(report: dict[str, Any]) -> list[str]:
    """Per method, the clips of the largest upper-body MPJPE."""
    detail = report.get("clips_detail", [])
    rows = []
    for name in report["methods"]:
        worst = sorted(detail, key=lambda d: -d["methods"][name]["mpjpe_upper_cm"])[:WORST]
        parts = [
            f"{Path(d['file']).name} ({d['methods'][name]['mpjpe_upper_cm']:.2f} cm, "
            f"p95 {d['methods'][name]['effector_error_p95_cm']:.3f})"
            for d in worst
        ]
        if parts:
            rows.append(f"worst {name}: " + ", ".join(parts))
    return rows


def _drag_rows(drag: dict[str, Any]) -> list[str]:
    natural = "reference" in drag
    rows = [
        f"dragged targets: {drag['paths']} paths, {drag['frames']:,} frames, "
        f"{100 * drag['out_of_reach_fraction']:.1f}% beyond the reach volume, root {drag.get('roots', 'standing')}",
        f"{'method':8} {'in p95':>8} {'in max':>8} {'out med':>8} {'rot p99':>8} {'pops':>6} {'accel':>11} "
        f"{'step med':>9} {'limits':>7}" + (f" {'natural':>8}" if natural else ""),
    ]
    for name, m in drag["methods"].items():
        i, o, a = m["effector_error_cm"], m["effector_error_out_of_reach_cm"], m["accel_deg"]
        rows.append(
            f"{name:8} {i['p95']:8.4f} {i['max']:8.3f} {o['median']:8.3f} {m['rot_speed_p99_deg']:8.2f} "
            f"{m['pops_per_1000']:6.2f} {a['median']:5.2f}/{a['p99']:5.1f} {m['step_us']['median']:7.2f}µs "
            f"{m['limit_violations_per_1000']:7.2f}" + (f" {m['naturalness_cm']:8.3f}" if natural else "")
        )
        if "root_flips" in m:
            rows.append(
                f"{'':8} planted feet slide {m['foot_skate_cm']:.4f} cm a frame (max {m['foot_skate_max_cm']:.4f}), "
                f"root flips {m['root_flips']}"
            )
    if natural:
        r = drag["reference"]
        rows.append(f"{'real':8} {'':70} {r['floor_cm']:8.3f}  ({r['poses']:,} reference poses against each other)")
    rows.append(f"({DRAG_COLUMNS})")
    return rows


def format_report(report: dict[str, Any]) -> str:
    """Tables of the report for people."""
    rows = []
    if "methods" in report:
        rows.append(
            f"{report['clips']} clips, {report['frames']:,} frames, effectors {', '.join(report['effectors'])}"
            + (", full body" if report.get("full_body") else "")
            + (", motion matching" if report.get("motion_matching") else "")
        )
        rows += _method_rows(report) + _worst_rows(report)
        rows.append(f"({UNITS}; accel: median/p99 of the largest upper-body acceleration, deg/frame^2)")
    if "drag" in report:
        rows += _drag_rows(report["drag"])
    return "\n".join(rows)


def plot_report(report: dict[str, Any], path: str | Path) -> None:
    """Bars comparing the methods: the protocol's accuracy, naturalness, smoothness and speed,
    and the drags' where the report has them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from posefield._files import atomic_output

    rows = ([_protocol_panels(report)] if "methods" in report else []) + (
        [_drag_panels(report["drag"])] if "drag" in report else []
    )
    if not rows:
        return
    fig, axes = plt.subplots(len(rows), 4, figsize=(15, 3.6 * len(rows)), squeeze=False)
    for ax_row, panels in zip(axes, rows, strict=True):
        for ax, panel in zip(ax_row, panels, strict=False):
            _bars(ax, *panel)
        for ax in ax_row[len(panels) :]:
            ax.axis("off")
    effectors = ", ".join(report["effectors"])
    what = f"{report['clips']} clips, {report['frames']:,} frames" if "methods" in report else "drags"
    fig.suptitle(f"posefield eval: {what}, {effectors}")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


COLOURS = {"apf": "tab:green", "dls": "tab:orange", "nearest": "tab:blue"}


def _bars(ax, title: str, values: dict[str, float], log: bool, line: float | None, line_label: str) -> None:
    names = list(values)
    ax.bar(names, list(values.values()), color=[COLOURS.get(k, "grey") for k in names])
    ax.set_title(title, fontsize=10)
    if log:
        ax.set_yscale("log")
    for i, v in enumerate(values.values()):
        ax.annotate(f"{v:.3g}", (i, v), ha="center", va="bottom", fontsize=9)
    if line is not None:
        ax.axhline(line, color="k", ls="--", lw=1, label=line_label)
        ax.legend()


def _protocol_panels(report: dict[str, Any]) -> list[tuple]:
    m, truth = report["methods"], report["reference"]
    per = lambda f: {k: f(v) for k, v in m.items()}  # noqa: E731
    return [
        ("effector error p95 (cm)", per(lambda v: v["effector_error_cm"]["p95"]), True, None, ""),
        ("upper-body MPJPE (cm)", per(lambda v: v["mpjpe_upper_cm"]), False, None, ""),
        ("pops beyond the truth's (per 1,000)", per(lambda v: v["pops_excess_per_1000"]), False, None, ""),
        (
            "acceleration median (deg/frame²)",
            per(lambda v: v["accel_deg"]["median"]),
            False,
            truth["accel_deg"]["median"],
            "truth",
        ),
    ]


def _drag_panels(drag: dict[str, Any]) -> list[tuple]:
    m = drag["methods"]
    per = lambda f: {k: f(v) for k, v in m.items()}  # noqa: E731
    panels = [
        ("drags: in-reach error p95 (cm)", per(lambda v: v["effector_error_cm"]["p95"]), True, None, ""),
        ("drags: pops (per 1,000)", per(lambda v: v["pops_per_1000"]), False, None, ""),
        ("drags: acceleration median (deg/frame²)", per(lambda v: v["accel_deg"]["median"]), False, None, ""),
    ]
    if "reference" in drag:
        floor = drag["reference"]["floor_cm"]
        panels.append(("drags: naturalness (cm)", per(lambda v: v["naturalness_cm"]), False, floor, "real poses"))
    return panels
