"""Pose database files: describing them (`posefield info x.pfdb`) and plotting their reach volume."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from posefield._core import PoseDatabase
from posefield._files import atomic_output


def describe_database(path: Path, db: PoseDatabase | None = None) -> dict[str, Any]:
    """The facts `posefield info` prints about a database, as plain data."""
    db = db if db is not None else PoseDatabase.load(path)
    header = db.header
    counts = db.cell_counts
    skeleton = db.skeleton
    neutral_clip, neutral_frame = db.origins[db.neutral]
    return {
        "kind": "database",
        "file": str(path),
        "format_version": header["format_version"],
        "bytes": path.stat().st_size if path.exists() else None,
        "rig_id": skeleton.rig_id,
        "joints": len(skeleton),
        "units": skeleton.units,
        "up": skeleton.up,
        "effectors": db.effectors,
        "settings": header["settings"],
        "clips": len(header["sources"]),
        "frames": header["frames"],
        "cells": db.num_cells,
        "poses": len(db),
        "poses_per_cell": {"min": int(counts.min()), "median": float(np.median(counts)), "max": int(counts.max())},
        "neutral": {"pose": db.neutral, "clip": header["sources"][neutral_clip]["path"], "frame": int(neutral_frame)},
        "memory_bytes": db.memory_bytes,
    }


def format_database(d: dict[str, Any]) -> str:
    """Human-readable lines for one database."""
    s = d["settings"]
    ppc = d["poses_per_cell"]
    n = d["neutral"]
    return "\n".join(
        [
            d["file"],
            f"  pose database, format {d['format_version']}, {d['bytes']:,} bytes",
            f"  rig      {d['rig_id']}: {d['joints']} joints, units {d['units']}, up {d['up']}",
            f"  effectors {', '.join(d['effectors'])}",
            f"  library  {d['clips']} clips, {d['frames']:,} frames",
            f"  cells    {d['cells']} of {s['cell_size_cm']:g} cm; poses {d['poses']} "
            f"(per cell min {ppc['min']}, median {ppc['median']:g}, max {ppc['max']})",
            f"  built    k<={s['poses_per_cell']} poses per cell, stride {s['stride']}, seed {s['seed']}, "
            f"<= {s['samples_per_cell']} samples per cell",
            f"  neutral  pose {n['pose']} from {n['clip']} frame {n['frame']}",
        ]
    )


def plot_coverage(db: PoseDatabase, path: str | Path) -> None:
    """Draws the reach volume: cells seen from the front, the side and above (colour: stored
    poses along the line of sight), and the distribution of poses per cell."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = db.cell_keys
    counts = db.cell_counts
    size = db.cell_size_cm
    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    # The character frame: x the character's left, y up, z forward. Seen from the front, its
    # left is on the viewer's right; from its right side, forward is to the viewer's right.
    views = [((0, 1), "front (x: its left, y: up)"), ((2, 1), "right side (z: forward, y: up)"), ((0, 2), "top (x, z)")]
    labels = {0: "x, the character's left", 1: "y, up", 2: "z, forward"}
    for ax, ((a, b), title) in zip(axes.flat[:3], views, strict=True):
        lo = keys[:, [a, b]].min(axis=0)
        span = keys[:, [a, b]].max(axis=0) - lo + 1
        image = np.zeros((span[1], span[0]))
        for key, count in zip(keys, counts, strict=True):
            i, j = key[b] - lo[1], key[a] - lo[0]
            image[i, j] += count
        extent = [lo[0] * size, (lo[0] + span[0]) * size, lo[1] * size, (lo[1] + span[1]) * size]
        shown = ax.imshow(np.ma.masked_equal(image, 0), origin="lower", extent=extent, cmap="viridis")
        ax.set_title(f"cells, {title}")
        ax.set_xlabel(f"{labels[a]} (cm)")
        ax.set_ylabel(f"{labels[b]} (cm)")
        fig.colorbar(shown, ax=ax, label="poses along the line of sight")
    hist = axes.flat[3]
    hist.hist(counts, bins=np.arange(0.5, counts.max() + 1.5))
    hist.set_xlabel("poses per cell")
    hist.set_ylabel("cells")
    hist.set_title(f"{db.num_cells} cells, {len(db)} poses, effector {db.effectors[0]}")
    fig.suptitle("pose database reach volume")
    fig.tight_layout()
    with atomic_output(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)
