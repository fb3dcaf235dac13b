"""The viewer: its sessions' validation, its server through raw websocket clients, and a real browser.

Browser tests drive Debian's chromium through Playwright (see ../shared/docs/real-clients.md); they
skip when either is missing, unless POSEFIELD_REQUIRE_BROWSER=1 (CI), where they fail instead.
"""

from __future__ import annotations

import math
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

import posefield
from conftest import SHARED, library_clips, needs_library, run_cli
from posefield.build import build_database
from posefield.quaternions import matrix_from_quat_xyzw
from posefield.viewer import InvalidMessage, Session, Viewer, as_choice, as_number, as_position, as_vector3
from posefield.viewer.wire import CHROMIUM_FLAGS

REQUIRE_BROWSER = os.environ.get("POSEFIELD_REQUIRE_BROWSER") == "1"
#: Values a browser (or anything speaking its protocol) might send instead of a number.
NOT_NUMBERS = [float("nan"), float("inf"), -float("inf"), "1.0", None, True, [1.0], {"x": 1}, b"1", object()]
#: ... instead of a point.
NOT_POINTS = [
    [float("nan"), 0.0, 0.0],
    [0.0, float("inf"), 0.0],
    [1.0, 2.0],
    [1.0, 2.0, 3.0, 4.0],
    ["1", "2", "3"],
    [None, 0.0, 0.0],
    [True, 0.0, 0.0],
    "1,2,3",
    None,
    5.0,
    {"x": 1, "y": 2, "z": 3},
    np.array([np.nan, 1.0, 2.0]),
]


@pytest.fixture(scope="module")
def db(tmp_path_factory) -> posefield.PoseDatabase:
    """Every 12th clip of the shared library, both hands (about 1 s)."""
    out = tmp_path_factory.mktemp("viewer") / "poses.pfdb"
    return build_database(library_clips()[::12], out, effectors=["right_hand", "left_hand"], progress=False)["database"]


def wait_until(condition, timeout: float = 10.0, every: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = condition()
        if value is not None and (isinstance(value, np.ndarray) or bool(value)):
            return value
        time.sleep(every)
    raise AssertionError(f"condition not met within {timeout} s")


# ---- validation, straight through the session's API ---------------------------------------------


def test_validators_reject_what_is_not_a_value():
    for bad in NOT_NUMBERS:
        with pytest.raises(InvalidMessage):
            as_number(bad, 0.0, 1.0)
    for bad in NOT_POINTS:
        with pytest.raises(InvalidMessage):
            as_vector3(bad)
    for bad in ["bogus", "", None, 1, ["apf"], "APF"]:
        with pytest.raises(InvalidMessage, match="choices are: apf, dls, nearest"):
            as_choice(bad, ["apf", "dls", "nearest"])
    assert (
        as_number(1e308, 0.0, 2.0) == 2.0 and as_number(-5, 0.0, 2.0) == 0.0 and as_number(np.float32(1.5), 0, 2) == 1.5
    )
    point, clamped = as_position((1e300, -1e300, 0.5), np.zeros(3), np.ones(3))
    assert clamped and point.tolist() == [1.0, 0.0, 0.5]


@needs_library
def test_session_rejects_malformed_values_and_keeps_working(db):
    s = Session(db)
    before = (s.target().tolist(), s.controls())
    for bad in NOT_POINTS:
        for unit in ("rig", "cm", "m"):
            with pytest.raises(InvalidMessage):
                s.set_target(bad, unit=unit)
    for bad in NOT_NUMBERS:
        for setter in (s.set_path_period, s.set_path_size, lambda v: s.set_target_axis(0, v)):
            with pytest.raises(InvalidMessage):
                setter(bad)
    for bad in ["bogus", None, 3, "left_foot", "Hand_R "]:
        for setter in (s.set_method, s.set_effector, s.set_path):
            with pytest.raises(InvalidMessage):
                setter(bad)
    with pytest.raises(InvalidMessage):
        s.set_target_axis(3, 1.0)
    assert (s.target().tolist(), s.controls()) == before
    # Finite but absurd values are clamped, never passed on as they are.
    far = s.set_target((1e12, -1e12, 1e300))
    assert np.all(np.abs(far - np.asarray(s.box).mean(axis=0)) <= 300.0 / db.skeleton.cm_per_unit + 1e-9)
    assert np.allclose(s.set_target((1e308, 0.0, -1e308), unit="m")[[0, 2]], [s.box[1][0], s.box[0][2]])
    assert s.set_path_period(1e9) == 60.0 and s.set_path_size(-4) == 2.0
    frame = s.step()
    assert np.all(np.isfinite(frame.positions)) and not frame.reached
    # And it still reaches a sensible target afterwards.
    s.set_target(before[0])
    for _ in range(120):
        frame = s.step()
    assert frame.reached and np.linalg.norm(s.effector_position() - frame.target) * db.skeleton.cm_per_unit < 0.5


@needs_library
def test_a_session_animates_another_character(db):
    character = posefield.load_motion(SHARED / "motion" / "cmu-cc" / "003_01.bvh")
    s = Session(db, rate_hz=120, character=character)
    assert s.effector_joint == "CC_Base_R_Hand"
    s.set_target(s.from_character_cm([-25.0, 20.0, 30.0]))
    for _ in range(90):
        frame = s.step()
    assert frame.positions.shape == (100, 3) and frame.ghosts.shape[1:] == (100, 3)
    assert np.linalg.norm(s.effector_position() - s.target()) * s.cm_per_unit < 0.5
    np.testing.assert_allclose(s.in_character_cm(s.target()), [-25.0, 20.0, 30.0], atol=1e-9)


@needs_library
def test_session_switches_method_effector_and_follows_a_path(db):
    s = Session(db, rate_hz=120)
    assert set(s.effectors) == {"right_hand", "left_hand"}
    for method in ("dls", "nearest", "apf"):
        assert s.set_method(method) == method
        s.step()
    s.set_effector("left_hand")
    assert s.effector_joint == db.skeleton.roles["left_hand"] and s.step().effector == s.effector_joint
    s.set_path("circle")
    s.set_path_size(20.0)
    s.set_path_period(1.0)
    radii = []
    for _ in range(120):  # one second: one full circle
        frame = s.step()
        radii.append(np.linalg.norm(frame.target - s.target_centre()) * db.skeleton.cm_per_unit)
    assert np.allclose(radii, 10.0, atol=1e-6)
    s.set_path("off")
    assert np.allclose(s.step().target, s.target_centre())


@needs_library
def test_session_loop_survives_errors_and_records(db):
    calls = []

    def draw(frame):
        calls.append(frame.step)
        if len(calls) % 3 == 0:
            raise RuntimeError("a drawing failure")

    s = Session(db, rate_hz=120, draw_hz=60, on_frame=draw, name="test")
    s.start_recording()
    s.start()
    try:
        wait_until(lambda: len(calls) >= 30)
        assert s.running and s.errors >= 9
    finally:
        s.stop()
    s.stop_recording()
    assert not s.running
    motion = s.recording_motion()
    assert motion is not None and motion.num_frames >= 20 and math.isclose(motion.frame_time, 1 / 60)
    again = posefield.parse_bvh(motion.to_bvh())
    assert again.num_frames == motion.num_frames


# ---- the server, through raw websocket clients -----------------------------------------------


@pytest.fixture()
def viewer(db):
    with Viewer(db, port=0) as v:
        yield v


@needs_library
def test_server_survives_malformed_messages_from_the_wire(viewer, db):
    from posefield.viewer.wire import WireClient

    cm, m = db.skeleton.cm_per_unit, db.skeleton.cm_per_unit / 100.0
    with WireClient(f"ws://127.0.0.1:{viewer.port}") as client, WireClient(f"ws://127.0.0.1:{viewer.port}") as other:
        viewer.wait_for_sessions(2)
        (cid, view), (other_id, other_view) = sorted(viewer.views().items())
        s = view.session
        target = s.target()
        for bad in ([math.nan, 0.0, 1.0], [0.0, math.inf, 1.0], [-math.inf, 0.0, 0.0]):
            rejected = s.rejected
            client.send_gizmo("/posefield/target", bad, owner=str(cid))
            wait_until(lambda: s.rejected > rejected)  # noqa: B023
        for handle, bad in [
            (view.method, "bogus"),
            (view.effector, "left_foot"),
            (view.path, "spiral"),
            (view.period, math.nan),
            (view.size, math.inf),
            (view.target_boxes[0], math.nan),
            (view.target_boxes[1], -math.inf),
            (view.method, 12),  # viser casts it to "12": still not a choice
        ]:
            rejected = s.rejected
            client.send_gui_value(handle._impl.uuid, bad)
            wait_until(lambda: s.rejected > rejected)  # noqa: B023
        client.send_gui_value(view.period._impl.uuid, "not a number")  # viser's own cast fails and is logged
        c = s.controls()
        assert np.allclose(s.target(), target) and (c.method, c.effector, c.path) == ("apf", "right_hand", "off")
        assert view.method.value == "apf" and view.path.value == "off" and view.period.value == 4.0
        assert s.running and s.errors == 0

        # A huge but finite drag is clamped, and the gizmo is put where the target really is.
        other.send_gizmo("/posefield/target", [1e30, 0.0, 0.0], owner=str(other_id))
        wait_until(lambda: 1e6 > other_view.session.target()[0] > target[0])
        wait_until(lambda: np.allclose(other_view.gizmo.position, other_view.session.target_centre() * m))

        # A message viser cannot decode drops that client only; the other one goes on reaching.
        client.send_raw({"type": "NoSuchMessage"})
        wait_until(lambda: len(viewer.sessions()) == 1)
        wait_until(lambda: not s.running)
        goal = target + np.array([8.0, -5.0, 6.0]) / cm
        other.send_gizmo("/posefield/target", (goal * m).tolist(), owner=str(other_id))
        wait_until(lambda: np.linalg.norm(other_view.session.effector_position() - goal) * cm < 0.5)
        assert other_view.session.errors == 0


@needs_library
def test_five_clients_get_60_steps_per_second_each(viewer):
    from posefield.viewer.wire import WireClient

    clients = [WireClient(f"ws://127.0.0.1:{viewer.port}") for _ in range(5)]
    try:
        sessions = viewer.wait_for_sessions(5)
        for s in sessions:
            s.set_path("figure8")  # keep every character moving, so every frame is sent
        time.sleep(1.0)
        steps = [s.steps for s in sessions]
        received = [c.bytes for c in clients]
        start = time.perf_counter()
        time.sleep(4.0)
        elapsed = time.perf_counter() - start
        rates = [(s.steps - n) / elapsed for s, n in zip(sessions, steps, strict=True)]
        bandwidth = [(c.bytes - n) / elapsed for c, n in zip(clients, received, strict=True)]
    finally:
        for c in clients:
            c.close()
    assert min(rates) >= 60.0, rates
    assert min(bandwidth) > 10_000, bandwidth  # every client is being sent its frames


# ---- a real browser -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def browser():
    missing = None
    chromium = shutil.which("chromium")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing = "the playwright package is not installed"
    if chromium is None:
        missing = "chromium is not installed (apt-get install -y chromium)"
    if missing:
        if REQUIRE_BROWSER:
            pytest.fail(f"POSEFIELD_REQUIRE_BROWSER=1 but {missing}")
        pytest.skip(missing)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, headless=True, args=CHROMIUM_FLAGS)
        yield b
        b.close()


def project(camera, point) -> tuple[float, float]:
    """Pixel of a world point (m) in a client's view: viser's camera is OpenCV-style (+z forward,
    +y down) with a vertical field of view."""
    w, x, y, z = camera.wxyz
    world_from_camera = matrix_from_quat_xyzw([x, y, z, w])
    p = world_from_camera.T @ (np.asarray(point, dtype=float) - camera.position)
    f = camera.image_height / 2 / math.tan(camera.fov / 2)
    return camera.image_width / 2 + f * p[0] / p[2], camera.image_height / 2 + f * p[1] / p[2]


def wait_until_drawn(page) -> None:
    """Waits (40 s at most) until the page's canvas shows a drawn scene, not a blank one."""
    page.wait_for_selector("canvas", timeout=30_000)
    deadline = time.monotonic() + 40
    while True:  # software WebGL: the first frame takes seconds
        time.sleep(2.0)
        variance, colours = rendered(page.screenshot())
        if (variance > 50 and colours > 200) or time.monotonic() > deadline:
            break
    assert variance > 50 and colours > 200, (variance, colours)


def rendered(png: bytes) -> tuple[float, int]:
    """Pixel variance and number of distinct colours of a screenshot."""
    import io

    from PIL import Image

    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3)
    return float(pixels.var(axis=0).mean()), len(np.unique(pixels, axis=0))


@pytest.mark.browser
@needs_library
def test_browser_shows_the_character_follows_the_target_and_downloads_bvh_and_gltf(browser, viewer, db, tmp_path):
    page = browser.new_page(viewport={"width": 1200, "height": 800}, accept_downloads=True)
    try:
        page.goto(viewer.url)
        (s,) = viewer.wait_for_sessions(1, timeout=30)
        wait_until_drawn(page)
        if os.environ.get("POSEFIELD_SCREENSHOT"):
            page.screenshot(path=os.environ["POSEFIELD_SCREENSHOT"])

        # Drag the gizmo 12 cm along its x arrow: the target follows the drag, the hand the target.
        cm = db.skeleton.cm_per_unit
        (view,) = viewer.views().values()
        start = s.target()
        grab = view.gizmo.position + np.array([0.9 * 0.22, 0.0, 0.0])  # on the arrow (gizmo scale 0.22 m)
        (x0, y0), (x1, y1) = project(view.client.camera, grab), project(view.client.camera, grab + (0.12, 0, 0))
        page.mouse.move(x0, y0)
        page.mouse.down()
        for i in range(1, 21):
            page.mouse.move(x0 + (x1 - x0) * i / 20, y0 + (y1 - y0) * i / 20)
            time.sleep(0.03)
        page.mouse.up()
        moved = wait_until(lambda: (s.target() - start) * cm if (s.target() - start)[0] * cm > 8 else None, timeout=15)
        assert abs(moved[0] - 12.0) < 2.0 and np.allclose(moved[1:], 0.0, atol=0.01), moved
        wait_until(lambda: np.linalg.norm(s.effector_position() - s.target()) * cm < 0.5, timeout=10)

        # Move the target through the GUI: one number box, then Enter, is one server callback. The
        # numbers are the character's frame (x its left, y up, z forward, from its hips).
        goal_x = round(float(s.in_character_cm(s.target())[0]) + 9.0, 1)
        box = page.get_by_label("Target x")
        box.fill(f"{goal_x}")
        box.press("Enter")
        wait_until(lambda: abs(s.in_character_cm(s.target())[0] - goal_x) < 1e-6, timeout=15)
        wait_until(lambda: np.linalg.norm(s.effector_position() - s.target()) * cm < 0.5, timeout=10)
        assert abs(s.in_character_cm(s.effector_position())[0] - goal_x) < 0.5

        # Record a second of it and download the BVH.
        page.get_by_role("button", name="Record").click()
        wait_until(lambda: s.recorded_frames >= 30, timeout=15)
        page.get_by_role("button", name="Stop recording").click()
        wait_until(lambda: not s.recording, timeout=10)
        for kind in ("BVH", "glTF"):
            with page.expect_download(timeout=30_000) as download:
                page.get_by_role("button", name=f"Download {kind}").click()
            path = Path(tmp_path) / download.value.suggested_filename
            download.value.save_as(path)
            motion = posefield.load_motion(path)
            assert motion.num_frames == s.recorded_frames and motion.skeleton.names == db.skeleton.names
        assert s.errors == 0 and s.rejected == 0
    finally:
        page.close()


# ---- crowd mode -----------------------------------------------------------------------------


@needs_library
def test_crowd_mode_steps_every_character_and_sends_the_frames(db):
    from posefield.viewer.wire import WireClient

    with Viewer(db, port=0, crowd=12, threads=2) as viewer, WireClient(f"ws://127.0.0.1:{viewer.port}") as client:
        crowd = viewer.crowd
        assert crowd is not None
        # Read while the loop steps the batch (regression: the batch, borrowed by its step, raised
        # "Already mutably borrowed").
        for _ in range(200):
            assert len(crowd.crowd) == 12 and crowd.crowd.threads == 2
        before, steps, received = crowd.positions(), crowd.steps, client.bytes
        time.sleep(2.0)
        moved = np.linalg.norm(crowd.positions() - before, axis=-1).max(axis=1) * db.skeleton.cm_per_unit
        assert crowd.steps - steps >= 40 and crowd.errors == 0
        assert np.all(moved > 1.0), moved  # every character reached after its own target
        assert client.bytes - received > 12 * 20 * 24 * 40  # the bones of every drawn frame went out
        assert viewer.sessions() == {}  # one crowd for everyone: no per-client solver
        residuals = crowd.residuals_cm()
        assert residuals.shape == (12, 1) and np.median(residuals) < 0.5


@needs_library
def test_view_crowd_refuses_bad_numbers_in_one_line(db, tmp_path):
    db.save(tmp_path / "poses.pfdb")
    for args, message in [
        (["--crowd", "0"], "count must be 1 to 1000000, got 0"),
        (["--crowd", "4", "--threads", "0"], "threads must be 1 to 1024, got 0"),
    ]:
        result = run_cli("view", str(tmp_path / "poses.pfdb"), *args, "--port", "0", timeout=60)
        assert result.returncode == 1 and result.stderr.strip().splitlines() == [f"posefield view: {message}"]
        assert result.stdout == "", result.stdout  # refused before a server started


@pytest.mark.browser
@needs_library
def test_browser_shows_a_crowd_moving(browser, db):
    with Viewer(db, port=0, crowd=25) as viewer:
        page = browser.new_page(viewport={"width": 1000, "height": 700})
        try:
            page.goto(viewer.url)
            page.wait_for_selector("canvas", timeout=30_000)
            deadline = time.monotonic() + 40
            while True:  # software WebGL: the first frame takes seconds
                time.sleep(2.0)
                first = page.screenshot()
                variance, colours = rendered(first)
                if (variance > 50 and colours > 100) or time.monotonic() > deadline:
                    break
            assert variance > 50 and colours > 100, (variance, colours)
            assert page.get_by_text("25 characters, each reaching for its own target").count() == 1
            before = viewer.crowd.positions()
            time.sleep(1.5)
            second = page.screenshot()
            moved = np.linalg.norm(viewer.crowd.positions() - before, axis=-1).max(axis=1) * db.skeleton.cm_per_unit
            assert np.all(moved > 1.0), moved
            assert changed_pixels(first, second, below=200) > 200  # and the browser drew them moving
            if os.environ.get("POSEFIELD_CROWD_SCREENSHOT"):
                page.screenshot(path=os.environ["POSEFIELD_CROWD_SCREENSHOT"])
        finally:
            page.close()


def changed_pixels(a: bytes, b: bytes, below: int) -> int:
    """How many pixels differ between two screenshots (by more than a little, in any channel),
    counting only rows from `below` down: the scene, not the GUI panel and notices above it."""
    import io

    from PIL import Image

    one, two = (np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)[below:] for png in (a, b))
    return int(np.count_nonzero(np.abs(one - two).max(axis=-1) > 24))


@needs_library
def test_the_gizmo_turns_the_hand_and_the_head_looks_at_the_second_one(db):
    from test_orientation import angle_deg, rotation_about, times

    s = Session(db, effector="right_hand")
    s.step()
    w, x, y, z = s.effector_rotation_wxyz()
    gx, gy, gz, gw = times(rotation_about([0, 0, 1], 30), [x, y, z, w])
    assert s.set_orientation([gw, gx, gy, gz]) is not None and s.controls().orienting
    eye = s.gaze_point()
    assert eye is not None
    s.set_look_at(eye + np.array([30, 20, 0]) / s.cm_per_unit)
    for _ in range(90):
        frame = s.step()
    w, x, y, z = s.effector_rotation_wxyz()
    assert angle_deg([x, y, z, w], [gx, gy, gz, gw]) < 0.5
    assert frame.orientation_error_deg < 0.5 and frame.look_at_error_deg < 1.0, frame
    for bad in ([np.nan, 0, 0, 1], [0, 0, 0, 0], "1,0,0,0", [1, 0, 0], [True, 0, 0, 0]):
        with pytest.raises(InvalidMessage):
            s.set_orientation(bad)
    for bad in NOT_POINTS:
        if bad is None:
            continue
        with pytest.raises(InvalidMessage):
            s.set_look_at(bad)
    s.set_orientation(None)
    s.set_look_at(None)
    assert not s.controls().orienting and s.controls().look_at is None
    assert s.step().orientation_error_deg == 0.0
