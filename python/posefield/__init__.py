"""posefield: characters that reach for moving targets in natural poses, guided by motion capture.

    >>> import posefield
    >>> motion = posefield.load_motion("tests/data/arm_yup_cm.bvh")
    >>> motion.skeleton.roles["right_hand"]
    'RightHand'
    >>> motion.world_positions().shape
    (3, 20, 3)

The heavy lifting happens in the Rust core (``posefield._core``); this package adds the command
line, plots, the viewer and orchestration.
"""

from posefield._core import (
    Builder,
    BvhError,
    DatabaseError,
    FileError,
    GltfError,
    InvalidInputError,
    MatchView,
    MismatchError,
    Motion,
    Pose,
    PoseDatabase,
    PosefieldError,
    PoseReference,
    Rig,
    RigError,
    Skeleton,
    Solver,
    SolverBatch,
    StepReport,
    __version__,
    load_clips,
    load_motion,
    load_motions,
    parse_bvh,
    retarget,
)
from posefield.build import build_database, load_database
from posefield.evaluate import evaluate

__all__ = [
    "Builder",
    "BvhError",
    "DatabaseError",
    "FileError",
    "GltfError",
    "InvalidInputError",
    "MatchView",
    "MismatchError",
    "Motion",
    "Pose",
    "PoseDatabase",
    "PoseReference",
    "PosefieldError",
    "Rig",
    "RigError",
    "Skeleton",
    "Solver",
    "SolverBatch",
    "StepReport",
    "__version__",
    "build_database",
    "evaluate",
    "load_clips",
    "load_database",
    "load_motion",
    "load_motions",
    "parse_bvh",
    "retarget",
]
