"""`posefield blender-addon`: the Blender add-on (python/posefield/blender/) as an installable zip,
and its installation into a user's Blender.

The zip holds the package `posefield_blender` (the add-on's files, and `_origin.json`: the folder
holding this `posefield` package and this installation's site-packages, which the add-on appends
to Blender's sys.path to import posefield; see posefield/blender/locate.py).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

import posefield
from posefield._core import InvalidInputError
from posefield._files import atomic_output

#: The add-on's module name inside Blender (the package folder in the zip).
ADDON = "posefield_blender"
SOURCE = Path(__file__).with_name("blender")
#: Seconds a Blender run may take (starting Blender headless takes a few).
BLENDER_TIMEOUT_S = 120


def origin() -> dict[str, str]:
    """Where this posefield is: what the add-on puts on Blender's sys.path."""
    return {
        "package_root": str(Path(posefield.__file__).resolve().parent.parent),
        "site_packages": sysconfig.get_paths()["purelib"],
        "version": posefield.__version__,
    }


def write_addon(out: Path) -> Path:
    """Writes the add-on zip to `out` atomically; returns `out`."""
    with atomic_output(out) as tmp, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(SOURCE.glob("*.py")):
            archive.write(path, f"{ADDON}/{path.name}")
        archive.writestr(f"{ADDON}/_origin.json", json.dumps(origin(), indent=1) + "\n")
    return out


def blender_executable(blender: str | None) -> str:
    found = shutil.which(blender or "blender")
    if found is None:
        where = f"'{blender}'" if blender else "blender on PATH"
        raise InvalidInputError(f"{where} not found: give --blender PATH (Blender 3.4 or newer)")
    return found


def run_blender(blender: str, code: str) -> str:
    """Runs `code` in headless Blender (the user's own configuration); returns its output."""
    run = subprocess.run(
        [blender, "-b", "--python-exit-code", "1", "--python-expr", code],
        capture_output=True,
        text=True,
        timeout=BLENDER_TIMEOUT_S,
    )
    if run.returncode != 0:
        last = (run.stderr.strip() or run.stdout.strip() or "no output").splitlines()[-1]
        raise InvalidInputError(f"{blender} failed (exit {run.returncode}): {last}")
    return run.stdout


@dataclass(frozen=True)
class Installed:
    """Where an installation went: the add-ons folder, Blender's version, and the preferences
    file that records the add-on as enabled (None where Blender did not say)."""

    addons: Path
    version: str
    preferences: Path | None

    def misplaced_preferences(self, config: str | None) -> bool:
        """True when `config` (BLENDER_USER_CONFIG) is set but Blender saved its preferences
        elsewhere: Blender 3.4 keeps writing them to the home folder's configuration while that
        folder exists, whatever the variable says."""
        if not config or self.preferences is None:
            return False
        return Path(config).resolve() not in self.preferences.resolve().parents


def install_addon(blender: str | None = None) -> Installed:
    """Installs and enables the add-on in the user's Blender, the documented way (Blender's own
    addon_install, addon_enable, save_userpref), so BLENDER_USER_SCRIPTS is honoured, and
    BLENDER_USER_CONFIG as far as Blender honours it (see `Installed.misplaced_preferences`)."""
    executable = blender_executable(blender)
    with tempfile.TemporaryDirectory(prefix="posefield-") as folder:
        archive = write_addon(Path(folder) / f"{ADDON}.zip")
        code = (
            "import bpy\n"
            f"bpy.ops.preferences.addon_install(filepath={str(archive)!r}, overwrite=True)\n"
            f"bpy.ops.preferences.addon_enable(module={ADDON!r})\n"
            "bpy.ops.wm.save_userpref()\n"
            "print('POSEFIELD_ADDONS=' + bpy.utils.user_resource('SCRIPTS', path='addons'))\n"
            "print('POSEFIELD_BLENDER=' + bpy.app.version_string)\n"
        )
        output = run_blender(executable, code)
    found = dict(line.split("=", 1) for line in output.splitlines() if line.startswith("POSEFIELD_"))
    # Blender says where it wrote them: "Writing userprefs: '<path>' ok".
    written = re.search(r"Writing userprefs: '(.+)'", output)
    return Installed(
        addons=Path(found["POSEFIELD_ADDONS"]),
        version=found["POSEFIELD_BLENDER"],
        preferences=Path(written.group(1)) if written else None,
    )
