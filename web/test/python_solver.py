"""The Python side of the package's tests (web/test/*.test.mjs): the shared Bandai-Namco
databases they load, and the Python `Solver` replaying a figure-eight the WebAssembly module
stepped, array by array.

    python web/test/python_solver.py databases OUT_DIR
    python web/test/python_solver.py replay FRAMES DATABASE CHARACTER SETTINGS_JSON
    python web/test/python_solver.py glb CLIP OUT
    python web/test/python_solver.py math INPUTS OUT
    python web/test/python_solver.py aims DATABASE STEPS_JSON

`databases` builds one.pfdb (the right hand) and three.pfdb (both hands and the head) from every
other training clip of dataset-2, as tests/test_ffi.py does, and prints their paths as JSON.
`replay` reads a run in bindings/c/figure8.c's layout ("PFF8"), steps the Python `Solver` on the
same targets and prints, per array, whether every bit is the same and the largest difference.
`glb` writes a clip as binary glTF (a skinned body). `math` evaluates the transcendental functions
the core calls with this platform's libm (glibc, as the native build does) on the inputs
(little-endian doubles: function number, x, y, ...) and writes the results. `aims` steps a
Solver on the database's own character through steps given as JSON (each a target and, where
given, an orientation, a look-at point and a root) and prints its rotations and last report."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

import posefield

REPO = Path(__file__).resolve().parents[2]
LIBRARY = REPO.parent / "shared" / "motion" / "bandai-namco"
EFFECTORS = {"one": ["right_hand"], "three": ["right_hand", "left_hand", "head"]}


def training_clips() -> list[Path]:
    """dataset-2's clips but the validation split (ids 009 and 010), every other one."""
    clips = sorted((LIBRARY / "dataset-2").glob("*.bvh"))
    return [p for p in clips if p.stem[-3:] not in ("009", "010")][::2]


def build(out: Path) -> dict[str, str]:
    clips = training_clips()
    if not clips:
        raise SystemExit(f"no clip in {LIBRARY / 'dataset-2'}")
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for mode, effectors in EFFECTORS.items():
        path = out / f"{mode}.pfdb"
        posefield.build_database(clips, path, effectors=effectors, progress=False)
        paths[mode] = str(path)
    return paths


def compare(frames_file: Path, db: Path, character: str, settings: dict) -> dict:
    sys.path.insert(0, str(REPO / "tests"))
    from figure8 import read_frames, replay

    theirs = read_frames(frames_file)
    ours = replay(db, character, settings, theirs["targets"])
    joints = theirs["transforms"].shape[1] // 7
    out: dict = {"frames": len(theirs["targets"]), "joints": joints}
    for name, values in ours.items():
        given = theirs[name]
        differ = np.flatnonzero((given.view(np.uint64) != values.view(np.uint64)).any(axis=1))
        out[name] = {
            "bit_equal": bool(differ.size == 0),
            "first_frame_differing": int(differ[0]) if differ.size else None,
            "max_abs_diff": float(np.abs(given - values).max()) if given.size else 0.0,
        }
    at = (slice(None), slice(None), slice(0, 3))
    positions = theirs["transforms"].reshape(-1, joints, 7)[at] - ours["transforms"].reshape(-1, joints, 7)[at]
    out["max_position_diff_cm"] = float(np.abs(positions).max() * cm_per_unit(character))
    return out


#: posefield_wasm_math's functions, in its numbering (crates/posefield-wasm/src/lib.rs).
MATH = [
    lambda x, y: math.sin(x),
    lambda x, y: math.cos(x),
    lambda x, y: math.tan(x),
    lambda x, y: math.asin(x),
    lambda x, y: math.acos(x),
    lambda x, y: math.atan(x),
    math.atan2,
    lambda x, y: math.exp(x),
    lambda x, y: math.log(x),
    math.pow,
    math.hypot,
]


def evaluate(inputs: Path, out: Path) -> None:
    triples = np.frombuffer(inputs.read_bytes(), "<f8").reshape(-1, 3)
    results = np.array([MATH[int(f)](x, y) for f, x, y in triples], dtype="<f8")
    out.write_bytes(results.tobytes())


def cm_per_unit(character: str) -> float:
    return float(posefield.load_motion(character).skeleton.cm_per_unit)


def aims(db: Path, steps: list[dict]) -> dict:
    solver = posefield.Solver(posefield.PoseDatabase.load(db), "apf")
    for step in steps:
        aims = {"orientation": step.get("orientation"), "look_at": step.get("look_at"), "root": step.get("root")}
        solver.step(step["target"], **aims)
    s = solver.last_step
    return {
        "rotations": solver.pose.rotations.ravel().tolist(),
        "report": [s.residual_cm, s.orientation_error_deg, s.look_at_error_deg],
    }


def main(argv: list[str]) -> int:
    if argv[:1] == ["databases"] and len(argv) == 2:
        print(json.dumps(build(Path(argv[1]))))
        return 0
    if argv[:1] == ["replay"] and len(argv) == 5:
        print(json.dumps(compare(Path(argv[1]), Path(argv[2]), argv[3], json.loads(argv[4]))))
        return 0
    if argv[:1] == ["glb"] and len(argv) == 3:
        posefield.load_motion(argv[1]).save_gltf(argv[2])
        print(json.dumps({"glb": argv[2]}))
        return 0
    if argv[:1] == ["aims"] and len(argv) == 3:
        print(json.dumps(aims(Path(argv[1]), json.loads(argv[2]))))
        return 0
    if argv[:1] == ["math"] and len(argv) == 3:
        evaluate(Path(argv[1]), Path(argv[2]))
        print(json.dumps({"results": argv[2]}))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
