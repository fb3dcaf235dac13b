"""The BVH writer end to end: files posefield writes, imported by Blender's own BVH importer (and read by
bvhio), put every joint where posefield's forward kinematics does, at every frame.

Needs `blender` on PATH (Debian: `apt-get install -y blender`, 3.4). Without it the test skips, unless
POSEFIELD_REQUIRE_BLENDER=1, where it fails. Blender runs once, headless, on every written file
(tests/blender_import.py); see ../shared/docs/real-clients.md for the import options and axis mapping.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import bvhio
import numpy as np
import pytest

import posefield
from conftest import CMU, DATA, LIBRARY, blender_or_skip, library_clips, run_cli, training_clips
from posefield.build import build_database
from posefield.reach import reach, shape_path

SCRIPT = Path(__file__).with_name("blender_import.py")
#: Largest allowed distance between Blender's and posefield's joint positions, in the rig's units.
TOLERANCE = 1e-3


def _reach(sources: list[Path], out: Path) -> None:
    db = build_database(sources, None, progress=False)["database"]
    solver = posefield.Solver(db)
    motion, summary = reach(solver, shape_path(solver, "figure8", seconds=1.0))
    assert summary["frames"] == 30
    motion.save_bvh(out)


def _round_trip(clip: Path, out: Path) -> None:
    original = posefield.load_motion(clip)
    original.save_bvh(out)
    back = posefield.load_motion(out)
    assert back.skeleton.names == original.skeleton.names
    np.testing.assert_allclose(back.world_positions(), original.world_positions(), rtol=0, atol=TOLERANCE)


def _retarget_onto_cmu(out: Path) -> None:
    """A Bandai-Namco clip retargeted by `posefield retarget` onto the CMU library's Character
    Creator rig (100 joints, twist and share bones, fingers)."""
    clip = next(p for p in library_clips() if "wave-right-hand" in p.name)
    character = CMU / "005_02.bvh"
    result = run_cli("retarget", str(clip), "--character", str(character), "-o", str(out))
    assert result.returncode == 0, result.stderr
    written = posefield.load_motion(out)
    assert written.skeleton.names == posefield.load_motion(character).skeleton.names
    assert written.num_frames == posefield.load_motion(clip).num_frames


# name -> (needs the shared libraries, writer of the file)
CASES = {
    # A database of every 100th training clip (8 clips, both datasets): Bandai-Namco rig, cm, Y up,
    # position channels on every joint.
    "reach-library": (True, lambda out: _reach(training_clips()[::100], out)),
    # Mixamo rig in inches, YXZ rotation order, ':' in joint names.
    "reach-mixamo": (False, lambda out: _reach([DATA / "mixamo_inches.bvh"], out)),
    # A real clip (the library's first, a bow: 128 frames), written back unchanged.
    "clip-library": (True, lambda out: _round_trip(library_clips()[0], out)),
    # A Bandai-Namco clip on the Character Creator rig (cm, Y up, ZYX rotation order, 100 joints).
    "retarget-cmu": (True, _retarget_onto_cmu),
    # Z up, metres, XYZ rotation order.
    "clip-zup-metres": (False, lambda out: _round_trip(DATA / "arm_zup_m.bvh", out)),
}


@pytest.fixture(scope="module")
def imported(tmp_path_factory) -> dict[str, tuple[Path, dict]]:
    """Every case's written file and what Blender made of it, from one Blender run."""
    blender = blender_or_skip()
    folder = tmp_path_factory.mktemp("blender")
    files: dict[str, Path] = {}
    for name, (needs_library, write) in CASES.items():
        if needs_library and not (LIBRARY.exists() and CMU.exists()):
            continue
        files[name] = folder / f"{name}.bvh"
        write(files[name])
    args = [arg for name, bvh in files.items() for arg in (str(bvh), str(folder / f"{name}.json"))]
    run = subprocess.run(
        [blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(SCRIPT), "--", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, f"blender failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return {name: (bvh, json.loads((folder / f"{name}.json").read_text())) for name, bvh in files.items()}


def _bvhio_positions(path: Path, names: list[str]) -> np.ndarray:
    root = bvhio.readAsHierarchy(str(path))
    layout = root.layout()
    out = np.full((len(root.Keyframes), len(names), 3), np.nan)
    for f in range(len(out)):
        root.loadPose(f)
        for joint, _, _ in layout:
            out[f, names.index(joint.Name)] = list(joint.PositionWorld)
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_blender_puts_every_joint_where_posefield_does(name, imported):
    if name not in imported:
        pytest.skip("../shared/motion (bandai-namco, cmu-cc) not found")
    path, blender = imported[name]
    motion = posefield.load_motion(path)
    ours = motion.world_positions()
    names = motion.skeleton.names
    # Blender has a bone for every joint (End Sites are no joints here), named as in the file.
    assert sorted(blender["positions"]) == sorted(names)
    assert blender["frames"] == motion.num_frames == len(ours)
    theirs = np.array([blender["positions"][n] for n in names]).transpose(1, 0, 2)
    assert theirs.shape == ours.shape
    error = np.linalg.norm(theirs - ours, axis=-1)
    f, j = np.unravel_index(error.argmax(), error.shape)
    worst = error[f, j]
    print(
        f"{name}: Blender {blender['blender']}, {len(ours)} frames x {len(names)} joints, worst error "
        f"{worst:.2e} {motion.skeleton.units} ({names[j]}, frame {f}); extent {np.abs(ours).max():.1f}"
    )
    assert worst < TOLERANCE, f"{names[j]} at frame {f}: {worst:.2e} {motion.skeleton.units} off"
    # Not everything at the origin: the comparison means something.
    assert np.ptp(ours, axis=(0, 1)).max() > 100 * TOLERANCE

    # The same file through an independent Python reader.
    other = _bvhio_positions(path, names)
    worst_bvhio = np.linalg.norm(other - ours, axis=-1).max()
    print(f"{name}: bvhio worst error {worst_bvhio:.2e} {motion.skeleton.units}")
    assert worst_bvhio < TOLERANCE
