"""What the match stage plays along a clip (`posefield view DB --replay CLIP --effectors
head,right_hand,left_hand --motion-matching`, without the viewer): the library clip and the time in
it, the feet it plants and the heading it gives, every quarter of a second, then how long its plays
last, how often each foot is planted against the real body's feet, and the heading against the
real body's.

    python benchmarks/match_replay.py three.pfdb ../shared/motion/cmu-cc/005_01.bvh
"""

from __future__ import annotations

import argparse

import numpy as np

from posefield import PoseDatabase
from posefield.evaluate import THREE_POINT
from posefield.viewer.replay import Replay, match_switches

#: A real foot is planted below this speed along the floor and this close to it (the core's
#: `eval::PLANTED_SPEED_CM_S` and `PLANTED_HEIGHT_CM`, as the evaluation's foot skate reads it).
PLANTED_CM_S, PLANTED_HEIGHT_CM = 30.0, 12.0


def entry_rows(replay: Replay, every_s: float = 0.25) -> list[str]:
    """One line per `every_s` seconds of the clip: what the match plays there."""
    fps, rows = 1.0 / replay.frame_time, []
    for f in range(0, replay.frames, max(round(every_s * fps), 1)):
        m = replay.matches[f]
        if m is None:
            rows.append(f"{f:5d} {f / fps:6.2f} s  (no match)")
            continue
        feet = ("L" if m.planted[0] else "-") + ("R" if m.planted[1] else "-")
        rows.append(
            f"{f:5d} {f / fps:6.2f} s  {m.name.rsplit('/', 1)[-1]:48s} at {m.time_s:6.2f} s  feet {feet}  "
            f"heading {m.heading_deg:+6.1f}°"
        )
    return rows


def play_lengths_s(replay: Replay) -> np.ndarray:
    """How long each play lasted before the next match took over, seconds."""
    lengths, run, last = [], 0, None
    for m in replay.matches:
        if m is None:
            last = None
            continue
        if last is not None and (m.clip != last.clip or abs(m.time_s - last.time_s - replay.frame_time) > 1e-6):
            lengths.append(run)
            run = 0
        run, last = run + 1, m
    return np.array([*lengths, run]) * replay.frame_time


def real_planted(replay: Replay, role: str) -> np.ndarray:
    """Whether the real foot is planted at each frame after the first, as the evaluation reads it:
    slower than 30 cm/s along the floor and within 12 cm of it."""
    s = replay.skeleton
    up, cm = "xyz".index(s.up), s.cm_per_unit
    p = replay.real[:, s.joint(s.roles[role])] * cm
    v = np.diff(p, axis=0) / replay.frame_time
    v[:, up] = 0.0
    return (np.linalg.norm(v, axis=1) <= PLANTED_CM_S) & (p[1:, up] - replay.floor * cm <= PLANTED_HEIGHT_CM)


def summary_rows(replay: Replay) -> list[str]:
    matched = [m for m in replay.matches if m is not None]
    lengths = play_lengths_s(replay)
    rows = [
        f"{len(matched)} of {replay.frames} frames matched; {match_switches(replay.matches, replay.frame_time)} new "
        f"matches; plays last {np.median(lengths):.2f} s (median), {lengths.max():.2f} s (longest); "
        f"{len({m.clip for m in matched})} library clips played"
    ]
    for k, role in enumerate(("left_foot", "right_foot")):
        ours = np.array([m is not None and m.planted[k] for m in replay.matches[1:]])
        real = real_planted(replay, role)
        rows.append(
            f"{role}: planted {ours.mean():.0%} of the frames (the real foot {real.mean():.0%}), "
            f"agreeing on {(ours == real).mean():.0%}, {np.abs(np.diff(ours.astype(int))).sum()} changes"
        )
    heading = np.abs([m.heading_deg for m in matched])
    median, p95 = np.median(heading), np.percentile(heading, 95)
    rows.append(f"heading against the real body's: median {median:.1f}°, p95 {p95:.1f}°")
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("database", help="a database of the head and both hands (with a motion index)")
    parser.add_argument("clip", help="the clip whose trackers are followed")
    args = parser.parse_args()
    replay = Replay(PoseDatabase.load(args.database), args.clip, effectors=list(THREE_POINT), motion_matching=True)
    print(replay.describe())
    print("\n".join(entry_rows(replay) + summary_rows(replay)))


if __name__ == "__main__":
    main()
