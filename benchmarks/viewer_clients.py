"""Solver steps per second per session with several clients connected to one viewer.

    python benchmarks/viewer_clients.py [--clients 5] [--seconds 10] [--browsers] [--database poses.pfdb]

Starts a viewer on a pose database (default: built from every 4th clip of the shared library, both
hands), connects the clients, puts every session's target on a figure-8 path (so every character
moves and every frame is sent), then counts each session's solver steps and drawn frames over the
window, and the bytes each client received. The clients are plain websocket clients speaking
viser's protocol in a separate process (default), or headless chromium pages (--browsers; Debian's
chromium with software WebGL, which competes with the server for the CPU). Target: at least 60
steps per second in every session with 5 clients.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from splits import training_clips

import posefield
from posefield.build import build_database
from posefield.viewer import Viewer
from posefield.viewer.wire import CHROMIUM_FLAGS

TARGET_STEPS_PER_S = 60.0
WIRE_CLIENTS = """
import json, sys, time
from posefield.viewer.wire import WireClient
url, n, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
clients = [WireClient(url) for _ in range(n)]
print("connected", flush=True)
sys.stdin.readline()  # the window starts
start = [c.bytes for c in clients]
sys.stdin.readline()  # the window ends
print(json.dumps([c.bytes - b for c, b in zip(clients, start)]), flush=True)
for c in clients:
    c.close()
"""


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--browsers", action="store_true", help="headless chromium pages instead of websocket clients")
    ap.add_argument("--database", type=Path, help="pose database (default: built from the shared library)")
    args = ap.parse_args()

    if args.database is not None:
        db = posefield.PoseDatabase.load(args.database)
    else:
        with tempfile.TemporaryDirectory() as tmp:
            db = build_database(
                training_clips()[::4], Path(tmp) / "poses.pfdb", effectors=["right_hand", "left_hand"], progress=False
            )["database"]
    print(f"database: {len(db):,} poses, effectors {', '.join(db.effectors)}")
    with Viewer(db, port=0) as viewer:
        if args.browsers:
            result = _with_browsers(viewer, args.clients, args.seconds)
        else:
            result = _with_wire_clients(viewer, args.clients, args.seconds)
    rates, frames, received = result
    kind = "headless chromium pages" if args.browsers else "websocket clients (another process)"
    print(f"{args.clients} {kind}, {args.seconds:g} s window, each session's target on a figure-8 path")
    for i, (r, f, b) in enumerate(zip(rates, frames, received, strict=True)):
        got = "" if b != b else f", {b / 1e3:7.1f} kB/s received"  # NaN: not measured (browsers)
        print(f"  session {i}: {r:6.1f} solver steps/s, {f:5.1f} frames/s drawn{got}")
    low = min(rates)
    verdict = "meets" if low >= TARGET_STEPS_PER_S else "MISSES"
    target = f"the target of {TARGET_STEPS_PER_S:g} with {args.clients} clients"
    print(f"slowest session: {low:.1f} steps/s ({verdict} {target})")
    return 0 if low >= TARGET_STEPS_PER_S else 1


def _measure(viewer: Viewer, count: int, seconds: float, between=None):
    views = list(viewer.views().values())[:count]
    for view in views:
        view.session.set_path("figure8")
    time.sleep(1.0)
    steps = [v.session.steps for v in views]
    frames = [v.frames_drawn for v in views]
    start = time.perf_counter()
    if between is not None:
        between(start)
    time.sleep(seconds)
    elapsed = time.perf_counter() - start
    rates = [(v.session.steps - n) / elapsed for v, n in zip(views, steps, strict=True)]
    drawn = [(v.frames_drawn - n) / elapsed for v, n in zip(views, frames, strict=True)]
    return rates, drawn, elapsed


def _with_wire_clients(viewer: Viewer, count: int, seconds: float):
    url = f"ws://127.0.0.1:{viewer.port}"
    child = subprocess.Popen(
        [sys.executable, "-c", WIRE_CLIENTS, url, str(count), str(seconds)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None and child.stdin is not None
    child.stdout.readline()
    viewer.wait_for_sessions(count)

    def begin(_start: float) -> None:
        child.stdin.write("start\n")
        child.stdin.flush()

    rates, drawn, elapsed = _measure(viewer, count, seconds, begin)
    child.stdin.write("end\n")
    child.stdin.flush()
    received = [b / elapsed for b in json.loads(child.stdout.readline())]
    child.wait(30)
    return rates, drawn, received


def _with_browsers(viewer: Viewer, count: int, seconds: float):
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium")
    if chromium is None:
        sys.exit("chromium not found (apt-get install -y chromium)")
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_FLAGS)
        pages = [browser.new_page(viewport={"width": 800, "height": 600}) for _ in range(count)]
        for page in pages:
            page.goto(viewer.url)
        viewer.wait_for_sessions(count, timeout=120)
        rates, drawn, _ = _measure(viewer, count, seconds)
        browser.close()
    return rates, drawn, [float("nan")] * count


if __name__ == "__main__":
    sys.exit(main())
