"""Each setting is defined once, in the core: the CLI, the stubs and the docs are derived from it."""

from __future__ import annotations

import ast

import pytest

import posefield
from conftest import DATA, REPO, run_cli
from posefield._core import build_settings_info, solver_settings_info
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
