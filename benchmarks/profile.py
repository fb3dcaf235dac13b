"""Instructions per step, stage by stage, counted by callgrind: the table docs/performance.md keeps.

    python benchmarks/profile.py --database right.pfdb --report eval.json [--only NAME,...] [--json out.json]

Instruction counts do not depend on the machine's load (wall-clock times on a shared machine
do), so they decide whether a change pays. Each scenario runs one bench binary of
crates/posefield-core under `valgrind --tool=callgrind`, collecting only inside
`posefield_core::solver::step::step` (one step, from its checks to its measures); the counts are
divided by the number of steps. Scenarios:

- `protocol`: the evaluation protocol's apf steps (`benches/protocol.rs`: the eval report's
  clips, `posefield eval DB CLIPS --max-clips 60 --seed 1 --json F` gives one), on --database;
- `apf_tracked`, `dls_tracked`, `dls_cold`: criterion's `benches/solver.rs` steps of those names;
- `free_root`, `matched`: criterion's `benches/free_root.rs` three-effector full-body step with a
  free root, without and with the match stage.

The benches are built with line tables (CARGO_PROFILE_BENCH_DEBUG=line-tables-only) so that
inlined stages are still told apart: a stage's count is the inclusive count of its function, or
of the lines of its file inside `step` where the compiler inlined it.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STEP = "posefield_core::solver::step::step"

#: Stage name -> the functions it counts (inclusive: each with what it calls). The stages are
#: kept out of line (`#[inline(never)]`, one call a step) so that a profile tells them apart.
STAGES = {
    "retrieve": ["posefield_core::solver::retrieve::retrieve"],
    "weigh": ["posefield_core::solver::retrieve::weigh"],
    "match": ["posefield_core::solver::matching::place", "posefield_core::solver::matching::set_legs"],
    "free root": [
        "posefield_core::solver::free_root::carry_anchor",
        "posefield_core::solver::free_root::follow_anchor",
    ],
    "attract": ["posefield_core::solver::attract::attract"],
    "reach": ["posefield_core::solver::reach::reach"],
    "carry": ["posefield_core::solver::carry::carry"],
}

#: Parts of the stages above (overlapping them), by function.
PARTS = {
    "importance": ["posefield_core::field::importance::importance"],
    "grid walk": ["posefield_core::grid::CellGrid::nearest_within", "posefield_core::grid::CellGrid::within"],
    "blend": ["posefield_core::field::attraction::blend_into"],
    "chain IK": ["posefield_core::solver::ik::chain::Chain::solve", "posefield_core::solver::reach::solve_single"],
    "stacked IK": ["posefield_core::solver::ik::tasks::solve"],
    "limits": ["posefield_core::limits::body::BodyLimits::project"],
}

SCENARIOS = {
    "protocol": ("protocol", None),
    "apf_tracked": ("solver", "step_apf_tracked_9dof_arm"),
    "dls_tracked": ("solver", "step_dls_tracked_9dof_arm"),
    "dls_cold": ("solver", "step_dls_cold_9dof_arm"),
    "free_root": ("free_root", "step_full_body_free_root"),
    "matched": ("free_root", "step_full_body_matched_free_root"),
}


def main() -> None:
    args = parse_args()
    binaries = build()
    rows = {}
    for name in args.only or list(SCENARIOS):
        bench, criterion_name = SCENARIOS[name]
        if bench == "protocol":
            command = [binaries[bench], str(args.database), str(args.report)]
        else:
            command = [binaries[bench], "--bench", "--profile-time", str(args.seconds), "--exact", criterion_name]
        rows[name] = profile(command)
        print(f"{name}: {rows[name]['step']:,.0f} instructions a step over {rows[name]['steps']:,} steps", flush=True)
    print()
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


def parse_args() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--database", type=Path, help="the protocol's database (posefield build TRAIN -o F)")
    ap.add_argument("--report", type=Path, help="an eval report whose clip_files the protocol scenario tracks")
    ap.add_argument("--only", type=lambda s: s.split(","), help=f"scenarios among {', '.join(SCENARIOS)}")
    ap.add_argument("--seconds", type=float, default=2.0, help="criterion's --profile-time under valgrind")
    ap.add_argument("--json", type=Path, help="write the counts here")
    args = ap.parse_args()
    if (args.only is None or "protocol" in args.only) and not (args.database and args.report):
        ap.error("the protocol scenario needs --database and --report")
    return args


def build() -> dict[str, str]:
    """The bench binaries, built with line tables; name -> path."""
    env = dict(os.environ, CARGO_PROFILE_BENCH_DEBUG="line-tables-only")
    command = ["cargo", "bench", "-p", "posefield-core", "--no-run", "--message-format=json"]
    out = subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True, text=True).stdout
    binaries = {}
    for line in out.splitlines():
        message = json.loads(line)
        if message.get("reason") == "compiler-artifact" and message.get("executable"):
            binaries[message["target"]["name"]] = message["executable"]
    return binaries


def profile(command: list[str]) -> dict:
    """Instructions a step, in all and by stage, of one run of `command` under callgrind."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        valgrind = ["valgrind", "--tool=callgrind", "--collect-atstart=no", f"--toggle-collect={STEP}"]
        valgrind.append(f"--callgrind-out-file={out}")
        subprocess.run(valgrind + command, check=True, capture_output=True, text=True)
        steps, inclusive = read_callgrind(out)
    per_step = lambda names: sum(inclusive.get(n, 0) for n in names) / max(steps, 1)  # noqa: E731
    row = {"steps": steps, "step": per_step([STEP])}
    row.update({stage: per_step(names) for stage, names in STAGES.items()})
    row["rest"] = row["step"] - sum(row[s] for s in STAGES)
    row.update({part: per_step(names) for part, names in PARTS.items()})
    return row


def read_callgrind(path: Path) -> tuple[int, dict[str, int]]:
    """How many times `STEP` was called, and each function's inclusive instructions (its own
    cost lines, wherever inlined code put them, plus the calls it makes to other functions)."""
    names: dict[str, str] = {}
    own: dict[str, int] = {}
    called: dict[str, int] = {}
    steps, fn, cfn, after_calls = 0, "", "", False
    for line in path.read_text(errors="replace").splitlines():
        m = re.match(r"(c?fn)=\((\d+)\)(?: (.*))?$", line)
        if m:
            kind, number, name = m.groups()
            names[number] = name or names.get(number, number)
            fn, cfn = (number, cfn) if kind == "fn" else (fn, number)
        elif line.startswith("calls="):
            after_calls = True
            steps += int(line.split("=")[1].split()[0]) if names.get(cfn) == STEP and names.get(fn) != STEP else 0
        elif line[:1].isdigit() or line[:1] in "+-*":
            cost = int(line.split()[1]) if len(line.split()) > 1 else 0
            if after_calls and cfn != fn:
                called[fn] = called.get(fn, 0) + cost
            elif not after_calls:
                own[fn] = own.get(fn, 0) + cost
            after_calls = False
    inclusive = {names.get(n, n): own.get(n, 0) + called.get(n, 0) for n in set(own) | set(called)}
    return steps, inclusive


def table(rows: dict[str, dict]) -> str:
    stages = [*STAGES, "rest", *PARTS]
    head = "| stage | " + " | ".join(rows) + " |"
    lines = [head, "|---|" + "---:|" * len(rows)]
    for stage in stages:
        if stage in PARTS:
            continue
        if all(r[stage] < 0.5 for r in rows.values()):
            continue
        lines.append(f"| {stage} | " + " | ".join(f"{r[stage]:,.0f}" for r in rows.values()) + " |")
    lines.append("| **step** | " + " | ".join(f"**{r['step']:,.0f}**" for r in rows.values()) + " |")
    for part in PARTS:
        if any(r.get(part, 0) >= 0.5 for r in rows.values()):
            counts = " | ".join(f"{r.get(part, 0):,.0f}" for r in rows.values())
            lines.append(f"| {part.strip()} (of the above) | {counts} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
