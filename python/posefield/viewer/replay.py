"""A replay (`posefield view DB --replay CLIP`): a clip's own trackers followed by the solver, the
solved body beside the real one, and the evaluation's figures as it plays.

    >>> from posefield.viewer.replay import Replay
    >>> replay = Replay(db, "walk.bvh", effectors=["head", "right_hand", "left_hand"])  # doctest: +SKIP
    >>> replay.figures_until(replay.frames - 1)  # doctest: +SKIP

The clip is solved once, up front, by the evaluation's own per-frame loop (`_core.track_clip`,
called as `posefield.evaluate` calls it), so the figures the viewer shows are the figures
`posefield eval` reports on that clip, not a second solve that might drift from it. What is played
back is that recorded solve: its body rotations and roots become rig poses (`solved_positions`),
whose joints' world positions come from the core's forward kinematics for every frame at once.
`Playback` is one client's clock over those frames (play, pause, a frame to look at, looping).
With `motion_matching` (a three-point replay), the same solve records what the match stage played
at every frame (`track_clip(..., keep_matches=True)`): `matches` holds one `MatchEntry` (or None)
per frame. Nothing here knows viser.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from posefield._core import InvalidInputError, Motion, PoseDatabase, PosefieldError, read_library_clips, track_clip
from posefield.clips import sample_clips
from posefield.evaluate import THREE_POINT, check_methods, check_three_point, protocol_modes, solver_effectors
from posefield.viewer.inputs import as_number
from posefield.viewer.paced_loop import PacedLoop

#: A playback is drawn at most this often (a 120 fps clip shows every other frame while playing).
MAX_DRAW_HZ = 60.0
#: A clock this close to a frame (in frames) is on it: sums of frame times do not land exactly.
EPSILON = 1e-6


@dataclass(frozen=True)
class Measured:
    """One figure of the panel: the track's per-frame key, and the statistic the evaluation
    reports of it over a clip (`mean` over the frames that have it, or the `p95` of them)."""

    label: str
    key: str
    unit: str
    statistic: str


#: The body in the world, as the three-point protocol (and every full-body run) reports it.
BODY_FIGURES = (
    Measured("MPJPE", "body_mpjpe_cm", "cm", "mean"),
    Measured("Hand error (H-PE)", "body_hand_cm", "cm", "mean"),
    Measured("Root error", "body_root_cm", "cm", "mean"),
    Measured("Heading error", "heading_error_deg", "°", "p95"),
    Measured("Velocity error (MPJVE)", "body_velocity_cm_s", "cm/s", "mean"),
    Measured("Trackers' error", "effector_error_cm", "cm", "p95"),
)
#: With the root given every frame: the shared protocol's figures (the body in the root's space).
ROOT_GIVEN_FIGURES = (
    Measured("Effector error", "effector_error_cm", "cm", "p95"),
    Measured("MPJPE upper body", "mpjpe_upper_cm", "cm", "mean"),
    Measured("MPJPE", "mpjpe_cm", "cm", "mean"),
    Measured("Velocity error (MPJVE)", "body_velocity_cm_s", "cm/s", "mean"),
)


@dataclass(frozen=True)
class MatchEntry:
    """What the match stage played at one frame: the library clip (its source file and its place
    in the motion index), the index frame and the time there, whether the clip plants the left and
    the right foot (locked where it landed), the heading it gave the body (`forward`: along the
    floor, world) and that heading against the real body's (degrees about up)."""

    name: str
    clip: int
    frame: float
    time_s: float
    planted: tuple[bool, bool]
    forward: np.ndarray
    heading_deg: float


def match_entries(db: PoseDatabase, track: dict) -> list[MatchEntry | None]:
    """Each frame's `MatchEntry` from a track kept with `keep_matches` (None where nothing
    matched); the clip's name is its file among the database's sources."""
    names = [s["path"] for s in db.header["sources"]]
    out: list[MatchEntry | None] = []
    for f, source in enumerate(np.asarray(track["match_source"])):
        if source < 0:
            out.append(None)
            continue
        out.append(
            MatchEntry(
                names[source] if source < len(names) else f"source {source}",
                int(track["match_clip"][f]),
                float(track["match_frame"][f]),
                float(track["match_time_s"][f]),
                (bool(track["match_planted"][f, 0]), bool(track["match_planted"][f, 1])),
                np.asarray(track["match_forward"][f], dtype=float),
                float(track["match_heading_deg"][f]),
            )
        )
    return out


def match_switches(matches: Sequence[MatchEntry | None], frame_time: float) -> int:
    """How many times the match stage took a new match after its first: another clip, or a jump
    within the one playing (a play moves on by `frame_time` seconds a frame)."""
    switches, last = 0, None
    for m in matches:
        if m is not None and last is not None:
            switches += m.clip != last.clip or abs(m.time_s - last.time_s - frame_time) > 1e-6
        last = m
    return switches


def read_clip(clip: str | Path | Motion, overrides: dict | None = None) -> tuple[str, Motion]:
    """The clip as the evaluation reads it (the same reader, so the same motion), and its name;
    one animation of a file (the first of a glTF file of several)."""
    if isinstance(clip, Motion):
        return "clip", clip
    if Path(clip).is_dir():
        raise InvalidInputError(f"{clip}: a folder; --replay takes one clip file (BVH or glTF)")
    (name, path), *_ = sample_clips([clip])
    ((motion, _),) = read_library_clips([(name, path)], **(overrides or {}))
    return name, motion


def replay_modes(db: PoseDatabase, name: str, motion: Motion, effectors: Sequence[str] | None, full_body: bool):
    """The protocol a replay runs and its modes, as `posefield eval` would: the three-point one
    when the effectors are the head and both hands (in any order), else the shared one with the
    effectors (the database's first by default) and, with `full_body`, a free root."""
    three = bool(effectors) and set(effectors or ()) == set(THREE_POINT)
    names = list(THREE_POINT) if three else solver_effectors(db, effectors)
    if set(names) == set(THREE_POINT):
        check_three_point(db, name, motion)
        return ("three-point", *protocol_modes("three-point", None, True, True, True))
    return ("posefield", *protocol_modes("posefield", names, full_body, full_body, False))


def body_joints_of(skeleton) -> list[int]:
    """The rig joint of each of the solver's body joints, in the core's order (its compact body):
    the root, then every joint on the way from it to a role's joint, in rig order."""
    parents, root = skeleton.parents, skeleton.root
    keep = np.zeros(len(parents), dtype=bool)
    keep[root] = True
    for joint in skeleton.roles.values():
        for k in [skeleton.joint(n) for n in ([joint] if isinstance(joint, str) else joint)]:
            while k >= 0 and not keep[k]:
                keep[k] = True
                k = int(parents[k])
    below = below_root(skeleton)
    return [root] + [j for j in range(len(parents)) if keep[j] and below[j] and j != root]


def below_root(skeleton) -> np.ndarray:
    """Which joints hang from the root (the root included): the ones a body is drawn with."""
    parents = skeleton.parents
    below = np.zeros(len(parents), dtype=bool)
    below[skeleton.root] = True
    for j in range(len(parents)):  # parents come before children
        below[j] |= parents[j] >= 0 and below[parents[j]]
    return below


def solved_positions(motion: Motion, rotations: np.ndarray, roots: np.ndarray) -> np.ndarray:
    """World positions (frames, joints, 3) of the recorded solve: body rotations (frames, body
    joints, 4) and world roots (frames, 7) on the clip's rig, the other joints (fingers, helpers)
    at the clip's first frame, as the solver's character holds them. The joints above the root
    are collapsed onto it (never drawn), so the root's world transform is its local one."""
    skeleton = motion.skeleton
    body = body_joints_of(skeleton)
    frames, joints = rotations.shape[:2]
    if joints != len(body):
        raise PosefieldError(
            f"cannot draw the solved body: the solve moved {joints} joints and the rig's body has {len(body)}"
        )
    r = np.repeat(motion.rotations[:1], frames, axis=0)
    t = np.repeat(motion.translations[:1], frames, axis=0)
    above = ~below_root(skeleton)
    r[:, above], t[:, above] = (0.0, 0.0, 0.0, 1.0), 0.0
    r[:, body[1:]] = rotations[:, 1:]
    r[:, skeleton.root], t[:, skeleton.root] = roots[:, 3:], roots[:, :3]
    return Motion(skeleton, r, t, motion.frame_time).world_positions()


def clip_floor(motion: Motion, world: np.ndarray) -> float:
    """The clip's floor along its up axis (rig units), as the evaluation finds it: a low
    percentile of the feet's lowest point; 0 for a rig without feet."""
    roles = motion.skeleton.roles
    feet = [motion.skeleton.joint(roles[r]) for r in ("left_foot", "left_toe", "right_foot", "right_toe") if r in roles]
    if not feet or not len(world):
        return 0.0
    lows = np.sort(world[:, feet, "xyz".index(motion.skeleton.up)].min(axis=1))
    return float(lows[len(lows) // 20])


class Replay:
    """A clip solved as `posefield eval` solves it, ready to play: the solved body, the real one,
    the trackers (the clip's own effectors) and the per-frame figures. Shared by every client."""

    def __init__(
        self,
        db: PoseDatabase,
        clip: str | Path | Motion,
        *,
        method: str = "apf",
        effectors: Sequence[str] | None = None,
        full_body: bool = False,
        overrides: dict | None = None,
        motion_matching: bool = False,
    ) -> None:
        check_methods([method])
        self.db, self.method = db, method
        self.name, self.motion = read_clip(clip, overrides)
        if self.motion.num_frames == 0:
            raise InvalidInputError(f"{self.name}: the clip has no frames to replay")
        self.protocol, names, full, free, orientation = replay_modes(db, self.name, self.motion, effectors, full_body)
        self.effectors, self.full_body, self.free_root, self.orientation = list(names), full, free, orientation
        if motion_matching and self.protocol != "three-point":
            raise InvalidInputError(
                "--motion-matching plays the body below a headset and two controllers: replay with "
                "--effectors " + ",".join(THREE_POINT)
            )
        modes = {"effectors": self.effectors, "full_body": full, "free_root": free}
        modes |= {"motion_matching": True, "keep_matches": True} if motion_matching else {}
        #: The evaluation's per-frame record of the clip (`_core.track_clip`).
        self.track = track_clip(
            db, self.motion, method, label=self.name, keep_rotations=True, orientation=orientation, **modes
        )
        self.motion_matching = motion_matching
        #: With `motion_matching`: what the match stage played at each frame (None: nothing).
        self.matches = match_entries(db, self.track) if motion_matching else []
        self.skeleton = self.motion.skeleton
        #: The real body and the solved one, (frames, joints, 3), world, rig units.
        self.real = self.motion.world_positions()
        self.solved = solved_positions(self.motion, self.track["rotations"], self.track["roots"])
        joints = [self.skeleton.joint(e) for e in self.effectors]
        #: The trackers: the clip's own effectors, (frames, effectors, 3) and their world rotations (x, y, z, w).
        self.targets = self.real[:, joints]
        self.target_rotations = self.motion.world_rotations()[:, joints]
        self.floor = clip_floor(self.motion, self.real)
        self.measured = BODY_FIGURES if full else ROOT_GIVEN_FIGURES

    @property
    def frames(self) -> int:
        return self.motion.num_frames

    @property
    def frame_time(self) -> float:
        return self.motion.frame_time

    def figures_until(self, frame: int) -> list[tuple[Measured, float, float]]:
        """Each figure at `frame` (the worst effector's, for the effectors' error; NaN where the
        frame has none: a velocity at the first frame) and over the frames up to it, as the
        evaluation takes it over a clip: so at the last frame, the clip's own figure."""
        f = min(max(int(frame), 0), self.frames - 1)
        out = []
        for m in self.measured:
            values = np.asarray(self.track[m.key], dtype=float)
            now = float(np.max(values[f])) if values.ndim > 1 else float(values[f])
            seen = values[: f + 1].reshape(-1)
            seen = seen[~np.isnan(seen)]
            if not seen.size:
                so_far = math.nan
            else:
                so_far = float(seen.mean()) if m.statistic == "mean" else float(np.percentile(seen, 95))
            out.append((m, now, so_far))
        return out

    def describe(self) -> str:
        """What is replayed, in one line."""
        if self.protocol == "three-point":
            how = "three-point: the head and both hands with their rotations, only the first frame's root given"
        elif self.free_root:
            how = f"{', '.join(self.effectors)}, full body: only the first frame's root given"
        else:
            how = f"{', '.join(self.effectors)}, the root given every frame"
        if self.motion_matching:
            how += "; motion matching on"
        return f"{self.name} ({self.frames} frames at {1 / self.frame_time:.0f} fps; {self.method}, {how})"

    def match_at(self, frame: int) -> MatchEntry | None:
        """What the match stage played at `frame` (None without motion matching or a match)."""
        return self.matches[min(max(int(frame), 0), self.frames - 1)] if self.matches else None

    def real_forward(self, frame: int) -> np.ndarray | None:
        """The real body's heading at `frame` as the evaluation reads it (its root's), along the
        floor, world: the match's forward turned back by its heading against the real one."""
        m = self.match_at(frame)
        if m is None:
            return None
        return turned_about(m.forward, up_vector(self.skeleton), -math.radians(m.heading_deg))


def up_vector(skeleton) -> np.ndarray:
    return np.eye(3)["xyz".index(skeleton.up)]


def turned_about(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
    """`v` turned by `angle` radians about the unit `axis` (right-handed: Rodrigues' formula)."""
    c, s = math.cos(angle), math.sin(angle)
    return v * c + np.cross(axis, v) * s + axis * float(axis @ v) * (1.0 - c)


def where_it_goes(replay: Replay) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Where the clip's root travels on the floor (metres): the middle of its path, the path's
    main direction (the character's forward at the first frame for a clip that stays put), its
    length, and that first forward direction."""
    m, up = replay.skeleton.cm_per_unit / 100.0, up_vector(replay.skeleton)
    flat = root_on_floor(replay)
    middle = (flat.min(axis=0) + flat.max(axis=0)) / 2
    roles, first = replay.skeleton.roles, replay.real[0] * m
    sides = [replay.skeleton.joint(roles[r]) for r in ("left_thigh", "right_thigh") if r in roles]
    forward = np.cross(first[sides[0]] - first[sides[1]], up) if len(sides) == 2 else np.cross(up, np.eye(3)[0])
    forward /= max(float(np.linalg.norm(forward)), 1e-9)
    _, _, axes = np.linalg.svd(flat - flat.mean(axis=0), full_matrices=False)
    length = float(np.ptp((flat - middle) @ axes[0])) if len(flat) > 1 else 0.0
    main = axes[0] if length > 0.5 else forward
    return middle, main, length, forward


def replay_camera(replay: Replay) -> tuple[np.ndarray, np.ndarray]:
    """Where a replay is first looked at from (metres): its first frame, from the character's
    front and right for a clip that stays put, from the front side of its path for one that
    travels (the view then follows the body: `root_on_floor`)."""
    up = up_vector(replay.skeleton)
    _, main, length, forward = where_it_goes(replay)
    root = replay.real[0, replay.skeleton.root] * replay.skeleton.cm_per_unit / 100.0
    look_at = root + 0.2 * up
    if length <= 0.5:
        left = np.cross(up, forward)
        return look_at, look_at + 1.9 * forward - 0.8 * left + 0.3 * up
    across = np.cross(up, main)
    across *= 1.0 if across @ forward >= 0 else -1.0
    ahead = main if main @ forward >= 0 else -main
    return look_at, look_at + 2.2 * across + 0.8 * ahead + 0.5 * up


def root_on_floor(replay: Replay) -> np.ndarray:
    """The real root's point on the floor plane, every frame (frames, 3), metres: what a view
    that follows the body moves by."""
    up = up_vector(replay.skeleton)
    roots = replay.real[:, replay.skeleton.root] * replay.skeleton.cm_per_unit / 100.0
    return roots - np.outer(roots @ up, up)


def replay_ground(replay: Replay) -> tuple[np.ndarray, float]:
    """The ground under a replay (metres): at the clip's floor, under the middle of its path, and
    wide enough for the whole path."""
    m, up = replay.skeleton.cm_per_unit / 100.0, up_vector(replay.skeleton)
    middle, _, length, _ = where_it_goes(replay)
    return middle + up * replay.floor * m, max(8.0, length + 4.0)


class Playback(PacedLoop):
    """One client's clock over a replay: the frame shown, playing or paused, looping or not. A
    background loop advances it in real time at the clip's frame rate (drawn at most
    `MAX_DRAW_HZ` times a second) and hands each new frame to `on_frame`."""

    def __init__(
        self, frames: int, frame_time: float, on_frame: Callable[[int], None] | None = None, name: str = "replay"
    ) -> None:
        self.frames, self.frame_time = int(frames), float(frame_time)
        self.tick_hz = min(1.0 / self.frame_time, MAX_DRAW_HZ)
        self.on_frame, self.name = on_frame, name
        self._lock = threading.Lock()
        self._at = 0.0  # where the clock is, in frames (fractional between two)
        self._playing, self._looping = True, True
        self._drawn: tuple[int, bool] | None = None
        PacedLoop.__init__(self)

    @property
    def frame(self) -> int:
        with self._lock:
            return self._frame_at()

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def looping(self) -> bool:
        return self._looping

    def _frame_at(self) -> int:
        return min(math.floor(self._at + EPSILON), self.frames - 1)

    def set_frame(self, value) -> int:
        """Shows frame `value` (clamped to the clip; a non-number raises InvalidMessage)."""
        f = round(as_number(value, 0, self.frames - 1))
        with self._lock:
            self._at = float(f)
        return f

    def set_playing(self, on: bool) -> None:
        with self._lock:
            if on and not self._looping and self._frame_at() == self.frames - 1:
                self._at = 0.0  # played to its end: play starts it again
            self._playing = bool(on)

    def set_looping(self, on: bool) -> None:
        self._looping = bool(on)

    def advance(self, dt: float) -> int:
        """Moves the clock on by `dt` seconds while playing (back to the start at the end when
        looping, else stopping at the last frame); returns the frame now."""
        with self._lock:
            if self._playing:
                self._at += dt / self.frame_time
                if self._looping and self._at + EPSILON >= self.frames:
                    self._at = max((self._at + EPSILON) % self.frames - EPSILON, 0.0)
                elif not self._looping and self._at + EPSILON >= self.frames - 1:
                    self._at, self._playing = float(self.frames - 1), False
            return self._frame_at()

    def _hz(self) -> float:
        return self.tick_hz

    def _tick(self) -> None:
        frame = self.advance(1.0 / self.tick_hz)
        shown = (frame, self._playing)  # a clip played to its end is drawn once more, stopped
        if shown != self._drawn and self.on_frame is not None:
            self._drawn = shown
            self.on_frame(frame)

    def _doing(self) -> str:
        return "drawing a frame"
