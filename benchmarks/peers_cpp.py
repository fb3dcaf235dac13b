"""pinocchio's C++ DLS loop and posefield's core dls step, measured side by side in one run.

    pip install -e ".[bench]"      # pin (pinocchio with its C++ headers and CMake config), cmeel-eigen, ...
    python benchmarks/peers_cpp.py [--database train.pfdb] [--repeat 10] [--rounds 5] [--json out.json]

Needs cmake and a C++17 compiler (ninja if present). The script builds benchmarks/peers_cpp/ (the
loop of pinocchio's documented inverse-kinematics example, position task, unit step: see dls.cpp)
against the `pin` wheel's pinocchio into benchmarks/peers_cpp/build (git-ignored; --build-dir to
move it), Release, -O3, generic x86-64 (CMakeLists.txt says why not -march=native).

The problem is peers.py's: posefield's 9-DOF arm (clavicle, upper arm, forearm: three ball joints,
effector the right hand), λ = 1.5 cm, tolerance 0.005 cm, at most 20 iterations, and its two
target sets, tracked (a figure-8, warm-started, after one untimed lap) and cold (random reachable
targets, each from the neutral configuration). The arm goes to the C++ program as the joint
placements of peers_chain.PinocchioArm in a text file with the targets; the program first writes
its hand for the neutral and 50 random configurations, which must match posefield's forward
kinematics to 1e-6 cm (else this aborts), then times every solve with std::chrono::steady_clock.

posefield's figures are its core's own per-step times (`_core.track_path`, timed in Rust with
Instant, no Python inside), for dls with peers.py's plain settings and for apf as it ships; a cold
dls solve is the second step of a fresh core solver whose first, untimed, targets the neutral hand
(0 iterations: the arm stays at neutral), a cold apf solve the first step of one (apf's first step
after a reset is its cold start by design: no smoothing). Iteration counts come
from an untimed replay through Solver.step whose errors must equal the core's exactly.

The C++ program and posefield's core take turns: --rounds turns of the C++ program on both sets,
then posefield's core on both, --repeat / --rounds timed laps each (after a first C++ run whose
output gives the kinematics check and whose timings are dropped), so that a shared machine's
shifting load falls on both alike. The tables give each solver's median and p99 µs per solve over
all its turns and each median as a multiple of posefield dls's, with mean iterations and errors.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from peers import (
    AGREEMENT_CM,
    DAMPING_CM,
    MAX_ITERATIONS,
    REACHED_CM,
    TOLERANCE_CM,
    argument_parser,
    build_default_database,
    figure_eight,
    random_targets,
    show_notes,
    write_report,
)
from peers_chain import (
    Arm,
    Contender,
    PinocchioArm,
    PinocchioContender,
    PosefieldContender,
    arm_of,
    deltas_from_euler,
    posefield_pose,
)

import posefield
from posefield import _core

SOURCE = Path(__file__).resolve().parent / "peers_cpp"
#: posefield dls as peers.py's plain-DLS row (clavicle weight 1, no step cap); apf as it ships.
PLAIN_DLS = {"clavicle_weight": 1.0, "max_ik_step_deg": 1e6}
SHARED = {"damping_cm": DAMPING_CM, "tolerance_cm": TOLERANCE_CM, "max_iterations": MAX_ITERATIONS}
METHODS = {"dls": PLAIN_DLS, "apf": {}}
CPP_VARIANTS = {
    "from_q": "pinocchio C++, example (computeFrameJacobian)",
    "fk_reused": "pinocchio C++, FK reused (getFrameJacobian)",
}
KINEMATIC_CONFIGURATIONS = 50


@dataclass
class Row:
    name: str
    solves: int
    median_us: float
    p99_us: float
    ratio: float
    mean_iterations: float
    median_error_cm: float
    max_error_cm: float
    #: Share of solves ending within peers.REACHED_CM of the target.
    reached: float


def main() -> None:
    args = parse_args()
    started, load = time.perf_counter(), os.getloadavg()[0]
    db = posefield.PoseDatabase.load(args.database or build_default_database())
    solvers = {m: posefield.Solver(db, m, **extra, **SHARED) for m, extra in METHODS.items()}
    arm = arm_of(solvers["dls"])
    pinocchio = PinocchioArm(arm)
    sets = {
        "tracked": (figure_eight(db, solvers["dls"], args.path_points), True),
        "cold": (random_targets(arm, args.cold_targets, np.random.default_rng(args.seed + 1)), False),
    }
    euler_rad = np.random.default_rng(args.seed).uniform(-np.pi / 3, np.pi / 3, (KINEMATIC_CONFIGURATIONS, 3, 3))
    cpp = Cpp(build(args.build_dir), pinocchio, euler_rad, sets, db.skeleton.cm_per_unit)
    first = cpp.run(1)
    print(f"pinocchio {first['pinocchio']}, {first['compiler']}, {first['flags']}")
    report = {"settings": settings(args, solvers), "cpp": {k: first[k] for k in ("pinocchio", "compiler", "flags")}}
    report["kinematics"] = check_kinematics(first, solvers["dls"], arm, euler_rad)
    root = np.array(solvers["dls"].root)
    laps = args.repeat // args.rounds
    runs, ours = alternate(cpp, db, sets, root, args.rounds, laps)
    for set_name, (targets, warm) in sets.items():
        replays = {m: replay(RootedContender(m, s, root), targets, warm, laps) for m, s in solvers.items()}
        python_loop = PinocchioContender(pinocchio, DAMPING_CM, TOLERANCE_CM, MAX_ITERATIONS)
        peer = replay(python_loop, targets, warm, laps)
        rows = table_rows(ours[set_name], replays, [run["variants"] for run in runs], set_name)
        agreement = check_solves(ours[set_name], replays, peer, runs[-1]["variants"], set_name, len(targets))
        print_table(set_name, targets, warm, rows, agreement, args)
        report[set_name] = {"targets": len(targets), "warm": warm, "rows": [asdict(r) for r in rows]}
        report[set_name]["agreement"] = agreement
    fresh_us = fresh_solver_overhead_us(db, root, solvers["dls"])
    report["notes"] = print_notes(first, fresh_us, time.perf_counter() - started, load)
    write_report(args.json, report)


def parse_args() -> argparse.Namespace:
    ap = argument_parser("timed laps of each target set, in all")
    ap.description = __doc__.splitlines()[0]
    ap.add_argument("--rounds", type=int, default=5, help="turns of C++ then posefield the laps are split into")
    ap.add_argument("--build-dir", type=Path, default=SOURCE / "build", help="cmake's build tree")
    args = ap.parse_args()
    if args.rounds < 1 or args.repeat % args.rounds:
        ap.error(f"--repeat ({args.repeat}) must be a positive multiple of --rounds ({args.rounds})")
    return args


def settings(args: argparse.Namespace, solvers: dict[str, posefield.Solver]) -> dict:
    return {
        "solvers": {name: s.settings for name, s in solvers.items()},
        **SHARED,
        "repeat": args.repeat,
        "rounds": args.rounds,
        "seed": args.seed,
        "database": str(args.database or "built from training_clips()"),
    }


def alternate(cpp: Cpp, db: posefield.PoseDatabase, sets: dict, root: np.ndarray, rounds: int, laps: int):
    """`rounds` turns of the C++ program on both sets, then posefield's core on both, `laps` timed laps
    each: the load of a shared machine moves within seconds, and taking turns spreads it over both.
    Returns the C++ outputs and, per set and method, posefield's times and errors over all turns."""
    runs, ours = [], {name: {m: ([], []) for m in METHODS} for name in sets}
    for _ in range(rounds):
        runs.append(cpp.run(laps))
        for name, (targets, warm) in sets.items():
            for method in METHODS:
                times, errors = core_times(db, targets, warm, root, method, laps)
                ours[name][method][0].append(times)
                ours[name][method][1].append(errors)
    pooled = {name: {m: tuple(map(np.concatenate, te)) for m, te in by.items()} for name, by in ours.items()}
    return runs, pooled


# ---- the C++ side ----------------------------------------------------------------------------


def build(build_dir: Path) -> Path:
    """Configures (once) and builds benchmarks/peers_cpp against the pin wheel's pinocchio."""
    prefix = subprocess.run(
        [sys.executable, "-m", "cmeel", "cmake"], capture_output=True, text=True, check=True
    ).stdout.strip()
    configure = ["cmake", "-S", str(SOURCE), "-B", str(build_dir), "-DCMAKE_BUILD_TYPE=Release"]
    configure.append(f"-DCMAKE_PREFIX_PATH={prefix}")
    if shutil.which("ninja") and not (build_dir / "CMakeCache.txt").exists():
        configure += ["-G", "Ninja"]
    for command in (configure, ["cmake", "--build", str(build_dir)]):
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"{' '.join(command)} failed:\n{done.stdout}{done.stderr}")
    return build_dir / "peers_dls"


@dataclass
class Cpp:
    """The built program and what every run of it reads."""

    program: Path
    pinocchio: PinocchioArm
    euler_rad: np.ndarray
    sets: dict
    cm_per_unit: float

    def run(self, laps: int) -> dict:
        with tempfile.TemporaryDirectory() as folder:
            given, written = Path(folder) / "input.txt", Path(folder) / "output.json"
            given.write_text(cpp_input(self.pinocchio, self.euler_rad, self.sets, self.cm_per_unit, laps))
            done = subprocess.run([str(self.program), str(given), str(written)], capture_output=True, text=True)
            if done.returncode != 0:
                sys.exit(f"{self.program} failed:\n{done.stdout}{done.stderr}")
            return json.loads(written.read_text())


def cpp_input(pinocchio: PinocchioArm, euler_rad: np.ndarray, sets: dict, cm_per_unit: float, repeat: int) -> str:
    """The text dls.cpp reads: settings, the model's joint placements (rotation row by row, then
    translation), the effector offset, configurations (quaternions x, y, z, w), the target sets.
    repr() writes each float so that it reads back exactly."""

    def numbers(values: np.ndarray) -> str:
        return " ".join(repr(float(v)) for v in np.ravel(values))

    model = pinocchio.model
    lines = ["posefield-peers-cpp 1", f"cm_per_unit {cm_per_unit!r}", f"damping_cm {DAMPING_CM!r}"]
    lines += [f"tolerance_cm {TOLERANCE_CM!r}", f"max_iterations {MAX_ITERATIONS}", f"repeat {repeat}"]
    lines.append(f"joints {model.njoints - 1}")
    for j in range(1, model.njoints):
        placement = model.jointPlacements[j]
        lines.append(f"{model.names[j]} {numbers(placement.rotation)} {numbers(placement.translation)}")
    lines.append(f"effector {numbers(model.frames[pinocchio.frame].placement.translation)}")
    lines.append(f"configurations {len(euler_rad)}")
    lines += [numbers(pinocchio.configuration(deltas_from_euler(euler))) for euler in euler_rad]
    for name, (targets, _) in sets.items():
        lines.append(f"{name} {len(targets)}")
        lines += [numbers(t) for t in targets]
    return "\n".join(lines) + "\n"


def check_kinematics(cpp: dict, solver: posefield.Solver, arm: Arm, euler_rad: np.ndarray) -> dict:
    """The C++ model's hand against posefield's Pose FK: the neutral configuration, then the random
    ones. Aborts beyond AGREEMENT_CM: the timings would not compare the same arm."""
    cm = solver.pose.skeleton.cm_per_unit
    solver.reset()
    neutral = float(np.linalg.norm(np.array(cpp["neutral_hand"]) - solver.pose.positions("world")[arm.effector]))
    ours = [posefield_pose(solver, arm, deltas_from_euler(e)).positions("world")[arm.effector] for e in euler_rad]
    random = float(np.linalg.norm(np.array(cpp["configuration_hands"]) - np.array(ours), axis=1).max())
    result = {"neutral_cm": neutral * cm, "random_max_cm": random * cm, "configurations": len(euler_rad)}
    print(
        f"kinematics: C++ model's hand vs posefield's Pose FK: neutral {result['neutral_cm']:.2e} cm, "
        f"{len(euler_rad)} random configurations (±60° per axis) at most {result['random_max_cm']:.2e} cm"
    )
    if max(result["neutral_cm"], result["random_max_cm"]) > AGREEMENT_CM:
        sys.exit(f"the C++ model and posefield disagree beyond {AGREEMENT_CM} cm; timings would not compare")
    return result


# ---- posefield's side -----------------------------------------------------------------------


def core_times(db: posefield.PoseDatabase, targets: np.ndarray, warm: bool, root: np.ndarray, method: str, laps: int):
    """Per-solve core step times (µs) and errors (cm), in the order of the timed solves."""
    kwargs = {**METHODS[method], **SHARED}
    if warm:
        path = np.tile(targets, (laps + 1, 1))[:, None]
        track = _core.track_path(db, path, root, method, **kwargs)
        return track["step_us"][len(targets) :], track["effector_error_cm"][len(targets) :, 0]
    first = cold_lead(db, root) if method == "dls" else np.empty((0, 3))
    paths = [np.vstack([first, t])[:, None] for _ in range(laps) for t in targets]
    tracks = [_core.track_path(db, path, root, method, **kwargs) for path in paths]
    return np.array([t["step_us"][-1] for t in tracks]), np.array([t["effector_error_cm"][-1, 0] for t in tracks])


def cold_lead(db: posefield.PoseDatabase, root: np.ndarray) -> np.ndarray:
    """An untimed first step for a cold dls solve: the neutral hand, reached at 0 iterations, so the arm
    stays exactly at neutral and the timed second step skips a fresh solver's first-step costs."""
    solver = posefield.Solver(db, "dls", **PLAIN_DLS, **SHARED)
    solver.reset()
    solver.step(solver.effector_position, root=root)
    if solver.last_step.iterations != 0:
        sys.exit("the neutral hand took the dls solver away from neutral: cold dls solves would not start there")
    return np.array([solver.effector_position])


class RootedContender(PosefieldContender):
    """Solver.step with the root given, as track_path gives it (root=None takes the database's f32
    root and lands 1e-13 cm away)."""

    def __init__(self, name: str, solver: posefield.Solver, root: np.ndarray) -> None:
        super().__init__(name, solver)
        self.root = root

    def solve(self, target: np.ndarray) -> None:
        self.pose = self.solver.step(target, root=self.root)

    def error_cm(self) -> float:
        return self.solver.residuals_cm[0]


def replay(contender: Contender, targets: np.ndarray, warm: bool, repeat: int) -> dict:
    """The timed runs' sequence of solves, untimed: iterations and errors of every solve, the last
    lap's hands."""
    contender.start()
    laps = repeat + 1 if warm else repeat
    iterations, errors, hands = [], [], []
    for lap in range(laps):
        for target in targets:
            if not warm:
                contender.start()
            contender.solve(target)
            if warm and lap == 0:
                continue
            iterations.append(contender.iterations())
            errors.append(contender.error_cm() if isinstance(contender, RootedContender) else np.nan)
            if lap == laps - 1:
                hands.append(contender.hand())
    return {"iterations": np.array(iterations), "errors_cm": np.array(errors), "hands": np.array(hands)}


def fresh_solver_overhead_us(db: posefield.PoseDatabase, root: np.ndarray, solver: posefield.Solver) -> float:
    """What the first step of a fresh core solver costs beyond a later one, both at 0 iterations
    (the target is the neutral hand): inside the cold apf figures, kept out of the cold dls ones."""
    solver.reset()
    hand = np.array(solver.effector_position)
    kwargs = {**PLAIN_DLS, **SHARED}
    path = np.tile(hand, (4, 1, 1))
    steps = np.array([_core.track_path(db, path, root, "dls", **kwargs)["step_us"] for _ in range(200)])
    return float(np.median(steps[:, 0]) - np.median(steps[:, 1:]))


# ---- the table and the checks -----------------------------------------------------------------


def p99(values: np.ndarray) -> float:
    """Nearest rank, as dls.cpp computes it."""
    return float(np.percentile(values, 99, method="inverted_cdf"))


def table_rows(ours: dict, replays: dict, runs: list[dict], set_name: str) -> list[Row]:
    """Every row's figures from its solves pooled over the rounds, computed alike for all."""
    rows = [row(f"posefield {m} (core step)", *ours[m], float(np.mean(replays[m]["iterations"]))) for m in ours]
    for key, name in CPP_VARIANTS.items():
        timed = [run[key][set_name] for run in runs]
        times, errors = (np.concatenate([t[k] for t in timed]) for k in ("times_us", "errors_cm"))
        rows.append(row(name, times, errors, float(np.mean([t["mean_iterations"] for t in timed]))))
    for r in rows:
        r.ratio = r.median_us / rows[0].median_us
    return rows


def row(name: str, times_us: np.ndarray, errors_cm: np.ndarray, mean_iterations: float) -> Row:
    return Row(
        name=name,
        solves=len(times_us),
        median_us=float(np.median(times_us)),
        p99_us=p99(times_us),
        ratio=np.nan,
        mean_iterations=mean_iterations,
        median_error_cm=float(np.median(errors_cm)),
        max_error_cm=float(np.max(errors_cm)),
        reached=float(np.mean(np.asarray(errors_cm) <= REACHED_CM)),
    )


def check_solves(ours: dict, replays: dict, peer: dict, variants: dict, set_name: str, lap: int) -> dict:
    """Did the timed runs solve the same problem? posefield's replay of one round against every round
    of its core run (must be exact: the iteration counts come from it), the C++ loop's last lap against
    pinocchio's Python loop (the same algorithm: same iterations, same hands), and against posefield dls."""
    exact = {}
    for m, (_, errors) in ours.items():
        replayed = np.tile(replays[m]["errors_cm"], len(errors) // len(replays[m]["errors_cm"]))
        exact[m] = float(np.abs(replayed - errors).max()) if len(replayed) == len(errors) else np.inf
    if max(exact.values()) != 0.0:
        sys.exit(f"posefield's replay strayed from its core run ({exact} cm): its iteration counts would not hold")
    result = {"replay_vs_core_cm": exact}
    for key in CPP_VARIANTS:
        c = variants[key][set_name]
        hands, iterations = np.array(c["last_lap_hands"]), np.array(c["last_lap_iterations"])
        ours_dls = replays["dls"]
        result[key] = {
            "python_pinocchio": comparison(iterations, hands, peer["iterations"][-lap:], peer["hands"]),
            "posefield_dls": comparison(iterations, hands, ours_dls["iterations"][-lap:], ours_dls["hands"]),
        }
    return result


def comparison(iterations: np.ndarray, hands: np.ndarray, other_iterations: np.ndarray, other: np.ndarray) -> dict:
    same = iterations == other_iterations
    distances = np.linalg.norm(hands - other, axis=1)
    return {
        "same_iterations": float(np.mean(same)),
        "max_hand_distance_same_iterations_cm": float(distances[same].max()) if same.any() else None,
    }


def print_table(
    set_name: str, targets: np.ndarray, warm: bool, rows: list[Row], agreement: dict, args: argparse.Namespace
) -> None:
    how = "warm-started from the previous solve" if warm else "each from the neutral configuration"
    print(f"\n{set_name}: {len(targets)} targets, {how}; {args.repeat} timed laps in {args.rounds} turns")
    print(
        f"{'solver':48s} {'solves':>6s} {'median µs':>10s} {'p99 µs':>8s} {'x dls':>6s} {'iters':>6s} "
        f"{'med err cm':>10s} {'max err cm':>10s} {'reached':>7s}"
    )
    for r in rows:
        print(
            f"{r.name:48s} {r.solves:6d} {r.median_us:10.3f} {r.p99_us:8.3f} {r.ratio:6.2f} {r.mean_iterations:6.2f} "
            f"{r.median_error_cm:10.2e} {r.max_error_cm:10.2e} {r.reached:7.1%}"
        )
    print("  same iterations on the last lap (and the largest hand distance where they are the same):")
    for key, name in CPP_VARIANTS.items():
        alike = [alikeness(agreement[key][other]) for other in ("python_pinocchio", "posefield_dls")]
        print(f"    {name}: as pinocchio's Python loop {alike[0]}, as posefield dls {alike[1]}")


def alikeness(comparison: dict) -> str:
    within = comparison["max_hand_distance_same_iterations_cm"]
    return f"{comparison['same_iterations']:6.1%} ({within:.1e} cm)" if within is not None else "never"


def print_notes(cpp: dict, fresh_us: float, elapsed_s: float, load_start: float) -> list[str]:
    notes = [
        "posefield's times are its core's per-step Instant pairs, pinocchio's per-solve steady_clock pairs "
        f"(one pair costs {cpp['clock_overhead_ns']:.0f} ns here, inside every figure of both)",
        "a posefield core step is more than the chain's DLS: targets into the root's space, the path "
        "history, the whole body's forward kinematics and the residual; the C++ loop is the arm alone",
        f"a fresh core solver's first step costs {fresh_us:.2f} µs more than a later one (both at 0 iterations): "
        "left out of the cold dls figures (an untimed first step), inside the cold apf ones",
        "posefield's step limits each correction to a tenth of the arm's reach, pinocchio's loop does not: "
        "far (cold) targets take posefield more iterations, and pinocchio's loop can fail to converge "
        f"in 20 (the 'reached' column: within {REACHED_CM} cm)",
        f"C++ built {cpp['flags']}: pinocchio's algorithms for double run inside the wheel's libpinocchio_default "
        "(generic x86-64); posefield's core is built for generic x86-64 too",
        f"total run {elapsed_s:.1f} s; one-minute load average {load_start:.2f} at the start, "
        f"{os.getloadavg()[0]:.2f} at the end ({os.cpu_count()} CPUs): other work beyond the benchmark's own "
        "process skews every figure",
    ]
    return show_notes(notes)


if __name__ == "__main__":
    main()
