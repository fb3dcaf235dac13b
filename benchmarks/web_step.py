"""The step in the browser against the native step, side by side in one run (issue 33).

    python benchmarks/web_step.py [--database three.pfdb] [--steps 2000] [--rounds 5]

Native: crates/posefield-wasm/examples/native_steps.rs (built here, release), the ABI's
`posefield_solver_step` along a figure-eight. Browser: the built page (python/posefield/web, `make
web`) in Debian's chromium through Playwright, its `benchmark()` making the same calls in its
WebAssembly module (timed with performance.now() over each round). The rounds alternate, native
then browser, on one database (default: both hands and the head from every other training clip of
dataset-2, as the tests build it) and its own character; one effector (apf), then three in full
body with the free root. Prints each round's microseconds a step, the medians and their ratio.
The page warms the module up when it loads (WebAssembly starts in a baseline compiler), so these
are the steady-state figures a person dragging a target gets."""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

import posefield
from posefield.viewer.wire import CHROMIUM_FLAGS
from posefield.webpage import WebServer

REPO = Path(__file__).resolve().parents[1]
LIBRARY = REPO.parent / "shared" / "motion" / "bandai-namco"
NATIVE = REPO / "target" / "release" / "examples" / "native_steps"
MODES = {
    "one effector": {"effectors": ["right_hand"]},
    "three, full body, free root": {
        "effectors": ["right_hand", "left_hand", "head"],
        "full_body": True,
        "free_root": True,
    },
}


def database(out: Path) -> Path:
    clips = sorted((LIBRARY / "dataset-2").glob("*.bvh"))
    clips = [p for p in clips if p.stem[-3:] not in ("009", "010")][::2]
    posefield.build_database(clips, out, effectors=["right_hand", "left_hand", "head"], progress=False)
    return out


def native(db: Path, settings: dict, steps: int) -> float:
    out = subprocess.run(
        [NATIVE, db, json.dumps(settings), str(steps), "1"], capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout)["us_per_step"][0]


def browser_page(playwright, url: str):
    chromium = shutil.which("chromium")
    browser = playwright.chromium.launch(
        executable_path=chromium, headless=True, args=[*CHROMIUM_FLAGS, "--disable-quic"]
    )
    page = browser.new_page(viewport={"width": 800, "height": 500})
    page.goto(url)
    page.wait_for_function("window.posefieldPage && window.posefieldPage.app", timeout=120_000)
    return browser, page


def compare(page, db: Path, steps: int, rounds: int) -> dict:
    results = {}
    for mode, settings in MODES.items():
        ours, theirs = [], []
        for _ in range(rounds):
            ours.append(native(db, settings, steps))
            call = (
                f"window.posefieldPage.app.benchmark({{settings: {json.dumps(settings)}, steps: {steps}, rounds: 1}})"
            )
            theirs.append(page.evaluate(call)["us_per_step"][0])
        native_us, browser_us = statistics.median(ours), statistics.median(theirs)
        results[mode] = {"native_us": ours, "browser_us": theirs, "ratio": browser_us / native_us}
        print(f"{mode}: native {native_us:.1f} µs, browser {browser_us:.1f} µs (medians of {rounds}), "
              f"ratio {browser_us / native_us:.2f}")  # fmt: skip
        print(f"  rounds, native:  {', '.join(f'{t:.1f}' for t in ours)}")
        print(f"  rounds, browser: {', '.join(f'{t:.1f}' for t in theirs)}")
    return results


def main() -> None:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--database", type=Path)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    cargo = ["cargo", "build", "-q", "--release", "-p", "posefield-wasm", "--example", "native_steps"]
    subprocess.run(cargo, cwd=REPO, check=True)
    with tempfile.TemporaryDirectory() as tmp:
        db = args.database or database(Path(tmp) / "three.pfdb")
        server = WebServer(db, port=0).start()
        with sync_playwright() as p:
            browser, page = browser_page(p, server.url)
            agent, warm = page.evaluate("[navigator.userAgent, window.posefieldPage.app.warmUpMs]")
            print(f"{db}: {agent}; the page's warm-up took {warm:.0f} ms")
            compare(page, db, args.steps, args.rounds)
            browser.close()
        server.stop()


if __name__ == "__main__":
    main()
