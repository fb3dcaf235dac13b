"""Every build and solver setting, as the core describes it (name, default, unit, range, meaning).

    >>> from posefield.settings import markdown
    >>> "cell_size_cm" in markdown()
    True

The core defines each setting once; the command line's flags, `docs/settings.md` and this
module's tables are derived from that description (a test checks the stubs and the docs
against it).
"""

from __future__ import annotations

from typing import Any

from posefield._core import build_settings_info, solver_settings_info

KINDS = {"build": build_settings_info, "solver": solver_settings_info}


def _shown(default: Any) -> str:
    if isinstance(default, list):
        return "[" + ", ".join(_shown(v) for v in default) + "]"
    if isinstance(default, float):
        return f"{default:.6g}"
    return "none" if default is None else str(default).lower() if isinstance(default, bool) else str(default)


def table(kind: str, owner: str | None = None) -> str:
    """A markdown table of the `kind` ("build" or "solver") settings (those of `owner` only, when
    given: "rig" or "character" for the solver's)."""
    rows = ["| setting | default | unit | range | meaning |", "|---|---|---|---|---|"]
    for i in KINDS[kind]():
        if owner is not None and i["owner"] != owner:
            continue
        rows.append(f"| `{i['name']}` | {_shown(i['default'])} | {i['unit']} | {i['range']} | {i['doc']} |")
    return "\n".join(rows)


def markdown() -> str:
    """The page `docs/settings.md` holds."""
    return (
        "# Settings\n\n"
        "Generated from the core's own description of its settings (`posefield settings --markdown`);\n"
        "a test keeps this page equal to it.\n\n"
        "## Build settings\n\n"
        "`posefield build --FLAG` (each setting's name in kebab case; list settings of names are given\n"
        "once per name, e.g. `--effector right_hand --effector left_hand`), or keywords of\n"
        "`posefield.build_database(...)` and `posefield.Builder(...)`.\n\n"
        f"{table('build')}\n\n"
        "## Solver settings\n\n"
        'Keywords of `posefield.Solver(db, method, ...)` (e.g. `Solver(db, "apf", radius_cm=12)`), the\n'
        "C ABI's settings JSON, and one flat set of names across both kinds below.\n\n"
        "### The rig's: every character of a rig shares them\n\n"
        "They decide the rig (the database retargeted onto the character, its chains, gaze and\n"
        "floor): a `SolverBatch` character, or a state made from a rig, cannot have its own.\n\n"
        f"{table('solver', 'rig')}\n\n"
        "### Each character's own\n\n"
        "How a character steps: `SolverBatch.set_settings(index, ...)` changes them for one.\n\n"
        f"{table('solver', 'character')}\n"
    )
