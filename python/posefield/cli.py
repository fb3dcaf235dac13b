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
