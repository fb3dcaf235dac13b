"""The `posefield` command line: argument parsing only; the work lives in the modules it calls.

Every failure the user can cause ends as one line on stderr and a non-zero exit, never a
traceback; a mistyped command or option gets the command's own usage and a suggestion.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from posefield._core import METHODS, InvalidInputError, PosefieldError, __version__, build_settings_info
from posefield._text import plural
from posefield.build import ENGINES
from posefield.evaluate import PROTOCOLS

EXIT_ERROR = 1
EXIT_INTERRUPTED = 130
UNITS = ["cm", "m", "inches", "mm"]


class Parser(argparse.ArgumentParser):
    """argparse, with a suggestion for a mistyped choice (a command, a method)."""

    def error(self, message: str):  # type: ignore[override]
        if "invalid choice:" in message:
            word = message.split("invalid choice:")[1].split("(")[0].strip().strip("'")
            choices = message.split("choose from")[-1].replace("'", "").replace(")", "").split(",")
            close = difflib.get_close_matches(word, [c.strip() for c in choices], n=1)
            if close:
                message += f"; did you mean '{close[0]}'?"
        super().error(message)


#: What an animation output may be (the format follows the extension).
ANIMATION_OUT = "the animation to write: .bvh or .glb (glTF 2.0 with a skinned body)"


def _unknown_options(parser: argparse.ArgumentParser, extra: list[str]) -> str:
    """'unrecognized arguments: --efector (did you mean --effector?)'."""
    known = [s for a in parser._actions for s in a.option_strings]
    hints = []
    for word in extra:
        close = difflib.get_close_matches(word.split("=")[0], known, n=1) if word.startswith("-") else []
        hints.append(f"{word} (did you mean {close[0]}?)" if close else word)
    return "unrecognized arguments: " + " ".join(hints)


# ---- shared options -----------------------------------------------------------------------------


def _rig_options(p: argparse.ArgumentParser, what: str = "the clips") -> None:
    p.add_argument("--units", choices=UNITS, help=f"the units of {what}, instead of detecting them from the height")
    p.add_argument("--up", choices=["y", "z"], help=f"the up axis of {what}, instead of detecting it")
    p.add_argument(
        "--mapping",
        type=Path,
        metavar="JSON",
        help=f"a role mapping file for {what} (write one to edit: posefield info FILE --write-mapping map.json)",
    )


def _overrides(args: argparse.Namespace) -> dict:
    return {"units": args.units, "up": args.up, "mapping": args.mapping}


def _character_option(p: argparse.ArgumentParser) -> None:
    """--character and the rig options that say how to read it."""
    _rig_options(p, "the character")
    p.add_argument(
        "--character",
        type=Path,
        metavar="FILE",
        help="the character to animate (a BVH or glTF file of any human rig; default the database's own): "
        "the database is retargeted onto it",
    )


def _character(args: argparse.Namespace):
    """The --character file as a Motion (read with the rig options), or None."""
    if args.character is None:
        return None
    from posefield._core import load_motion

    return load_motion(args.character, **_overrides(args))


def _flag(name: str, default: Any) -> str:
    """`cell_size_cm` -> `--cell-size-cm`; a list of names is repeated one at a time (`--effector`)."""
    if isinstance(default, list) and (not default or isinstance(default[0], str)):
        name = name.removesuffix("s")
    return "--" + name.replace("_", "-")


def _shown(default: Any) -> str:
    if isinstance(default, list):
        return ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in default)
    return str(default)


def _setting_options(p: argparse.ArgumentParser, infos: list[dict[str, Any]]) -> None:
    """One option per setting the core describes (name, default, unit, doc): flags and help are
    derived, never written out here."""
    for info in infos:
        name, default, unit = info["name"], info["default"], info["unit"]
        suffix = f" {unit}" if unit and default is not None else ""
        accepts = f"; {info['range']}" if info["range"] else ""
        help_text = f"{info['doc']} (default {_shown(default)}{suffix}{accepts})"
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


def _progress_bar(label: str, enabled: bool):
    """A rich progress bar (or nothing) and an update callback (done, total)."""
    if not enabled:
        return None, None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), transient=True)
    task = bar.add_task(label, total=None)
    bar.start()
    return bar, lambda done, total: bar.update(task, completed=done, total=total)


# ---- commands -----------------------------------------------------------------------------------


def cmd_info(args: argparse.Namespace) -> int:
    from posefield.info import describe_file, format_description, write_mapping

    if args.write_mapping is not None:
        if len(args.files) != 1:
            raise InvalidInputError("--write-mapping writes the mapping of one file: give one FILE")
        write_mapping(args.files[0], args.write_mapping, **_overrides(args))
        print(f"{args.write_mapping}: the role mapping of {args.files[0]} (edit it, then pass --mapping)")
        return 0
    failures, results = 0, []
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
    from posefield.build import build_database, format_build
    from posefield.database import plot_coverage

    report = build_database(
        args.library,
        args.output,
        skip_bad=args.skip_bad,
        progress=not args.json and sys.stderr.isatty(),
        engine=args.engine,
        scheduler=args.scheduler,
        **_overrides(args),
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
    print(format_build(report))
    return 0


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
            protocol=args.protocol,
            full_body=args.full_body or args.free_root,
            free_root=args.free_root,
            settings=_eval_settings(methods, args),
            orientation=args.orientation,
            look_at=args.look_at,
            drag=args.drag,
            reference=args.reference,
            drag_roots=args.drag_roots,
            progress=update,
            **_overrides(args),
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
    for path, what in ((args.json, "report"), (args.plot, "plot")):
        if path:
            print(f"{what}: {path}")
    return 0


def _eval_settings(methods: list[str], args: argparse.Namespace) -> dict[str, dict[str, Any]] | None:
    """The solver settings `posefield eval`'s switches give every method (None: none)."""
    given = {"limits": False} if args.no_limits else {}
    if args.motion_matching:
        given["motion_matching"] = True
    return {m: dict(given) for m in methods} if given else None


def cmd_settings(args: argparse.Namespace) -> int:
    from posefield.settings import KINDS, markdown

    if args.markdown:
        print(markdown(), end="")
        return 0
    for kind, info in KINDS.items():
        print(f"{kind} settings:")
        for i in info():
            unit = f" {i['unit']}" if i["unit"] else ""
            accepts = f" ({i['range']})" if i["range"] else ""
            print(f"  {i['name']} = {json.dumps(i['default'])}{unit}{accepts}\n      {i['doc']}")
    return 0


#: `posefield reach`'s options that `reach_command` takes as they are parsed.
REACH_OPTIONS = (
    "path",
    "path_units",
    "path_space",
    "shape",
    "centre",
    "size_cm",
    "seconds",
    "fps",
    "cycles",
    "method",
    "effector",
    "look_at",
)


def cmd_reach(args: argparse.Namespace) -> int:
    from posefield.reach import reach_command

    options = {name: getattr(args, name) for name in REACH_OPTIONS}
    summary = reach_command(args.database, args.output, character=_character(args), **options)
    r = summary["residual_cm"]
    gaze = summary.get("look_at_error_deg")
    looking = f"; the gaze within {gaze['median']:.2f}° of the point (median), {gaze['max']:.2f}° (max)" if gaze else ""
    print(
        f"{args.output}: {plural(summary['frames'], 'frame')} at {summary['fps']:g} fps, {summary['effector']} "
        f"within {r['median']:.3f} cm (median), {r['max']:.3f} cm (max); "
        f"{plural(summary['out_of_reach_frames'], 'frame')} out of reach{looking}"
    )
    return 0


def cmd_retarget(args: argparse.Namespace) -> int:
    from posefield._core import load_motion, retarget

    clip = load_motion(args.clip, **_overrides(args))
    character_overrides = {"units": args.character_units, "up": args.character_up, "mapping": args.character_mapping}
    character = load_motion(args.character, **character_overrides)
    motion = retarget(clip, character)
    motion.save(args.output)
    print(f"{args.output}: {args.clip} on {args.character}'s rig, {plural(motion.num_frames, 'frame')}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from posefield._core import PoseDatabase
    from posefield.demo import open_browser
    from posefield.evaluate import announce_motion_index
    from posefield.viewer import Viewer

    db = PoseDatabase.load(args.database)
    effectors = [e.strip() for e in (args.effectors or "").split(",") if e.strip()] or None
    viewer = Viewer(
        db, host=args.host, port=args.port, method=args.method, effector=args.effector, character=_character(args),
        crowd=args.crowd, threads=args.threads, full_body=args.full_body, replay=args.replay, effectors=effectors,
        clip_options=_overrides(args), motion_matching=args.motion_matching,
    )  # fmt: skip
    if args.motion_matching:
        announce_motion_index(db, "three-point")
    how = "opened in your browser" if not args.no_browser and open_browser(viewer.url) else "open it in a browser"
    print(f"posefield viewer: {viewer.url}  ({how}; Ctrl-C to stop)", flush=True)
    viewer.serve_forever()
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from posefield.demo import run_demo

    return run_demo(
        args.library,
        view=not args.no_view,
        host=args.host,
        port=args.port,
        output=args.output,
        browser=not args.no_browser,
        web=args.web,
    )


def cmd_blender_addon(args: argparse.Namespace) -> int:
    from posefield.blender_addon import install_addon, write_addon

    if args.output is None and not args.install:
        raise InvalidInputError("give -o ZIP to write the add-on, --install to install it, or both")
    if args.output is not None:
        write_addon(args.output)
        print(f"{args.output}: the posefield add-on (Blender: Edit > Preferences > Add-ons > Install...)")
    if args.install:
        installed = install_addon(args.blender)
        print(f"installed and enabled in Blender {installed.version}: {installed.addons}")
        config = os.environ.get("BLENDER_USER_CONFIG")
        if installed.misplaced_preferences(config):
            print(
                f"note: Blender saved the preferences that enable it in {installed.preferences}, not in "
                f"BLENDER_USER_CONFIG ({config}): Blender does so while that folder exists",
                file=sys.stderr,
            )
    return 0


# ---- the parser ---------------------------------------------------------------------------------


def _info(sub) -> None:
    p = sub.add_parser("info", help="describe motion files or a pose database")
    p.add_argument(
        "files", nargs="+", type=Path, metavar="FILE", help="motion files (BVH, glTF) or pose databases (.pfdb)"
    )
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    p.add_argument(
        "--write-mapping",
        type=Path,
        metavar="JSON",
        help="write FILE's detected roles, units and up axis as a mapping file to edit (then pass --mapping)",
    )
    _rig_options(p, "the files")
    p.set_defaults(run=cmd_info)


def _build(sub) -> None:
    p = sub.add_parser("build", help="preprocess a motion library (any rigs) into a pose database")
    p.add_argument(
        "library",
        nargs="+",
        type=Path,
        metavar="LIBRARY",
        help="motion files (.bvh, .glb, .gltf) or folders (recursive)",
    )
    p.add_argument("-o", "--output", type=Path, required=True, help="the pose database file to write (.pfdb)")
    _setting_options(p, build_settings_info())
    p.add_argument("--skip-bad", action="store_true", help="skip unreadable clips instead of stopping")
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the reach volume (cells, poses per cell)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument(
        "--engine",
        choices=ENGINES,
        default=ENGINES[0],
        help="local: this process (default); dask: a dask cluster, the same file byte for byte",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="with --engine dask: the scheduler (e.g. tcp://host:8786); default a local cluster of 2 workers",
    )
    _rig_options(p)
    p.set_defaults(run=cmd_build)


#: `posefield eval`'s on/off switches: what the run gives the solver, and asks of it.
EVAL_SWITCHES = (
    ("--full-body", "give only the root's floor point and heading: height, tilt, legs solved"),
    ("--free-root", "full body, giving nothing of the root after the first frame: heading and floor point solved too"),
    ("--no-limits", "every method without the joint limits learned from the library (for comparison)"),
    ("--orientation", "the targets carry the clip's own effector orientations too (adds orientation_error_deg)"),
    ("--look-at", "the head also looks at a point 1 m along the clip's own head's gaze (adds look_at_error_deg)"),
    (
        "--motion-matching",
        "three-point bodies (--protocol three-point, or --free-root with --effectors head,right_hand,left_hand): "
        "the root and legs from the database's motion index, the library clip whose trackers' last second fits "
        "best played on (the motion_matching setting; off by default, see the README)",
    ),
)


def _eval(sub) -> None:
    p = sub.add_parser("eval", help="the evaluation protocol on held-out clips (of any rig)")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    p.add_argument("clips", nargs="*", type=Path, metavar="CLIPS", help="held-out motion files (BVH, glTF) or folders")
    p.add_argument("--json", type=Path, metavar="FILE", help="write the protocol's JSON report here")
    p.add_argument(
        "--methods", default=",".join(METHODS), help=f"comma-separated, of {', '.join(METHODS)} (default all)"
    )
    p.add_argument(
        "--protocol",
        choices=PROTOCOLS,
        default="posefield",
        help="posefield (default): the root given, the effectors as asked; three-point: a headset and two "
        "controllers (head and hands, position and rotation), the whole body solved from the first frame's "
        "root, the learned trackers' figures (MPJPE, H-PE, MPJVE, jitter)",
    )
    p.add_argument("--max-clips", type=int, metavar="N", help="evaluate this many clips, drawn with --seed")
    p.add_argument("--seed", type=int, default=0, help="seed of the clip draw and of the dragged paths (default 0)")
    p.add_argument("--effector", help="effector joint or role (default: the database's first)")
    p.add_argument(
        "--effectors",
        metavar="LIST",
        help="several effectors at once, comma-separated (e.g. right_hand,left_hand,head)",
    )
    for flag, text in EVAL_SWITCHES:
        p.add_argument(flag, action="store_true", help=text)
    p.add_argument("--drag", type=int, metavar="N", help="also N seeded random dragged-target paths (300 frames)")
    p.add_argument(
        "--reference",
        nargs="+",
        type=Path,
        metavar="CLIPS",
        help="real clips the drags' naturalness is measured against (default: the database's own library; "
        "clips outside the database give the honest figure)",
    )
    p.add_argument(
        "--drag-roots",
        nargs="+",
        type=Path,
        metavar="CLIPS",
        help="the drags' root follows stretches of these clips (walking, turning) instead of standing still",
    )
    p.add_argument("--plot", type=Path, metavar="PNG", help="draw the methods side by side")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _rig_options(p)
    p.set_defaults(run=cmd_eval)


def _point(text: str) -> tuple[float, float, float]:
    """`X,Y,Z` as three numbers (argparse's type for a point)."""
    parts = text.replace(" ", "").split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected three numbers X,Y,Z, got '{text}'")
    return values  # type: ignore[return-value]


def _reach(sub) -> None:
    p = sub.add_parser("reach", help="animate a character following a target path (BVH or glTF out)")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--path", type=Path, metavar="CSV", help="CSV of targets x, y, z per frame (a header allowed)")
    source.add_argument("--shape", choices=["circle", "line", "figure8"], help="a generated path")
    p.add_argument("-o", "--output", type=Path, required=True, help=ANIMATION_OUT)
    p.add_argument("--path-units", default="cm", choices=UNITS, help="units of --path and --centre (default cm)")
    p.add_argument(
        "--path-space",
        default="world",
        choices=["world", "model"],
        help="world: the file's space (default); model: the character's frame at its starting root "
        "(x its left, y up, z forward)",
    )
    p.add_argument("--centre", type=float, nargs=3, metavar=("X", "Y", "Z"), help="shape centre (world)")
    p.add_argument(
        "--look-at",
        type=_point,
        metavar="X,Y,Z",
        help="a point the head faces throughout (in --path-units and --path-space)",
    )
    p.add_argument("--size-cm", type=float, default=25.0, help="shape size (default 25)")
    p.add_argument("--seconds", type=float, default=4.0, help="duration of one pass (default 4)")
    p.add_argument("--cycles", type=float, default=1.0, help="passes over the shape (default 1)")
    p.add_argument("--fps", type=float, default=30.0, help="frame rate (default 30)")
    p.add_argument("--method", default="apf", choices=METHODS, help="the method (default apf)")
    p.add_argument("--effector", help="effector joint or role (default: the database's first)")
    _character_option(p)
    p.set_defaults(run=cmd_reach)


def _retarget(sub) -> None:
    p = sub.add_parser("retarget", help="a clip of one rig on another character's rig (BVH or glTF out)")
    p.add_argument("clip", type=Path, help="the clip to retarget (BVH or glTF)")
    p.add_argument(
        "--character", type=Path, required=True, metavar="FILE", help="the character's rig (BVH or glTF: a skin)"
    )
    p.add_argument("-o", "--output", type=Path, required=True, help=ANIMATION_OUT)
    _rig_options(p, "the clip")
    p.add_argument("--character-units", choices=UNITS, help="the character's units, instead of detecting them")
    p.add_argument("--character-up", choices=["y", "z"], help="the character's up axis, instead of detecting it")
    p.add_argument("--character-mapping", type=Path, metavar="JSON", help="a role mapping file for the character")
    p.set_defaults(run=cmd_retarget)


def _viewer_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8080, help="port (default 8080; the next free one if taken)")


def _view(sub) -> None:
    p = sub.add_parser("view", help="the browser viewer: drag a target, the character reaches for it")
    p.add_argument("database", type=Path, help="pose database (.pfdb)")
    _viewer_options(p)
    p.add_argument("--no-browser", action="store_true", help="serve the viewer without opening a browser")
    p.add_argument("--method", default="apf", choices=METHODS, help="initial method (default apf)")
    p.add_argument("--effector", help="initial effector joint or role (default: the database's first)")
    p.add_argument(
        "--crowd", type=int, metavar="N", help="N characters in a grid, each reaching for its own moving target"
    )
    p.add_argument("--threads", type=int, help="crowd: threads stepping it (default: one per core)")
    p.add_argument(
        "--full-body",
        action="store_true",
        help="the whole body follows the target: root heading and place solved (a free root), feet stepping",
    )
    p.add_argument(
        "--replay",
        type=Path,
        metavar="CLIP",
        help="play a clip back: the solver follows its own trackers (solved once, as posefield eval solves it), "
        "the solved body beside a ghost of the real one, the evaluation's figures live; the clip's rig is the "
        "character (--units, --up and --mapping read the clip)",
    )
    p.add_argument(
        "--effectors",
        metavar="LIST",
        help="--replay: the effectors tracked, comma-separated: head,right_hand,left_hand is the three-point "
        "protocol (their rotations too, only the first frame's root given); default --effector with the root "
        "given every frame (--full-body: a free root)",
    )
    p.add_argument(
        "--motion-matching",
        action="store_true",
        help="--replay with --effectors head,right_hand,left_hand: the root and legs from the database's motion "
        "index (the motion_matching setting); the scene shows the library clip played and its frame, the feet it "
        "plants and the heading it gives against the real body's",
    )
    _character_option(p)
    p.set_defaults(run=cmd_view)


def _demo(sub) -> None:
    p = sub.add_parser("demo", help="find or download a motion library, build, animate, open the viewer")
    p.add_argument("--library", type=Path, help="folder of BVH files (default $POSEFIELD_LIBRARY, else a download)")
    p.add_argument("--no-view", action="store_true", help="build and write the animation, then exit")
    p.add_argument("--no-browser", action="store_true", help="serve the viewer without opening a browser")
    p.add_argument(
        "--web",
        action="store_true",
        help="serve the web page instead: posefield in WebAssembly, solving in the browser (three-point, WebXR)",
    )
    p.add_argument("-o", "--output", type=Path, help="the reach animation to write (default: in the user cache)")
    _viewer_options(p)
    p.set_defaults(run=cmd_demo)


def _settings(sub) -> None:
    p = sub.add_parser("settings", help="list every build and solver setting: default, unit, meaning")
    p.add_argument("--markdown", action="store_true", help="print the page docs/settings.md holds")
    p.set_defaults(run=cmd_settings)


def _blender_addon(sub) -> None:
    p = sub.add_parser("blender-addon", help="the Blender add-on: write its zip, or install it into Blender")
    p.add_argument("-o", "--output", type=Path, metavar="ZIP", help="write the installable add-on zip here")
    p.add_argument(
        "--install",
        action="store_true",
        help="install and enable it in your Blender configuration (honours BLENDER_USER_SCRIPTS and, as far as "
        "Blender does, BLENDER_USER_CONFIG: it says where Blender saved the preferences when that was elsewhere)",
    )
    p.add_argument("--blender", metavar="PATH", help="the Blender to install into (default blender on PATH)")
    p.set_defaults(run=cmd_blender_addon)


COMMANDS: list[Callable[[Any], None]] = [
    _info,
    _build,
    _eval,
    _reach,
    _retarget,
    _view,
    _demo,
    _settings,
    _blender_addon,
]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="posefield",
        description="Potential-field guided IK: characters reaching for moving targets in natural poses.",
    )
    parser.add_argument("--version", action="version", version=f"posefield {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:
        subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        command = subparsers.choices[args.command]
        command.error(_unknown_options(command, extra))
    try:
        return int(args.run(args) or 0)
    except PosefieldError as e:
        print(f"posefield {args.command}: {e}", file=sys.stderr)
        return EXIT_ERROR
    except BrokenPipeError:
        return 0
    except OSError as e:  # a file that cannot be opened: one line, the file named
        name = f"{e.filename}: " if getattr(e, "filename", None) else ""
        print(f"posefield {args.command}: {name}{e.strerror or e}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"posefield {args.command}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
