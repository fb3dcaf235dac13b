"""Finding the posefield installation inside Blender, whose Python is not the one posefield was
installed into (Debian's Blender 3.4 runs Debian's Python 3.11 with its own numpy).

posefield's extension is abi3 (any CPython >= 3.9), so Blender can import it from wherever it was
installed. Where to look, the first that is given wins (each replaces the others, so a user who
points elsewhere never silently gets the original):

1. the add-on preference "posefield location" (Edit > Preferences > Add-ons > posefield);
2. the environment variable POSEFIELD_PYTHONPATH (folders separated by os.pathsep);
3. `_origin.json`, written into the zip by `posefield blender-addon`: the folder holding the
   `posefield` package that wrote it, and that installation's site-packages.

Each folder is *appended* to sys.path, after Blender's own: Blender's numpy (or any package Blender
already has) keeps winning, since one process cannot import two numpy versions and Blender's own
add-ons (glTF) use it; the installation's site-packages only fills in what Blender lacks. posefield
works with numpy 1.24 (Debian's) as well as 2.x: rust-numpy picks the C API at run time.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path
from types import ModuleType

ENVIRONMENT = "POSEFIELD_PYTHONPATH"
ORIGIN = Path(__file__).with_name("_origin.json")


class NotFound(Exception):
    """posefield cannot be imported; the message says where it was looked for and how to fix it."""


def search_path(preference: str = "") -> tuple[list[str], str]:
    """The folders to add to sys.path and where they came from."""
    if preference.strip():
        return [preference.strip()], "the add-on preference 'posefield location'"
    if os.environ.get(ENVIRONMENT, "").strip():
        return [p for p in os.environ[ENVIRONMENT].split(os.pathsep) if p], f"${ENVIRONMENT}"
    if ORIGIN.exists():
        origin = json.loads(ORIGIN.read_text())
        return [origin["package_root"], origin["site_packages"]], f"{ORIGIN.name} (the installation that wrote it)"
    return [], "nowhere (no preference, no $POSEFIELD_PYTHONPATH, no _origin.json)"


def import_posefield(preference: str = "") -> ModuleType:
    """posefield, imported from the folders `search_path` names (once per Blender session)."""
    if "posefield" in sys.modules:
        return sys.modules["posefield"]
    folders, source = search_path(preference)
    for folder in folders:
        if folder not in sys.path:
            sys.path.append(folder)
    try:
        return importlib.import_module("posefield")
    except ImportError as e:
        # A failed import leaves no half-imported package behind: the next try starts clean.
        for name in [n for n in sys.modules if n == "posefield" or n.startswith("posefield.")]:
            del sys.modules[name]
        shown = ", ".join(folders) or "-"
        raise NotFound(
            f"posefield is not importable ({e}); looked in {shown} from {source}; set the add-on "
            f"preference 'posefield location' or ${ENVIRONMENT} to the folder holding the posefield package"
        ) from None
