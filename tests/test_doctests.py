"""The examples in the package's docstrings run and print what they say (those marked
`+SKIP` need files a user has, such as a database of their own)."""

from __future__ import annotations

import doctest
import importlib

import pytest

from conftest import REPO

MODULES = sorted(
    "posefield." + p.relative_to(REPO / "python" / "posefield").with_suffix("").as_posix().replace("/", ".")
    for p in (REPO / "python" / "posefield").rglob("*.py")
    if ">>>" in p.read_text()
)


def test_there_are_docstring_examples():
    assert len(MODULES) >= 5


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name, monkeypatch):
    monkeypatch.chdir(REPO)  # examples name files relative to the repository, as the README does
    module = importlib.import_module(name.removesuffix(".__init__"))
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
