"""Both hands at once in full-body mode: the root is solved and the feet stay planted while the
hands come down to a box on the floor.

    python examples/04_two_hands_full_body.py [LIBRARY]
"""

import tempfile
from pathlib import Path

import numpy as np

import posefield
from posefield.library import example_library

library = example_library()  # argv[1], $POSEFIELD_LIBRARY, the demo's download
db_path = Path(tempfile.mkdtemp()) / "hands.pfdb"
clips = sorted(library.rglob("*.bvh"))[::20]
posefield.build_database(clips, db_path, effectors=["right_hand", "left_hand"], progress=False)
db = posefield.PoseDatabase.load(db_path)

solver = posefield.Solver(db, effectors=["right_hand", "left_hand"], full_body=True)
start = np.array(solver.effector_positions)  # (2, 3)
hips = solver.root[1]
box = np.array([[-15.0, 25.0, 35.0], [15.0, 25.0, 35.0]])  # either side of a box, 25 cm up
for i in range(120):
    solver.step(start + (box - start) * min(1.0, i / 45))
print(f"hips from {hips:.1f} to {solver.root[1]:.1f} cm; hands {np.round(solver.residuals_cm, 3)} cm from target")
