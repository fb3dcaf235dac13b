"""The core's modules form layers without cycles, and ARCHITECTURE.md draws them as they are
(its graph is checked against the `use` lines of the source)."""

from __future__ import annotations

import re
from collections import defaultdict

from conftest import REPO

SRC = REPO / "crates" / "posefield-core" / "src"
VIEWER = REPO / "python" / "posefield" / "viewer"
ADDON = REPO / "python" / "posefield" / "blender"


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


def documented_graph(name: str = "module graph") -> dict[str, set[str]]:
    text = (REPO / "ARCHITECTURE.md").read_text()
    block = text.split(f"<!-- {name} -->")[1].split(f"<!-- end {name} -->")[0]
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


PACKAGE = REPO / "python" / "posefield"


def package_graph() -> dict[str, set[str]]:
    """The package's top-level module -> the top-level modules (or subpackages) it imports, lazy
    imports inside functions included (`import posefield` counts as `__init__`)."""
    graph = {}
    for path in PACKAGE.glob("*.py"):
        text = path.read_text()
        used = set(re.findall(r"^\s*from posefield\.(\w+)", text, re.M))
        used |= set(re.findall(r"^\s*import posefield\.(\w+)", text, re.M))
        for names in re.findall(r"^\s*from posefield import (.+)$", text, re.M):
            used |= {n.strip().split(" as ")[0] for n in names.strip("()").split(",")}
        if re.search(r"^\s*import posefield\s*$", text, re.M):
            used.add("__init__")
        graph[path.stem] = used - {path.stem, "_core"}
    return graph


def test_the_package_has_no_import_cycle():
    graph = package_graph()
    # The measure sees the imports that made the old cycles (lazy ones included).
    assert "distributed" in graph["build"] and "drag" in graph["evaluate"]
    assert cycle(graph) is None, " -> ".join(cycle(graph) or [])


def viewer_graph() -> dict[str, set[str]]:
    """The viewer's module -> the viewer modules it imports."""
    return {
        p.stem: set(re.findall(r"^\s*from posefield\.viewer\.(\w+) import", p.read_text(), re.M))
        for p in VIEWER.glob("*.py")
    }


def test_the_viewer_modules_have_no_import_cycle():
    graph = viewer_graph()
    assert cycle(graph) is None, cycle(graph)


#: The viewer's modules that know nothing of viser (tests drive them directly), and its bottom
#: layer: the validation of a browser's values and the paced loop, which use no other viewer module.
VISER_FREE = {"inputs", "paced_loop", "session", "replay", "crowd", "scene"}
VIEWER_BOTTOM = {"inputs", "paced_loop"}


def test_the_viewers_low_layers_stand_alone():
    graph = viewer_graph()
    assert set(graph) >= VISER_FREE | VIEWER_BOTTOM, "the measure reads them"
    for module in VIEWER_BOTTOM:
        assert graph[module] == set(), module
    for module in VISER_FREE:
        assert not re.search(r"^\s*(import|from) viser\b", (VIEWER / f"{module}.py").read_text(), re.M), module
    # The quaternion arithmetic is the package's bottom layer: it imports nothing of posefield.
    assert package_graph()["quaternions"] == set()


def addon_graph() -> dict[str, set[str]]:
    """The Blender add-on's module -> the add-on modules it imports (relative imports, lazy ones
    inside functions included)."""
    graph = {}
    for path in ADDON.glob("*.py"):
        text = path.read_text()
        used = set(re.findall(r"^\s*from \.(\w+) import", text, re.M))
        for names in re.findall(r"^\s*from \. import (.+)$", text, re.M):
            used |= {n.strip() for n in names.split(",")}
        graph[path.stem] = used
    return graph


def test_architecture_md_draws_the_blender_addon_as_it_is():
    assert documented_graph("blender add-on graph") == addon_graph()
    assert cycle({k: v for k, v in addon_graph().items() if k != "__init__"}) is None


def test_the_blender_addon_stays_apart_from_the_package():
    """The add-on imports posefield only through locate (it runs in Blender's Python, where
    posefield is not on the path until locate puts it there), and posefield never imports the
    add-on (it needs bpy)."""
    for path in ADDON.glob("*.py"):
        assert not re.search(r"^\s*(import posefield|from posefield)", path.read_text(), re.M), path.name
    for path in (REPO / "python" / "posefield").rglob("*.py"):
        if ADDON not in path.parents:
            assert not re.search(r"^\s*(from|import) posefield\.blender\b", path.read_text(), re.M), path.name


#: The longest function each part of the code may hold, lines (issue 16): a step reads as its stages.
LONGEST = {"rust": 80, "python": 60}
RUST_FN = re.compile(r"^(\s*)(pub(\([^)]*\))?\s+)?(const\s+)?(unsafe\s+)?fn\s+(\w+)")


def rust_function_lengths(path) -> list[tuple[str, int]]:
    """(name, lines) of every function in a Rust file: from its `fn` line to the brace that closes
    it at the same indentation (rustfmt's layout)."""
    lines = path.read_text().splitlines()
    out = []
    for i, line in enumerate(lines):
        m = RUST_FN.match(line)
        if not m or line.rstrip().endswith(";"):
            continue
        close = m.group(1) + "}"
        end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith(close)), i)
        out.append((m.group(6), end - i + 1))
    return out


def _ours(pattern: str) -> list:
    """The repository's own files matching `pattern`: every crate, test, benchmark and binding, not
    what tools install (a virtual environment, node_modules, cargo's target)."""
    skip = {"node_modules", "target", "build", "dist"}
    return sorted(
        p
        for p in REPO.rglob(pattern)
        if not skip.intersection(p.relative_to(REPO).parts)
        and not any(part.startswith(".") for part in p.relative_to(REPO).parts)
    )


def test_no_function_is_longer_than_its_part_allows():
    import ast

    long = [
        f"{p.relative_to(REPO)}: {name} ({n} lines)"
        for p in _ours("*.rs")
        for name, n in rust_function_lengths(p)
        if n > LONGEST["rust"]
    ]
    for p in _ours("*.py"):
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > LONGEST["python"]:
                    long.append(f"{p.relative_to(REPO)}: {node.name} ({n} lines)")
    assert not long, long
    # The measure itself sees a Rust function whole, not its first line only.
    lengths = dict(rust_function_lengths(SRC / "settings.rs"))
    assert lengths["merged_onto"] > 10


#: Names ARCHITECTURE.md cites that are not the project's: the standard library's, and joints of
#: the rigs it speaks of.
FOREIGN = {"Arc", "Bip01", "CC_Base", "CC_Base_BoneRoot", "RL_BoneRoot", "Xposition"}


def _sources() -> str:
    parts = [REPO / "crates", PACKAGE]
    return "\n".join(p.read_text() for d in parts for p in d.rglob("*") if p.suffix in (".rs", ".py"))


def cited_in_architecture_md() -> tuple[set[str], set[str]]:
    """The paths (`a/b.rs`, `x.py`, `dir/`) and the code names (`Type`, `Type::method`,
    `module::function`, `_core.function`) ARCHITECTURE.md cites in backticks."""
    tokens = set(re.findall(r"`([^`\s]+)`", (REPO / "ARCHITECTURE.md").read_text()))
    paths = {t for t in tokens if re.fullmatch(r"[\w.-]+(/[\w.-]*)*", t) and ("/" in t or t.endswith((".rs", ".py")))}
    names = {t for t in tokens if re.fullmatch(r"([A-Z]\w+|\w+::\w+|_core\.\w+)", t) and not t.isupper()}
    return paths, names


def test_architecture_md_cites_only_what_exists():
    paths, names = cited_in_architecture_md()
    files = [
        p.relative_to(REPO).as_posix()
        for p in REPO.rglob("*")
        if not {"target", ".venv", "node_modules", ".git"} & set(p.relative_to(REPO).parts)
    ]
    missing = [
        p for p in sorted(paths) if not any(f == p.rstrip("/") or f.endswith("/" + p.rstrip("/")) for f in files)
    ]
    source = _sources()

    def defined(name: str) -> bool:
        owner, _, member = name.replace("_core.", "_core::").partition("::")
        if member and not re.search(rf"\bfn {member}\b", source):
            return False
        if owner[0].isupper():
            return bool(
                re.search(rf"\b(struct|enum|trait|type|class) {owner}\b|create_exception!\([^)]*\b{owner}\b", source)
            )
        return True

    missing += [n for n in sorted(names - FOREIGN) if not defined(n)]
    assert not missing, missing
    assert {"step.rs", "solver/within_limits.rs"} <= paths and "StepFrame::fill" in names, "the measure reads them"


SOLVER = SRC / "solver"


def solver_graph() -> dict[str, set[str]]:
    """File of the core's `solver/` -> the files of `solver/` it uses (`super::file` paths, in `use`
    lines and inline); `ik/` counts as one file. `mod.rs` (the owners and the re-exports) is left
    out: a file that names something through it (`super::Name`) is an edge to `mod`."""
    files = {p.stem for p in SOLVER.glob("*.rs")} - {"mod"} | {"ik"}
    graph: dict[str, set[str]] = defaultdict(set)
    for path in SOLVER.glob("*.rs"):
        if path.stem == "mod":
            continue
        code = _code(path.read_text())
        graph[path.stem]
        used = re.findall(r"super::(\w+)", code)
        for group in re.findall(r"super::\{([^}]*)\}", code):
            used += re.findall(r"^\s*(\w+)", group, re.M) + re.findall(r",\s*(\w+)", group)
        for name in used:
            graph[path.stem].add(name if name in files else "mod")
    return dict(graph)


def test_the_solver_files_have_no_import_circle():
    graph = solver_graph()
    through_mod = sorted(f for f, deps in graph.items() if "mod" in deps)
    assert not through_mod, f"name what they use by its file, not through solver/mod.rs: {through_mod}"
    assert cycle(graph) is None, " -> ".join(cycle(graph) or [])
    # The stages take their context from context.rs; only step.rs (and the owners) call them.
    assert "step" not in set().union(*graph.values()) - graph.get("batch", set())
