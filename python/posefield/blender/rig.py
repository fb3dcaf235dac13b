"""An armature as posefield's skeleton, and posefield's poses back on its pose bones.

posefield's skeletons are BVH-like (ARCHITECTURE.md): at rest every local rotation is the identity
and every joint's space is aligned with the world. A Blender bone's rest space is not: it is
`bone.matrix_local` (armature space) inside the armature object's `matrix_world`. With `w_j` the
world rotation of bone j's rest space, `o_j` the joint's rest offset and `s` the object's
(uniform) scale, posefield's local rotation `q_j` and translation `t_j` and the pose bone's
`rotation_quaternion` `b_j` and `location` `l_j` are related by

    q_j = w_j b_j w_j⁻¹        t_j = o_j + s w_j l_j

because both sides then give every joint the same world rotation relative to rest (induction from
the root: a child's rest offset turns with its parent in both). So the skeleton is built in world
space (metres in a default scene, Z up), the hand bone's head lands where posefield puts the hand,
and targets are the empties' world positions as they are. This holds for bones that inherit their
parent's rotation and scale, with local location (Blender's defaults, and what its BVH importer
makes); the armature's own pose-bone scale is left as it is.

Joint j of the skeleton is bone `bones[j]`: parents before children, names with spaces written with
underscores (BVH names are single words).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: How far from uniform the armature object's scale may be (relative).
UNIFORM_SCALE = 1e-6


class RigProblem(Exception):
    """The armature cannot be a posefield skeleton (the message says why)."""


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton products of (..., 4) quaternions stored x, y, z, w (posefield's layout).

    Written here, not imported from posefield's own modules: the add-on may run against another
    posefield installation than the one it came with, so it uses only posefield's public API."""
    av, aw, bv, bw = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    vector = aw * bv + bw * av + np.cross(av, bv)
    return np.concatenate([vector, aw * bw - np.sum(av * bv, axis=-1, keepdims=True)], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    return q * np.array([-1.0, -1.0, -1.0, 1.0])


def rotation_matrices(q: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices of unit (..., 4) xyzw quaternions."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def xyzw(wxyz) -> np.ndarray:
    """A Blender quaternion (w, x, y, z) in posefield's layout, normalised in double precision."""
    q = np.array([wxyz[1], wxyz[2], wxyz[3], wxyz[0]], dtype=np.float64)
    return q / np.linalg.norm(q)


def joint_name(bone_name: str) -> str:
    return "_".join(bone_name.split())


def bones_parents_first(armature) -> list:
    """The armature's bones, every parent before its children (depth first, Blender's child order)."""
    ordered, stack = [], [b for b in reversed(armature.bones) if b.parent is None]
    while stack:
        bone = stack.pop()
        ordered.append(bone)
        stack.extend(reversed(bone.children))
    return ordered


def uniform_scale(obj) -> float:
    """The armature object's scale, which must be the same along every axis."""
    if obj is None or obj.type != "ARMATURE":
        what = "nothing is active" if obj is None else f"the active object '{obj.name}' is of type {obj.type}"
        raise RigProblem(f"select an armature: {what}")
    scales = np.linalg.norm(np.array(obj.matrix_world, dtype=np.float64)[:3, :3], axis=0)
    if np.ptp(scales) > UNIFORM_SCALE * scales.max():
        raise RigProblem(f"'{obj.name}' has a non-uniform scale {tuple(scales)}: apply it (Ctrl-A) first")
    return float(scales.mean())


def checked_bones(obj) -> list:
    """The armature's bones, parents first, checked to make a posefield skeleton."""
    bones = bones_parents_first(obj.data)
    tops = [b.name for b in bones if b.parent is None]
    if len(tops) != 1:
        # A BVH skeleton has one root; a rig's control bones beside it are no joints of a body.
        raise RigProblem(f"'{obj.name}' needs one top bone (the others' ancestor); it has {len(tops)}: {tops}")
    for bone in bones:
        if not bone.use_inherit_rotation or bone.inherit_scale != "FULL" or not bone.use_local_location:
            raise RigProblem(
                f"bone '{bone.name}' of '{obj.name}' does not inherit its parent's rotation and scale "
                "with local location (Blender's defaults), which posefield's skeletons assume"
            )
    if len({joint_name(b.name) for b in bones}) != len(bones):
        raise RigProblem(f"'{obj.name}' has bone names that differ only by spaces")
    return bones


@dataclass
class Rig:
    """What the conversion needs of one armature object, read once at its rest pose."""

    names: list[str]  # bone names, joint order
    joints: list[str]  # the same as BVH joint names
    parents: list[int]  # joint index of each joint's parent (-1 for a top joint)
    offsets: np.ndarray  # (joints, 3) rest offsets in world axes (a top joint's: its world position)
    rest: np.ndarray  # (joints, 4) xyzw: w_j, each bone's rest space in the world
    rest_matrices: np.ndarray  # (joints, 3, 3): the same as matrices
    scale: float  # the object's uniform scale s
    order: np.ndarray  # joint index of each of obj.pose.bones, in that collection's order
    tails: np.ndarray  # (joints, 3) tail minus head at rest, world axes (BVH End Sites)

    @classmethod
    def of(cls, obj) -> Rig:
        """The rig of armature object `obj` (RigProblem if it cannot be a posefield skeleton)."""
        scale = uniform_scale(obj)
        bones = checked_bones(obj)
        world = np.array(obj.matrix_world, dtype=np.float64)
        index = {b.name: j for j, b in enumerate(bones)}
        heads = np.array([(world @ [*b.head_local, 1.0])[:3] for b in bones])
        tails = np.array([(world @ [*b.tail_local, 1.0])[:3] for b in bones]) - heads
        parents = [index[b.parent.name] if b.parent else -1 for b in bones]
        offsets = np.array([heads[j] - (heads[p] if p >= 0 else 0.0) for j, p in enumerate(parents)])
        object_rotation = obj.matrix_world.to_quaternion()
        rest = np.array([xyzw(object_rotation @ b.matrix_local.to_quaternion()) for b in bones])
        return cls(
            names=[b.name for b in bones],
            joints=[joint_name(b.name) for b in bones],
            parents=parents,
            offsets=offsets,
            rest=rest,
            rest_matrices=rotation_matrices(rest),
            scale=scale,
            order=np.array([index[pb.name] for pb in obj.pose.bones]),
            tails=tails,
        )

    # ---- the skeleton -------------------------------------------------------------------------

    def bvh(self) -> str:
        """The rest pose as a one-frame BVH text (world axes, the scene's units), for
        `posefield.parse_bvh(text, up="z")` or `load_motion`: every joint at zero rotation."""
        lines = ["HIERARCHY"]
        children: dict[int, list[int]] = {}
        for j, p in enumerate(self.parents):
            children.setdefault(p, []).append(j)
        self._joint_lines(0, children, 0, lines)
        # The motion line lists channels in the text's joint order, which is joint order here
        # (parents first, depth first): the top joint's position, then zero rotations.
        values = [*self.offsets[0], *np.zeros(3 * len(self.parents))]
        lines += ["MOTION", "Frames: 1", "Frame Time: 0.0333333", " ".join(_number(v) for v in values)]
        return "\n".join(lines) + "\n"

    def _joint_lines(self, j: int, children: dict[int, list[int]], depth: int, lines: list[str]) -> None:
        pad = "  " * depth
        top = self.parents[j] < 0
        lines.append(f"{pad}{'ROOT' if top else 'JOINT'} {self.joints[j]}")
        lines.append(f"{pad}{{")
        lines.append(f"{pad}  OFFSET {' '.join(_number(v) for v in self.offsets[j])}")
        position = "Xposition Yposition Zposition " if top else ""
        lines.append(f"{pad}  CHANNELS {6 if top else 3} {position}Zrotation Xrotation Yrotation")
        for child in children.get(j, []):
            self._joint_lines(child, children, depth + 1, lines)
        if j not in children:
            lines += [f"{pad}  End Site", f"{pad}  {{", f"{pad}    OFFSET {' '.join(map(_number, self.tails[j]))}"]
            lines.append(f"{pad}  }}")
        lines.append(f"{pad}}}")

    # ---- poses --------------------------------------------------------------------------------

    def read_pose(self, obj) -> tuple[np.ndarray, np.ndarray]:
        """The armature's current pose as posefield's (joints, 4) xyzw local rotations and
        (joints, 3) translations (whatever each bone's rotation mode; its scale is ignored)."""
        parts = [pose_bone.matrix_basis.decompose() for pose_bone in obj.pose.bones]
        quaternions = np.array([rotation for _, rotation, _ in parts], dtype=np.float64)
        return self.posefield_pose(quaternions, np.array([location for location, _, _ in parts], dtype=np.float64))

    def posefield_pose(self, quaternions: np.ndarray, locations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pose-bone (w, x, y, z) rotations and locations, (bones, 4) and (bones, 3) in
        `obj.pose.bones` order, as posefield's local rotations and translations (joint order)."""
        by_joint = np.empty(len(self.order), dtype=int)
        by_joint[self.order] = np.arange(len(self.order))
        b = quaternions[by_joint][:, [1, 2, 3, 0]]
        b /= np.linalg.norm(b, axis=1, keepdims=True)
        rotations = quat_multiply(quat_multiply(self.rest, b), conjugate(self.rest))
        translations = self.offsets + self.scale * np.einsum("jab,jb->ja", self.rest_matrices, locations[by_joint])
        return rotations, translations

    def blender_pose(self, rotations: np.ndarray, translations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """posefield's local rotations and translations as pose-bone `rotation_quaternion`
        (w, x, y, z) and `location`, in `obj.pose.bones` order: (bones, 4) and (bones, 3).
        The inverse of `posefield_pose`."""
        b = quat_multiply(quat_multiply(conjugate(self.rest), rotations), self.rest)
        locations = np.einsum("jba,jb->ja", self.rest_matrices, translations - self.offsets) / self.scale
        return b[self.order][:, [3, 0, 1, 2]], locations[self.order]

    @staticmethod
    def use_quaternions(obj) -> None:
        """Switches every pose bone to quaternion rotation, which is what posefield's poses write
        (exactly, with no Euler order's gimbal lock); the pose stays as it is."""
        for pose_bone in obj.pose.bones:
            if pose_bone.rotation_mode != "QUATERNION":
                pose_bone.rotation_mode = "QUATERNION"  # Blender converts the current rotation

    def write_pose(self, obj, rotations: np.ndarray, translations: np.ndarray) -> None:
        """Puts posefield's pose on the armature's pose bones (in quaternion rotation mode:
        `use_quaternions` first)."""
        quaternions, locations = self.blender_pose(rotations, translations)
        bones = obj.pose.bones
        bones.foreach_set("rotation_quaternion", quaternions.ravel())
        bones.foreach_set("location", locations.ravel())
        # foreach_set skips RNA's update callbacks: tell the depsgraph the pose changed.
        obj.update_tag()


def _number(v: float) -> str:
    # repr round-trips a double exactly: the skeleton posefield reads is the armature's, bit for bit.
    return repr(float(v))
