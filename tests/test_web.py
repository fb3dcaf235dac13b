"""The web page (web/page, built by `make web` into python/posefield/web) in a real Chromium:
served by a plain static server, it loads the module and a database built here from the shared
library; the character stands, a drag moves the hand to the target, the three-point body follows
its gizmos, a GLB dropped on the page is animated, and in WebXR (an emulated headset and
controllers: npm's iwer) the avatar's head and hands meet a clip's on every frame. Each test takes
a screenshot: into a temporary folder, or the folder $POSEFIELD_WEB_SCREENSHOTS names (the README's
are `POSEFIELD_WEB_SCREENSHOTS=docs pytest tests/test_web.py`). `posefield demo --web` serves the
same page.

Browser tests need Debian's chromium and Playwright: they skip without them, unless
POSEFIELD_REQUIRE_BROWSER=1 (CI), where they fail; so does a page that is not built."""

from __future__ import annotations

import functools
import http.server
import os
import shutil
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import LIBRARY, REPO, library_clips, needs_library, validation_clips
from posefield.viewer.wire import CHROMIUM_FLAGS
from posefield.webpage import PAGE

REQUIRE_BROWSER = os.environ.get("POSEFIELD_REQUIRE_BROWSER") == "1"
EFFECTORS = ["right_hand", "left_hand", "head"]

pytestmark = [needs_library, pytest.mark.browser]


def skip_or_fail(why: str) -> None:
    if REQUIRE_BROWSER:
        pytest.fail(f"POSEFIELD_REQUIRE_BROWSER=1 but {why}")
    pytest.skip(why)


@pytest.fixture(scope="module")
def shots(tmp_path_factory) -> Path:
    """Where the screenshots go: $POSEFIELD_WEB_SCREENSHOTS (relative to the repository), else a
    temporary folder."""
    given = os.environ.get("POSEFIELD_WEB_SCREENSHOTS")
    return REPO / given if given else tmp_path_factory.mktemp("screenshots")


@pytest.fixture(scope="module")
def database(tmp_path_factory) -> Path:
    """Both hands and the head, from every other training clip of dataset-2 (as test_ffi.py)."""
    held_out = set(validation_clips())
    clips = [p for p in library_clips() if p.parent.name == "dataset-2" and p not in held_out][::2]
    path = tmp_path_factory.mktemp("web") / "poses.pfdb"
    posefield.build_database(clips, path, effectors=EFFECTORS, progress=False)
    return path


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


class StaticServer:
    """Python's plain http.server over `root`, in a thread: any static server, no special types."""

    def __init__(self, root: Path) -> None:
        handler = functools.partial(QuietHandler, directory=str(root))
        self.httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=self.httpd.serve_forever, daemon=True).start()
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/"


@pytest.fixture(scope="module")
def site(database, tmp_path_factory):
    """A copy of the built page with the database beside it, on a plain static server."""
    if not (PAGE / "index.html").is_file():
        skip_or_fail(f"the web page is not built in {PAGE} (make web)")
    root = tmp_path_factory.mktemp("site")
    shutil.copytree(PAGE, root, dirs_exist_ok=True)
    shutil.copy(database, root / "poses.pfdb")
    server = StaticServer(root)
    yield server
    server.httpd.shutdown()


@pytest.fixture(scope="module")
def browser():
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        skip_or_fail("the playwright package is not installed")
    if chromium is None:
        skip_or_fail("chromium is not installed (apt-get install -y chromium)")
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, headless=True, args=[*CHROMIUM_FLAGS, "--disable-quic"])
        yield b
        b.close()


def open_page(browser, url: str, width: int = 960, height: int = 600):
    """The page at `url`, once its app is up (or failing with what its status says)."""
    page = browser.new_page(viewport={"width": width, "height": height})
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(url)
    ready = "window.posefieldPage && (window.posefieldPage.app || document.querySelector('#status.error'))"
    page.wait_for_function(ready, timeout=60_000)
    status = page.text_content("#status")
    assert page.evaluate("Boolean(window.posefieldPage.app)"), f"the page did not start: {status} {errors}"
    page.errors = errors
    return page


def settle(page, seconds: float = 1.0, frames: int = 5) -> None:
    """Lets the page step (and draw) a while, `frames` frames at least: software WebGL draws a
    few frames a second."""
    first = page.evaluate("window.posefieldPage.app.frames")
    time.sleep(seconds)
    page.wait_for_function(f"window.posefieldPage.app.frames > {first + frames}", timeout=60_000)


def settled(page, tolerance_cm: float, timeout: float = 60.0) -> np.ndarray:
    """Each effector's miss (cm) once every one is within `tolerance_cm` and stays so over a few
    frames (or the last seen, after `timeout` s)."""
    deadline = time.monotonic() + timeout
    while True:
        settle(page, 0.3)
        misses = misses_cm(page)
        if (misses < tolerance_cm).all() or time.monotonic() > deadline:
            settle(page, 0.3)
            return misses_cm(page)


def drag(page, start: dict, by: tuple[float, float], steps: int = 20) -> None:
    """A mouse drag from the pixel `start` by `by` pixels."""
    page.mouse.move(start["x"], start["y"])
    page.mouse.down()
    for i in range(1, steps + 1):
        page.mouse.move(start["x"] + by[0] * i / steps, start["y"] + by[1] * i / steps)
        time.sleep(0.02)
    page.mouse.up()


def gizmo_pixel(page, name: str) -> dict:
    return page.evaluate(f"(a => a.screenOf(a.gizmos.get('{name}').position.toArray()))(window.posefieldPage.app)")


def misses_cm(page) -> np.ndarray:
    """Each effector's distance from its target, cm, as the rendered bones have them."""
    ours = np.array(page.evaluate("window.posefieldPage.app.effectorWorld()"))
    targets = np.array(page.evaluate("window.posefieldPage.app.targetWorld()"))
    return 100 * np.linalg.norm(ours - targets, axis=1)


def rendered(png: bytes) -> tuple[float, int]:
    """Pixel variance and number of distinct colours of a screenshot."""
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return float(pixels.var(axis=0).mean()), len(np.unique(pixels, axis=0))


def roles(page, *names: str) -> list[int]:
    return page.evaluate(f"{list(names)}.map(r => window.posefieldPage.app.character.roleJoint(r))")


def test_the_character_stands_and_a_drag_moves_the_hand_to_the_target(browser, site, shots):
    page = open_page(browser, site.url)
    settle(page)
    joints = np.array(page.evaluate("window.posefieldPage.app.jointsWorld()"))
    left_foot, right_foot, head, root = roles(page, "left_foot", "right_foot", "head", "root")
    assert joints[[left_foot, right_foot], 1].max() < 0.2, "the feet are on the floor"
    assert joints[head, 1] > 1.3 and 0.7 < joints[root, 1] < 1.1, "standing, not lying or floating"
    variance, colours = rendered(page.screenshot())
    assert variance > 50 and colours > 200, (variance, colours)

    ball = "window.posefieldPage.app.gizmos.get('hand').position.toArray()"
    before = np.array(page.evaluate(ball))
    drag(page, gizmo_pixel(page, "hand"), (-80, -60))
    miss = settled(page, 0.01)[0]
    after = np.array(page.evaluate(ball))
    assert 100 * np.linalg.norm(after - before) > 10, "the drag moved the target"
    print(f"the drag moved the target {100 * np.linalg.norm(after - before):.1f} cm; the hand is {miss:.5f} cm from it")
    assert miss < 0.01, f"the hand is {miss:.4f} cm from the target"
    stats = page.text_content("#stats")
    assert "step" in stats and "µs" in stats and "residual" in stats, stats
    page.screenshot(path=shots / "web-reach.png")
    assert not page.errors, page.errors
    page.close()


def test_the_three_point_body_follows_its_gizmos(browser, site, shots):
    page = open_page(browser, site.url)
    page.click("[data-mode=three]")
    settle(page)
    root = roles(page, "root")[0]
    start = np.array(page.evaluate("window.posefieldPage.app.jointsWorld()"))[root]
    drag(page, gizmo_pixel(page, "head"), (-55, 10))
    settle(page)
    drag(page, gizmo_pixel(page, "right"), (-35, -70))
    drag(page, gizmo_pixel(page, "left"), (25, -30))
    misses = settled(page, 0.5)
    moved = np.array(page.evaluate("window.posefieldPage.app.jointsWorld()"))[root]
    walked = 100 * np.linalg.norm((moved - start)[[0, 2]])
    assert walked > 5, "the body moved after the headset"
    print(f"the root moved {walked:.1f} cm on the floor; the right hand, the left, the head miss by {misses} cm")
    assert (misses < 0.5).all(), f"the right hand, the left, the head miss their targets by {misses} cm"
    page.screenshot(path=shots / "web-three-point.png")
    assert not page.errors, page.errors
    page.close()


def test_a_glb_and_a_database_opened_on_the_page_are_used_and_a_bad_file_says_why(browser, site, shots, tmp_path):
    glb = tmp_path / "cc_005_01.glb"
    posefield.load_motion(LIBRARY.parent / "cmu-cc" / "005_01.bvh").save_gltf(glb)
    page = open_page(browser, site.url)
    page.set_input_files("#file", str(glb))
    page.wait_for_function("window.posefieldPage.app.characterName === 'cc_005_01.glb'", timeout=60_000)
    assert page.evaluate("window.posefieldPage.app.character.jointCount") == 100
    assert page.evaluate(
        "window.posefieldPage.app.avatar.group.getObjectByProperty('isSkinnedMesh', true) !== undefined"
    )
    drag(page, gizmo_pixel(page, "hand"), (-55, -35))
    miss = settled(page, 0.01)[0]
    print(f"the GLB's hand bone is {miss:.5f} cm from the target")
    assert miss < 0.01, f"the GLB's hand bone is {miss:.4f} cm from the target"
    page.screenshot(path=shots / "web-glb.png")

    bad = tmp_path / "broken.glb"
    bad.write_bytes(glb.read_bytes()[:500])
    page.set_input_files("#file", str(bad))
    page.wait_for_selector("#status.error", timeout=30_000)
    status = page.text_content("#status")
    assert "POSEFIELD_STATUS_GLTF" in status and "broken.glb" in status, status
    assert page.evaluate("window.posefieldPage.app.characterName") == "cc_005_01.glb", "the character stayed"
    assert settled(page, 0.01)[0] < 0.01, "and still reaches"

    # A database of one's own, of the right hand alone: one hand works, three-point cannot.
    own = tmp_path / "right_hand.pfdb"
    clips = [p for p in library_clips() if p.parent.name == "dataset-1"][::6]
    posefield.build_database(clips, own, effectors=["right_hand"], progress=False)
    page.set_input_files("#file", str(own))
    page.wait_for_function("window.posefieldPage.app.dbName === 'right_hand.pfdb'", timeout=60_000)
    assert page.evaluate("window.posefieldPage.app.modes()") == ["reach"]
    assert page.is_disabled("[data-mode=three]")
    drag(page, gizmo_pixel(page, "hand"), (-40, -30))
    assert settled(page, 0.01)[0] < 0.01, "the database's own character reaches"
    page.close()


#: Held-out clips the three-point solver meets (natively) within 0.5 cm on every frame, once
#: its root stands under the first frame's head: a wave (both hands moving, standing still) and
#: a run (the free root carried 9 m after the headset). On other clips a taller actor's raised
#: hands are out of the database character's reach (up to 18 cm short), as natively.
XR_CLIPS = ["dataset-2_wave-both-hands_normal_009.bvh", "dataset-2_run_exhausted_009.bvh"]


def yaw_towards(forward: np.ndarray) -> list[float]:
    """The quaternion (x, y, z, w) turning about +Y that makes -Z look along `forward` (a device's
    forward in WebXR)."""
    angle = np.arctan2(-forward[0], -forward[2])
    return [0.0, float(np.sin(angle / 2)), 0.0, float(np.cos(angle / 2))]


def clip_trackers(path: Path) -> list[dict]:
    """Each frame's head and wrists (metres, +Y up, as the page's world) and the body's heading
    (the thighs' left-to-right crossed with up) for the headset and controllers to turn by."""
    motion = posefield.load_motion(path)
    skeleton = motion.skeleton
    assert skeleton.up == "y", path
    roles = ["head", "right_hand", "left_hand", "left_thigh", "right_thigh"]
    index = {r: skeleton.joint(skeleton.roles[r]) for r in roles}
    world = motion.world_positions() * skeleton.cm_per_unit / 100
    frames = []
    for p in world:
        forward = np.cross(p[index["left_thigh"]] - p[index["right_thigh"]], [0, 1, 0])
        q = yaw_towards(forward / np.linalg.norm(forward))
        devices = {"head": "head", "right": "right_hand", "left": "left_hand"}
        frames.append({k: p[index[r]].tolist() for k, r in devices.items()} | {"q": q})
    return frames


#: Runs in the page: after each headset frame, puts the emulated devices where the next clip
#: frame's head and wrists are (holding the first a few frames while the body settles) and tags
#: the frame the pose belongs to, so that the page's log says which clip frame each entry met.
DRIVER = """([frames, hold]) => {
  const app = window.posefieldPage.app;
  const { place } = app.xr.emulator;
  const V = (p) => new app.THREE.Vector3(...p), Q = (q) => new app.THREE.Quaternion(...q);
  const put = (f) => ['head', 'right', 'left'].forEach((k) => place(k, V(f[k]), Q(f.q)));
  put(frames[0]);
  app.xr.log.length = 0;
  let k = -hold;
  app.xr.afterFrame.push(() => {
    k += 1;
    put(frames[Math.min(Math.max(k, 0), frames.length - 1)]);
    app.xr.tag = k >= 0 && k < frames.length ? k : null;
  });
}"""


def test_in_webxr_the_avatar_meets_the_clip_s_head_and_hands_on_every_frame(browser, site, shots):
    page = open_page(browser, site.url + "?xr=emulate&xr_fps=30", width=560, height=350)
    worst = []
    for name in XR_CLIPS:
        frames = clip_trackers(LIBRARY / "dataset-2" / name)
        page.evaluate("window.posefieldPage.app.xr.afterFrame.length = 0; window.posefieldPage.app.xr.tag = null")
        page.evaluate(DRIVER, [frames, 3])
        if page.evaluate("!window.posefieldPage.app.xr.session"):
            page.click("#vr")
        else:
            page.evaluate("window.posefieldPage.app.xr.resetPending = true")
        tagged = "window.posefieldPage.app.xr.log.some(e => e.tag === {})"
        if name == XR_CLIPS[0]:  # both hands up, waving
            page.wait_for_function(tagged.format(len(frames) // 3), timeout=300_000, polling=200)
            page.screenshot(path=shots / "web-xr.png")
        page.wait_for_function(tagged.format(len(frames) - 1), timeout=300_000, polling=500)
        log = [e for e in page.evaluate("window.posefieldPage.app.xr.log") if e["tag"] is not None]
        assert [e["tag"] for e in log] == list(range(len(frames))), "one headset frame for every clip frame"
        wanted = np.array([[f["right"], f["left"], f["head"]] for f in frames])
        targets = np.array([e["targets"] for e in log])
        assert np.abs(targets - wanted).max() < 1e-5, "the page's targets are the clip's (through the WebXR poses)"
        misses = 100 * np.linalg.norm(np.array([e["avatar"] for e in log]) - wanted, axis=2)
        worst.append(misses.max(axis=0))
        late = np.flatnonzero(misses.max(axis=1) >= 0.5)
        assert late.size == 0, f"{name}: frames {late[:5]} miss by up to {misses.max():.3f} cm"
    print(f"largest misses (right hand, left hand, head), cm: {dict(zip(XR_CLIPS, worst, strict=True))}")
    assert not page.errors, page.errors
    page.close()


def test_posefield_demo_web_serves_the_page_and_a_three_point_database(browser, tmp_path):
    if not (PAGE / "index.html").is_file():
        skip_or_fail(f"the web page is not built in {PAGE} (make web)")
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache")}
    command = [sys.executable, "-m", "posefield.cli", "demo", "--web", "--no-browser", "--library", str(LIBRARY)]
    process = subprocess.Popen([*command, "--port", "8590"], stdout=subprocess.PIPE, text=True, env=env)
    try:
        url = None
        for line in process.stdout:
            if line.startswith("posefield web page: "):
                url = line.split()[3]
                break
        assert url and url.startswith("http://127.0.0.1:"), url
        with urllib.request.urlopen(url + "posefield.wasm") as response:
            assert response.headers["Content-Type"] == "application/wasm"
        served = tmp_path / "served.pfdb"
        with urllib.request.urlopen(url + "poses.pfdb") as response:
            served.write_bytes(response.read())
        assert posefield.PoseDatabase.load(served).effectors == EFFECTORS
        page = open_page(browser, url)
        page.wait_for_function("window.posefieldPage.app.modes().length === 2")
        assert "poses.pfdb" in page.text_content("#status")
        page.close()
    finally:
        process.terminate()
        process.wait(timeout=30)
