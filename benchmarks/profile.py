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
- `free_root`: criterion's `benches/free_root.rs` three-effector full-body step with a free root.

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

#: Stage name -> the functions (or `file.rs:function` pairs, for inlined code) it counts.
STAGES = {
    "retrieve": ["posefield_core::solver::retrieve::retrieve"],
    "weigh": ["posefield_core::solver::retrieve::weigh"],
    "free root": [
        "posefield_core::solver::free_root::carry_anchor",
        "posefield_core::solver::free_root::follow_anchor",
        "solver/free_root.rs:" + STEP,
    ],
    "attract": ["posefield_core::solver::attract::attract", "solver/attract.rs:" + STEP],
    "reach": ["posefield_core::solver::reach::reach", "solver/reach.rs:" + STEP],
    "carry": ["posefield_core::solver::carry::carry", "solver/carry.rs:" + STEP],
}

#: Parts of the stages above (overlapping them), by function.
PARTS = {
    "  importance": ["posefield_core::field::importance::importance"],
    "  chain IK": ["posefield_core::solver::ik::chain::Chain::solve"],
    "  stacked IK": ["posefield_core::solver::ik::tasks::solve"],
    "  limits": [
        "posefield_core::limits::body::BodyLimits::project",
        "posefield_core::limits::body::BodyLimits::project_joints",
    ],
}

SCENARIOS = {
    "protocol": ("protocol", None),
    "apf_tracked": ("solver", "step_apf_tracked_9dof_arm"),
    "dls_tracked": ("solver", "step_dls_tracked_9dof_arm"),
    "dls_cold": ("solver", "step_dls_cold_9dof_arm"),
    "free_root": ("free_root", "step_full_body_free_root"),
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
        steps = calls_of(out.read_text(errors="replace"), STEP)
        annotated = subprocess.run(
            ["callgrind_annotate", "--inclusive=yes", "--threshold=100", str(out)],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    inclusive = inclusive_counts(annotated)
    total = inclusive.get(STEP, 0)
    row = {"steps": steps, "step": total / max(steps, 1)}
    for stage, names in STAGES.items():
        count = sum(inclusive.get(n, 0) for n in names)
        row[stage] = count / max(steps, 1)
    row["rest"] = row["step"] - sum(row[s] for s in STAGES)
    for part, names in PARTS.items():
        row[part] = sum(inclusive.get(n, 0) for n in names) / max(steps, 1)
    return row


def calls_of(text: str, function: str) -> int:
    """How many times `function` was called (callgrind's calls= lines after a cfn naming it)."""
    names = {}
    calls, pending = 0, False
    for line in text.splitlines():
        m = re.match(r"c?fn=\((\d+)\)(?: (.*))?", line)
        if m:
            number, name = m.groups()
            if name:
                names[number] = name
            pending = line.startswith("cfn=") and names.get(number) == function
            continue
        if pending and line.startswith("calls="):
            calls += int(line.split("=")[1].split()[0])
            pending = False
    return calls


def inclusive_counts(annotated: str) -> dict[str, int]:
    """`function` and `file.rs:function` (the file's tail from its `src/` on) -> inclusive Ir."""
    counts: dict[str, int] = {}
    for line in annotated.splitlines():
        m = re.match(r"\s*([\d,]+) \([\s\d.]+%\)\s+(\S+?):(\S.*?)(?: \[.*\])?$", line)
        if not m:
            continue
        ir, file, function = int(m.group(1).replace(",", "")), m.group(2), m.group(3).strip()
        short = file.split("/src/", 1)[-1]
        # A function's own file (not inlined into another): its whole inclusive count.
        if "[" in line:
            counts[function] = max(counts.get(function, 0), ir)
        counts[f"{short}:{function}"] = counts.get(f"{short}:{function}", 0) + ir
    return counts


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
            lines.append(f"| {part.strip()} (of the above) | " + " | ".join(f"{r.get(part, 0):,.0f}" for r in rows.values()) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
