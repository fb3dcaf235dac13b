"""glTF end to end: what posefield writes is valid glTF (Khronos' validator: 0 errors, 0 warnings), Blender's
glTF importer puts every joint where posefield does, what Blender's exporter writes reads back as the same
motion, round trips through BVH keep rotations, and a file of several animations is several clips.

Needs node with tools/gltf-validator installed (`npm ci --prefix tools/gltf-validator`) and `blender` on
PATH; without them those tests skip, unless POSEFIELD_REQUIRE_GLTF_VALIDATOR=1 / POSEFIELD_REQUIRE_BLENDER=1,
where they fail. Every .glb written here is validated by the last test of this file.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import CMU, DATA, LIBRARY, REPO, blender_or_skip, glb_pack, glb_parts, library_clips, run_cli

VALIDATOR = REPO / "tools" / "gltf-validator"
BLENDER_SCRIPT = Path(__file__).with_name("blender_gltf_import.py")
#: Largest allowed distance between Blender's joints and posefield's, in centimetres.
BLENDER_TOLERANCE_CM = 0.01
#: Every .glb the tests of this file write; validated at the end.
WRITTEN: list[Path] = []


def written(path: Path) -> Path:
    WRITTEN.append(path)
    return path


def save(motion: posefield.Motion, path: Path) -> Path:
    motion.save_gltf(path)
    return written(path)


def to_gltf_axes(motion: posefield.Motion, points: np.ndarray) -> np.ndarray:
    """Rig-unit points in glTF's metres and +Y up, as the writer converts them."""
    metres = points * motion.skeleton.cm_per_unit / 100
    if motion.skeleton.up == "z":
        x, y, z = np.moveaxis(metres, -1, 0)
        return np.stack([x, z, -y], axis=-1)
    return metres


def rotation_angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (radians) between the rotations of quaternions (x, y, z, w), either sign; by atan2, which
    stays exact for tiny angles (arccos of a dot product bottoms out near 1e-7)."""
    b = b * np.sign(np.sum(a * b, axis=-1, keepdims=True) + 1e-300)
    return 4 * np.arctan2(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def conjugated_z_up(motion: posefield.Motion) -> np.ndarray:
    """The motion's local rotations in glTF's axes (a Z-up rig's turned by -90 degrees about X)."""
    q = motion.rotations
    if motion.skeleton.up != "z":
        return q
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([x, z, -y, w], axis=-1)


def test_data_round_trips_through_gltf(tmp_path):
    for clip in sorted(DATA.glob("*.bvh")):
        original = posefield.load_motion(clip)
        back = posefield.load_motion(save(original, tmp_path / f"{clip.stem}.glb"))
        assert back.skeleton.names == original.skeleton.names
        assert (back.skeleton.units, back.skeleton.up) == ("m", "y")
        expected = to_gltf_axes(original, original.world_positions())
        np.testing.assert_allclose(back.world_positions(), expected, rtol=0, atol=1e-6)
        assert rotation_angles(back.rotations, conjugated_z_up(original)).max() < 1e-6
        assert back.skeleton.roles == original.skeleton.roles


@pytest.mark.skipif(not LIBRARY.exists(), reason="../shared/motion/bandai-namco not found")
def test_real_clips_round_trip_through_gltf(tmp_path):
    """Single-precision glTF keeps clips whose root travels metres to about 1e-7 m and 1e-7 rad."""
    for clip in library_clips()[:: max(1, len(library_clips()) // 8)] + sorted(CMU.glob("*.bvh"))[:2]:
        original = posefield.load_motion(clip)
        back = posefield.load_motion(save(original, tmp_path / f"{clip.stem}.glb"))
        expected = to_gltf_axes(original, original.world_positions())
        position = np.abs(back.world_positions() - expected).max()
        rotation = rotation_angles(back.rotations, conjugated_z_up(original)).max()
        print(f"{clip.name}: {position:.1e} m, {rotation:.1e} rad, {back.frame_rate:.4f} fps")
        assert position < 1e-6 and rotation < 1e-6
        assert abs(back.frame_time - original.frame_time) < 1e-6 * original.frame_time


def _through_bvh(clip: Path, tmp_path: Path) -> float:
    first = posefield.load_motion(save(posefield.load_motion(clip), tmp_path / f"{clip.stem}.glb"))
    first.save_bvh(tmp_path / f"{clip.stem}.bvh")
    via_bvh = posefield.load_motion(tmp_path / f"{clip.stem}.bvh")
    again = posefield.load_motion(save(via_bvh, tmp_path / f"{clip.stem}-again.glb"))
    assert again.skeleton.names == first.skeleton.names and again.num_frames == first.num_frames
    return float(rotation_angles(again.rotations, first.rotations).max())


def test_gltf_to_bvh_to_gltf_keeps_rotations(tmp_path):
    clips = sorted(DATA.glob("*.bvh")) + library_clips()[:1] + sorted(CMU.glob("*.bvh"))[:1]
    worst = {clip.name: _through_bvh(clip, tmp_path) for clip in clips}
    print("glTF -> BVH -> glTF, largest rotation change (rad):", worst)
    assert max(worst.values()) < 1e-6


def _two_animations(tmp_path: Path) -> Path:
    """A file of two animations: posefield's own, and a copy of it named "again"."""
    data = posefield.load_motion(DATA / "arm_yup_cm.bvh").to_glb()
    document, binary = glb_parts(data)
    document["animations"].append({**document["animations"][0], "name": "again"})
    path = tmp_path / "lib" / "two.glb"
    path.parent.mkdir()
    path.write_bytes(glb_pack(document, binary))
    return written(path)


def test_a_file_of_several_animations_is_several_clips(tmp_path):
    path = _two_animations(tmp_path)
    clips = posefield.load_clips(path)
    assert len(clips) == 2 and all(c.num_frames == 3 for c in clips)
    np.testing.assert_array_equal(clips[0].rotations, clips[1].rotations)
    np.testing.assert_array_equal(posefield.load_motion(path).rotations, clips[0].rotations)
    assert len(posefield.load_clips(DATA / "arm_yup_cm.bvh")) == 1
    labels = [label for label, _ in posefield._core.find_clips([path.parent])]
    assert labels == ["lib/two.glb#0", "lib/two.glb#1"]
    report = posefield.build_database([path.parent], None, progress=False)
    assert report["clips"] == 2 and report["frames"] == 6
    sources = [s["path"] for s in report["database"].header["sources"]]
    assert sources == labels
    hashes = {s["blake3"] for s in report["database"].header["sources"]}
    assert len(hashes) == 2, "each clip of one file hashes differently"


def test_evaluation_reads_each_animation_of_a_file(tmp_path):
    """Regression: the evaluation read a file's first animation once per animation, and found only
    that one among the database's sources."""
    path = _two_animations(tmp_path)
    database = tmp_path / "two.pfdb"
    posefield.build_database([path.parent], database, progress=False)
    report = posefield.evaluate(database, [path.parent], methods=["dls"])
    assert report["clip_files"] == [f"{path}#0", f"{path}#1"]
    assert report["database_sources_evaluated"] == report["clip_files"]
    assert report["frames"] == 6


def test_save_dispatches_on_the_extension(tmp_path):
    motion = posefield.load_motion(DATA / "arm_zup_m.bvh")
    motion.save(written(tmp_path / "clip.glb"))
    motion.save(tmp_path / "clip.bvh")
    assert (tmp_path / "clip.glb").read_bytes() == motion.to_glb()
    assert (tmp_path / "clip.bvh").read_text() == motion.to_bvh()
    with pytest.raises(posefield.InvalidInputError, match=r"\.bvh, \.glb"):
        motion.save(tmp_path / "clip.fbx")


def test_info_reads_gltf(tmp_path):
    path = save(posefield.load_motion(DATA / "mixamo_inches.bvh"), tmp_path / "mixamo.glb")
    result = run_cli("info", str(path), "--json")
    assert result.returncode == 0, result.stderr
    [info] = json.loads(result.stdout)
    assert (info["units"], info["up"], info["frames"]) == ("m", "y", 1)
    assert info["roles"]["right_hand"] == "mixamorig:RightHand"


@pytest.mark.skipif(not LIBRARY.exists() or not CMU.exists(), reason="../shared motion not found")
def test_retarget_onto_a_gltf_character_writes_gltf(tmp_path):
    """The character may be a glTF skin and the output a .glb: the Character Creator rig read
    from glTF takes the Bandai-Namco clip as it does from BVH."""
    clip = next(p for p in library_clips() if "wave-right-hand" in p.name)
    character = save(posefield.load_motion(CMU / "005_02.bvh").slice(0, 1), tmp_path / "cc.glb")
    out = written(tmp_path / "wave_on_cc.glb")
    result = run_cli("retarget", str(clip), "--character", str(character), "-o", str(out))
    assert result.returncode == 0, result.stderr
    via_gltf = posefield.load_motion(out)
    via_bvh = posefield.retarget(posefield.load_motion(clip), CMU / "005_02.bvh")
    assert via_gltf.num_frames == via_bvh.num_frames and len(via_gltf.skeleton.names) == 100
    cm = via_bvh.skeleton.cm_per_unit
    gap = np.abs(via_gltf.world_positions() * 100 - to_gltf_axes(via_bvh, via_bvh.world_positions()) * 100)
    assert gap.max() < 0.01, f"{gap.max()} cm ({cm} cm per unit)"


# --- Blender ---------------------------------------------------------------------------------------


def _blender_cases() -> dict[str, tuple[Path, int]]:
    """name -> (a real clip, check every n-th frame)."""
    cases: dict[str, tuple[Path, int]] = {}
    cmu = sorted(CMU.glob("*.bvh"))
    if os.environ.get("POSEFIELD_REQUIRE_SHARED") == "1" and not cmu:
        pytest.fail(f"POSEFIELD_REQUIRE_SHARED=1 but {CMU} holds no clip")
    if LIBRARY.exists():
        cases["bandai-namco"] = (library_clips()[0], 1)
    if cmu:
        cases["cmu-cc"] = (cmu[0], 4)
    if not cases:
        pytest.skip("../shared/motion not found")
    return cases


@pytest.fixture(scope="module")
def blender_runs(tmp_path_factory) -> dict[str, tuple[posefield.Motion, dict, Path]]:
    """Each case's clip, what Blender's importer made of posefield's .glb, and Blender's own export."""
    blender = blender_or_skip("blender python3-numpy")
    folder = tmp_path_factory.mktemp("blender-gltf")
    args, motions = [], {}
    for name, (clip, stride) in _blender_cases().items():
        # Retimed to a whole number of frames per second (CMU's 0.016667 s is 59.9988 fps): Blender's
        # scene rate is a whole number, and its exporter samples whole frames.
        m = posefield.load_motion(clip)
        rate = round(m.frame_rate)
        motions[name] = posefield.Motion(m.skeleton, m.rotations, m.translations, frame_time=1 / rate)
        glb = save(motions[name], folder / f"{name}.glb")
        args += [str(glb), repr(motions[name].frame_rate), str(stride), str(folder / f"{name}.json")]
        args.append(str(folder / f"{name}-blender.glb"))
    command = [blender, "-b", "--factory-startup", "--python-exit-code", "1", "--python", str(BLENDER_SCRIPT)]
    run = subprocess.run([*command, "--", *args], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"blender failed ({run.returncode}):\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return {
        name: (m, json.loads((folder / f"{name}.json").read_text()), folder / f"{name}-blender.glb")
        for name, m in motions.items()
    }


@pytest.mark.parametrize("name", ["bandai-namco", "cmu-cc"])
def test_blender_imports_every_joint_where_posefield_has_it(name, blender_runs):
    if name not in blender_runs:
        pytest.skip(f"no {name} clip in ../shared/motion")
    motion, blender, _ = blender_runs[name]
    names = motion.skeleton.names
    assert sorted(blender["positions"]) == sorted(names)
    theirs = np.array([blender["positions"][n] for n in names]).transpose(1, 0, 2)
    ours = to_gltf_axes(motion, motion.world_positions()[blender["frames"]])
    error_cm = np.linalg.norm(theirs - ours, axis=-1) * 100
    f, j = np.unravel_index(error_cm.argmax(), error_cm.shape)
    print(
        f"{name}: Blender {blender['blender']}, {len(ours)} frames x {len(names)} joints checked, worst "
        f"{error_cm[f, j]:.2e} cm ({names[j]}, frame {blender['frames'][f]})"
    )
    assert error_cm.max() < BLENDER_TOLERANCE_CM
    assert np.ptp(ours, axis=(0, 1)).max() > 0.5, "the clip moves: the comparison means something"


@pytest.mark.parametrize("name", ["bandai-namco", "cmu-cc"])
def test_what_blender_exports_reads_back_as_the_same_motion(name, blender_runs):
    """Blender's exporter writes bones whose bind rotations are not the identity, an armature node
    and constant scale channels: posefield's reader normalises them away."""
    if name not in blender_runs:
        pytest.skip(f"no {name} clip in ../shared/motion")
    motion, _, exported = blender_runs[name]
    back = posefield.load_motion(exported)
    assert sorted(back.skeleton.names) == sorted(motion.skeleton.names)
    order = [back.skeleton.names.index(n) for n in motion.skeleton.names]
    frames = min(back.num_frames, motion.num_frames)
    assert frames >= motion.num_frames - 1, "Blender exports every frame (perhaps less the last)"
    theirs = back.world_positions()[:frames, order] * 100
    ours = to_gltf_axes(motion, motion.world_positions()[:frames]) * 100
    worst = np.linalg.norm(theirs - ours, axis=-1).max()
    print(f"{name}: Blender's export read by posefield, worst {worst:.2e} cm over {frames} frames")
    assert worst < BLENDER_TOLERANCE_CM
    assert back.skeleton.roles["root"] == motion.skeleton.roles["root"]


# --- Khronos' validator (last: it checks every file written above) ---------------------------------


def validate(paths: list[Path]) -> dict[str, dict]:
    """Khronos' validator's report on each file: errors, warnings, infos, hints and messages."""
    node = shutil.which("node")
    if node is None or not (VALIDATOR / "node_modules" / "gltf-validator").exists():
        message = "Khronos' glTF validator not installed (npm ci --prefix tools/gltf-validator)"
        if os.environ.get("POSEFIELD_REQUIRE_GLTF_VALIDATOR") == "1":
            pytest.fail(f"POSEFIELD_REQUIRE_GLTF_VALIDATOR=1 but {message}")
        pytest.skip(message)
    run = subprocess.run(
        [node, str(VALIDATOR / "validate.mjs"), *map(str, paths)], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def test_the_validator_reports_no_error_and_no_warning_on_any_written_file(tmp_path):
    motion = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    save(motion.slice(0, 0), tmp_path / "rig-only.glb")
    save(motion.slice(0, 1), tmp_path / "one-frame.glb")
    files = [p for p in dict.fromkeys(WRITTEN) if p.exists()]
    reports = validate(files)
    for path, report in reports.items():
        print(f"{Path(path).name}: {report['errors']} errors, {report['warnings']} warnings, {report['infos']} infos")
    bad = {p: r["messages"] for p, r in reports.items() if r["errors"] or r["warnings"]}
    assert not bad, bad
    assert len(reports) == len(files) >= 3
