"""The evaluation protocol: its JSON, its definitions, and the acceptance figures of the solver
on the validation clips (dataset-2 ids 009-010) with a database of everything else."""

from __future__ import annotations

import json

import jsonschema
import numpy as np
import pytest

import posefield
from conftest import DATA, SHARED, needs_library, run_cli, training_clips, validation_clips
from posefield.build import build_database
from posefield.evaluate import evaluate
from posefield.figures import BODY_FIGURES, body_summary, summarize

SCHEMA = SHARED / "docs" / "eval.schema.json"


@pytest.fixture(scope="module")
def training_db(tmp_path_factory):
    out = tmp_path_factory.mktemp("eval") / "train.pfdb"
    build_database(training_clips(), out, progress=False)
    return out


@pytest.fixture(scope="module")
def report(training_db):
    return evaluate(training_db, validation_clips())


@needs_library
def test_report_follows_the_schema(report):
    jsonschema.validate(report, json.loads(SCHEMA.read_text()))
    assert report["clips"] == 140 and report["effectors"] == ["right_hand"]
    assert report["frames"] == sum(m.num_frames for m in posefield.load_motions(validation_clips()))


@needs_library
def test_apf_meets_the_acceptance_figures(report):
    apf, dls, nearest = (report["methods"][m] for m in ("apf", "dls", "nearest"))
    assert apf["effector_error_cm"]["p95"] <= 0.05
    assert apf["effector_error_cm"]["max"] <= 0.5
    assert apf["mpjpe_upper_cm"] <= 0.55 * dls["mpjpe_upper_cm"]
    assert apf["mpjpe_upper_cm"] < nearest["mpjpe_upper_cm"]
    assert apf["pops_excess_per_1000"] <= 0.5


def test_summary_definitions_on_hand_made_tracks():
    # Two clips of 3 frames: frame 0 of each has no previous frame and counts for no speed.
    track = {
        "effector_error_cm": np.array([0.0, 1.0, 2.0]),
        "mpjpe_cm": np.array([1.0, 2.0, 3.0]),
        "mpjpe_upper_cm": np.array([2.0, 2.0, 2.0]),
        "rot_speed_deg": np.array([0.0, 30.0, 1.0]),
        "pops": np.array([False, True, False]),
        "reference_rot_speed_deg": np.array([0.0, 25.0, 0.0]),
        "reference_pops": np.array([False, True, False]),
        "accel_deg": np.array([0.0, 0.0, 5.0]),
        "reference_accel_deg": np.array([0.0, 0.0, 4.0]),
        "step_us": np.array([1.0, 2.0, 3.0]),
        "limit_excess_deg": np.array([0.0, 0.01, 3.0]),
        "limits_on": True,
        "limits_learned": True,
    }
    other = {**track, "pops": np.array([False, False, True]), "reference_pops": np.array([False, False, False])}
    s = summarize([track, other])
    assert s["effector_error_cm"] == {"median": 1.0, "p95": pytest.approx(2.0), "max": 2.0}
    assert s["mpjpe_cm"] == 2.0 and s["mpjpe_upper_cm"] == 2.0
    assert s["pops_per_1000"] == 500.0  # 2 of the 4 frames that have a previous one
    assert s["pops_excess_per_1000"] == 250.0  # the first pop is the truth's own
    assert s["step_us"]["median"] == 2.0
    assert s["limit_violations_per_1000"] == pytest.approx(1000 / 3)  # 0.01° is rounding, 3° is not
    assert s["limits_on"] and not summarize([track, {**other, "limits_on": False}])["limits_on"]


def test_body_figures_pool_as_agrol_does():
    """Each clip's mean over the frames that have a figure, then the mean over clips (AGRoL's
    test.py); a clip of 3 frames has no jitter, said so and left out of the jitter's mean."""
    nan = float("nan")

    def clip(frames: int, error: float, velocity: float, jitter: float) -> dict:
        per = {key: np.full(frames, error) for _, (key, _) in BODY_FIGURES.items()}
        per["body_velocity_cm_s"] = np.array([nan] + [velocity] * (frames - 1))
        jerk = np.array([nan] * 3 + [jitter] * (frames - 3)) if frames > 3 else np.full(frames, nan)
        per["body_jitter_m_s3"] = jerk
        per["reference_body_jitter_m_s3"] = jerk / 2
        return per

    # A long clip (100 frames) and a short one (3 frames) count the same, as in AGRoL.
    b = body_summary([clip(100, 2.0, 10.0, 300.0), clip(3, 4.0, 30.0, nan)])
    assert b["mpjpe_cm"] == 3.0 and b["hand_pe_cm"] == 3.0 and b["root_pe_cm"] == 3.0
    assert b["mpjve_cm_s"] == 20.0
    assert b["jitter_1e2_m_s3"] == 3.0 and b["reference_jitter_1e2_m_s3"] == 1.5  # 10² m/s³
    assert b["clips_without_jitter"] == 1 and b["jitter_ratio"] == 2.0


@needs_library
def test_cli_samples_clips_reproducibly_and_plots(training_db, tmp_path):
    out, plot = tmp_path / "eval.json", tmp_path / "eval.png"
    clips = [str(p) for p in validation_clips()]
    args = ["eval", str(training_db), *clips, "--max-clips", "6", "--seed", "3", "--methods", "apf,dls"]
    result = run_cli(*args, "--json", str(out), "--plot", str(plot))
    assert result.returncode == 0, result.stderr
    first = json.loads(out.read_text())
    assert first["clips"] == 6 and sorted(first["methods"]) == ["apf", "dls"]
    assert "apf" in result.stdout and plot.stat().st_size > 10_000
    again = run_cli(*args, "--json", str(out))
    assert json.loads(out.read_text())["clip_files"] == first["clip_files"]
    assert again.returncode == 0


@needs_library
def test_clips_of_another_rig_are_measured_on_their_own_rig(training_db, tmp_path):
    out = tmp_path / "other.json"
    result = run_cli("eval", str(training_db), str(DATA / "mixamo_inches.bvh"), "--json", str(out))
    assert result.returncode == 0, result.stderr
    report = json.loads(out.read_text())
    assert report["effectors"] == ["right_hand"] and report["clips"] == 1
    assert report["methods"]["apf"]["effector_error_cm"]["max"] < 1.0
    no_hands = tmp_path / "no_hands.bvh"
    no_hands.write_text((DATA / "arm_yup_cm.bvh").read_text().replace("RightHand", "RightPalm"))
    result = run_cli("eval", str(training_db), str(no_hands))
    assert result.returncode != 0 and "Traceback" not in result.stderr
    assert "no_hands.bvh" in result.stderr and "right_hand" in result.stderr
    result = run_cli("eval", str(training_db), str(DATA), "--methods", "apf,ik")
    assert result.returncode != 0 and "methods ['ik'] unknown" in result.stderr


@needs_library
def test_no_limits_compares_the_methods_without_the_learned_joint_limits(training_db, tmp_path):
    # Classical IK on the arm alone bends the elbow past anything in the library; with the
    # limits (the default) apf never leaves them, and dls only where they would keep the hand off
    # its target (they yield there: a body reaches).
    clips = [str(p) for p in validation_clips() if p.stem.endswith("_009")][:12]
    figures = {}
    for flag in ([], ["--no-limits"]):
        out = tmp_path / f"eval{len(flag)}.json"
        result = run_cli("eval", str(training_db), *clips, "--methods", "apf,dls", "--json", str(out), *flag)
        assert result.returncode == 0, result.stderr
        methods = json.loads(out.read_text())["methods"]
        figures[bool(flag)] = {m: methods[m]["limit_violations_per_1000"] for m in methods}
    assert figures[False]["apf"] == 0.0 and figures[True]["apf"] == 0.0
    assert 0.0 < figures[False]["dls"] < figures[True]["dls"]
