"""Follow a figure-8 with the right hand and save the animation as BVH.

python examples/03_follow_a_path.py [LIBRARY] [OUT.bvh]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

import posefield
from posefield.library import example_library
from posefield.reach import shape_path

library = example_library()  # argv[1], $POSEFIELD_LIBRARY, the demo's download
out = Path(sys.argv[2]) if len(sys.argv) > 2 else Path(tempfile.mkdtemp()) / "figure8.bvh"
db_path = Path(tempfile.mkdtemp()) / "poses.pfdb"
posefield.build_database(sorted(library.rglob("*.bvh"))[::20], db_path, progress=False)
db = posefield.PoseDatabase.load(db_path)

solver = posefield.Solver(db)
targets = shape_path(solver, "figure8", size_cm=30, seconds=4)  # world targets, (120, 3)
motion = solver.follow(targets)
motion.save_bvh(out)
hand = db.skeleton.joint("right_hand")
error = np.linalg.norm(motion.world_positions()[:, hand] - targets, axis=1) * db.skeleton.cm_per_unit
print(f"{out}: {motion.num_frames} frames, hand within {error.max():.3f} cm of the path")
