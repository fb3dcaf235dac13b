"""The core's modules form layers without cycles, and ARCHITECTURE.md draws them as they are
(its graph is checked against the `use` lines of the source)."""

from __future__ import annotations

import re
from collections import defaultdict

from conftest import REPO

SRC = REPO / "crates" / "posefield-core" / "src"
VIEWER = REPO / "python" / "posefield" / "viewer"


def _code(text: str) -> str:
    """The source without comments and without its test module."""
    text = text.split("#[cfg(test)]")[0]
    return "\n".join(line.split("//")[0] for line in text.splitlines())


def core_graph() -> dict[str, set[str]]:
    """Top-level module -> the top-level modules it uses (crate::name references)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in SRC.rglob("*.rs"):
        module = path.relative_to(SRC).parts[0].removesuffix(".rs")
        if module == "lib":
            continue
        graph[module]
        for used in re.findall(r"crate::([a-z_]+)", _code(path.read_text())):
            if used != module:
                graph[module].add(used)
    return dict(graph)


def documented_graph() -> dict[str, set[str]]:
    text = (REPO / "ARCHITECTURE.md").read_text()
    block = text.split("<!-- module graph -->")[1].split("<!-- end module graph -->")[0]
    graph = {}
    for module, deps in re.findall(r"^- `(\w+)` → (.*)$", block, re.M):
        graph[module] = set() if deps.strip() == "(nothing)" else set(re.findall(r"`(\w+)`", deps))
    return graph


def cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """A cycle of the graph, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_core_has_no_import_cycle():
    assert cycle(core_graph()) is None, " -> ".join(cycle(core_graph()) or [])


def test_architecture_md_draws_the_core_as_it_is():
    assert documented_graph() == core_graph()


def test_the_runtime_never_imports_the_offline_build():
    graph = core_graph()
    for runtime in ("database", "field", "solver", "eval", "archive", "character"):
        assert "offline" not in graph.get(runtime, set()), runtime


def test_the_viewer_modules_have_no_import_cycle():
    graph = {
        p.stem: set(re.findall(r"^from posefield\.viewer\.(\w+) import", p.read_text(), re.M))
        for p in VIEWER.glob("*.py")
    }
    assert cycle(graph) is None, cycle(graph)
