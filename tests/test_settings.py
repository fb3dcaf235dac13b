"""Each setting is defined once, in the core: the CLI, the stubs and the docs are derived from it."""

from __future__ import annotations

import ast
import re

import pytest

import posefield
from conftest import DATA, REPO, run_cli
from posefield._core import build_settings_info, solver_settings_info
from posefield.build import build_database
from posefield.settings import markdown


def _stub_typed_dict(name: str) -> list[str]:
    tree = ast.parse((REPO / "python" / "posefield" / "_core.pyi").read_text())
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name == name:
            return [n.target.id for n in node.body if isinstance(n, ast.AnnAssign)]
    raise AssertionError(f"{name} not in the stubs")


def test_the_stubs_list_every_build_setting():
    assert _stub_typed_dict("_BuildSettings") == [i["name"] for i in build_settings_info()]


def test_docs_settings_page_is_derived_from_the_core():
    assert (REPO / "docs" / "settings.md").read_text() == markdown()


def test_every_setting_has_a_doc_and_a_default():
    for info in build_settings_info() + solver_settings_info():
        assert info["doc"].endswith("."), info
        assert "default" in info


def test_build_flags_come_from_the_settings():
    result = run_cli("build", "--help")
    assert result.returncode == 0
    for info in build_settings_info():
        flag = "--" + info["name"].replace("_", "-").removesuffix("s" if info["name"] == "effectors" else "")
        assert flag in result.stdout, flag


def test_every_build_setting_can_be_set_from_python(tmp_path):
    motion = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    builder = posefield.Builder(motion.skeleton, history_s=[0.1, 0.2], kmeans_iterations=5)
    assert builder.settings["history_s"] == [0.1, 0.2]
    assert builder.settings["kmeans_iterations"] == 5
    # The core's default, merged in.
    default = next(i["default"] for i in build_settings_info() if i["name"] == "poses_per_cell")
    assert builder.settings["poses_per_cell"] == default


def test_unknown_build_settings_are_rejected_with_the_valid_names():
    motion = posefield.load_motion(DATA / "arm_yup_cm.bvh")
    with pytest.raises(posefield.InvalidInputError, match="unknown build setting 'poses'; settings are: effectors"):
        posefield.Builder(motion.skeleton, poses=3)


def test_build_settings_reach_the_database(tmp_path):
    out = tmp_path / "db.pfdb"
    result = run_cli(
        "build", str(DATA / "arm_yup_cm.bvh"), "-o", str(out), "--history-s", "0.1", "--kmeans-iterations", "3"
    )
    assert result.returncode == 0, result.stderr
    settings = posefield.PoseDatabase.load(out).header["settings"]
    assert settings["history_s"] == [0.1] and settings["kmeans_iterations"] == 3


def test_settings_command_lists_them_all():
    result = run_cli("settings")
    assert result.returncode == 0
    for info in build_settings_info() + solver_settings_info():
        assert f"  {info['name']} = " in result.stdout


#: A value outside each range (by the range's words). An infinity is refused on its way in: JSON,
#: which carries the settings across, cannot hold it.
_OUTSIDE = {
    "finite": float("inf"),
    "a positive number": 0.0,
    "0 or more": -0.5,
    "in (0, 1]": 1.5,
    "in [0, 1]": -0.1,
    "in [0, 10]": 11.0,
}


@pytest.fixture(scope="module")
def small_db(tmp_path_factory):
    out = tmp_path_factory.mktemp("settings") / "db.pfdb"
    build_database([DATA / "arm_yup_cm.bvh"], out, progress=False)
    return posefield.PoseDatabase.load(out)


@pytest.mark.parametrize("info", [i for i in solver_settings_info() if i["range"]], ids=lambda i: i["name"])
def test_each_ranged_solver_setting_refuses_a_value_outside_its_range(info, small_db):
    posefield.Solver(small_db, "apf", **{info["name"]: info["default"]})
    bad = _OUTSIDE[info["range"]]
    words = "a finite number" if info["range"] == "finite" else info["range"]
    with pytest.raises(posefield.InvalidInputError, match=re.escape(f"setting {info['name']} must be {words}")):
        posefield.Solver(small_db, "apf", **{info["name"]: bad})
