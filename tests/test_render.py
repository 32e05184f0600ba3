"""Rendering: PNGs and GIFs of a match recorded from the original (golden crowd trace) and of trajectories."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load
from PIL import Image

import urwpg_jax  # noqa: F401  (before jax)
from urwpg_jax import cli, render
from urwpg_jax.match_state import MatchState
from urwpg_jax.params import FieldGeometry, Params
from urwpg_jax.replay import Replay, _geometry, _validated, load_replay, write_replay
from urwpg_jax.shapes import TAIL3, fish_shape
from urwpg_jax.state import BallState, Contacts, FishState


def golden_replay(name: str = "match3v3_crowd_600") -> Replay:
    """The original's recorded match as a Replay; teams follow by name (TeamsRef flips at the exchange)."""
    g = load(name)
    trace = g["trace"]
    names = [t["name"] for t in trace[0]["teams"]]  # TeamsRef before the exchange = Teams = slot order
    cols: dict[str, list] = {
        k: []
        for k in (
            "fish_pos",
            "fish_theta",
            "fish_tail",
            "ball_pos",
            "scores",
            "remaining",
            "total_seconds",
            "exchanged",
            "period",
            "done",
        )
    }
    for row in trace:
        teams = {t["name"]: t for t in row["teams"]}
        fish = [f for n in names for f in teams[n]["fish"]]
        cols["fish_pos"].append([[f["X"], f["Z"]] for f in fish])
        cols["fish_theta"].append([f["th"] for f in fish])
        cols["fish_tail"].append([f["tail"] for f in fish])
        cols["ball_pos"].append([[row["ball"]["X"], row["ball"]["Z"]]])
        cols["scores"].append([teams[n]["score"] for n in names])
        cols["remaining"].append(row["remaining"])
        cols["total_seconds"].append(g["inputs"]["TotalSeconds"])
        cols["exchanged"].append(row["exchanged"])
        cols["period"].append(int(row["period"]))
        cols["done"].append(row["cycle"] > 0 and not row["running"])
    arrays = {
        k: (f32(v) if k in ("fish_pos", "fish_theta", "fish_tail", "ball_pos") else np.asarray(v))
        for k, v in cols.items()
    }
    for k in ("scores", "remaining", "total_seconds", "period"):
        arrays[k] = arrays[k].astype(np.int32)
    for k in ("exchanged", "done"):
        arrays[k] = arrays[k].astype(np.bool_)
    params = Params.default(pose_noise=False, obs_noise=False)
    header = {
        "format": "urwpg-replay",
        "version": 1,
        "mission": "match3v3",
        "overrides": {},
        "strategies": names,
        "seed": None,
        "physics": "urwpg",
        "pose_noise": False,
        "obs_noise": False,
        "ms_per_cycle": 100,
        "cycles": len(trace) - 1,
        "fish_per_team": 3,
        "num_slots": 2,
        "num_balls": 1,
        "geometry": _geometry(params),
        "urwpg_jax": urwpg_jax.__version__,
        "extra": {"source": name},
    }
    return _validated(header, arrays, where=name)


@pytest.fixture(scope="module")
def crowd() -> Replay:
    return golden_replay()


def _image_and_mapper(fig):
    """Draw ``fig``; return (H, W, 3) uint8 and a function mm (x, z) -> (row, col) pixel."""
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    ax = fig.axes[0]
    h = img.shape[0]

    def to_px(x: float, z: float) -> tuple[int, int]:
        dx, dy = ax.transData.transform((x, z))
        return int(round(h - dy)), int(round(dx))

    return img, to_px


def _is_red(rgb) -> bool:
    r, g, b = (int(v) for v in rgb)
    return r > 150 and g < 90 and b < 90


def _is_yellow(rgb) -> bool:
    r, g, b = (int(v) for v in rgb)
    return r > 150 and g > 140 and b < 80


def _near_colour(img, rc, pred, radius: int = 2) -> bool:
    r, c = rc
    patch = img[r - radius : r + radius + 1, c - radius : c + radius + 1].reshape(-1, 3)
    return any(pred(p) for p in patch)


@pytest.mark.parametrize("cycle", [120, 450])
def test_figure__each_slot_keeps_its_colour_and_tail_drawn(crowd, cycle):
    """Slot 0 fish are red and slot 1 yellow before and after the exchange; tails and the ball are drawn."""
    assert bool(crowd.exchanged[cycle]) == (cycle > 300)
    fig = render.figure(crowd, None, cycle, dpi=100)
    img, to_px = _image_and_mapper(fig)
    pos, th = crowd.fish_pos[cycle], crowd.fish_theta[cycle]
    for i in range(6):
        # a point on the body half-way to the head, clear of the fish number label at the centre
        x, z = pos[i] + 40 * np.array([np.cos(th[i]), np.sin(th[i])])
        pred = _is_red if i < 3 else _is_yellow
        assert _near_colour(img, to_px(x, z), pred), f"fish {i} at cycle {cycle} is not its slot colour"
    shape = fish_shape(
        crowd.params().fish, jnp.asarray(pos), jnp.asarray(th), jnp.asarray(crowd.fish_tail[cycle])
    )
    tail3 = np.asarray(shape.parts)[:, TAIL3, :4].mean(axis=1)
    water = np.array([0xBF, 0xE3, 0xF2])
    for i in range(6):
        rgb = img[to_px(*tail3[i])]
        assert np.abs(rgb.astype(int) - water).sum() > 60, f"fish {i}'s last tail segment is not drawn"
    bx, bz = crowd.ball_pos[cycle, 0]
    r, g, b = (int(v) for v in img[to_px(bx + 20, bz + 20)])
    assert r > 200 and g < 170 and b > 140, "the ball is not drawn where it is"


def test_figure__empty_water_where_nothing_is(crowd):
    """A point of open water far from fish, ball and lines shows the water colour (the test can fail)."""
    fig = render.figure(crowd, None, 0, dpi=100)
    img, to_px = _image_and_mapper(fig)
    assert tuple(img[to_px(700, 800)]) == (0xBF, 0xE3, 0xF2)
    assert tuple(img[to_px(-1420, -600)]) != (0xBF, 0xE3, 0xF2)  # inside the left-top goal block


def test_score_line__slots_in_order_sides_flip_and_clock(crowd):
    """The score line lists slot 0 first, its side flips at the exchange, the clock counts down."""
    before, after = render.score_line(crowd, 250), render.score_line(crowd, 400)
    assert before.startswith("Team1 (red, L) 0  :  Team2 (yellow, R) 0")
    assert after.startswith("Team1 (red, R) 0  :  Team2 (yellow, L) 0")
    assert "00:35" in before and "cycle 250" in before and "00:20" in after
    assert "clutch shot" in render.score_line(crowd, 600)  # the tie went to clutch time at cycle 600


def test_render_frame__writes_png_of_the_figure_size(crowd, tmp_path):
    """render_frame writes a PNG image, -1 meaning the last cycle."""
    out = render.render_frame(crowd, None, -1, tmp_path / "f.png", dpi=50)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] == 400 and 250 < im.size[1] < 350


def test_render_frame__cycle_out_of_range_refused(crowd, tmp_path):
    """A cycle outside the recording is refused, naming the range."""
    with pytest.raises(ValueError, match=r"0\.\.600"):
        render.render_frame(crowd, None, 601, tmp_path / "f.png")


def test_render_gif__frames_duration_and_motion(crowd, tmp_path):
    """A GIF of every 100th cycle has 7 frames (last included) at 100 ms, and the picture changes."""
    out = render.render_gif(crowd, None, tmp_path / "m.gif", fps=10, every=100, dpi=40)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames == 7
        assert im.info["duration"] == 100 and im.info.get("loop") == 0
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(3)
        mid = np.asarray(im.convert("RGB"))
    assert (first != mid).any(axis=-1).mean() > 0.005


def test_render_gif__too_many_frames_says_which_every(crowd, tmp_path):
    """A GIF over max_frames is refused before rendering, naming an every that fits."""
    with pytest.raises(ValueError, match="every=7"):
        render.render_gif(crowd, None, tmp_path / "x.gif", every=1, max_frames=100)
    assert not (tmp_path / "x.gif").exists()


def _traj(rows: int) -> MatchState:
    def state(c: int) -> MatchState:
        fish = FishState.at_rest(
            np.array([[-600.0 + 50 * c, 0.0], [600.0, 300.0]], np.float32), np.array([0.0, np.pi], np.float32)
        )
        return MatchState(
            fish=fish,
            balls=BallState.at_rest(np.array([[0.0, 0.0]], np.float32)),
            remaining_cycles=np.int32(100 - c),
            total_seconds=np.int32(10),
            exchanged=np.bool_(False),
            period=np.int32(0),
            scores=np.array([c, 0], np.int32),
            done=np.bool_(False),
            pause_needed=np.bool_(False),
            contacts=Contacts.none(fish, 1),
            rules=(),
        )

    return jax.tree_util.tree_map(
        lambda *xs: np.stack([np.asarray(x) for x in xs]), *[state(c) for c in range(rows)]
    )


def test_render_frame__trajectory_with_params_and_names(tmp_path):
    """A trajectory renders given its Params and names; without a mission it is refused."""
    traj = _traj(3)
    fig = render.figure(traj, Params.default(), 2, names=["A", "B"], dpi=60)
    assert fig.texts[0].get_text().startswith("A (red, L) 2  :  B (yellow, R) 0")
    with pytest.raises(ValueError, match="needs the mission"):
        render.render_frame(traj, None, 0, tmp_path / "x.png")


def test_draw_field__obstacles_drawn_and_goalless_field_has_no_goals():
    """Rectangle and round obstacles are filled; a field with its goal blocks off the pool draws no goals."""
    off = FieldGeometry(goal_blocks=tuple(tuple((5000.0 + x, 5000.0) for x in range(4)) for _ in range(4)))
    params = Params.default(field=off)
    assert not render._has_goals(params) and render._has_goals(Params.default())
    traj = _traj(1)
    obstacles = {
        "rect": np.array([[[-200, -900], [200, -900], [200, -700], [-200, -700]]], np.float32),
        "round_center": np.array([[900.0, 600.0]]),
        "round_radius": np.array([80.0]),
    }
    fig = render.figure(traj, params, 0, obstacles=obstacles, dpi=100)
    img, to_px = _image_and_mapper(fig)
    assert tuple(img[to_px(0, -800)]) == (0x8A, 0x6F, 0x4E)
    assert tuple(img[to_px(900, 600)]) == (0x8A, 0x6F, 0x4E)
    assert tuple(img[to_px(-1420, -600)]) == (0xBF, 0xE3, 0xF2)  # no goal block drawn


def test_replay_command__summary_frame_and_gif(crowd, tmp_path, capsys):
    """`urwpg replay FILE --frame C --png P --render G` prints the summary and writes both images."""
    path = write_replay(tmp_path / "crowd.npz", crowd)
    rc = cli.main(
        [
            "replay",
            str(path),
            "--frame",
            "10",
            "--png",
            str(tmp_path / "f.png"),
            "--render",
            str(tmp_path / "g.gif"),
            "--every",
            "200",
            "--dpi",
            "30",
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0 and "Team1 vs Team2" in out and "0 : 0" in out
    assert (tmp_path / "f.png").stat().st_size > 0
    with Image.open(tmp_path / "g.gif") as im:
        assert im.n_frames == 4
    assert load_replay(path).cycles == 600


def test_replay_command__foreign_file_is_a_clear_error(tmp_path, capsys):
    """A foreign file gives exit status 2 and a one-line error, no traceback."""
    p = tmp_path / "x.npz"
    np.savez(p, a=np.zeros(2))
    assert cli.main(["replay", str(p)]) == 2
    err = capsys.readouterr().err
    assert "not a urwpg replay" in err and "Traceback" not in err


def test_frames__cached_background_matches_a_full_draw(crowd):
    """GIF frames (cached field, moving parts redrawn) equal a full draw of the cycle below the score line."""
    rows = dict(render.frames(crowd, None, every=150, dpi=50))
    for row in (150, 450):
        fig = render.figure(crowd, None, row, dpi=50)
        full, _ = _image_and_mapper(fig)
        band = int(0.45 * 50) + 1
        np.testing.assert_array_equal(rows[row][band:], full[band:])


def test_render__cjk_team_names_without_missing_glyph_warnings(tmp_path):
    """Chinese team names are drawn with a CJK font when one is installed: no "Glyph missing" warnings; the
    score line keeps the names."""
    import warnings

    from _replays import golden_v2

    from urwpg_jax import fonts

    rp = golden_v2("match3v3_rules_goals", team_names=("红队", "黄色潜艇"), events=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fig = render.figure(rp, None, 5, dpi=50)
        fig.canvas.draw()
    messages = [str(w.message) for w in caught]
    assert not [m for m in messages if "missing from" in m], messages[:3]
    text = fig.texts[0].get_text()
    if fonts.find_font("红队黄色潜艇") is not None:
        assert text.startswith("红队 (red, L) 0  :  黄色潜艇 (yellow, R) 0") and not messages
    else:  # no CJK font here: '?' and one warning that says what to install
        assert text.startswith("?? (red, L)") and sum("fonts-noto-cjk" in m for m in messages) == 1


def test_matplotlib_text__no_font_means_question_marks_and_one_warning(monkeypatch):
    """Without any font for some characters they become '?' and the warning comes once, not per frame."""
    import warnings

    from urwpg_jax import fonts

    monkeypatch.setattr(fonts, "find_font", lambda text, dirs=fonts.FONT_DIRS: None)
    monkeypatch.setattr(fonts, "_warned", set())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(5):
            text, family = fonts.matplotlib_text("队A 1 : 0 B", "monospace")
    assert text == "?A 1 : 0 B" and family == "monospace"
    assert len(caught) == 1 and "apt-get install fonts-noto-cjk" in str(caught[0].message)
    assert fonts.matplotlib_text("plain ascii")[0] == "plain ascii"
