"""The browser replay viewer: a self-contained page, and in headless Chromium its controls and its drawing.

The page is written for replays built from the original's recorded traces (no compile) and for a match this
simulator recorded (a 60-cycle open-loop rollout of the crowd trace's decisions). The browser tests skip with
the reason when Chromium or the ``playwright`` package is missing (``.ci/run`` installs Chromium).
"""

from __future__ import annotations

import base64
import json
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _replays import golden_v2
from conftest import golden_arrays, load_match

import urwpg_jax
from urwpg_jax import cli, fonts
from urwpg_jax.replay import from_trajectory, load_replay, match_of, write_replay
from urwpg_jax.rollout import rollout
from urwpg_jax.shapes import fish_shape
from urwpg_jax.viewer import browser as vb
from urwpg_jax.viewer import html_document, viewport, write_html
from urwpg_jax.viewer.bench import measure, synthetic_replay

CJK_NAMES = ("红队", "黄色潜艇")
WATER = (0xBF, 0xE3, 0xF2)
BALL = (0xFF, 0x7A, 0xB6)
TEAM = ((0xE0, 0x26, 0x2B), (0xF5, 0xD0, 0x00))
NO_BROWSER = vb.unavailable()
needs_browser = pytest.mark.skipif(NO_BROWSER is not None, reason=f"no headless browser: {NO_BROWSER}")


@pytest.fixture(scope="module")
def goal():
    """The original's 3v3 goal trace (4 goals, the exchange, full time), with Chinese team names."""
    return golden_v2("match3v3_goal_600", team_names=CJK_NAMES)


@pytest.fixture(scope="module")
def recorded():
    """A match recorded by this simulator: 60 cycles of the crowd trace's decisions, open loop, noise off."""
    g = golden_arrays(load_match("match3v3_crowd_600.json")["trace"], 3)
    mission = urwpg_jax.make("match3v3", noise=False, total_seconds=60)
    res = rollout(mission, keys=jax.random.split(jax.random.key(0), 1), num_cycles=60, record=True,
                  decisions=jnp.asarray(g["dec"][:60])[None])
    traj = match_of(jax.device_get(res.trajectory), 0)
    return from_trajectory(traj, mission, {"strategies": ["crowd-a", "crowd-b"], "seed": 0})


def _data(page_html: str) -> dict:
    m = re.search(r'<script type="application/json" id="urwpg-data">(.*?)</script>', page_html, re.S)
    assert m, "no data element in the page"
    return json.loads(m.group(1))


def _decode(a: dict) -> np.ndarray:
    dt = {"f32": "<f4", "i32": "<i4", "i8": "i1", "u8": "u1"}[a["dtype"]]
    return np.frombuffer(base64.b64decode(a["b64"]), dt).reshape(a["shape"])


# ------------------------------------------------------------------------------------------ the page itself
def test_html__self_contained_no_external_references(goal, tmp_path):
    """The page has no external script, style, font or link: everything is inline."""
    page = write_html(goal, tmp_path / "m.html").read_text(encoding="utf-8")
    assert "<script src" not in page and "<link" not in page and "@import" not in page
    assert "http://" not in page and "https://" not in page
    assert page.count("<script") == 2  # the data element and the viewer's script


def test_html__data_round_trips_every_recorded_array(goal):
    """Each embedded array decodes to the replay's array, bit for bit; scene and events are the replay's."""
    data = _data(html_document(goal, embed_font=False))
    assert set(data["arrays"]) == {k for k in goal.arrays if k in data["arrays"]}
    for name in ("fish_pos", "fish_theta", "fish_tail", "ball_pos", "fish_v", "fish_gear", "fish_target",
                 "fish_decision", "fish_contact", "foul_flag", "ball_v", "ball_vdir", "scores", "remaining"):
        got = _decode(data["arrays"][name])
        want = goal.arrays[name]
        assert got.shape == want.shape and np.array_equal(got, want.astype(got.dtype)), name
    assert data["scene"]["teams"][0]["name"] == "红队" and data["events"] == goal.events
    assert [e["cycle"] for e in data["events"] if e["kind"] == "goal"] == [134, 267, 410, 520]


def test_html__team_names_cannot_break_out_of_the_data():
    """A team name containing '</script>' stays inside the JSON data."""
    rp = golden_v2("match3v3_rules_goals", team_names=("</script><b>x", "B"), events=False)
    page = html_document(rp, embed_font=False)
    assert "</script><b>" not in page
    assert _data(page)["scene"]["teams"][0]["name"] == "</script><b>x"


NO_CJK_FONT = fonts.find_font("红队") is None


@pytest.mark.skipif(NO_CJK_FONT, reason="no CJK font installed (apt-get install fonts-noto-cjk)")
def test_html__cjk_names_get_an_embedded_font_subset_with_their_glyphs(goal):
    """With a CJK font installed, the page inlines a subset that covers the names' characters."""
    from io import BytesIO

    from fontTools.ttLib import TTFont

    page = html_document(goal)
    m = re.search(r'"urwpg-names"; src: url\(data:font/(otf|ttf);base64,([A-Za-z0-9+/=]+)\)', page)
    assert m, "no embedded font"
    raw = base64.b64decode(m.group(2))
    assert len(raw) < 60_000
    cmap = TTFont(BytesIO(raw)).getBestCmap()
    assert all(ord(c) in cmap for c in "".join(CJK_NAMES))
    assert ord("丁") not in cmap  # a subset, not the whole font


def test_viewport__widens_to_parked_fish_but_not_without_limit(goal):
    """The view covers the field plus margin; a fish parked below the field widens it, at most 1.5x."""
    v = viewport(goal)
    assert v["x0"] < -1500 and v["x1"] > 1500 and v["z0"] < -1000 and v["z1"] > 1000
    arrays = {k: a.copy() for k, a in goal.arrays.items()}
    arrays["fish_pos"][:, 5] = [0.0, 1250.0]  # parked outside the pool (MatchTransfer parks fish so)
    parked = type(goal)(header=goal.header, arrays=arrays)
    assert viewport(parked)["z1"] > 1250 + 184
    arrays["fish_pos"][:, 5] = [0.0, 1e5]
    assert viewport(type(goal)(header=goal.header, arrays=arrays))["z1"] <= 1500 + 0.03 * 4600


def test_replay_command__html_from_a_version1_file(tmp_path, capsys):
    """`urwpg replay FILE --html OUT` writes the viewer, also for a version-1 file without a scene."""
    from test_replay import META, _trajectory

    from urwpg_jax.params import Params
    from urwpg_jax.replay import save_replay

    path = save_replay(tmp_path / "v2.npz", Params.default(), _trajectory(), META)
    with np.load(path) as z:
        files = {k: z[k] for k in z.files}
    header = json.loads(files["header"].tobytes())
    header["version"] = 1
    for k in ("scene", "events", "contacts_known"):
        header.pop(k, None)
    files["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    for k in ("fish_v", "fish_vdir", "fish_omega", "fish_gear", "fish_target", "fish_contact", "ball_v",
              "ball_vdir"):
        files.pop(k, None)
    old = tmp_path / "v1.npz"
    np.savez(old, **files)
    assert cli.main(["replay", str(old), "--html", str(tmp_path / "v1.html")]) == 0
    assert "urwpg-replay v1" in capsys.readouterr().out
    data = _data((tmp_path / "v1.html").read_text(encoding="utf-8"))
    assert data["scene"]["field"]["length_x"] == 3000 and len(data["scene"]["field"]["goal_blocks"]) == 4
    assert "fish_v" not in data["arrays"]
    assert [e["kind"] for e in data["events"]] == ["goal", "exchange", "full_time"]


# ------------------------------------------------------------------------------------------ in the browser
@pytest.fixture(scope="module")
def chromium():
    if NO_BROWSER is not None:
        pytest.skip(f"no headless browser: {NO_BROWSER}")
    with vb.chromium() as b:
        yield b


@pytest.fixture(scope="module")
def goal_page(goal, chromium, tmp_path_factory):
    path = write_html(goal, tmp_path_factory.mktemp("viewer") / "goal.html")
    pg = vb.open_viewer(chromium, path)
    yield pg
    pg.page.close()


def _cycle(pg) -> int:
    shown = pg.page.text_content("#cycle")
    c = int(pg.page.get_attribute("#cycle", "data-cycle"))
    assert shown == f"cycle {c} / {pg.page.evaluate('window.urwpg.meta.cycles')}"
    assert c == pg.page.evaluate("window.urwpg.cycle()")
    return c


@needs_browser
def test_browser__loads_without_console_errors_or_network(goal_page):
    """The page draws with no console error or warning and asks the network for nothing."""
    assert goal_page.errors == []
    assert goal_page.requests == []
    assert goal_page.page.evaluate("window.urwpg.loadMs") > 0


@needs_browser
def test_browser__cjk_team_names_have_glyphs(goal_page):
    """The embedded font (or an installed one) has glyphs for the Chinese team names."""
    page = goal_page.page
    assert page.text_content("#teams").count("红队") == 1
    assert page.evaluate("document.fonts.check('16px urwpg-names', '红队黄色潜艇')")
    if fonts.find_font("红队") is not None:  # the subset was embedded: its face is loaded
        status = page.evaluate(
            "document.fonts.ready.then(() => [...document.fonts].map(f => f.family + ':' + f.status))")
        assert any(s.startswith("urwpg-names") and s.endswith("loaded") for s in status), status


@needs_browser
def test_browser__step_keys_scrub_and_event_controls(goal_page, goal):
    """Step buttons and keys move one (shift: ten) cycle; Home/End; scrub bar; next-event; marker strip."""
    page = goal_page.page
    page.evaluate("window.urwpg.seek(100)")
    page.click("#fwd")
    assert _cycle(goal_page) == 101
    page.click("#back")
    page.click("#back")
    assert _cycle(goal_page) == 99
    page.keyboard.press("ArrowRight")
    assert _cycle(goal_page) == 100
    page.keyboard.press("Shift+ArrowRight")
    assert _cycle(goal_page) == 110
    page.keyboard.press("End")
    assert _cycle(goal_page) == 600
    page.keyboard.press("Home")
    assert _cycle(goal_page) == 0
    box = page.locator("#scrub").bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    assert abs(_cycle(goal_page) - 300) <= 8
    page.evaluate("window.urwpg.seek(0)")
    page.click("#nextev")
    first = goal.events[0]["cycle"]
    assert _cycle(goal_page) == first
    page.keyboard.press("n")
    assert _cycle(goal_page) == next(e["cycle"] for e in goal.events if e["cycle"] > first)
    # the strip under the scrub bar: a click on the first goal's tick jumps to it
    mk = page.locator("#markers").bounding_box()
    u = mk["x"] + 8 + (mk["width"] - 16) * 134 / 600
    page.mouse.click(u, mk["y"] + 4)
    assert _cycle(goal_page) == 134
    assert "goal 红队 (1:0)" in page.text_content("#now")


@needs_browser
def test_browser__play_pause_and_speed(goal_page):
    """Play advances the cycle in real time times the speed; pause stops it; [ and ] change the speed."""
    page = goal_page.page
    page.evaluate("window.urwpg.seek(0)")
    page.select_option("#speed", "16")
    assert page.evaluate("window.urwpg.speed()") == 16
    page.click("#play")
    assert page.evaluate("window.urwpg.playing()")
    page.wait_for_function("window.urwpg.cycle() >= 30", timeout=10_000)
    page.click("#play")
    assert not page.evaluate("window.urwpg.playing()")
    stopped = _cycle(goal_page)
    page.wait_for_timeout(300)
    assert _cycle(goal_page) == stopped > 0
    page.keyboard.press("[")
    assert page.evaluate("window.urwpg.speed()") == 8
    page.keyboard.press("]")
    page.keyboard.press("]")
    assert page.evaluate("window.urwpg.speed()") == 16  # 16x is the top speed
    page.keyboard.press(" ")
    assert page.evaluate("window.urwpg.playing()")
    page.keyboard.press(" ")
    assert not page.evaluate("window.urwpg.playing()")


@needs_browser
def test_browser__panel_shows_the_selected_fish_and_ball(goal_page, goal):
    """The panel lists the selected fish's pose, speed, gears in force, decided and issued, and the ball's."""
    page = goal_page.page
    c, i = 200, 4
    page.select_option("#fishsel", str(i))
    page.evaluate(f"window.urwpg.seek({c})")
    text = page.text_content("#fishinfo")
    v, t = goal.fish_gear[c, i]
    tv, tt = goal.fish_target[c, i]
    dv, dt = goal.fish_decision[c, i]
    assert f"{CJK_NAMES[1]} · fish 1" in text
    assert f"gears in forceV{v} / T{t}" in text and f"gears decidedV{tv} / T{tt}" in text
    assert f"decision issuedV{dv} / T{dt}" in text
    assert f"{goal.fish_v[c, i]:.2f} mm/s" in text
    x, z = goal.fish_pos[c, i]
    assert f"position{x:.1f}, {z:.1f} mm" in text
    bx, bz = goal.ball_pos[c, 0]
    assert f"ball 0{bx:.1f}, {bz:.1f} mm" in text
    page.select_option("#fishsel", "0")


@needs_browser
def test_browser__fish_shapes_match_the_simulator(goal_page, goal):
    """The page's fish polygons equal urwpg_jax.shapes.fish_shape within 0.01 mm (every fish, 3 cycles)."""
    page = goal_page.page
    geom = goal.params().fish
    for c in (0, 200, 450):
        want = np.asarray(fish_shape(geom, jnp.asarray(goal.fish_pos[c]), jnp.asarray(goal.fish_theta[c]),
                                     jnp.asarray(goal.fish_tail[c])).parts)
        for i in range(6):
            args = [*map(float, goal.fish_pos[c, i]), float(goal.fish_theta[c, i]),
                    *map(float, goal.fish_tail[c, i])]
            got = page.evaluate("a => window.urwpg.fishShape(...a).parts", args)
            for p, (k, pts) in enumerate(zip((5, 4, 4, 4, 4, 4, 3, 3), got, strict=True)):
                assert np.abs(np.asarray(pts) - want[i, p, :k]).max() < 0.01, (c, i, p)


def _screenshot(pg, replay, cycle: int) -> tuple[np.ndarray, callable]:
    """(H, W, 3) uint8 of the field canvas at ``cycle`` and the mm -> (row, col) map computed in Python."""
    from io import BytesIO

    from PIL import Image

    page = pg.page
    page.evaluate(f"window.urwpg.pause(); window.urwpg.seek({cycle})")
    img = np.asarray(Image.open(BytesIO(page.locator("#field").screenshot())).convert("RGB"))
    v = viewport(replay)
    h, w = img.shape[:2]
    scale = min(w / (v["x1"] - v["x0"]), h / (v["z1"] - v["z0"]))

    def to_px(x: float, z: float) -> tuple[int, int]:
        return int(round((z - v["z0"]) * scale - 0.5)), int(round((x - v["x0"]) * scale - 0.5))

    js = page.evaluate("window.urwpg.mmToPx(1000, -500)")
    r, col = to_px(1000, -500)
    assert abs(js[0] - 0.5 - col) <= 1 and abs(js[1] - 0.5 - r) <= 1, "the page maps mm to pixels differently"
    return img, to_px


def _close(rgb, want, tol: int = 40) -> bool:
    return all(abs(int(a) - int(b)) <= tol for a, b in zip(rgb, want, strict=True))


def _inside(pt, poly) -> bool:
    """Point in polygon (ray casting); poly (K, 2)."""
    x, z = pt
    hit = False
    for (x0, z0), (x1, z1) in zip(poly, np.roll(poly, -1, axis=0), strict=True):
        if (z0 > z) != (z1 > z) and x < x0 + (z - z0) * (x1 - x0) / (z1 - z0):
            hit = not hit
    return hit


def _check_fish_and_ball(img, to_px, replay, cycle: int) -> None:
    pos, th = replay.fish_pos[cycle], replay.fish_theta[cycle]
    n, f = pos.shape[0], replay.fish_per_team
    parts = np.asarray(fish_shape(replay.params().fish, jnp.asarray(pos), jnp.asarray(th),
                                  jnp.asarray(replay.fish_tail[cycle])).parts)
    sizes = (5, 4, 4, 4, 4, 4, 3, 3)
    checked = 0
    for i in range(n):
        x, z = pos[i] + 40 * np.array([np.cos(th[i]), np.sin(th[i])])  # on the body, clear of the number
        covered = any(_inside((x, z), parts[j, p, :k])
                      for j in range(n) if j != i for p, k in enumerate(sizes))
        if covered or np.hypot(*(replay.ball_pos[cycle, 0] - [x, z])) < 70:
            continue  # another fish or the ball is drawn over this point
        rgb = img[to_px(x, z)]
        assert _close(rgb, TEAM[i // f]), f"fish {i} at cycle {cycle}: {rgb.tolist()} is not its team colour"
        checked += 1
    assert checked >= n // 2
    bx, bz = replay.ball_pos[cycle, 0]
    assert _close(img[to_px(bx, bz)], BALL), f"the ball is not drawn at ({bx}, {bz})"


@needs_browser
@pytest.mark.parametrize("cycle", [200, 450])
def test_browser__screenshot_shows_fish_and_ball_where_the_replay_says(goal_page, goal, cycle):
    """At a given cycle each fish's body shows its team colour and the ball its colour, at the pixels the
    replay's positions map to; open water elsewhere (so the check can fail)."""
    img, to_px = _screenshot(goal_page, goal, cycle)
    assert bool(goal.exchanged[cycle]) == (cycle > 300)
    _check_fish_and_ball(img, to_px, goal, cycle)
    assert _close(img[to_px(700, 800)], WATER, 3)
    moved = goal.fish_pos[cycle] + np.array([0.0, 400.0])  # where the fish are not
    assert sum(_close(img[to_px(*p)], TEAM[0], 40) or _close(img[to_px(*p)], TEAM[1], 40) for p in moved) <= 1


@needs_browser
def test_browser__recorded_rollout_draws_and_marks_the_ball_stops(recorded, chromium, tmp_path):
    """A match this simulator recorded: no console errors, fish and ball where recorded, and the
    fresh-contact ball stops marked on the timeline and the field at the cycles the original shows them."""
    golden = golden_v2("match3v3_crowd_600")
    want = [e["cycle"] for e in golden.events if e["kind"] == "ball_stop" and e["cycle"] <= 60]
    got = [e["cycle"] for e in recorded.events if e["kind"] == "ball_stop"]
    assert got == want and len(got) >= 3
    pg = vb.open_viewer(chromium, write_html(recorded, tmp_path / "rec.html"))
    try:
        assert pg.errors == [] and pg.requests == []
        img, to_px = _screenshot(pg, recorded, 20)
        _check_fish_and_ball(img, to_px, recorded, 20)
        pg.page.evaluate(f"window.urwpg.seek({got[0]})")
        assert "ball stop: fresh contact" in pg.page.text_content("#now")
        ball_stops = pg.page.locator("#events li[data-kind=ball_stop]").count()
        assert ball_stops == len(got)
    finally:
        pg.page.close()


@needs_browser
def test_browser__a_ten_minute_5v5_loads_and_plays(chromium, record_property):
    """A 6000-cycle 5v5 page loads and plays at 16x (speed is reported, with a generous bound only; the
    measured numbers are in README, from `urwpg bench --viewer`)."""
    r = measure(6000, play_seconds=1.0, browser=chromium)
    record_property("viewer_load_ms", r["load_ms"])
    print(f"\n6000-cycle 5v5 viewer: load {r['load_ms']:.0f} ms, {r['fps']:.0f} fps at 16x, "
          f"{r['html_bytes'] / 1e6:.1f} MB")
    assert r["console_errors"] == []
    assert r["load_ms"] < 20_000 and r["frames"] > 5


def test_synthetic_replay__is_a_valid_long_5v5():
    """The benchmark's synthetic match has the shapes of a 10-minute 5v5 recording and reads back."""
    rp = synthetic_replay(6000)
    assert rp.fish_pos.shape == (6001, 10, 2) and rp.header["scene"]["field"]["length_x"] == 4500
    assert {"fish_v", "fish_gear", "fish_decision", "ball_v"} <= set(rp.arrays)


def test_play_command__html(tmp_path, monkeypatch):
    """`urwpg play A B --html OUT` writes a viewer page with the issued decisions and the team names."""
    from urwpg_jax.reference.match import Match

    run = Match.run
    monkeypatch.setattr(Match, "run", lambda self, cycles=None: run(self, 30))  # 30 cycles are enough here
    out = tmp_path / "m.html"
    rc = cli.main(["play", "demo_3v3", "demo_3v3", "--seconds", "60", "--no-noise", "--html", str(out),
                   "--replay", str(tmp_path / "m.npz")])
    assert rc == 0 and out.exists()
    rp = load_replay(tmp_path / "m.npz")
    assert rp.has("fish_decision") and (rp.fish_decision[0] == -1).all()
    assert (rp.fish_decision[1:] >= 0).all() and rp.header["version"] == 2
    data = _data(out.read_text(encoding="utf-8"))
    assert [t["name"] for t in data["scene"]["teams"]] == rp.header["extra"]["team_names"]
    write_replay(tmp_path / "again.npz", rp)


@needs_browser
def test_browser__any_mission_one_team_ten_balls_obstacles_zones(chromium, tmp_path):
    """A one-team mission with ten balls of different radii and colours, a rotated rectangle, a round
    obstacle, a channel and a circular zone: each is drawn in its colour where the scene puts it."""
    from urwpg_jax.match_state import MatchState
    from urwpg_jax.params import FIELD_4500, Params
    from urwpg_jax.state import BallState, Contacts, FishState

    colours = [f"#{r:02x}{g:02x}{b:02x}" for r, g, b in
               [(200, 30, 30), (30, 200, 30), (30, 30, 200), (200, 200, 30), (200, 30, 200), (30, 200, 200),
                (120, 60, 20), (20, 120, 60), (60, 20, 120), (250, 140, 0)]]
    ball_xz = np.stack([np.linspace(-1800, 1800, 10), np.full(10, 1100.0)], -1).astype(np.float32)
    c, s = np.cos(0.5), np.sin(0.5)
    box = [[float(800 + 300 * x * c - 100 * z * s), float(-500 + 300 * x * s + 100 * z * c)]
           for x, z in ((-1, -1), (1, -1), (1, 1), (-1, 1))]

    class Course:
        name = "course"
        params = Params.default(field=FIELD_4500)

        def scene(self):
            return {"field": {"length_x": 4500, "length_z": 3000, "goal_blocks": []},
                    "balls": [{"radius": 30 + 10 * k, "color": colours[k]} for k in range(10)],
                    "rect_obstacles": [{"vertices": box, "color": "#604020", "name": "wall"}],
                    "round_obstacles": [{"center": [-900, -600], "radius": 150, "color": "#303030"}],
                    "channels": [{"vertices": [[-400, 300], [400, 300], [400, 600], [-400, 600]],
                                  "color": "#0000ff"}],
                    "zones": [{"kind": "circle", "center": [1700, 300], "radius": 200, "label": "hole",
                               "color": "#ff0000"}],
                    "teams": [{"color": "#e0262b", "name": "solo"}]}

    fish = FishState.at_rest(np.array([[-1500.0, -1000.0], [1500.0, -1000.0]], np.float32),
                             np.zeros(2, np.float32))
    state = MatchState(fish=fish, balls=BallState.at_rest(ball_xz), remaining_cycles=np.int32(10),
                       total_seconds=np.int32(1), exchanged=np.bool_(False), period=np.int32(0),
                       scores=np.zeros(1, np.int32), done=np.bool_(False), pause_needed=np.bool_(False),
                       contacts=Contacts.none(fish, 10), rules=())
    traj = jax.tree_util.tree_map(lambda x: np.stack([np.asarray(x)] * 3), state)
    rp = from_trajectory(traj, Course(), {"strategies": ["solo"]})
    pg = vb.open_viewer(chromium, write_html(rp, tmp_path / "course.html"))
    try:
        assert pg.errors == []
        img, to_px = _screenshot(pg, rp, 1)
        for k in range(10):
            want = tuple(int(colours[k][i:i + 2], 16) for i in (1, 3, 5))
            assert _close(img[to_px(*ball_xz[k])], want, 3), f"ball {k}"
        assert _close(img[to_px(800, -500)], (0x60, 0x40, 0x20), 3)  # the rotated rectangle's centre
        assert _close(img[to_px(800 + 290 * c, -500 + 290 * s)], (0x60, 0x40, 0x20), 3)  # along its long side
        assert _close(img[to_px(800 - 290 * s, -500 + 290 * c)], WATER, 3)  # off its short side: water
        assert _close(img[to_px(-900, -600)], (0x30, 0x30, 0x30), 3)
        ch, zone = img[to_px(0, 450)], img[to_px(1700, 300)]
        assert ch[2] > 200 and ch[0] < 150 and zone[0] > 200 and zone[1] < 200  # blue channel, red zone
        fx, fz = rp.fish_pos[1, 1]
        assert _close(img[to_px(fx + 40, fz)], TEAM[0])  # both fish in the one team's colour
        assert pg.page.text_content("#teams").strip().startswith("solo")
    finally:
        pg.page.close()
