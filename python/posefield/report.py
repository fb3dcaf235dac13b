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
    "per 1,000; accel: median and 99th percentile of the largest upper-body angular acceleration "
    "(deg/frame^2)"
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
        if "foot_skate_cm" in m:
            rows.append(
                f"{'':8} foot skate {m['foot_skate_cm']:.3f} cm, root error {m['root_error_cm']:.2f} cm "
                f"(max {m['root_error_max_cm']:.2f}), root flips {m['root_flips']}, lowest joint "
                f"{m['below_floor_max_cm']:.2f} cm below the floor"
            )
    r = report["reference"]
    blank = " " * 44
    rows.append(
        f"{'truth':8} {blank} {r['rot_speed_p99_deg']:8.2f} {r['pops_per_1000']:6.2f} {'':7} "
        f"{r['accel_deg']['median']:5.2f}/{r['accel_deg']['p99']:5.1f}"
    )
    return rows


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
    rows = [
        f"dragged targets: {drag['paths']} paths, {drag['frames']:,} frames, "
        f"{100 * drag['out_of_reach_fraction']:.1f}% beyond the reach volume",
        f"{'method':8} {'in p95':>8} {'in max':>8} {'out med':>8} {'rot p99':>8} {'pops':>6} {'accel':>11} "
        f"{'step med':>9}",
    ]
    for name, m in drag["methods"].items():
        i, o, a = m["effector_error_cm"], m["effector_error_out_of_reach_cm"], m["accel_deg"]
        rows.append(
            f"{name:8} {i['p95']:8.4f} {i['max']:8.3f} {o['median']:8.3f} {m['rot_speed_p99_deg']:8.2f} "
            f"{m['pops_per_1000']:6.2f} {a['median']:5.2f}/{a['p99']:5.1f} {m['step_us']['median']:7.2f}µs"
        )
    rows.append(f"({DRAG_COLUMNS})")
    return rows


def format_report(report: dict[str, Any]) -> str:
    """Tables of the report for people."""
    rows = []
    if "methods" in report:
        rows.append(
            f"{report['clips']} clips, {report['frames']:,} frames, effectors {', '.join(report['effectors'])}"
            + (", full body" if report.get("full_body") else "")
        )
        rows += _method_rows(report) + _worst_rows(report)
        rows.append(f"({UNITS}; accel: median/p99 of the largest upper-body acceleration, deg/frame^2)")
    if "drag" in report:
        rows += _drag_rows(report["drag"])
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
        ("acceleration median (deg/frame²)", [m[k]["accel_deg"]["median"] for k in methods], False),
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
    truth = report["reference"]
    for ax, value in ((axes.flat[4], truth["rot_speed_p99_deg"]), (axes.flat[5], truth["accel_deg"]["median"])):
        ax.axhline(value, color="k", ls="--", lw=1, label="truth")
        ax.legend()
    effectors = ", ".join(report["effectors"])
    fig.suptitle(f"posefield eval: {report['clips']} clips, {report['frames']:,} frames, {effectors}")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
