"""The `posefield` command line: argument parsing only; the work lives in the modules it calls.

Every failure the user can cause ends as one line on stderr and a non-zero exit, never a
traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from posefield._core import PosefieldError

EXIT_ERROR = 1
EXIT_INTERRUPTED = 130


def _rig_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--units", choices=["cm", "m", "inches", "mm"], help="override the detected units")
    p.add_argument("--up", choices=["y", "z"], help="override the detected up axis")
    p.add_argument("--mapping", type=Path, help="JSON file mapping roles to joint names")


def _overrides(args: argparse.Namespace) -> dict:
    return {"units": args.units, "up": args.up, "mapping": args.mapping}


def cmd_info(args: argparse.Namespace) -> int:
    from posefield.info import describe_file, format_description

    failures = 0
    results = []
    for path in args.files:
        try:
            results.append(describe_file(path, **_overrides(args)))
        except PosefieldError as e:
            failures += 1
            print(f"posefield info: {e}", file=sys.stderr)
            continue
        if not args.json:
            print(format_description(results[-1]))
    if args.json:
        json.dump(results, sys.stdout, indent=1)
        print()
    return EXIT_ERROR if failures else 0


def cmd_build(args: argparse.Namespace) -> int:
    from posefield.build import build_database
    from posefield.database import plot_coverage

    report = build_database(
        args.library,
        args.output,
        effectors=args.effector or ["right_hand"],
        cell_size_cm=args.cell_size_cm,
        poses_per_cell=args.poses_per_cell,
        stride=args.stride,
        samples_per_cell=args.samples_per_cell,
        seed=args.seed,
        skip_bad=args.skip_bad,
        progress=not args.json and sys.stderr.isatty(),
        **_overrides(args),
    )
    db = report.pop("database")
    if args.plot:
        plot_coverage(db, args.plot)
        report["plot"] = str(args.plot)
    if args.json:
        json.dump(report, sys.stdout, indent=1)
        print()
        return 0
    for item in report["skipped"]:
        print(f"skipped {item['file']}: {item['reason']}", file=sys.stderr)
    print(
        f"{report['output']}: {report['clips']} clips, {report['frames']:,} frames -> {report['cells']} cells, "
        f"{report['poses']} poses, {report['bytes']:,} bytes in {report['seconds']:.2f} s"
        + (f" ({len(report['skipped'])} clips skipped)" if report["skipped"] else "")
    )
    if args.plot:
        print(f"coverage plot: {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="posefield",
        description="Potential-field guided IK: characters reaching for moving targets in natural poses.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("info", help="describe BVH files or a pose database")
    p.add_argument("files", nargs="+", type=Path, metavar="FILE")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    _rig_options(p)
    p.set_defaults(run=cmd_info)

    p = sub.add_parser("build", help="preprocess a motion library into a pose database")
    p.add_argument("library", nargs="+", type=Path, metavar="LIBRARY", help="BVH files or folders (recursive)")
    p.add_argument("-o", "--output", type=Path, required=True, help="the pose database file to write (.pfdb)")
    p.add_argument(
        "--effector",
        action="append",
        metavar="JOINT_OR_ROLE",
        help="effector joint or role (default right_hand); repeat for several, the first picks the cell",
    )
    p.add_argument("--cell-size-cm", type=float, default=10.0, help="grid cell edge (default 10)")
    p.add_argument("--poses-per-cell", type=int, default=8, help="representative poses per cell (default 8)")
    p.add_argument("--stride", type=int, default=1, help="use every Nth frame (default 1)")
    p.add_argument("--samples-per-cell", type=int, default=512, help="poses per cell fed to k-means (default 512)")
    p.add_argument("--seed", type=int, default=0, help="k-means seed (default 0)")
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable clips and clips of other rigs")
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the reach volume (cells, poses per cell)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    _rig_options(p)
    p.set_defaults(run=cmd_build)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except PosefieldError as e:
        print(f"posefield {args.command}: {e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"posefield {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
