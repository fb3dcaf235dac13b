"""Are two installs of posefield the same where they should be? Builds the same databases and
runs the same evaluations with each `posefield` command, then compares the files byte for byte
(the evaluations' step times and the machine-dependent fields aside). For a refactoring that must
change no figure: install the commit before into another venv and pass its command.

    python benchmarks/identity.py OLD_VENV/bin/posefield .venv/bin/posefield [--keep DIR]

Databases: one hand (the default build), and the head and both hands (`--index-hz 0` where the
newer build would add a motion index; `--new-build-args` passes it). Evaluations on the
validation clips: apf, dls and nearest with the root given; both hands in full body; the
three-point protocol; orientation and look-at; eight dragged paths.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import tempfile
from pathlib import Path

from splits import training_clips, validation_clips

#: Keys whose values are the machine's, not the method's.
VOLATILE = {"step_us", "seconds", "database", "clip_files", "database_sources_evaluated"}


def builds(library: list[str]) -> dict[str, list[str]]:
    """Database file -> `posefield build` arguments."""
    return {
        "one.pfdb": [*library],
        "three.pfdb": [*library, "--effector", "head", "--effector", "right_hand", "--effector", "left_hand"],
    }


def evals(clips: list[str]) -> dict[str, list[str]]:
    """Report file -> `posefield eval` arguments."""
    return {
        "given.json": ["one.pfdb", *clips, "--methods", "apf,dls,nearest"],
        "aimed.json": ["three.pfdb", *clips, "--effectors", "right_hand,head", "--orientation", "--look-at"],
        "three_point.json": ["three.pfdb", *clips, "--protocol", "three-point", "--methods", "apf"],
        "drag.json": ["one.pfdb", "--drag", "8", "--methods", "apf,dls"],
    }


def run(posefield: str, out: Path, library: list[str], clips: list[str], extra: list[str]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for name, args in builds(library).items():
        subprocess.run([posefield, "build", *args, *extra, "-o", name], cwd=out, check=True, capture_output=True)
    for name, args in evals(clips).items():
        cmd = [posefield, "eval", *args, "--quiet", "--json", name]
        subprocess.run(cmd, cwd=out, check=True, capture_output=True)
        (out / name).write_text(json.dumps(stable(json.loads((out / name).read_text())), indent=1))


def stable(value):
    """`value` without the volatile keys, at any depth."""
    if isinstance(value, dict):
        return {k: stable(v) for k, v in value.items() if k not in VOLATILE}
    if isinstance(value, list):
        return [stable(v) for v in value]
    return value


def database_difference(old: Path, new: Path) -> str:
    """What differs between two databases read back (by the newer reader): the header's changed
    keys and settings, and whether every stored pose and cell is the same."""
    import numpy as np

    from posefield import PoseDatabase

    a, b = PoseDatabase.load(old), PoseDatabase.load(new)
    tables = ("effector_positions", "model_positions", "cell_keys", "cell_counts", "origins")
    same = len(a) == len(b) and all(np.array_equal(getattr(a, t), getattr(b, t)) for t in tables)
    same = same and all(np.array_equal(a.pose(i).rotations, b.pose(i).rotations) for i in range(len(a)))
    sa, sb = a.header["settings"], b.header["settings"]
    settings = {k: (sa.get(k), sb.get(k)) for k in sorted(set(sa) | set(sb)) if sa.get(k) != sb.get(k)}
    keys = sorted((set(a.header) | set(b.header)) - {"settings"})
    others = [k for k in keys if a.header.get(k) != b.header.get(k)]
    poses = "every pose and cell the same" if same else "POSES OR CELLS DIFFER"
    return f"{poses}; header settings differing {settings}, other header keys differing {others}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", help="the older install's posefield command")
    parser.add_argument("new", help="the newer install's posefield command")
    parser.add_argument("--new-build-args", default="--index-hz 0", help="extra build arguments for the newer")
    parser.add_argument("--keep", type=Path, help="keep both outputs under this folder")
    args = parser.parse_args()
    library = [str(p) for p in training_clips()[::12]]
    clips = [str(p) for p in validation_clips()[::4]]
    with tempfile.TemporaryDirectory() as scratch:
        root = args.keep or Path(scratch)
        run(args.old, root / "old", library, clips, [])
        run(args.new, root / "new", library, clips, args.new_build_args.split())
        names = [*builds(library), *evals(clips)]
        same = [n for n in names if (root / "old" / n).read_bytes() == (root / "new" / n).read_bytes()]
        for n in names:
            verdict = "identical" if n in same else "DIFFERENT"
            if n.endswith(".pfdb") and n not in same:
                verdict += f" bytes: {database_difference(root / 'old' / n, root / 'new' / n)}"
            print(f"{n:18} {verdict}")
        print(f"{len(same)} of {len(names)} files identical")


if __name__ == "__main__":
    main()
