"""IK solvers side by side on the same 9-DOF arm and the same targets: posefield, pinocchio, ikpy.

    python benchmarks/peers.py [--database train.pfdb] [--repeat 10] [--ikpy-solves N] [--json out.json]

The arm is posefield's `dls` chain (clavicle, upper arm, forearm: three ball joints, effector
Hand_R), the rest of the body at the neutral pose and the root at its default; peers_chain.py
rebuilds it for pinocchio (three spherical joints) and ikpy (nine revolute links). The script
first checks that every model puts the hand at the same place for the same configuration
(1e-6 cm, else it aborts), then times each solve with perf_counter_ns on two target sets:

- tracked: a figure-8 in the character's frontal plane, every solve warm-started from the last
  (one untimed lap first, so the timed laps start on the path);
- cold: random reachable targets (hand positions of seeded random configurations), each solved
  from the neutral configuration.

All DLS solvers share λ = 1.5 cm, tolerance 0.005 cm and 20 iterations at most. Prints one
table per target set with each solver's median time per solve as a multiple of posefield dls's.
Targets (the benchmark's issue): posefield dls at least 5x faster than pinocchio driven from
Python and 1000x faster than ikpy.

pinocchio's C++ loop is measured by peers_cpp.py (it builds a C++ program, so this script leaves it
out), side by side with posefield's core step in the same run:

    python benchmarks/peers_cpp.py [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from ikpy.chain import Chain
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parent))

from peers_chain import (
    Arm,
    Contender,
    IkpyContender,
    PinocchioArm,
    PinocchioContender,
    PosefieldContender,
    arm_of,
    deltas_from_euler,
    ikpy_angles,
    ikpy_chain,
    ikpy_hand,
    posefield_pose,
    reference_hand,
)
from splits import training_clips

import posefield
from posefield.build import build_database

DAMPING_CM = 1.5
TOLERANCE_CM = 0.005
MAX_ITERATIONS = 20
#: posefield calls a step "reached" within this distance of the target, cm.
REACHED_CM = 0.5
#: The models must agree this closely for the timings to compare the same problem, cm.
AGREEMENT_CM = 1e-6
TARGET_PINOCCHIO, TARGET_IKPY = 5.0, 1000.0
CPP_NOTE = (
    "pinocchio's C++ DLS loop is not timed here: python benchmarks/peers_cpp.py builds it and times it "
    "beside posefield's core step, in one run"
)


@dataclass
class Row:
    name: str
    solves: int
    median_us: float
    ratio: float
    mean_iterations: float | None
    median_error_cm: float
    max_error_cm: float
    reached: float
    #: Per timed solve (None where a solver does not say); compared, not written to the JSON.
    iterations: list = field(default_factory=list, repr=False)

    def numbers(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "iterations"}


def main() -> None:
    args = parse_args()
    started = time.perf_counter()
    db = posefield.PoseDatabase.load(args.database or build_default_database())
    solvers = make_solvers(db)
    arm = arm_of(solvers["posefield dls"])
    pinocchio, ikpy = PinocchioArm(arm), ikpy_chain(arm)
    effector = db.skeleton.names[arm.effector]
    print(f"arm: {' -> '.join(arm.names)} -> {effector}, three ball joints (9 DOF), body at neutral, root fixed")
    kinematics = check_kinematics(solvers["posefield dls"], arm, pinocchio, ikpy, np.random.default_rng(args.seed))
    contenders = [PosefieldContender(name, s) for name, s in solvers.items()]
    contenders += [PinocchioContender(pinocchio, DAMPING_CM, TOLERANCE_CM, MAX_ITERATIONS), IkpyContender(ikpy)]
    sets = {
        "tracked": (figure_eight(db, solvers["posefield dls"], args.path_points), True),
        "cold": (random_targets(arm, args.cold_targets, np.random.default_rng(args.seed + 1)), False),
    }
    report = {"database": str(args.database or "built from training_clips()"), "settings": settings(args, solvers)}
    report["kinematics"] = kinematics
    for set_name, (targets, warm) in sets.items():
        rows = [measure(c, targets, warm, args) for c in contenders]
        if warm:
            rows.insert(1, measure_follow(solvers["posefield dls"], targets, args.repeat))
        rows = with_ratios(rows)
        report[set_name] = {"targets": len(targets), "warm": warm, "rows": [r.numbers() for r in rows]}
        report[set_name]["acceptance"] = print_table(set_name, targets, warm, rows, args)
        report[set_name]["same_iterations_as_pinocchio"] = same_iterations(rows)
    notes = print_notes(kinematics, time.perf_counter() - started)
    report["notes"] = notes
    write_report(args.json, report)


def write_report(path: Path | None, report: dict) -> None:
    """The report as JSON at `path` (nothing when None)."""
    if path:
        path.write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {path}")


def show_notes(notes: list[str]) -> list[str]:
    """Prints `notes` after the tables; returns them for the report."""
    print()
    for note in notes:
        print(f"note: {note}")
    return notes


def argument_parser(repeat_help: str) -> argparse.ArgumentParser:
    """The options both peer benchmarks take: the database, laps, target sets, seed, report."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--database", type=Path, help="a pose database (default: build one from training_clips())")
    ap.add_argument("--repeat", type=int, default=10, help=repeat_help)
    ap.add_argument("--path-points", type=int, default=300)
    ap.add_argument("--cold-targets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="write every number here")
    return ap


def parse_args() -> argparse.Namespace:
    ap = argument_parser("timed laps of each target set, posefield and pinocchio")
    ap.add_argument("--ikpy-solves", type=int, default=None, help="ikpy solves per set (default: all targets)")
    return ap.parse_args()


def build_default_database() -> Path:
    out = Path(tempfile.mkdtemp()) / "train.pfdb"
    build_database(training_clips(), out, progress=False)
    return out


def make_solvers(db: posefield.PoseDatabase) -> dict[str, posefield.Solver]:
    """The peer problem is plain unweighted DLS: clavicle weight 1 and no per-iteration step cap
    (pinocchio's loop has none). The capped and apf rows show posefield as it ships."""
    shared = {"damping_cm": DAMPING_CM, "tolerance_cm": TOLERANCE_CM, "max_iterations": MAX_ITERATIONS}
    return {
        "posefield dls": posefield.Solver(db, "dls", clavicle_weight=1.0, max_ik_step_deg=1e6, **shared),
        "posefield dls, 20° step cap": posefield.Solver(db, "dls", clavicle_weight=1.0, **shared),
        "posefield apf (whole body)": posefield.Solver(db, "apf", **shared),
    }


def settings(args: argparse.Namespace, solvers: dict[str, posefield.Solver]) -> dict:
    return {
        "solvers": {name: s.settings for name, s in solvers.items()},
        "damping_cm": DAMPING_CM,
        "tolerance_cm": TOLERANCE_CM,
        "max_iterations": MAX_ITERATIONS,
        "repeat": args.repeat,
        "ikpy_solves": args.ikpy_solves,
        "seed": args.seed,
    }


def check_kinematics(
    solver: posefield.Solver, arm: Arm, pinocchio: PinocchioArm, ikpy: Chain, rng: np.random.Generator, count: int = 50
) -> dict:
    """Every model's hand for the same random configurations, against posefield's forward kinematics
    (Pose.positions) and the numpy reference; aborts if any strays by more than AGREEMENT_CM."""
    names = ["numpy reference", "pinocchio", "ikpy"]
    worst = {name: [0.0, 0.0] for name in names}
    solver_world = 0.0
    for _ in range(count):
        euler = rng.uniform(-np.pi / 3, np.pi / 3, (3, 3))
        deltas = deltas_from_euler(euler)
        solver.reset(posefield_pose(solver, arm, deltas))
        ours = solver.pose.positions("world")[arm.effector]
        reference = reference_hand(arm, deltas)
        hands = [reference, pinocchio.hand(pinocchio.configuration(deltas)), ikpy_hand(ikpy, ikpy_angles(euler))]
        for name, hand in zip(names, hands, strict=True):
            distances = (np.linalg.norm(hand - ours), np.linalg.norm(hand - reference))
            worst[name] = [max(w, float(d)) for w, d in zip(worst[name], distances, strict=True)]
        solver_world = max(solver_world, float(np.linalg.norm(np.array(solver.effector_position) - ours)))
    internal = posefield_internal(solver, arm, solver_world)
    print_kinematics(count, worst, internal)
    failed = [name for name in names if max(worst[name]) > AGREEMENT_CM]
    if failed:
        sys.exit(f"kinematic models disagree beyond {AGREEMENT_CM} cm: {', '.join(failed)}; timings would not compare")
    return {"configurations": count, "agreement_cm": AGREEMENT_CM, "max_distance_cm": worst, "posefield": internal}


def posefield_internal(solver: posefield.Solver, arm: Arm, solver_world: float) -> dict:
    """Where posefield disagrees with itself, apart from the peers: its database keeps quaternions as
    f32, and neither the neutral rotations nor the default root are renormalised when read."""
    solver.reset()
    neutral = solver.pose
    return {
        "effector_position_vs_pose_fk_cm": solver_world,
        "neutral_pose_fk_vs_peers_cm": float(
            np.linalg.norm(neutral.positions("world")[arm.effector] - reference_hand(arm, Rotation.identity(3)))
        ),
        "neutral_rotation_norm_error": float(np.abs(np.linalg.norm(neutral.rotations, axis=1) - 1).max()),
        "root_rotation_norm_error": float(abs(np.linalg.norm(solver.root[3:]) - 1)),
    }


def print_kinematics(count: int, worst: dict, internal: dict) -> None:
    print(f"kinematics: largest hand distance over {count} random configurations (±60° per axis), cm")
    print(f"  {'model':20s} {'to posefield Pose FK':>20s} {'to numpy reference':>20s}")
    for name, (to_ours, to_reference) in worst.items():
        print(f"  {name:20s} {to_ours:20.2e} {to_reference:20.2e}")
    verdict = "OK" if max(max(w) for w in worst.values()) <= AGREEMENT_CM else "FAILED"
    print(f"  all within {AGREEMENT_CM:g} cm: {verdict}")
    print("  posefield against itself (not a peer disagreement; see the notes):")
    lines = {
        "Solver.effector_position vs Pose FK, same configurations": "effector_position_vs_pose_fk_cm",
        "Pose FK at the solver's neutral pose vs the peers' neutral": "neutral_pose_fk_vs_peers_cm",
    }
    for label, key in lines.items():
        print(f"    {label:58s} {internal[key]:.2e}")


def figure_eight(db: posefield.PoseDatabase, solver: posefield.Solver, points: int) -> np.ndarray:
    """A figure-8, 25 cm tall and 12.5 cm wide, in the frontal plane (up and the shoulder-to-shoulder
    direction) around the middle of the database's reach volume."""
    # The reach volume in the world (the root where it stands): the database's own effector
    # positions are in the character frame, whose axes are not the root joint's.
    middle = np.asarray(solver.reach_volume)[:, 0].mean(axis=0)
    up = np.zeros(3)
    up["xyz".index(db.skeleton.up[-1])] = -1.0 if db.skeleton.up.startswith("-") else 1.0
    lateral = shoulder_line(solver)
    lateral = lateral - (lateral @ up) * up
    lateral /= np.linalg.norm(lateral)
    t = np.linspace(0.0, 2 * np.pi, points, endpoint=False)
    return middle + np.outer(12.5 * np.sin(t), up) + np.outer(6.25 * np.sin(2 * t), lateral)


def shoulder_line(solver: posefield.Solver) -> np.ndarray:
    solver.reset()
    roles, skeleton = solver.pose.skeleton.roles, solver.pose.skeleton
    positions = solver.pose.positions("world")
    left, right = (skeleton.joint(str(roles[f"{side}_upper_arm"])) for side in ("left", "right"))
    return positions[left] - positions[right]


def random_targets(arm: Arm, count: int, rng: np.random.Generator) -> np.ndarray:
    """Hand positions of random configurations, ±60° per Euler angle: reachable by construction."""
    return np.array(
        [reference_hand(arm, deltas_from_euler(rng.uniform(-np.pi / 3, np.pi / 3, (3, 3)))) for _ in range(count)]
    )


def measure(contender: Contender, targets: np.ndarray, warm: bool, args: argparse.Namespace) -> Row:
    """Times every solve; errors are each model's own forward kinematics against the target."""
    slow = isinstance(contender, IkpyContender)
    repeat = 1 if slow else args.repeat
    timed = targets[: args.ikpy_solves] if slow and args.ikpy_solves else targets
    times, errors, iterations = [], [], []
    contender.start()
    if warm:
        # An untimed lap of the closed path: the timed laps then start from the solution at its end.
        for target in targets:
            contender.solve(target)
    for _ in range(repeat):
        for target in timed:
            if not warm:
                contender.start()
            begin = time.perf_counter_ns()
            contender.solve(target)
            times.append(time.perf_counter_ns() - begin)
            errors.append(float(np.linalg.norm(contender.hand() - target)))
            iterations.append(contender.iterations())
    return summary(contender.name, times, errors, iterations)


def measure_follow(solver: posefield.Solver, targets: np.ndarray, repeat: int) -> Row:
    """The tracked path through Solver.follow: the loop over steps runs in the core, no Python per step."""
    solver.reset()
    solver.follow(targets)
    times, errors = [], []
    effector = solver.pose.skeleton.joint(solver.effector)
    for _ in range(repeat):
        begin = time.perf_counter_ns()
        motion = solver.follow(targets)
        times.extend([(time.perf_counter_ns() - begin) / len(targets)] * len(targets))
        errors.extend(np.linalg.norm(motion.positions("world")[:, effector] - targets, axis=1).tolist())
    return summary("posefield dls, follow() (per step)", times, errors, [None])


def summary(name: str, times: list, errors: list[float], iterations: list) -> Row:
    counted = [i for i in iterations if i is not None]
    return Row(
        name=name,
        solves=len(errors),
        median_us=float(np.median(times)) / 1e3,
        ratio=float("nan"),
        mean_iterations=float(np.mean(counted)) if counted else None,
        median_error_cm=float(np.median(errors)),
        max_error_cm=float(np.max(errors)),
        reached=float(np.mean(np.array(errors) <= REACHED_CM)),
        iterations=iterations,
    )


def with_ratios(rows: list[Row]) -> list[Row]:
    base = rows[0].median_us
    for row in rows:
        row.ratio = row.median_us / base
    return rows


def print_table(set_name: str, targets: np.ndarray, warm: bool, rows: list[Row], args: argparse.Namespace) -> dict:
    how = "warm-started from the previous solve" if warm else "each from the neutral configuration"
    print(f"\n{set_name}: {len(targets)} targets, {how}")
    print(
        f"{'solver':36s} {'solves':>6s} {'median µs':>10s} {'x dls':>8s} {'iters':>6s} "
        f"{'med err cm':>10s} {'max err cm':>10s} {'reached':>7s}"
    )
    for r in rows:
        iters = f"{r.mean_iterations:6.2f}" if r.mean_iterations is not None else f"{'-':>6s}"
        print(
            f"{r.name:36s} {r.solves:6d} {r.median_us:10.2f} {r.ratio:8.1f} {iters} "
            f"{r.median_error_cm:10.2e} {r.max_error_cm:10.2e} {r.reached:7.1%}"
        )
    ikpy_solves = next(r for r in rows if r.name == IkpyContender.NAME).solves
    subset = f"{ikpy_solves} of the {len(targets)} targets (--ikpy-solves)" if ikpy_solves < len(targets) else "them"
    print(f"  the other solvers did {args.repeat} timed laps of the targets, ikpy solved {subset} once")
    same = same_iterations(rows)
    print(f"  posefield dls and pinocchio ran the same number of iterations on {same:.1%} of the solves")
    return acceptance(rows)


def same_iterations(rows: list[Row]) -> float:
    """Plain DLS on identical kinematics should take identical iterations: the share where it does."""
    ours, peer = rows[0].iterations, next(r for r in rows if r.name == PinocchioContender.NAME).iterations
    return float(np.mean([a == b for a, b in zip(ours, peer, strict=True)]))


def acceptance(rows: list[Row]) -> dict:
    by_name = {r.name: r for r in rows}
    checks = {
        "pinocchio/ours-dls": (by_name[PinocchioContender.NAME].ratio, TARGET_PINOCCHIO),
        "ikpy/ours-dls": (by_name[IkpyContender.NAME].ratio, TARGET_IKPY),
    }
    result = {}
    for label, (ratio, target) in checks.items():
        passed = ratio >= target
        print(f"  {label:20s} {ratio:10.1f}x  (target >= {target:g}x)  {'PASS' if passed else 'FAIL'}")
        result[label] = {"ratio": ratio, "target": target, "passed": passed}
    return result


def print_notes(kinematics: dict, elapsed_s: float) -> list[str]:
    internal = kinematics["posefield"]
    notes = [
        CPP_NOTE,
        "times include the Python call into each library and one perf_counter_ns pair (about 0.1 µs)",
        "errors: each model's own hand position against the target; ikpy stops on scipy's least_squares "
        "tolerances (1e-8, relative), the DLS solvers at 0.005 cm",
        f"posefield's neutral rotations are f32 values not renormalised in f64 (|q|-1 up to "
        f"{internal['neutral_rotation_norm_error']:.1e}), so its FK is not exactly rigid: built from normalised "
        f"rotations, the peers agree with it to {kinematics['max_distance_cm']['pinocchio'][0]:.1e} cm, and at "
        f"its unnormalised neutral pose (where every cold solve starts) to "
        f"{internal['neutral_pose_fk_vs_peers_cm']:.1e} cm",
        f"posefield's Solver places its root with the f32 root quaternion, not renormalised (|q|-1 = "
        f"{internal['root_rotation_norm_error']:.1e}): its effector_position strays from its own Pose FK by up to "
        f"{internal['effector_position_vs_pose_fk_cm']:.1e} cm; both are far below the 0.005 cm tolerance",
        f"total run {elapsed_s:.1f} s",
    ]
    return show_notes(notes)


if __name__ == "__main__":
    main()
