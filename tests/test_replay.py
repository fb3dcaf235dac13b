"""The viewer's replay (`posefield view DB --replay CLIP`): its figures are the evaluation's, its
drawn body is the recorded solve, its clock plays, loops and stops, bad input is one line, and a
real browser shows it with its figures; the panel says what follows the gizmo; and `view --no-browser`.

Browser tests drive Debian's chromium through Playwright (as tests/test_viewer.py's); they skip
when either is missing, unless POSEFIELD_REQUIRE_BROWSER=1 (CI), where they fail instead.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_viewer import browser, wait_until, wait_until_drawn  # noqa: F401  (browser: a fixture)

import posefield
from conftest import CMU, DATA, library_clips, needs_library, run_cli, validation_clips
from posefield import cli
from posefield.build import build_database
from posefield.evaluate import THREE_POINT, check_motion_matching, evaluate
from posefield.quaternions import matrix_from_quat_xyzw
from posefield.viewer import InvalidMessage, Viewer
from posefield.viewer.replay import Playback, Replay, match_switches
from posefield.viewer.replay_view import clip_text, match_text

WALK = CMU / "005_01.bvh"  # "walk", 299 frames at 60 fps


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    """Every 12th clip of the shared library, the head and both hands (about 1 s)."""
    out = tmp_path_factory.mktemp("replay") / "three.pfdb"
    build_database(library_clips()[::12], out, effectors=list(THREE_POINT), progress=False)
    return out


@pytest.fixture(scope="module")
def walk(three):
    return Replay(posefield.PoseDatabase.load(three), WALK, effectors=["head", "right_hand", "left_hand"])


@pytest.fixture(scope="module")
def matched_walk(three):
    """The walk replayed with the match stage on."""
    return Replay(posefield.PoseDatabase.load(three), WALK, effectors=list(THREE_POINT), motion_matching=True)


def so_far(replay: Replay, frame: int) -> dict[str, float]:
    return {m.key: value for m, _, value in replay.figures_until(frame)}


@needs_library
def test_a_three_point_replay_shows_the_figures_of_the_evaluation(three, walk):
    assert walk.protocol == "three-point" and walk.effectors == list(THREE_POINT)
    assert walk.full_body and walk.free_root and walk.orientation
    report = evaluate(three, [WALK], methods=["apf"], protocol="three-point")
    apf, clip = report["methods"]["apf"], report["clips_detail"][0]["methods"]["apf"]["three_point"]
    shown = so_far(walk, walk.frames - 1)  # over the whole clip: what eval reports for it
    assert shown["body_mpjpe_cm"] == clip["mpjpe_cm"] == apf["three_point"]["mpjpe_cm"]
    assert shown["body_hand_cm"] == clip["hand_pe_cm"]
    assert shown["body_root_cm"] == clip["root_pe_cm"]
    assert shown["body_velocity_cm_s"] == clip["mpjve_cm_s"]
    assert shown["heading_error_deg"] == apf["heading_error_deg"]["p95"]
    assert shown["effector_error_cm"] == apf["effector_error_cm"]["p95"]
    # Part way through, the figures are those of the frames so far; the first has no velocity.
    half = so_far(walk, 99)
    assert half["body_mpjpe_cm"] == pytest.approx(walk.track["body_mpjpe_cm"][:100].mean(), rel=1e-12)
    (_, now, first), *_ = [f for f in walk.figures_until(0) if f[0].key == "body_velocity_cm_s"]
    assert math.isnan(now) and math.isnan(first)


@needs_library
def test_the_drawn_bodies_are_the_solve_and_the_clip(walk):
    """The solved body drawn is the recorded solve: its trackers' joints are where the solve put
    them (the evaluation's effector errors, frame by frame), and on the first frame it stands
    where the real one does (only that frame's place on the floor is given)."""
    s, cm = walk.skeleton, walk.skeleton.cm_per_unit
    joints = [s.joint(e) for e in walk.effectors]
    drawn_error = np.linalg.norm(walk.solved[:, joints] - walk.targets, axis=-1) * cm
    np.testing.assert_allclose(drawn_error, walk.track["effector_error_cm"], atol=1e-6)
    np.testing.assert_allclose(walk.real, posefield.load_motion(WALK).world_positions())
    up = "xyz".index(s.up)
    solved_root, real_root = walk.solved[0, s.root], walk.real[0, s.root]
    assert np.allclose(np.delete(solved_root, up), np.delete(real_root, up), atol=1e-9)
    assert abs(solved_root[up] - real_root[up]) * cm < 5.0  # its height is solved
    assert np.linalg.norm(walk.solved[-1, s.root] - walk.real[-1, s.root]) * cm < 50.0  # walked along with it


@needs_library
def test_the_one_hand_replay_is_the_shared_protocol_on_any_rig(three):
    """The default replay: the database's first effector, the root given every frame, on a rig
    with a joint above its root (the Bandai one's)."""
    clip = validation_clips()[0]
    replay = Replay(posefield.PoseDatabase.load(three), clip)
    assert replay.protocol == "posefield" and replay.effectors == ["right_hand"] and not replay.full_body
    report = evaluate(three, [clip], methods=["apf"])
    shown, detail = so_far(replay, replay.frames - 1), report["clips_detail"][0]["methods"]["apf"]
    assert shown["effector_error_cm"] == report["methods"]["apf"]["effector_error_cm"]["p95"]
    assert shown["mpjpe_upper_cm"] == detail["mpjpe_upper_cm"] and shown["mpjpe_cm"] == detail["mpjpe_cm"]
    s = replay.skeleton
    assert s.parents[s.root] >= 0  # a joint above the root
    hand = s.joint("right_hand")
    drawn_error = np.linalg.norm(replay.solved[:, hand] - replay.targets[:, 0], axis=-1) * s.cm_per_unit
    # Within a micrometre: this rig's first frame places its joints up to 1e-5 cm off their rest
    # offsets, which the drawn rig pose keeps (as the solver's own rig pose does).
    np.testing.assert_allclose(drawn_error, replay.track["effector_error_cm"][:, 0], atol=1e-4)
    np.testing.assert_allclose(replay.solved[:, s.root], replay.real[:, s.root], atol=1e-9)  # the root given


def test_playback_plays_loops_stops_and_shows_a_moment():
    p = Playback(10, 0.1)
    assert p.playing and p.looping and p.frame == 0
    assert [p.advance(0.1) for _ in range(12)] == [1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 1, 2]
    p.set_looping(False)
    assert [p.advance(0.1) for _ in range(9)][-3:] == [9, 9, 9] and not p.playing
    p.set_playing(True)  # played to its end: play starts it again
    assert p.frame == 0 and p.advance(0.1) == 1
    p.set_playing(False)
    assert p.set_frame(5.4) == 5 and p.advance(1.0) == 5 and p.frame == 5  # paused: it stays
    assert p.set_frame(1e300) == 9 and p.set_frame(-3) == 0
    for bad in (math.nan, math.inf, "3", None, True, [1]):
        with pytest.raises(InvalidMessage):
            p.set_frame(bad)
    assert p.frame == 0
    drawn = []
    clock = Playback(40, 1 / 120, on_frame=drawn.append)  # drawn at most 60 times a second
    assert clock.tick_hz == 60.0
    clock.start()
    try:
        wait_until(lambda: len(drawn) >= 10)
    finally:
        clock.stop()
    assert not clock.running and drawn[:3] == [2, 4, 6] and clock.errors == 0


@needs_library
def test_bad_replays_are_refused_in_one_line(three, tmp_path, capsys):
    result = run_cli("view", str(three), "--replay", str(tmp_path / "missing.bvh"), "--port", "0", timeout=60)
    assert result.returncode == 1 and result.stdout == ""  # refused before a server started
    assert result.stderr.strip().splitlines() == [
        f"posefield view: {tmp_path / 'missing.bvh'}: No such file or directory (os error 2)"
    ]
    headless = tmp_path / "headless.bvh"
    headless.write_text((DATA / "arm_yup_cm.bvh").read_text().replace("Head", "Skull"))
    two_hands = tmp_path / "two.pfdb"
    build_database(library_clips()[::24], two_hands, effectors=["right_hand", "left_hand"], progress=False)
    three_point = ["--effectors", "head,right_hand,left_hand"]
    for args, message in [
        ([str(three), "--replay", str(headless), *three_point], f"{headless}: the three-point protocol tracks "
         "right_hand, left_hand, head, and this clip's rig has no head (name its joint in a --mapping file)"),
        ([str(two_hands), "--replay", str(WALK), *three_point], "this database has no head effector"),
        ([str(three), "--replay", str(DATA)], "a folder; --replay takes one clip file"),
        ([str(three), "--replay", str(WALK), "--crowd", "4"], "give a replay or a crowd, not both"),
        ([str(three), "--replay", str(WALK), "--character", str(WALK)], "give no character"),
        ([str(three), "--effectors", "right_hand,left_hand"], "several effectors are for a replay"),
        ([str(three), "--replay", str(WALK), "--method", "dls", "--effector", "left_foot"], "left_foot"),
    ]:  # fmt: skip
        assert cli.main(["view", *args, "--port", "0"]) == 1
        out, err = capsys.readouterr()
        assert out == "" and len(err.strip().splitlines()) == 1 and message in err, (args, err)


@needs_library
def test_view_opens_a_browser_unless_told_not_to(three, monkeypatch, capsys):
    """As `demo` does: the viewer opened in the user's browser where there is one (the demo's own
    `open_browser`), only its address printed with --no-browser."""
    import posefield.demo

    opened = []
    monkeypatch.setattr(posefield.demo, "open_browser", lambda url: opened.append(url) or True)
    monkeypatch.setattr(Viewer, "serve_forever", Viewer.stop)
    assert cli.main(["view", str(three), "--port", "0", "--no-browser"]) == 0
    assert opened == [] and "(open it in a browser; Ctrl-C to stop)" in capsys.readouterr().out
    assert cli.main(["view", str(three), "--port", "0", "--replay", str(WALK)]) == 0
    assert len(opened) == 1 and opened[0].startswith("http://localhost:")
    assert f"posefield viewer: {opened[0]}  (opened in your browser; Ctrl-C to stop)" in capsys.readouterr().out


@needs_library
def test_the_panel_says_what_follows_the_gizmo(three):
    from posefield.viewer.wire import WireClient

    for full_body, says in [(False, "the hand follows"), (True, "the whole body follows it")]:
        with Viewer(three, port=0, full_body=full_body) as viewer, WireClient(f"ws://127.0.0.1:{viewer.port}"):
            (view,) = viewer.wait_for_views(1)
            assert says in view.intro.content and ("hand follows" in view.intro.content) != full_body


@needs_library
def test_a_replay_survives_malformed_values_from_the_wire(three, walk):
    from posefield.viewer.wire import WireClient

    with Viewer(three, port=0, replay=walk) as viewer, WireClient(f"ws://127.0.0.1:{viewer.port}") as client:
        (view,) = viewer.wait_for_views(1)
        assert viewer.sessions() == {}  # a replay's clients have no solver of their own
        wait_until(lambda: view.frames_drawn > 5)
        for bad in (math.nan, math.inf, -math.inf):
            rejected = view.rejected
            client.send_gui_value(view.slider._impl.uuid, bad)
            wait_until(lambda: view.rejected > rejected)  # noqa: B023
        client.send_gui_value(view.slider._impl.uuid, 200.0)
        wait_until(lambda: view.shown_frame >= 200)
        drawn = view.frames_drawn
        wait_until(lambda: view.frames_drawn > drawn + 5)  # and it plays on
        assert view.playback.running and view.playback.errors == 0


@pytest.mark.browser
@needs_library
def test_browser_shows_a_replay_with_its_figures(browser, three, walk):  # noqa: F811
    with Viewer(three, port=0, replay=walk) as viewer:
        page = browser.new_page(viewport={"width": 960, "height": 640})
        try:
            page.goto(viewer.url)
            (view,) = viewer.wait_for_views(1, timeout=30)
            view._set_playing(False)  # software WebGL drawing 60 frames a second leaves the page slow
            wait_until_drawn(page)
            text = page.inner_text("body")
            assert "posefield replay" in text and "Whole clip" in text and "Hand error (H-PE)" in text, text
            # Look at a moment: the frame's box, then Enter; the figures are those up to it.
            box = page.locator(".mantine-NumberInput-input")
            box.fill("120")
            box.press("Enter")
            wait_until(lambda: view.shown_frame == 120, timeout=15)
            mpjpe = f"{so_far(walk, 120)['body_mpjpe_cm']:.2f}"
            wait_until(lambda: "Frame 120 of 0–298" in page.inner_text("body"), timeout=15)
            assert mpjpe in page.inner_text("body"), page.inner_text("body")
            page.get_by_role("button", name="Play").click()
            wait_until(lambda: view.playback.playing and view.shown_frame > 125, timeout=15)
            assert view.rejected == 0 and view.playback.errors == 0
        finally:
            page.close()


def _lower_body(db, *flags: str, tmp_path) -> dict:
    """`posefield eval DB WALK --methods apf FLAGS`'s JSON report."""
    out = tmp_path / f"eval{len(flags)}.json"
    assert cli.main(["eval", str(db), str(WALK), "--methods", "apf", "--quiet", "--json", str(out), *flags]) == 0
    return json.loads(out.read_text())


@needs_library
def test_motion_matching_reaches_the_solver_from_the_command_line(three, tmp_path, capsys):
    """`posefield eval --protocol three-point --motion-matching` turns the match stage on: the
    legs come from the library's clips, not the stepping legs (the lower body differs), and the
    report says so; the same holds for a free root with the three trackers as effectors."""
    three_point = ["--protocol", "three-point"]
    stepped = _lower_body(three, *three_point, tmp_path=tmp_path)
    matched = _lower_body(three, *three_point, "--motion-matching", tmp_path=tmp_path)
    assert matched["motion_matching"] is True and stepped["motion_matching"] is False
    lower = [r["methods"]["apf"]["three_point"]["lower_pe_cm"] for r in (stepped, matched)]
    assert abs(lower[0] - lower[1]) > 0.5, lower
    free = ["--effectors", "head,right_hand,left_hand", "--free-root"]
    free_stepped = _lower_body(three, *free, tmp_path=tmp_path)
    free_matched = _lower_body(three, *free, "--motion-matching", "--max-clips", "1", tmp_path=tmp_path)
    lower = [r["methods"]["apf"]["three_point"]["lower_pe_cm"] for r in (free_stepped, free_matched)]
    assert abs(lower[0] - lower[1]) > 0.5, lower
    assert "motion matching" in capsys.readouterr().out


@needs_library
def test_motion_matching_where_it_cannot_apply_is_one_line_naming_what_to_add(three, tmp_path, capsys):
    check_motion_matching("posefield", list(THREE_POINT), True, True)  # a three-point body: accepted
    add, trackers = "add --protocol three-point (or", "--effectors right_hand,left_hand,head"
    full_body = str(WALK), "--full-body"
    for args, message in [
        (["eval", str(three), str(WALK)], f"{add} {trackers} --free-root)"),
        (["eval", str(three), *full_body, "--effectors", "head,left_hand,right_hand"], f"{add} --free-root)"),
        (["eval", str(three), "--drag", "2", "--effector", "right_hand", "--free-root"], f"{add} {trackers})"),
        (["view", str(three), "--port", "0"], f"add --replay CLIP {trackers}"),
        (["view", str(three), "--port", "0", "--replay", str(WALK)], f"replay with {trackers}"),
    ]:  # fmt: skip
        assert cli.main([*args, "--motion-matching"]) == 1
        out, err = capsys.readouterr()
        assert out == "" and len(err.strip().splitlines()) == 1, (args, err)
        assert "--motion-matching plays the body below a headset and two controllers" in err and message in err, err


@needs_library
def test_a_database_without_a_motion_index_says_so_in_one_line(tmp_path, capsys):
    plain = tmp_path / "plain.pfdb"
    build_database(library_clips()[::24], plain, effectors=list(THREE_POINT), index_hz=0, progress=False)
    report = _lower_body(plain, "--protocol", "three-point", "--motion-matching", tmp_path=tmp_path)
    err = capsys.readouterr().err
    assert [line for line in err.splitlines() if "motion index" in line] == [
        "three-point mode: this database has no motion index (rebuild it with the head and both hands as "
        "effectors for the legs, heading and stride from its clips); its legs step procedurally"
    ]
    assert report["motion_matching"] is True  # asked for; the legs step as without it


@needs_library
def test_a_matched_replay_records_what_the_match_played_every_frame(three, walk, matched_walk):
    """One entry per frame, from the same solve as the figures (not a second one): every frame
    after the first (which places the root) plays a clip of the database's sources, at a time
    within it; a walk's feet are planted and lifted in turn."""
    r, db = matched_walk, posefield.PoseDatabase.load(three)
    assert len(r.matches) == r.frames and r.matches[0] is None and None not in r.matches[1:]
    assert walk.matches == [] and walk.match_at(5) is None  # off: nothing recorded
    assert not np.allclose(r.solved, walk.solved)  # the match moved the body
    np.testing.assert_array_equal(r.track["match_source"] >= 0, [m is not None for m in r.matches])
    sources = [s["path"] for s in db.header["sources"]]
    up = np.eye(3)["xyz".index(r.skeleton.up)]
    for m in r.matches[1:]:
        assert m.name in sources and m.frame >= 0 and m.clip >= 0, m
        assert m.time_s >= 0 and abs(np.linalg.norm(m.forward) - 1) < 1e-9 and abs(m.forward @ up) < 1e-9
        assert -180 <= m.heading_deg <= 180
    real = r.real_forward(100)
    assert abs(np.linalg.norm(real) - 1) < 1e-9 and abs(real @ up) < 1e-9
    planted = np.array([m.planted for m in r.matches[1:]])
    assert planted.any(axis=0).all() and (~planted).any(axis=0).all(), "each foot planted and lifted"
    switches = match_switches(r.matches, r.frame_time)
    assert 0 < switches < r.frames / 2, switches  # plays run on: not a new clip every frame
    text = match_text(r, 100)
    m = r.matches[100]
    assert m.name in text and f"{m.time_s:.2f} s" in text and "from the real body's" in text, text
    assert "Motion matching" in clip_text(r) and "Match" in match_text(r, 0)


@needs_library
def test_a_solver_says_what_its_match_plays(three):
    db = posefield.PoseDatabase.load(three)
    modes = {"effectors": list(THREE_POINT), "full_body": True, "free_root": True}
    on, off = posefield.Solver(db, motion_matching=True, **modes), posefield.Solver(db, **modes)
    for solver in (on, off):
        targets = solver.effector_positions
        for _ in range(3):
            solver.step(targets)
    assert off.matched is None
    view = on.matched
    assert isinstance(view, posefield.MatchView) and view.name == db.header["sources"][view.source]["path"]
    assert view.frame >= 0 and len(view.forward) == 3 and len(view.heading) == 4 and len(view.planted) == 2
    on.reset()
    assert on.matched is None


@needs_library
def test_a_frame_asked_for_while_the_loop_syncs_is_shown(three, matched_walk):
    """A regression (a flaky test before): the playback loop put the frame slider back to the
    clock's frame between viser storing a client's value and the callback reading it, and the
    view stayed at the old frame. Here that interleaving, by hand."""
    from posefield.viewer.wire import WireClient

    with Viewer(three, port=0, replay=matched_walk) as viewer, WireClient(f"ws://127.0.0.1:{viewer.port}"):
        (view,) = viewer.wait_for_views(1)
        view._set_playing(False)
        shown = view.playback.frame
        view.slider._impl.value = 120.0  # what viser does with the client's value, first
        view._sync_controls()  # the loop's sync, in between
        view._on_slider(None)  # then the callback
        wait_until(lambda: view.shown_frame == 120)
        assert shown != 120 and view.slider.value == 120.0


@needs_library
def test_a_matched_replay_draws_what_the_match_plays(three, matched_walk):
    """The scene's marks and the panel follow the frame: the clip's name and time, the feet, the
    heading arrows (drawn on the floor, along the match's and the real body's headings)."""
    from posefield.viewer.wire import WireClient

    r = matched_walk
    with Viewer(three, port=0, replay=r) as viewer, WireClient(f"ws://127.0.0.1:{viewer.port}") as client:
        (view,) = viewer.wait_for_views(1)
        view._set_playing(False)
        client.send_gui_value(view.slider._impl.uuid, 120.0)
        m, marks = r.matches[120], view.match
        wait_until(lambda: view.shown_frame == 120 and f"{m.time_s:.2f} s" in view.matched.content)
        assert m.name in view.matched.content and marks.label.text.endswith(f"{m.time_s:.2f} s")
        w, x, y, z = marks.heading.wxyz
        np.testing.assert_allclose(matrix_from_quat_xyzw([x, y, z, w]) @ (0, 0, 1), m.forward, atol=1e-6)
        up = "xyz".index(r.skeleton.up)
        assert abs(marks.heading.position[up] - r.floor * r.skeleton.cm_per_unit / 100) < 0.01
        assert view.playback.errors == 0 and view.rejected == 0
