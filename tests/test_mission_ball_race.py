"""抢球大作战 (ball_race): recorded runs of the original replayed bit for bit, the rules on hand-built scenes, the
conformance checker, the official template and the parametric baseline.

The pocket field (3000 x 2000, no goal blocks), left half; the right half mirrors it::

    x=-1500          -1152  -978 -964                 0
      +----------------+------+---+-------------------+  z=-1000
      |                +obs2--+ | |                   |
      |   open side    |pocket| |o|         ooo       |  9 balls at (40(i-3), 120(j-1))
      |   (the way in) | left | |b|         ooo       |  ball 4 (centre) counts 3
      |                |      | |s|         ooo       |
      |                +obs1--+ |5|                   |  z = +-507..557
      +----------------+------+---+-------------------+  z=+1000
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _mission_replay import FISH_BALL, Runner, arrays, compare, load, placed_match, play_cli

import strategies
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.ball_race import BALL_RACE_WEIGHTS
from urwpg_jax.rules.common import PI_F
from urwpg_jax.testing import check_mission

TRACES = ("ball_race_600", "ball_race_score", "ball_race_tie", "demo_ball_race_selfplay")


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make("ball_race", noise=False, minutes=1)


@pytest.fixture(scope="module")
def bare(mission):
    """The mission without collisions, one object for the reference Match tests (compiled once)."""
    return mission.replace(collide=no_collisions)


@pytest.fixture(scope="module")
def runner(mission):
    """The compiled chunk runner (collisions on): slot 0 the parametric baseline, slot 1 the template."""
    return Runner(mission, (strategies.get("pocket_pusher", mission=mission), strategies.get("demo_ball_race")))


@pytest.fixture(scope="module")
def traces():
    return {name: arrays(load(name)) for name in TRACES}


# ------------------------------------------------------------------------------ recorded runs of the original
@pytest.mark.parametrize("name", TRACES)
def test_ball_race__recorded_run_replays_bit_exact(mission, runner, traces, name):
    """Every cycle: fish, balls, scores, clock, exchange, running, HtMissionVariables and FISH_BALL bits."""
    g = traces[name]
    traj = runner.replay(g)
    assert compare(mission, traj, g, fish_bits=FISH_BALL, ball_fish=True) == []


def test_ball_race__recorded_runs_fire_every_rule(traces):
    """What the recordings cover (so the replays above check it): pockets on both sides, ball 4 worth 3, the
    exchange, clutch time ended by a score, a tied clutch ending in a draw, the template's V0/T0."""
    events = {name: [(c, e["type"]) for c, e in g["events"] if e["type"] != "message_box"]
              for name, g in traces.items()}
    s = traces["ball_race_score"]
    assert (34, "score") in events["ball_race_score"] and (36, "score") in events["ball_race_score"]
    assert s["score"][300].tolist() == [1, 1] and s["exch"][300] == 1
    assert s["score"][-1].tolist() == [1, 4] and s["run"][-1] == 0  # clutch: Team2 pockets ball 4 (+3)
    assert s["ht"][-1] == {"CompetitionPeriod": "3"}
    t = traces["ball_race_tie"]
    assert t["score"][-1].tolist() == [2, 2] and t["run"][-1] == 0 and len(t["rem"]) == 3601
    assert (2100, "half_court_exchange") in events["ball_race_tie"]  # the exchange in clutch time
    d = traces["demo_ball_race_selfplay"]
    assert {tuple(x) for x in d["dec"][1:].reshape(-1, 2).tolist()} == {(0, 0)}


# ------------------------------------------------------------------------------ rules on hand-built scenes
@pytest.fixture(scope="module")
def still(mission):
    """(mission without collisions, run(state, n)) with every fish V0/T7."""
    m = mission.replace(collide=no_collisions)
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (2, 2, 1))

    @jax.jit
    def run(s, n):
        return jax.lax.fori_loop(0, n, lambda i, st: m.step(jax.random.key(0), st, rest), s)

    return m, lambda s, n=1: run(s, jnp.asarray(n, jnp.int32))


def _balls(state, placed: dict[int, tuple[float, float]]):
    """Balls moved off the pitch centre (far from every pocket) except the ones placed."""
    pos = np.asarray(state.balls.pos).copy()
    pos[:, 0] = np.linspace(-600, 600, pos.shape[0])
    pos[:, 1] = 800.0
    for k, p in placed.items():
        pos[k] = p
    return state.replace(balls=state.balls.replace(pos=jnp.asarray(pos, jnp.float32)))


def test_init__kickoff_layout_and_ball_grid(mission):
    """SetMission: (-540, +-135) facing 0, (540, +-135) facing pi, balls on the 3 x 3 grid, period 0."""
    s = mission.init(jax.random.key(0))
    np.testing.assert_array_equal(np.asarray(s.fish.pos), [[-540, 135], [-540, -135], [540, 135], [540, -135]])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), [0, 0, PI_F, PI_F])
    want = [[x, z] for x in (-120, 0, 120) for z in (-120, 0, 120)]
    np.testing.assert_array_equal(np.asarray(s.balls.pos), want)
    assert mission.mission_variables(s) == {"CompetitionPeriod": "0"}
    assert [int(r) for r in mission.ball_radii] == [58] * 9


@pytest.mark.parametrize("ball, pos, scores", [
    (0, (-1065.0, 0.0), [1, 0]),      # left pocket: the LEFT team
    (4, (-1065.0, 300.0), [3, 0]),    # the dark orange ball counts 3
    (2, (1065.0, -300.0), [0, 1]),    # right pocket: the RIGHT team
    (4, (1036.0, 449.0), [0, 3]),     # edges: x - R = 978, z + R = 507 still inside
    (1, (-1094.0, -449.0), [1, 0]),   # x - R = -1152, z - R = -507
    (1, (-1095.0, 0.0), [0, 0]),      # 1 mm out of the open side
    (1, (1065.0, 450.0), [0, 0]),     # 1 mm into the block
])
def test_score__balls_in_pockets(still, ball, pos, scores):
    """IsBallInSpecialGoal with R = 58: x - R >= -1152, x + R <= -978, |z| + R <= 507 (and the mirror)."""
    m, run = still
    s = run(_balls(m.init(jax.random.key(0)), {ball: pos}))
    assert np.asarray(s.scores).tolist() == scores


def test_score__recomputed_every_cycle(still):
    """The score is the pocket's content: a ball taken out stops counting; after the exchange the balls are
    mirrored into the other pocket and each team keeps its score."""
    m, run = still
    s = run(_balls(m.init(jax.random.key(0)), {4: (-1065.0, 0.0), 0: (1065.0, 100.0), 1: (1065.0, -200.0)}))
    assert np.asarray(s.scores).tolist() == [3, 2]
    out_pos = s.balls.pos.at[1].set(jnp.array([1250.0, -200.0], jnp.float32))
    out = s.replace(balls=s.balls.replace(pos=out_pos))
    assert np.asarray(run(out).scores).tolist() == [3, 1]
    s = run(s.replace(remaining_cycles=jnp.asarray(301, jnp.int32)))
    assert bool(s.exchanged) and np.asarray(s.scores).tolist() == [3, 2]
    np.testing.assert_array_equal(np.asarray(s.balls.pos[4]), [1065, 0])  # through the origin
    np.testing.assert_array_equal(np.asarray(s.fish.pos), [[540, 135], [540, -135], [-540, 135], [-540, -135]])
    s = run(s)
    assert np.asarray(s.scores).tolist() == [3, 2]


def test_game_over__tie_goes_to_clutch_and_a_difference_ends_it(still):
    """A tie at the whistle: period 3, 300 s, fish back at kick-off, balls stay; then any score difference
    ends the match at once (without a message box, so the tails keep waving)."""
    m, run = still
    s0 = _balls(m.init(jax.random.key(0)), {0: (-1065.0, 0.0), 8: (1065.0, 0.0)})
    s0 = s0.replace(remaining_cycles=jnp.asarray(1, jnp.int32))
    moved = s0.fish.pos.at[0].set(jnp.array([-900.0, 700.0], jnp.float32))
    s = run(s0.replace(fish=s0.fish.replace(pos=moved)))
    assert (int(s.period), int(s.total_seconds), int(s.remaining_cycles), bool(s.done)) == (3, 300, 3000, False)
    assert m.mission_variables(s) == {"CompetitionPeriod": "3"} and np.asarray(s.scores).tolist() == [1, 1]
    np.testing.assert_array_equal(np.asarray(s.fish.pos[0]), [-540, 135])
    np.testing.assert_array_equal(np.asarray(s.balls.pos[0]), [-1065, 0])
    in_pos = s.balls.pos.at[4].set(jnp.array([1065.0, 300.0], jnp.float32))
    s2 = run(s.replace(balls=s.balls.replace(pos=in_pos)))
    assert bool(s2.done) and np.asarray(s2.scores).tolist() == [1, 4]
    assert int(run(s2, 3).remaining_cycles) == int(s2.remaining_cycles)  # finished: absorbing


def test_game_over__winner_ends_and_tied_clutch_is_a_draw(still):
    """Different scores at the whistle end the match; a tie at the end of clutch time ends it as a draw."""
    m, run = still
    s0 = m.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32))
    s = run(_balls(s0, {0: (-1065.0, 0.0)}))
    assert bool(s.done) and int(s.period) == 0 and np.asarray(s.scores).tolist() == [1, 0]
    s = run(_balls(s0.replace(period=jnp.asarray(3, jnp.int32)), {}))
    assert bool(s.done) and np.asarray(s.scores).tolist() == [0, 0]


def test_ball_race__weights():
    """Ball 4 is the only 3-point ball."""
    assert BALL_RACE_WEIGHTS == (1, 1, 1, 1, 3, 1, 1, 1, 1)


def test_ball_race__conformance(mission):
    """ball_race passes the conformance checker (collisions off: the replays above cover them)."""
    check_mission(mission.replace(collide=no_collisions))


def test_ball_race__names_and_scene(mission):
    """All three names build it; the scene has 9 balls (ball 4 dark orange), 6 obstacles and both pockets."""
    for n in ("ball_race", "NewMatch2V2BallRace", "抢球大作战", "ball_race-v0"):
        assert urwpg_jax.make(n).name == "ball_race"
    sc = mission.scene()
    assert len(sc["balls"]) == 9 and sc["balls"][4]["color"] == "#ff8c00"
    assert [r["name"] for r in sc["rect_obstacles"]] == [f"obs{i}" for i in range(1, 7)]
    assert [z["vertices"][0] for z in sc["zones"]] == [[-1152.0, -507.0], [978.0, -507.0]]


# ------------------------------------------------------------------------------ strategies
def test_demo__twin_plays_as_the_policy(bare):
    """The 抢球大作战 template's IStrategy twin and JAX policy give the same match (urwpg compat)."""
    from urwpg_jax.commands.compat import check

    rep = check("demo_ball_race", strategies.get("demo_ball_race"), mission=bare, seeds=(0,), cycles=30)
    assert rep.identical, rep.difference


def test_match__plays_from_a_given_placement(bare):
    """reference.Match(mission, [pocket_pusher, template], initial=...) starts from the placement; ball 0 lies
    in the left pocket, so the LEFT team (slot 0) scores 1 from the first cycle."""
    fish = [[-900.0, 600.0, 1.0], [-300.0, -200.0, 0.0], [700.0, 100.0, 3.0], [400.0, -500.0, -2.0]]
    balls = [[-1065.0, 0.0]] + [[-400.0 + 100.0 * k, 800.0] for k in range(8)]
    result, _ = placed_match(bare, ["pocket_pusher", "demo_ball_race"], fish, balls)
    assert result.cycles == 3 and result.scores == (1, 0)


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 抢球大作战 pocket_pusher demo_ball_race --seconds 1`` plays and prints the score
    (a 1 s match ends 0 : 0 and goes to clutch-shot time, so it stops at the cycle cap, unfinished)."""
    out = play_cli(capsys, "抢球大作战", ["pocket_pusher", "demo_ball_race"])
    assert "ball_race: " in out and " 0 : 0 " in out


def test_parametric__route_leaves_the_pushing_fish_room():
    """pocket_pusher's route on the left half (the right half mirrors it), from the pocket's geometry (the
    obstacles of spec 6.2, a fish reaching 512 mm behind the ball it pushes):

    * on the lane (just above the block tops) the ball goes straight on towards the end wall;
    * in the descent (beyond the block, above the final-push height) it goes down and outwards, the pushing
      fish's tail end (512 mm behind the ball) inside the side wall;
    * in the strip below that it goes towards the pocket, the tail end inside the end wall and the side wall,
      the ball's line crossing the mouth (x = -1152) where the ball fits (|z| <= 507 - 58).
    """
    from strategies import pocket_pusher as pp

    g = pp.default_gains()
    r = 58.0

    def route(pts):
        b = jnp.asarray(np.asarray(pts, np.float32))
        t, end = pp.ball_route(g, b, jnp.full((len(pts),), r, jnp.float32), jnp.asarray(-1.0, jnp.float32))
        return np.asarray(b), np.asarray(t), np.asarray(end)

    lane = float(pp.lane_w(g, jnp.asarray(r)))
    assert 557 + r < lane < 557 + r + 120
    b, t, end = route([[-x, s * lane] for x in (900, 1000, 1100) for s in (1, -1)])
    assert not end.any() and np.all(t[:, 0] < b[:, 0]) and np.allclose(t[:, 1], b[:, 1])
    descent = [[-x, s * z] for x in (1190, 1250, 1320) for z in (520, 580, 640) for s in (1, -1)]
    strip = [[-x, s * z] for x in (1210, 1260, 1310) for z in (280, 380, 470) for s in (1, -1)]
    for pts, steep_lo in ((descent, False), (strip, True)):
        b, t, end = route(pts)
        assert end.all()
        d = (t - b) / np.linalg.norm(t - b, axis=1, keepdims=True)
        tail = b - 512.0 * d
        assert np.all(np.abs(tail[:, 1]) <= 1000.0), tail
        assert np.all(np.sign(d[:, 1]) == -np.sign(b[:, 1]))  # downwards, towards the pocket's rows
        if steep_lo:  # the final push: towards the pocket, the fish clear of the end wall
            assert np.all(d[:, 0] > 0) and np.all(tail[:, 0] >= -1500.0), tail
            z_mouth = b[:, 1] + d[:, 1] * (-1152.0 - b[:, 0]) / d[:, 0]
            assert np.all(np.abs(z_mouth) <= 507.0 - r), z_mouth
        else:  # the descent: outwards, away from the block's corner
            assert np.all(d[:, 0] < 0)


@pytest.mark.slow
def test_parametric__scores_against_the_template():
    """pocket_pusher (slot 0) against the V0/T0 template, noise on, 8 seeds of a 10-minute match: it pockets
    a ball in at least 5 (measured: 6 of these 8, first goals at cycles 2436..5099; 4 before the turn on the
    spot kept a crawl; see its docstring)."""
    from urwpg_jax.rollout import rollout

    m = urwpg_jax.make("ball_race")
    pol = strategies.get("pocket_pusher", mission=m)
    r = rollout(m, (pol, strategies.get("demo_ball_race")), keys=jax.random.split(jax.random.key(0), 8))
    scored = (np.asarray(r.goal_slots) == 0).any(axis=1)
    assert int(scored.sum()) >= 5, np.asarray(r.scores).tolist()
    assert np.all(np.asarray(r.scores)[:, 1] == 0)  # the template never scores
