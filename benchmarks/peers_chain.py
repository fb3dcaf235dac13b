"""The benchmark's 9-DOF arm, built for each peer from posefield's own skeleton and neutral pose.

The arm is the solver's `dls` chain with the rest of the body frozen at the neutral pose and the
root at its default: the chain base (the clavicle's parent) is a fixed world transform, and each
of the three chain joints is a fixed placement (rest offset, neutral local rotation) followed by
a ball joint; the effector hangs at its rest offset from the last one.

A configuration is the three ball joints' rotations relative to the neutral pose, `deltas`
(a scipy Rotation of length 3), so that each joint's local rotation is `neutral * delta`; the
neutral configuration is therefore identity everywhere for every model. ikpy can only express
a ball joint as three revolute joints, so the configurations shared by all models are intrinsic
x-y-z Euler angles, `euler_rad` of shape (3, 3).

The Contender classes at the end drive every solver the same way for the timing loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import ikpy.chain
import ikpy.link
import numpy as np
import pinocchio as pin
from scipy.spatial.transform import Rotation

import posefield

#: Intrinsic x, then y, then z: the order of ikpy's three revolute links per ball joint.
EULER = "XYZ"
AXES = np.eye(3)


@dataclass(frozen=True)
class Arm:
    """The chain's fixed geometry (rig units, world space at the solver's default root)."""

    joints: list[int]
    names: list[str]
    effector: int
    world_from_base: Rotation
    base_position: np.ndarray
    #: Per chain joint: rest offset in its parent's space, and neutral local rotation.
    offsets: np.ndarray
    neutral: Rotation
    effector_offset: np.ndarray


def arm_of(solver: posefield.Solver) -> Arm:
    """The solver's chain: the three joints above its effector, from its neutral pose."""
    solver.reset()
    skeleton = solver.pose.skeleton
    effector = skeleton.joint(solver.effector)
    joints = [int(skeleton.parents[effector])]
    while len(joints) < 3:
        joints.insert(0, int(skeleton.parents[joints[0]]))
    base = int(skeleton.parents[joints[0]])
    pose = solver.pose
    return Arm(
        joints=joints,
        names=[skeleton.names[j] for j in joints],
        effector=effector,
        world_from_base=Rotation.from_quat(pose.orientations("world")[base]),
        base_position=pose.positions("world")[base].copy(),
        offsets=skeleton.offsets[joints].copy(),
        neutral=Rotation.from_quat(pose.rotations[joints]),
        effector_offset=skeleton.offsets[effector].copy(),
    )


def deltas_from_euler(euler_rad: np.ndarray) -> Rotation:
    return Rotation.from_euler(EULER, euler_rad)


def reference_hand(arm: Arm, deltas: Rotation) -> np.ndarray:
    """Plain numpy forward kinematics: the fourth, independent model (and the target maker)."""
    rotation, position = arm.world_from_base, arm.base_position
    for k in range(3):
        position = position + rotation.apply(arm.offsets[k])
        rotation = rotation * arm.neutral[k] * deltas[k]
    return position + rotation.apply(arm.effector_offset)


def posefield_pose(solver: posefield.Solver, arm: Arm, deltas: Rotation) -> posefield.Pose:
    """A pose of the solver's rig: neutral, with the chain joints at `neutral * delta` (resets the solver
    to read its neutral pose)."""
    solver.reset()
    neutral = solver.pose
    rotations = neutral.rotations.copy()
    rotations[arm.joints] = (arm.neutral * deltas).as_quat()
    motion = posefield.Motion(neutral.skeleton, rotations[None], neutral.translations[None])
    return motion.pose(0)


def chain_deltas(arm: Arm, pose: posefield.Pose) -> Rotation:
    """The inverse of posefield_pose: a pose's chain rotations relative to the neutral ones."""
    return arm.neutral.inv() * Rotation.from_quat(pose.rotations[arm.joints])


class PinocchioArm:
    """Three spherical joints (nq 12, nv 9) and the effector as an operational frame."""

    def __init__(self, arm: Arm) -> None:
        self.model = pin.Model()
        parent = 0
        world_from_base = pin.SE3(arm.world_from_base.as_matrix(), arm.base_position)
        for k, name in enumerate(arm.names):
            placement = pin.SE3(arm.neutral[k].as_matrix(), arm.offsets[k])
            if k == 0:
                # A fixed base folds into the first joint's placement (the universe is joint 0).
                placement = world_from_base * placement
            parent = self.model.addJoint(parent, pin.JointModelSpherical(), placement, name)
        hand = pin.SE3(np.eye(3), arm.effector_offset)
        self.frame = self.model.addFrame(pin.Frame("effector", parent, 0, hand, pin.FrameType.OP_FRAME))
        self.data = self.model.createData()
        self.neutral = pin.neutral(self.model)

    @staticmethod
    def configuration(deltas: Rotation) -> np.ndarray:
        """pinocchio's spherical joints take quaternions x, y, z, w, as scipy writes them."""
        return deltas.as_quat().ravel()

    def hand(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.frame)
        return self.data.oMf[self.frame].translation.copy()

    def solve(
        self, target: np.ndarray, q: np.ndarray, damping: float, tolerance: float, max_iterations: int
    ) -> tuple[np.ndarray, int]:
        """pinocchio's examples/inverse-kinematics.py loop, position only, with unit step (plain DLS)."""
        model, data, frame = self.model, self.data, self.frame
        damp = damping * damping * np.eye(3)
        iteration = 0
        while True:
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, frame)
            err = target - data.oMf[frame].translation
            if np.linalg.norm(err) <= tolerance or iteration >= max_iterations:
                return q, iteration
            jacobian = pin.computeFrameJacobian(model, data, q, frame, pin.LOCAL_WORLD_ALIGNED)[:3]
            v = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + damp, err)
            q = pin.integrate(model, q, v)
            iteration += 1


def ikpy_chain(arm: Arm) -> ikpy.chain.Chain:
    """OriginLink, the fixed base, three revolute links (x, y, z) per ball joint, the effector."""
    links: list[ikpy.link.Link] = [ikpy.link.OriginLink()]
    links.append(_fixed("base", arm.base_position, arm.world_from_base))
    for k, name in enumerate(arm.names):
        for axis in range(3):
            # The placement sits on the first of the three links; the other two only rotate.
            origin = arm.offsets[k] if axis == 0 else np.zeros(3)
            orientation = arm.neutral[k] if axis == 0 else Rotation.identity()
            links.append(
                ikpy.link.URDFLink(
                    name=f"{name}_{'xyz'[axis]}",
                    origin_translation=origin,
                    origin_orientation=orientation.as_euler("xyz"),
                    rotation=AXES[axis],
                )
            )
    links.append(_fixed("effector", arm.effector_offset, Rotation.identity()))
    mask = [False, False] + [True] * 9 + [False]
    return ikpy.chain.Chain(links, active_links_mask=mask, name="arm")


def _fixed(name: str, translation: np.ndarray, rotation: Rotation) -> ikpy.link.URDFLink:
    # URDF's rpy is extrinsic x-y-z, scipy's lower-case "xyz".
    return ikpy.link.URDFLink(
        name=name, origin_translation=translation, origin_orientation=rotation.as_euler("xyz"), joint_type="fixed"
    )


def ikpy_angles(euler_rad: np.ndarray) -> np.ndarray:
    """All the chain's link values: zeros for the origin, base and effector links."""
    return np.concatenate([[0.0, 0.0], np.asarray(euler_rad).ravel(), [0.0]])


def ikpy_hand(chain: ikpy.chain.Chain, angles: np.ndarray) -> np.ndarray:
    return chain.forward_kinematics(angles)[:3, 3]


class Contender:
    """One solver driven the same way as the others: back to neutral, solve (timed), read the hand."""

    name: str

    def start(self) -> None: ...
    def solve(self, target: np.ndarray) -> None: ...
    def hand(self) -> np.ndarray: ...
    def iterations(self) -> int | None: ...


class PosefieldContender(Contender):
    def __init__(self, name: str, solver: posefield.Solver) -> None:
        self.name, self.solver = name, solver
        self.effector = solver.pose.skeleton.joint(solver.effector)
        self.pose = solver.pose

    def start(self) -> None:
        self.solver.reset()

    def solve(self, target: np.ndarray) -> None:
        self.pose = self.solver.step(target)

    def hand(self) -> np.ndarray:
        return self.pose.positions("world")[self.effector]

    def iterations(self) -> int | None:
        return self.solver.last_step.iterations


class PinocchioContender(Contender):
    NAME = "pinocchio, DLS loop in Python"

    def __init__(self, arm: PinocchioArm, damping: float, tolerance: float, max_iterations: int) -> None:
        self.name, self.arm = self.NAME, arm
        self.settings = (damping, tolerance, max_iterations)
        self.q, self.count = arm.neutral.copy(), 0

    def start(self) -> None:
        self.q = self.arm.neutral.copy()

    def solve(self, target: np.ndarray) -> None:
        self.q, self.count = self.arm.solve(target, self.q, *self.settings)

    def hand(self) -> np.ndarray:
        return self.arm.hand(self.q)

    def iterations(self) -> int | None:
        return self.count


class IkpyContender(Contender):
    """ikpy as documented: inverse_kinematics from an initial position (scipy least_squares, its defaults)."""

    NAME = "ikpy, inverse_kinematics"

    def __init__(self, chain: ikpy.chain.Chain) -> None:
        self.name, self.chain = self.NAME, chain
        self.neutral = ikpy_angles(np.zeros((3, 3)))
        self.angles = self.neutral.copy()

    def start(self) -> None:
        self.angles = self.neutral.copy()

    def solve(self, target: np.ndarray) -> None:
        self.angles = self.chain.inverse_kinematics(target, initial_position=self.angles)

    def hand(self) -> np.ndarray:
        return ikpy_hand(self.chain, self.angles)

    def iterations(self) -> int | None:
        return None
