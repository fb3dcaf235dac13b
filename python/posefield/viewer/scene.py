"""Drawing the character in a viser scene: a solid figure of one cylinder per bone and a sphere per
joint (instanced meshes), translucent ghosts of the candidate poses, the target marker, the ground;
for a replay, the real body seen through, the trackers with their axes and what the match stage
plays (the heading arrows on the floor, the planted feet, the clip's name).

Positions arrive in the rig's world space and units; viser gets metres (`metres_per_unit`), and the
scene's up direction follows the rig's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from posefield._core import Skeleton

BODY_COLOUR = (112, 140, 186)
JOINT_COLOUR = (86, 108, 150)
EFFECTOR_COLOUR = (240, 150, 40)
GHOST_COLOUR = (176, 120, 230)
#: A replay's real body (the clip's own pose), drawn translucent.
REAL_COLOUR = (40, 200, 90)
REAL_OPACITY = 0.5
#: A replay's match: the heading arrow it gives the body, a foot the clip plants, one it lifts.
MATCH_COLOUR = (200, 60, 170)
PLANTED_COLOUR = (225, 50, 50)
LIFTED_COLOUR = (190, 190, 190)
REACHED_COLOUR = (40, 190, 90)
OUT_OF_REACH_COLOUR = (225, 50, 50)
#: Most candidate poses drawn as ghosts (the heaviest ones).
MAX_GHOSTS = 6
#: Bone radius (cm, for a rig whose thigh + shin is 80 cm) by the role of the bone's parent joint.
RADIUS_CM = {
    "root": 7.0,
    "spine": 7.5,
    "neck": 4.5,
    "left_shoulder": 4.5,
    "right_shoulder": 4.5,
    "left_upper_arm": 4.2,
    "right_upper_arm": 4.2,
    "left_forearm": 3.6,
    "right_forearm": 3.6,
    "left_thigh": 6.5,
    "right_thigh": 6.5,
    "left_shin": 5.0,
    "right_shin": 5.0,
    "left_foot": 3.8,
    "right_foot": 3.8,
}
HEAD_RADIUS_CM = 10.0
DEFAULT_RADIUS_CM = 4.0


def cylinder_mesh(segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder of radius 1 along z from -0.5 to 0.5: (vertices, faces)."""
    angle = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.cos(angle), np.sin(angle)], axis=1)
    bottom = np.column_stack([ring, np.full(segments, -0.5)])
    top = np.column_stack([ring, np.full(segments, 0.5)])
    vertices = np.vstack([bottom, top, [[0, 0, -0.5], [0, 0, 0.5]]])
    i = np.arange(segments)
    j = (i + 1) % segments
    nb, nt = 2 * segments, 2 * segments + 1
    sides = np.concatenate([np.stack([i, j, j + segments], 1), np.stack([i, j + segments, i + segments], 1)])
    caps = np.concatenate(
        [np.stack([np.full(segments, nb), j, i], 1), np.stack([np.full(segments, nt), i + segments, j + segments], 1)]
    )
    return vertices.astype(np.float32), np.concatenate([sides, caps]).astype(np.uint32)


def sphere_mesh(rings: int = 10, segments: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere of radius 1: (vertices, faces)."""
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2 * np.pi * np.arange(segments) / segments
    t, p = np.meshgrid(theta, phi, indexing="ij")
    body = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1).reshape(-1, 3)
    vertices = np.vstack([[[0, 0, 1]], body, [[0, 0, -1]]])
    faces = []
    seg = np.arange(segments)
    nxt = (seg + 1) % segments
    faces.append(np.stack([np.zeros(segments, int), 1 + seg, 1 + nxt], 1))
    for r in range(rings - 2):
        a, b = 1 + r * segments, 1 + (r + 1) * segments
        faces.append(np.stack([a + seg, b + seg, b + nxt], 1))
        faces.append(np.stack([a + seg, b + nxt, a + nxt], 1))
    last, bottom = 1 + (rings - 2) * segments, len(vertices) - 1
    faces.append(np.stack([last + nxt, last + seg, np.full(segments, bottom)], 1))
    return vertices.astype(np.float32), np.concatenate(faces).astype(np.uint32)


def quat_wxyz_from_z(directions: np.ndarray) -> np.ndarray:
    """Quaternions (wxyz) rotating +z onto each unit direction (n, 3)."""
    d = directions
    q = np.column_stack([1.0 + d[:, 2], -d[:, 1], d[:, 0], np.zeros(len(d))])
    flipped = q[:, 0] < 1e-9
    q[flipped] = (0.0, 1.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class Rig:
    """What the drawing needs from a skeleton: the bones, their radii, the head, the units."""

    def __init__(self, skeleton: Skeleton) -> None:
        parents = skeleton.parents
        root = skeleton.root
        below_root = {root}
        for j in range(len(parents)):  # parents come before children
            if parents[j] in below_root:
                below_root.add(j)
        role_of = {}
        for role, joint in skeleton.roles.items():
            for name in [joint] if isinstance(joint, str) else joint:
                role_of[skeleton.joint(name)] = "spine" if role == "spine" else role
        self.metres_per_unit = skeleton.cm_per_unit / 100.0
        self.up = skeleton.up
        self.bones = np.array([(int(parents[j]), j) for j in sorted(below_root) if j != root], dtype=int).reshape(-1, 2)
        self.joints = np.array(sorted(below_root), dtype=int)
        #: The character's size against a 1.7 m person (bone radii and markers follow it).
        self.size = size = self._size_factor(skeleton, role_of)
        cm = lambda r: r * size / skeleton.cm_per_unit  # noqa: E731
        self.bone_radius = np.array([cm(RADIUS_CM.get(role_of.get(p, ""), DEFAULT_RADIUS_CM)) for p, _ in self.bones])
        by_joint = {}
        for (p, j), r in zip(self.bones, self.bone_radius, strict=True):
            by_joint[p] = max(by_joint.get(p, 0.0), r)
            by_joint[j] = max(by_joint.get(j, 0.0), r)
        self.joint_radius = np.array([by_joint.get(j, cm(DEFAULT_RADIUS_CM)) for j in self.joints])
        self.head = next((j for j, r in role_of.items() if r == "head"), None)
        self.neck = next((j for j, r in role_of.items() if r == "neck"), None)
        if self.head is not None:
            self.joint_radius[list(self.joints).index(self.head)] = cm(HEAD_RADIUS_CM)

    @staticmethod
    def _size_factor(skeleton: Skeleton, role_of: dict[int, str]) -> float:
        """The rig's leg length against 80 cm, so that radii follow the character's size."""
        offsets = np.linalg.norm(skeleton.offsets, axis=1) * skeleton.cm_per_unit
        joint = {r: j for j, r in role_of.items()}
        legs = [offsets[joint[r]] for r in ("right_shin", "right_foot") if r in joint]
        return float(np.clip(sum(legs) / 80.0, 0.3, 3.0)) if len(legs) == 2 else 1.0

    def bone_transforms(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cylinder instances for positions (..., joints, 3): centres, wxyz, scales (flattened)."""
        a = positions[..., self.bones[:, 0], :].reshape(-1, 3)
        b = positions[..., self.bones[:, 1], :].reshape(-1, 3)
        delta = b - a
        length = np.linalg.norm(delta, axis=1)
        direction = np.where(length[:, None] > 1e-9, delta / np.maximum(length, 1e-9)[:, None], (0.0, 0.0, 1.0))
        radius = np.tile(self.bone_radius, len(a) // len(self.bones))
        scales = np.column_stack([radius, radius, length])
        return (a + b) / 2, quat_wxyz_from_z(direction), scales

    def joint_centres(self, positions: np.ndarray) -> np.ndarray:
        """Sphere centres: the joints, the head sphere moved up from the head joint."""
        centres = positions[self.joints].copy()
        if self.head is not None and self.neck is not None:
            up = positions[self.head] - positions[self.neck]
            n = np.linalg.norm(up)
            if n > 1e-9:
                k = list(self.joints).index(self.head)
                centres[k] += up / n * self.joint_radius[k] * 0.7
        return centres


def joint_colours(rig: Rig, effectors: list[int]) -> np.ndarray:
    """Every drawn joint's colour: the effectors' stand out."""
    colours = np.tile(JOINT_COLOUR, (len(rig.joints), 1))
    colours[np.isin(rig.joints, effectors)] = EFFECTOR_COLOUR
    return colours.astype(np.uint8)


class Body:
    """One body in a scene: a cylinder per bone and a sphere per joint (two instanced meshes),
    solid or, with `opacity`, translucent (a replay's real body, seen through)."""

    def __init__(
        self,
        scene: Any,
        rig: Rig,
        positions: np.ndarray,
        prefix: str,
        *,
        colour: tuple[int, int, int] = BODY_COLOUR,
        joint_colours: Any = JOINT_COLOUR,
        opacity: float | None = None,
    ) -> None:
        self.rig = rig
        self.m = rig.metres_per_unit
        cyl_v, cyl_f = cylinder_mesh()
        sph_v, sph_f = sphere_mesh()
        centres, wxyz, scales = rig.bone_transforms(positions)
        self._scales = scales
        seen_through = {} if opacity is None else {"opacity": opacity, "cast_shadow": False, "receive_shadow": False}
        self.bones = scene.add_batched_meshes_simple(
            f"{prefix}/bones", cyl_v, cyl_f, wxyz, centres * self.m, batched_scales=scales * self.m,
            batched_colors=colour, lod="off", **seen_through,
        )  # fmt: skip
        self.joints = scene.add_batched_meshes_simple(
            f"{prefix}/joints", sph_v, sph_f, np.tile((1.0, 0, 0, 0), (len(rig.joints), 1)),
            rig.joint_centres(positions) * self.m, batched_scales=rig.joint_radius * self.m,
            batched_colors=joint_colours, lod="off", **seen_through,
        )  # fmt: skip

    def draw(self, positions: np.ndarray) -> None:
        """The body at world `positions` (joints, 3), rig units."""
        centres, wxyz, scales = self.rig.bone_transforms(positions)
        self.bones.batched_positions = (centres * self.m).astype(np.float32)
        self.bones.batched_wxyzs = wxyz.astype(np.float32)
        if np.abs(scales - self._scales).max() > 1e-6 * max(1.0, float(np.abs(scales).max())):
            self._scales = scales
            self.bones.batched_scales = (scales * self.m).astype(np.float32)
        self.joints.batched_positions = (self.rig.joint_centres(positions) * self.m).astype(np.float32)


class Figure:
    """The character, its candidate ghosts and the target marker in one client's scene."""

    def __init__(self, scene: Any, rig: Rig, positions: np.ndarray, effector: int, prefix: str = "/posefield") -> None:
        self.rig = rig
        self.m = rig.metres_per_unit
        self.body = Body(scene, rig, positions, prefix, joint_colours=self._joint_colours(effector))
        self.bones, self.joints = self.body.bones, self.body.joints
        cyl_v, cyl_f = cylinder_mesh()
        g = MAX_GHOSTS * len(rig.bones)
        self.ghosts = scene.add_batched_meshes_simple(
            f"{prefix}/ghosts", cyl_v, cyl_f, np.tile((1.0, 0, 0, 0), (g, 1)), np.zeros((g, 3)),
            batched_scales=np.zeros((g, 3)), batched_colors=GHOST_COLOUR, batched_opacities=np.zeros(g),
            opacity=1.0, cast_shadow=False, receive_shadow=False, lod="off",
        )  # fmt: skip
        self.marker = scene.add_icosphere(
            f"{prefix}/target_marker", radius=rig.size * 2.5 / 100.0, color=REACHED_COLOUR
        )
        self._effector = effector
        self._reached: bool | None = True
        self._ghosts_on = True
        self._ghosts_empty = True

    def _joint_colours(self, effector: int) -> np.ndarray:
        return joint_colours(self.rig, [effector])

    def draw(self, positions: np.ndarray, target: np.ndarray, reached: bool, effector: int) -> None:
        """The character at world `positions` (joints, 3), the target marker (rig units)."""
        self.body.draw(positions)
        if effector != self._effector:
            self._effector = effector
            self.joints.batched_colors = self._joint_colours(effector)
        self.marker.position = tuple(float(v) for v in target * self.m)
        if reached != self._reached:
            self._reached = reached
            self.marker.color = REACHED_COLOUR if reached else OUT_OF_REACH_COLOUR

    def draw_ghosts(self, world_positions: np.ndarray, weights: np.ndarray) -> None:
        """Candidate poses (k, joints, 3), world, as ghosts whose opacity follows their importance."""
        k = min(len(weights), MAX_GHOSTS) if self._ghosts_on else 0
        if k == 0:
            if not self._ghosts_empty:
                self.ghosts.batched_opacities = np.zeros(MAX_GHOSTS * len(self.rig.bones), dtype=np.float32)
                self._ghosts_empty = True
            return
        order = np.argsort(-weights)[:k]
        padded = np.repeat(world_positions[order[:1]], MAX_GHOSTS, axis=0)
        padded[:k] = world_positions[order]
        centres, wxyz, scales = self.rig.bone_transforms(padded)
        w = weights[order] / max(float(weights[order].max()), 1e-12)
        per_ghost = np.zeros(MAX_GHOSTS)
        per_ghost[:k] = 0.1 + 0.4 * w
        self.ghosts.batched_positions = (centres * self.m).astype(np.float32)
        self.ghosts.batched_wxyzs = wxyz.astype(np.float32)
        self.ghosts.batched_scales = (scales * self.m * (0.8, 0.8, 1.0)).astype(np.float32)
        self.ghosts.batched_opacities = np.repeat(per_ghost, len(self.rig.bones)).astype(np.float32)
        self._ghosts_empty = False

    def show_ghosts(self, on: bool) -> None:
        self._ghosts_on = bool(on)


class Trackers:
    """A replay's trackers (the clip's own effectors, which the solver follows): a small sphere at
    each (inside the solved joint while it is on its tracker) and its axes, which turn with the
    tracker's rotation and stick out of the body."""

    def __init__(self, scene: Any, rig: Rig, positions: np.ndarray, rotations_xyzw: np.ndarray, prefix: str) -> None:
        self.m = rig.metres_per_unit
        sph_v, sph_f = sphere_mesh()
        n = len(positions)
        self.spheres = scene.add_batched_meshes_simple(
            f"{prefix}/spheres", sph_v, sph_f, np.tile((1.0, 0, 0, 0), (n, 1)), positions * self.m,
            batched_scales=np.full(n, rig.size * 0.025), batched_colors=EFFECTOR_COLOUR, lod="off",
            cast_shadow=False,
        )  # fmt: skip
        self.axes = scene.add_batched_axes(
            f"{prefix}/axes", wxyz_of(rotations_xyzw), positions * self.m,
            axes_length=rig.size * 0.2, axes_radius=rig.size * 0.008,
        )  # fmt: skip

    def draw(self, positions: np.ndarray, rotations_xyzw: np.ndarray) -> None:
        """The trackers at world `positions` (trackers, 3), rig units, turned by their world
        rotations (trackers, 4: x, y, z, w)."""
        at = (positions * self.m).astype(np.float32)
        self.spheres.batched_positions = at
        self.axes.batched_positions = at
        self.axes.batched_wxyzs = wxyz_of(rotations_xyzw).astype(np.float32)


class MatchMarks:
    """What a replay's match stage plays, drawn by the solved body: an arrow on the floor along
    the heading it gives the body (magenta) beside one along the real body's (green), a disc on
    the floor under each solved foot (red while the clip plants it, and so locks it; grey while it
    lifts it) and a label naming the clip and the time in it."""

    def __init__(self, scene: Any, rig: Rig, floor: float, joints: tuple[int, list[int]], prefix: str) -> None:
        """`floor`: the floor's height along up (rig units); `joints`: the root and the left and
        right foot joints (rig joints)."""
        self.m, self.rig = rig.metres_per_unit, rig
        self.up = np.eye(3)["xyz".index(rig.up)]
        self.floor = floor
        self.root, self.foot_joints = joints
        length = 0.7 * rig.size
        arrow = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, length]]])
        shape = {"shaft_radius": 0.015 * rig.size, "head_radius": 0.045 * rig.size, "head_length": 0.12 * rig.size}
        self.heading = scene.add_arrows(f"{prefix}/heading", arrow, MATCH_COLOUR, **shape)
        self.real_heading = scene.add_arrows(f"{prefix}/real_heading", arrow, REAL_COLOUR, **shape)
        cyl_v, cyl_f = cylinder_mesh()
        r, thin = 0.06 * rig.size, 0.006 * rig.size
        self.feet = scene.add_batched_meshes_simple(
            f"{prefix}/feet", cyl_v, cyl_f, quat_wxyz_from_z(np.tile(self.up, (2, 1))), np.zeros((2, 3)),
            batched_scales=np.tile((r, r, thin), (2, 1)), batched_colors=LIFTED_COLOUR, lod="off", cast_shadow=False,
        )  # fmt: skip
        self.label = scene.add_label(f"{prefix}/label", "", font_screen_scale=0.9, anchor="bottom-center")
        self._shown: bool | None = None

    def on_floor(self, p: np.ndarray) -> np.ndarray:
        """A world point (rig units) dropped onto the floor, in metres (a little above it)."""
        return (p - self.up * float(p @ self.up) + self.up * (self.floor + 0.5 / self.m / 100.0)) * self.m

    def draw(self, match: Any, real_forward: Any, solved: np.ndarray, real: np.ndarray) -> None:
        """The marks of `match` (a `MatchEntry`, or None: hidden) by the solved body's world
        positions `solved` and the real body's `real` (joints, 3; rig units), the real heading
        along `real_forward` (world)."""
        shown = match is not None
        if shown != self._shown:
            self._shown = shown
            for handle in (self.heading, self.real_heading, self.feet, self.label):
                handle.visible = shown
        if match is None:
            return
        root = self.root
        self.heading.position = tuple(self.on_floor(solved[root]))
        self.heading.wxyz = tuple(quat_wxyz_from_z(np.asarray(match.forward)[None])[0])
        self.real_heading.position = tuple(self.on_floor(real[root]))
        self.real_heading.wxyz = tuple(quat_wxyz_from_z(np.asarray(real_forward)[None])[0])
        self.feet.batched_positions = np.array([self.on_floor(solved[j]) for j in self.foot_joints], dtype=np.float32)
        colours = [PLANTED_COLOUR if planted else LIFTED_COLOUR for planted in match.planted]
        self.feet.batched_colors = np.array(colours, dtype=np.uint8)
        top = solved[self.rig.head] if self.rig.head is not None else solved[root]
        self.label.position = tuple(top * self.m + self.up * 0.25 * self.rig.size)
        self.label.text = f"{match.name.rsplit('/', 1)[-1]} · {match.time_s:.2f} s"


def wxyz_of(xyzw: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) from posefield's order (x, y, z, w) to viser's (w, x, y, z)."""
    return np.roll(np.asarray(xyzw, dtype=float), 1, axis=-1)


def add_ground(
    scene: Any, up: str, metres_per_unit: float, size_m: float = 8.0, centre_m: Any = (0.0, 0.0, 0.0)
) -> None:
    """The up direction and a ground grid at `centre_m` (the origin: height 0; a replay's: its
    clip's floor under the clip's path), `size_m` across (1 m sections, 10 cm cells)."""
    scene.set_up_direction("+y" if up == "y" else "+z")
    scene.add_grid(
        "/ground", width=size_m, height=size_m, plane="xz" if up == "y" else "xy", cell_size=0.1, section_size=1.0,
        plane_color=(235, 235, 235), plane_opacity=0.6, shadow_opacity=0.2,
        position=tuple(float(v) for v in centre_m),
    )  # fmt: skip
