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
from typing import Any

from posefield._core import METHODS, InvalidInputError, PosefieldError, build_settings_info

EXIT_ERROR = 1
EXIT_INTERRUPTED = 130


def _rig_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--units", choices=["cm", "m", "inches", "mm"], help="override the detected units")
    p.add_argument("--up", choices=["y", "z"], help="override the detected up axis")
    p.add_argument("--mapping", type=Path, help="JSON file mapping roles to joint names")


def _overrides(args: argparse.Namespace) -> dict:
    return {"units": args.units, "up": args.up, "mapping": args.mapping}


def _flag(name: str, default: Any) -> str:
    """`cell_size_cm` -> `--cell-size-cm`; a list of names is repeated one at a time (`--effector`)."""
    if isinstance(default, list) and (not default or isinstance(default[0], str)):
        name = name.removesuffix("s")
    return "--" + name.replace("_", "-")


def _setting_options(p: argparse.ArgumentParser, infos: list[dict[str, Any]]) -> None:
    """One option per setting the core describes (name, default, unit, doc): flags and help are
    derived, never written out here."""
    for info in infos:
        name, default, unit = info["name"], info["default"], info["unit"]
        shown = (
            ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in default)
            if isinstance(default, list)
            else default
        )
        help_text = f"{info['doc']} (default {shown}{' ' + unit if unit and default is not None else ''})"
        kwargs: dict[str, Any] = {"dest": name, "default": None, "help": help_text.replace("%", "%%")}
        if isinstance(default, bool):
            kwargs["action"] = "store_true"
        elif isinstance(default, list):
            is_text = not default or isinstance(default[0], str)
            kwargs.update({"action": "append"} if is_text else {"nargs": "+", "type": float})
            kwargs["metavar"] = "NAME" if is_text else "VALUE"
        else:
            kwargs["type"] = type(default) if default is not None else str
        p.add_argument(_flag(name, default), **kwargs)


def _given_settings(args: argparse.Namespace, infos: list[dict[str, Any]]) -> dict[str, Any]:
    """The settings given on the command line (the core fills in the rest)."""
    return {i["name"]: getattr(args, i["name"]) for i in infos if getattr(args, i["name"]) is not None}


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

    build, engine = build_database, {}
    if args.engine == "dask":
        from posefield.distributed import build_distributed

        build, engine = build_distributed, {"scheduler": args.scheduler}
    elif args.scheduler is not None:
        raise InvalidInputError("--scheduler needs --engine dask")
    report = build(
        args.library,
        args.output,
        skip_bad=args.skip_bad,
        progress=not args.json and sys.stderr.isatty(),
        **_overrides(args),
        **engine,
        **_given_settings(args, build_settings_info()),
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


def _progress_bar(label: str, enabled: bool):
    """A rich progress bar (or nothing) and an update callback (done, total)."""
    if not enabled:
        return None, None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), transient=True)
    task = bar.add_task(label, total=None)
    bar.start()
    return bar, lambda done, total: bar.update(task, completed=done, total=total)


def cmd_eval(args: argparse.Namespace) -> int:
    from posefield._files import write_text
    from posefield.evaluate import run_eval, warn_about_sources
    from posefield.report import format_report, plot_report

    if not args.clips and not args.drag:
        raise InvalidInputError("give held-out CLIPS, or --drag N for dragged-target paths, or both")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    effectors = [e.strip() for e in (args.effectors or args.effector or "").split(",") if e.strip()] or None
    bar, update = _progress_bar("evaluating", not args.quiet and sys.stderr.isatty())
    try:
        report = run_eval(
            args.database,
            args.clips,
            methods=methods,
            max_clips=args.max_clips,
            seed=args.seed,
            effectors=effectors,
            full_body=args.full_body,
            drag=args.drag,
            progress=update,
        )
    finally:
        if bar is not None:
            bar.stop()
    warn_about_sources(report)
    if args.json:
        write_text(args.json, json.dumps(report, indent=1) + "\n")
    if args.plot:
        plot_report(report, args.plot)
    print(format_report(report))
    if args.json:
        print(f"report: {args.json}")
    if args.plot:
        print(f"plot: {args.plot}")
    return 0


def cmd_settings(args: argparse.Namespace) -> int:
    from posefield.settings import KINDS, markdown

    if args.markdown:
        print(markdown(), end="")
        return 0
    for kind, info in KINDS.items():
        print(f"{kind} settings:")
        for i in info():
            unit = f" {i['unit']}" if i["unit"] else ""
            print(f"  {i['name']} = {json.dumps(i['default'])}{unit}\n      {i['doc']}")
    return 0


def cmd_reach(args: argparse.Namespace) -> int:
    import numpy as np

    from posefield._core import PoseDatabase
    from posefield.reach import reach, read_path, shape_path

    db = PoseDatabase.load(args.database)
    if args.path is not None:
        targets = read_path(args.path, args.path_units, db)
    else:
        centre = None
        if args.centre is not None:
            centre = (
                np.asarray(args.centre, dtype=float)
                * {"cm": 1, "m": 100, "inches": 2.54, "mm": 0.1}[args.path_units]
                / db.skeleton.cm_per_unit
            )
        targets = shape_path(
            db,
            args.shape,
            centre=centre,
            size_cm=args.size_cm,
            seconds=args.seconds,
            fps=args.fps,
            cycles=args.cycles,
        )
    settings = {} if args.effector is None else {"effector": args.effector}
    motion, summary = reach(db, targets, method=args.method, fps=args.fps, **settings)
    motion.save_bvh(args.output)
    r = summary["residual_cm"]
    print(
        f"{args.output}: {summary['frames']} frames at {summary['fps']:g} fps, {summary['effector']} "
        f"within {r['median']:.3f} cm (median), {r['max']:.3f} cm (max); "
        f"{summary['out_of_reach_frames']} frames out of reach"
    )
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
    _setting_options(p, build_settings_info())
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable clips and clips of other rigs")
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the reach volume (cells, poses per cell)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--engine",
        choices=["local", "dask"],
        default="local",
        help="local: this process (default); dask: a dask cluster, the same file byte for byte",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --engine dask: the scheduler (e.g. tcp://host:8786); default a local cluster of 2 workers",
    )
    _rig_options(p)
    p.set_defaults(run=cmd_build)

    p = sub.add_parser("eval", help="the evaluation protocol on held-out clips")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    p.add_argument("clips", nargs="*", type=Path, metavar="CLIPS", help="held-out BVH files or folders")
    p.add_argument("--json", type=Path, help="write the protocol's JSON report here")
    p.add_argument(
        "--methods", default=",".join(METHODS), help=f"comma-separated, of {', '.join(METHODS)} (default all)"
    )
    p.add_argument("--max-clips", type=int, help="evaluate this many clips, drawn with --seed")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--effector", help="effector joint or role (default: the database's first)")
    p.add_argument(
        "--effectors",
        metavar="LIST",
        help="several effectors at once, comma-separated (e.g. right_hand,left_hand,head)",
    )
    p.add_argument(
        "--full-body",
        action="store_true",
        help="give only the root's floor point and heading: height, tilt, legs solved",
    )
    p.add_argument("--drag", type=int, metavar="N", help="also N seeded random dragged-target paths (300 frames)")
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the methods side by side")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=cmd_eval)

    p = sub.add_parser("reach", help="animate the character following a target path, as BVH")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--path", type=Path, help="CSV of world targets x, y, z per frame")
    source.add_argument("--shape", choices=["circle", "line", "figure8"], help="a generated path")
    p.add_argument("-o", "--output", type=Path, required=True, help="the BVH file to write")
    p.add_argument("--path-units", default="cm", choices=["cm", "m", "inches", "mm"], help="units of --path/--centre")
    p.add_argument("--centre", type=float, nargs=3, metavar=("X", "Y", "Z"), help="shape centre, world")
    p.add_argument("--size-cm", type=float, default=25.0, help="shape size (default 25)")
    p.add_argument("--seconds", type=float, default=4.0, help="duration of one pass (default 4)")
    p.add_argument("--cycles", type=float, default=1.0, help="passes over the shape (default 1)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate (default 30)")
    p.add_argument("--method", default="apf", choices=METHODS, help="the method (default apf)")
    p.add_argument("--effector", help="effector joint or role (default: the database's first)")
    p.set_defaults(run=cmd_reach)

    p = sub.add_parser("settings", help="list every build and solver setting: default, unit, meaning")
    p.add_argument("--markdown", action="store_true", help="print the page docs/settings.md holds")
    p.set_defaults(run=cmd_settings)

    # ---- view and demo: the browser viewer -----------------------------------------------------
    p = sub.add_parser("view", help="the browser viewer: drag a target, the character reaches for it")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    _viewer_options(p)
    p.add_argument("--method", default="apf", choices=METHODS, help="initial method (default apf)")
    p.add_argument("--effector", help="initial effector joint or role (default: the database's first)")
    p.set_defaults(run=cmd_view)

    p = sub.add_parser("demo", help="find or download a motion library, build, animate, open the viewer")
    p.add_argument("--library", type=Path, help="folder of BVH files (default $POSEFIELD_LIBRARY, else a download)")
    p.add_argument("--no-view", action="store_true", help="build and write the animation, then exit")
    p.add_argument("-o", "--output", type=Path, help="the reach animation to write (default: in the user cache)")
    _viewer_options(p)
    p.set_defaults(run=cmd_demo)
    return parser


def _viewer_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one if taken)")


def cmd_view(args: argparse.Namespace) -> int:
    from posefield._core import PoseDatabase
    from posefield.viewer import Viewer

    db = PoseDatabase.load(args.database)
    viewer = Viewer(db, host=args.host, port=args.port, method=args.method, effector=args.effector)
    print(f"posefield viewer: {viewer.url}  (Ctrl-C to stop)", flush=True)
    viewer.serve_forever()
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from posefield.demo import run_demo

    return run_demo(args.library, view=not args.no_view, host=args.host, port=args.port, output=args.output)


# ---- end of view and demo ---------------------------------------------------------------------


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
