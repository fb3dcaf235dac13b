"""The C ABI (crates/posefield-ffi) through its three bindings, against the Python `Solver`.

A C program (bindings/c/figure8.c), the C# test (bindings/csharp, compiled with Mono's `mcs`, run
with `mono`) and the C++ test (bindings/cpp, GoogleTest) each drive one character state (a rig made
once, then a state made on it) along a figure-eight on a database built here from the shared
Bandai-Namco library, with a shared CMU take's Character Creator rig as the character, and write
every frame; the Python `Solver` replays the same targets
and must give the same bits: local rotations, world transforms, residuals and the step report, for
one effector (apf) and for three in full body with the free root. The bindings' bad-input tests
pass too, the C ones under valgrind with 0 errors and 0 bytes definitely lost.

Needs gcc, g++ and GoogleTest (libgtest-dev), Mono (mono-mcs, mono-runtime) and valgrind: without
one, its tests skip, unless POSEFIELD_REQUIRE_NATIVE=1 (CI), where they fail."""

from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import CMU, REPO, library_clips, needs_library, tool_or_skip, validation_clips
from figure8 import read_frames, replay

CHARACTER = CMU / "005_01.bvh"
INCLUDE = REPO / "crates" / "posefield-ffi" / "include"
BINDINGS = REPO / "bindings"
MODES = {
    "one": {},
    "three": {"effectors": ["right_hand", "left_hand", "head"], "full_body": True, "free_root": True},
}
# The settings the rig takes (every character of it shares them); the rest are each state's own.
RIG_SETTINGS = {"effectors", "full_body"}


def split(settings: dict) -> tuple[str, str]:
    """`settings` as the ABI takes them: the rig's JSON and the state's."""
    rig = {k: v for k, v in settings.items() if k in RIG_SETTINGS}
    own = {k: v for k, v in settings.items() if k not in RIG_SETTINGS}
    return json.dumps(rig), json.dumps(own)


VALGRIND = ["valgrind", "--error-exitcode=1", "--leak-check=full", "--errors-for-leak-kinds=definite"]

pytestmark = needs_library


def tool(name: str, packages: str) -> str:
    """`name` on PATH, or the test skips (fails under POSEFIELD_REQUIRE_NATIVE=1)."""
    return tool_or_skip(name, packages, "POSEFIELD_REQUIRE_NATIVE")


def run(command: list, timeout: float = 300, **kwargs) -> subprocess.CompletedProcess:
    result = subprocess.run([str(c) for c in command], capture_output=True, text=True, timeout=timeout, **kwargs)
    assert result.returncode == 0, f"{command[0]} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
    return result


@pytest.fixture(scope="module")
def native() -> Path:
    """The folder holding libposefield_ffi.so, built here (incremental: a no-op when current)."""
    tool("cargo", "cargo")
    run(["cargo", "build", "-q", "-p", "posefield-ffi", "--lib"], cwd=REPO, timeout=1200)
    folder = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target")) / "debug"
    assert (folder / "libposefield_ffi.so").exists()
    return folder


@pytest.fixture(scope="module")
def databases(tmp_path_factory) -> dict[str, Path]:
    """A database per mode from every other training clip of dataset-2 (right hand; both hands
    and the head)."""
    held_out = set(validation_clips())
    clips = [p for p in library_clips() if p.parent.name == "dataset-2" and p not in held_out][::2]
    assert clips, "no dataset-2 clip in the shared library"
    assert CHARACTER.exists(), f"{CHARACTER} is missing"
    out = tmp_path_factory.mktemp("ffi")
    paths = {}
    for mode, settings in MODES.items():
        paths[mode] = out / f"{mode}.pfdb"
        effectors = settings.get("effectors", ["right_hand"])
        posefield.build_database(clips, paths[mode], effectors=effectors, progress=False)
    return paths


@pytest.fixture(scope="module")
def programs(native, tmp_path_factory) -> dict[str, Path]:
    """The C programs, compiled against the checked-in header and the library."""
    gcc = tool("gcc", "gcc")
    out = tmp_path_factory.mktemp("c")
    flags = ["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror", "-pthread", f"-I{INCLUDE}"]
    link = [f"-L{native}", "-lposefield_ffi", "-lm", f"-Wl,-rpath,{native}"]
    built = {}
    for name in ("figure8", "test_bad_input", "test_threads"):
        built[name] = out / name
        run([gcc, *flags, BINDINGS / "c" / f"{name}.c", "-o", built[name], *link])
    return built


@pytest.fixture(scope="module")
def csharp(native, tmp_path_factory) -> list[str]:
    """The C# binding and its test program, compiled with Mono's mcs; the command that runs it."""
    mcs, mono = tool("mcs", "mono-mcs"), tool("mono", "mono-runtime")
    exe = tmp_path_factory.mktemp("csharp") / "PosefieldTests.exe"
    sources = [p for part in ("Posefield", "tests") for p in sorted((BINDINGS / "csharp" / part).glob("*.cs"))]
    run([mcs, "-warnaserror", f"-out:{exe}", *sources])
    return [mono, str(exe)]


def native_env(native: Path, **extra: str) -> dict[str, str]:
    return {**os.environ, "LD_LIBRARY_PATH": str(native), **extra}


@pytest.fixture(scope="module")
def cpp_run(native, databases, tmp_path_factory) -> tuple[Path, str]:
    """The C++ GoogleTest program, built and run once: the folder its figure-eights are in, and
    its output."""
    gxx = tool("g++", "g++")
    if not Path("/usr/include/gtest/gtest.h").exists() and os.environ.get("POSEFIELD_REQUIRE_NATIVE") != "1":
        pytest.skip("GoogleTest not installed (Debian: apt-get install -y libgtest-dev)")
    out = tmp_path_factory.mktemp("cpp")
    exe = out / "test_posefield"
    source = BINDINGS / "cpp" / "tests" / "test_posefield.cpp"
    flags = ["-std=c++17", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{INCLUDE}", f"-I{BINDINGS / 'cpp'}"]
    link = [f"-L{native}", "-lposefield_ffi", f"-Wl,-rpath,{native}", "-lgtest", "-lgtest_main", "-pthread"]
    run([gxx, *flags, source, "-o", exe, *link])
    env = native_env(
        native,
        POSEFIELD_TEST_DB_ONE=str(databases["one"]),
        POSEFIELD_TEST_DB_THREE=str(databases["three"]),
        POSEFIELD_TEST_CHARACTER=str(CHARACTER),
        POSEFIELD_TEST_OUT=str(out),
    )
    return out, run([exe], env=env).stdout


def assert_python_gives_the_same_bits(run_file: Path, db: Path, mode: str) -> None:
    frames = read_frames(run_file)
    assert len(frames["targets"]) == 90, "every frame was written"
    assert np.ptp(frames["targets"], axis=0).max() > 5, "the targets move"
    python = replay(db, str(CHARACTER), MODES[mode], frames["targets"])
    for name, values in python.items():
        theirs = frames[name]
        assert theirs.shape == values.shape, name
        differ = np.flatnonzero((theirs.view(np.uint64) != values.view(np.uint64)).any(axis=1))
        assert differ.size == 0, f"{name} differ from Python's from frame {differ[:1]} on ({run_file.name})"


@pytest.mark.parametrize("mode", MODES)
def test_the_c_program_matches_python_bit_for_bit(programs, native, databases, mode, tmp_path):
    out = tmp_path / "c.bin"
    result = run([programs["figure8"], databases[mode], CHARACTER, *split(MODES[mode]), out], env=native_env(native))
    assert "90 frames, 100 joints" in result.stdout
    assert_python_gives_the_same_bits(out, databases[mode], mode)


@pytest.mark.parametrize("mode", MODES)
def test_the_csharp_binding_matches_python_bit_for_bit(csharp, native, databases, mode, tmp_path):
    out = tmp_path / "csharp.bin"
    run([*csharp, "figure8", databases[mode], CHARACTER, *split(MODES[mode]), out], env=native_env(native))
    assert_python_gives_the_same_bits(out, databases[mode], mode)


@pytest.mark.parametrize("mode", MODES)
def test_the_cpp_wrapper_matches_python_bit_for_bit(cpp_run, databases, mode):
    folder, _ = cpp_run
    assert_python_gives_the_same_bits(folder / f"cpp_{mode}.bin", databases[mode], mode)


def test_the_cpp_wrapper_passes_its_googletest_suite(cpp_run):
    _, output = cpp_run
    passed = re.search(r"\[  PASSED  \] (\d+) tests", output)
    assert passed and int(passed.group(1)) >= 9, output
    assert "FAILED" not in output, output


def test_the_csharp_binding_turns_bad_input_and_use_after_dispose_into_exceptions(csharp, native, databases):
    result = run([*csharp, "bad-input", databases["one"], CHARACTER], env=native_env(native))
    assert "bad-input: 0 failure(s)" in result.stdout, result.stdout


def valgrind_clean(command: list, native: Path) -> str:
    """Runs `command` under valgrind; asserts 0 errors and 0 bytes definitely lost."""
    valgrind = tool("valgrind", "valgrind")
    result = run([valgrind, *VALGRIND[1:], *command], env=native_env(native), timeout=600)
    assert "ERROR SUMMARY: 0 errors" in result.stderr, result.stderr[-3000:]
    lost = re.search(r"definitely lost: ([\d,]+) bytes", result.stderr)
    assert lost is None or lost.group(1) == "0", result.stderr[-3000:]
    assert lost or "no leaks are possible" in result.stderr, result.stderr[-3000:]
    return result.stdout


def test_the_c_bad_input_tests_pass_under_valgrind(programs, native, databases):
    out = valgrind_clean([programs["test_bad_input"], databases["one"], CHARACTER], native)
    assert "0 failure(s)" in out, out


def test_c_solvers_on_many_threads_at_once_pass_under_valgrind(programs, native, databases):
    out = valgrind_clean([programs["test_threads"], databases["one"]], native)
    assert "4 threads x 40 frames, 0 failure(s)" in out, out


def test_the_c_figure_eight_runs_clean_under_valgrind(programs, native, databases, tmp_path):
    settings = split(MODES["three"])
    out = valgrind_clean([programs["figure8"], databases["three"], CHARACTER, *settings, tmp_path / "v.bin", 5], native)
    assert "5 frames, 100 joints, 3 effector(s)" in out, out
