"""A figure-eight run as bindings/c/figure8.c writes it ("PFF8"), and the Python `Solver` replaying
its targets in the same layout: what the bindings' tests (tests/test_ffi.py) and the web
package's (web/test/python_solver.py) compare bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import posefield


def read_frames(path: Path) -> dict[str, np.ndarray]:
    """Per array (targets, rotations, transforms, residuals, report), one row a frame."""
    data = path.read_bytes()
    assert data[:4] == b"PFF8", path
    version, frames, joints, effectors = (int(v) for v in np.frombuffer(data, "<u4", 4, 4))
    assert version == 1, version
    sizes = {"targets": 3 * effectors, "rotations": 4 * joints, "transforms": 7 * joints}
    sizes |= {"residuals": effectors, "report": 6}
    values = np.frombuffer(data, "<f8", offset=20).reshape(frames, -1)
    assert values.shape[1] == sum(sizes.values()), path
    out, at = {}, 0
    for name, size in sizes.items():
        out[name] = values[:, at : at + size]
        at += size
    return out


def replay(db: Path, character: str, settings: dict, targets: np.ndarray) -> dict[str, np.ndarray]:
    """The Python `Solver` on the same database, character and targets, in the same layout."""
    solver = posefield.Solver(posefield.PoseDatabase.load(db), "apf", character=character, **settings)
    effectors = len(solver.effectors)
    rows: dict[str, list] = {"rotations": [], "transforms": [], "residuals": [], "report": []}
    for frame in targets:
        pose = solver.step(frame.reshape(effectors, 3) if effectors > 1 else frame)
        rows["rotations"].append(pose.rotations.ravel())
        rows["transforms"].append(np.hstack([pose.positions("world"), pose.orientations("world")]).ravel())
        rows["residuals"].append(solver.residuals_cm)
        s = solver.last_step
        rows["report"].append(
            [s.iterations, s.residual_cm, s.reached, s.candidates, s.orientation_error_deg, s.look_at_error_deg]
        )
    return {k: np.asarray(v, dtype=np.float64) for k, v in rows.items()}
