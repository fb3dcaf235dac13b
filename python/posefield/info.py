"""`posefield info`: what a BVH file (or a pose database) holds, for people and scripts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from posefield._core import Motion, load_motion


def describe_motion(path: Path, motion: Motion) -> dict[str, Any]:
    """The facts `posefield info` prints about one clip, as plain data."""
    skeleton = motion.skeleton
    height = motion.height_cm
    return {
        "kind": "motion",
        "file": str(path),
        "joints": skeleton.names,
        "roles": skeleton.roles,
        "helpers": skeleton.helpers,
        "frame_rate": round(motion.frame_rate, 6),
        "frames": motion.num_frames,
        "duration_s": round(motion.num_frames * motion.frame_time, 6),
        "height_cm": None if height is None else round(height, 2),
        "up": skeleton.up,
        "units": skeleton.units,
        "rig_id": skeleton.rig_id,
    }


def describe_file(path: Path, **overrides: Any) -> dict[str, Any]:
    """Describes a BVH file (or, for ``.pfdb``, a pose database)."""
    if path.suffix == ".pfdb":
        from posefield.database import describe_database

        return describe_database(path)
    return describe_motion(path, load_motion(path, **overrides))


def format_description(d: dict[str, Any]) -> str:
    """Human-readable lines for what `describe_file` returned."""
    if d["kind"] == "database":
        from posefield.database import format_database

        return format_database(d)
    return format_motion(d)


def format_motion(d: dict[str, Any]) -> str:
    """Human-readable lines for one clip."""
    roles = d["roles"]
    spine = ",".join(roles.get("spine", [])) or "-"
    named = " ".join(f"{k}={v}" for k, v in roles.items() if k != "spine")
    height = "unknown" if d["height_cm"] is None else f"{d['height_cm']:.1f} cm"
    lines = [
        d["file"],
        f"  joints   {len(d['joints'])}: {', '.join(d['joints'])}",
        f"  roles    spine={spine} {named}",
        f"  helpers  {', '.join(d['helpers']) or '-'}",
        f"  frames   {d['frames']} at {d['frame_rate']:.2f} fps ({d['duration_s']:.2f} s)",
        f"  height   {height}   up {d['up']}   units {d['units']}   rig {d['rig_id']}",
    ]
    return "\n".join(lines)


def mapping_of(motion: Motion) -> dict[str, Any]:
    """The mapping file a rig's detection amounts to: units, up axis, and every role's joint (the
    spine as its joints, comma-separated)."""
    roles = dict(motion.skeleton.roles)
    spine = roles.pop("spine", [])
    if spine:
        roles["spine"] = ",".join(spine)
    return {"units": motion.skeleton.units, "up": motion.skeleton.up, "roles": roles}


def write_mapping(path: Path, out: Path, **overrides: Any) -> None:
    """Writes `path`'s detected (or overridden) mapping as JSON to `out`, atomically."""
    import json

    from posefield._files import write_text

    write_text(out, json.dumps(mapping_of(load_motion(path, **overrides)), indent=1) + "\n")
