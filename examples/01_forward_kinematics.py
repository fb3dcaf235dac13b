"""Load a BVH clip, see what posefield found in it, and where the right hand goes.

python examples/01_forward_kinematics.py [FILE.bvh]
"""

import sys
from pathlib import Path

import posefield

path = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).parents[1] / "tests/data/arm_yup_cm.bvh"
motion = posefield.load_motion(path)
skeleton = motion.skeleton
print(motion, skeleton)
print("roles:", skeleton.roles)

hand = skeleton.joint("right_hand")  # a role or a joint name
world = motion.world_positions()  # (frames, joints, 3), rig units
model = motion.model_positions()  # in the character's frame: x its left, y up, z forward
for frame in range(min(3, motion.num_frames)):
    cm = world[frame, hand] * skeleton.cm_per_unit
    print(f"frame {frame}: right hand at {cm.round(2)} cm (world), {model[frame, hand].round(2)} (hips space)")
