"""Build a small pose database and reach for one target with each method.

    python examples/02_reach_one_target.py [LIBRARY]

LIBRARY defaults to ../shared/motion/bandai-namco (every 20th clip, for speed).
"""

import tempfile
from pathlib import Path

import numpy as np

import posefield
from posefield.library import example_library

library = example_library()  # argv[1], $POSEFIELD_LIBRARY, the demo's download
clips = sorted(library.rglob("*.bvh"))[::20]
db_path = Path(tempfile.mkdtemp()) / "poses.pfdb"
report = posefield.build_database(clips, db_path, progress=False)
print(f"database: {report['poses']} poses in {report['cells']} cells from {report['clips']} clips")

db = posefield.PoseDatabase.load(db_path)
for method in ("apf", "dls", "nearest"):
    solver = posefield.Solver(db, method)
    target = np.array(solver.effector_position) + [10.0, 15.0, 20.0]  # rig units (cm here)
    for _ in range(30):  # one second at 30 fps toward a target that stays put
        pose = solver.step(target)
    step = solver.last_step
    print(f"{method:8s} residual {step.residual_cm:.3f} cm, reached {step.reached}")
