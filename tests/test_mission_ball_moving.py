"""水中搬运 (``ball_moving``, Match1V1Moving): recorded runs of the original replayed bit for bit, the hole rule on
hand-built scenes, the conformance checker, and its strategies.

Pool (3000 x 2000, +Z down), balls at kick-off and their holes (ball k scores in hole k only)::

     hole 3 (-480,-320)                                ball 3 (960,-232)
              hole 1 (-240,-160)             ball 1 (800,-116)
     hole 4 (-480,0)   hole 0 (0,0)   ball 0 (640,0)       ball 4 (960,0)
              hole 2 (-240,160)              ball 2 (800,116)
     hole 5 (-480,320)                                 ball 5 (960,232)
   fish 0 (-1020, 135), fish 1 (-1020, -135), facing +x
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import _mission_replay as R  # noqa: N812
from _mission_replay import placed_match, play_cli
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.ball_moving import Match1V1Moving, hole_positions
from urwpg_jax.testing import check_mission

RECORDINGS = ("ball_moving_scripted_600", "ball_moving_six_130")


@pytest.fixture(scope="module")
def mission() -> Match1V1Moving:
    return urwpg_jax.make("ball_moving", noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replays(mission):
    recs = [R.load(n) for n in RECORDINGS]
    gs = [R.arrays(r) for r in recs]
    decs = [np.asarray(g["dec"][: len(r["trace"]) - 1]) for g, r in zip(gs, recs, strict=True)]
    return recs, gs, [R.replay(mission, g, d) for g, d in zip(gs, decs, strict=True)]


def _private(st) -> list:
    r = st.rules
    return [np.asarray(hole_positions()).tolist() + [[0, 0]] * 4, 80, np.asarray(r.in_hole).tolist(),
            np.asarray(r.in_hole_remaining).tolist(), int(r.last_remaining)]


def test_ball_moving__names_and_layout(mission):
    """make() by registry, class and menu name; SetMission's layout is the recorded one (row 0)."""
    for name in ("ball_moving", "Match1V1Moving", "水中搬运", "ball_moving-v0"):
        assert urwpg_jax.make(name).name == "ball_moving"
    rec = R.load(RECORDINGS[0])
    s = mission.init(jax.random.key(3))
    ini = R.initial(R.arrays(rec))
    np.testing.assert_array_equal(np.asarray(s.fish.pos), np.float32(ini["fish"])[:, :2])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), np.float32(ini["fish"])[:, 2])
    np.testing.assert_array_equal(np.asarray(s.balls.pos), np.float32(ini["balls"]))
    np.testing.assert_array_equal(np.asarray(s.fish.init_phase), [f["InitPhase"] for f in rec["inputs"]["fish"]])
    assert [b["RadiusMm"] for b in rec["inputs"]["balls"]] == list(mission.ball_radii)
    assert mission.field.goal_blocks == tuple(tuple(tuple(float(v) for v in p) for p in blk)
                                              for blk in rec["inputs"]["field"]["goal_block_vertices_LT_LB_RT_RB"])
    assert mission.mission_variables(s) == rec["trace"][0]["ht"]
    assert _private(s) == rec["trace"][0]["pv"][:5]


@pytest.mark.parametrize("i", range(len(RECORDINGS)))
def test_ball_moving__recorded_run_replays_bit_exact(mission, replays, i):
    """Every cycle: fish, balls, collision bits, tails, score, clock, HtMissionVariables, private fields."""
    recs, gs, trajs = replays
    # the six-ball run's last row: ours ends the match, the original would loop for ever (module docstring);
    # test_ball_moving__six_balls_end_the_match checks its done flags
    bad = R.compare(mission, trajs[i], gs[i], private=_private, done=None if i == 1 else "running")
    assert not bad, bad[:6]


def test_ball_moving__six_balls_end_the_match(mission, replays):
    """The recorded six-ball run: 4 balls in at cycle 1, ball 0 at 42, ball 4 (pushed by ball 0) at 130, which
    sets the clock to 0 and ends the match with straight tails; the time-out run still runs at RemainingCycles 0
    (cycle 600) with straight tails, as recorded."""
    recs, gs, trajs = replays
    six = trajs[1]
    assert np.flatnonzero(np.diff(six.scores[:, 0])).tolist() == [0, 41, 129]
    assert np.asarray(six.done).tolist() == [False] * 130 + [True]
    assert int(six.remaining_cycles[-1]) == 0 and np.all(six.fish.tail[-1] == 0)
    assert not np.any(trajs[0].done) and int(trajs[0].remaining_cycles[-1]) == 0
    assert np.all(trajs[0].fish.tail[-1] == 0)
    m = mission.measure(jax.tree_util.tree_map(lambda a: a[-1], six))
    np.testing.assert_allclose(np.asarray(m), [6 + 470 / 601], rtol=1e-6)  # ball 4 went in at RemainingCycles 470


# ------------------------------------------------------------------------------------------- rule scenes
@pytest.fixture(scope="module")
def bare() -> Match1V1Moving:
    """The mission with the collision pass off (the hole rule only reads ball positions)."""
    return urwpg_jax.make("ball_moving", noise=False, collide=no_collisions, total_seconds=60)


@pytest.fixture(scope="module")
def run(bare):
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (1, 2, 1))

    @jax.jit
    def _run(state, n):
        return jax.lax.fori_loop(0, n, lambda i, s: bare.step(jax.random.key(0), s, rest), state)

    return lambda state, n=1: _run(state, jnp.asarray(n, jnp.int32))


def _with_balls(state, moves: dict[int, tuple[float, float]]):
    pos = np.asarray(state.balls.pos).copy()
    for k, p in moves.items():
        pos[k] = p
    return state.replace(balls=state.balls.replace(pos=jnp.asarray(pos, jnp.float32)))


def test_hole__22_mm_is_outside_and_counts_once(bare, run):
    """dx^2 + dz^2 = 484 is not in; 483.9 is, scores once (score, flag, clock stamp, message box)."""
    s0 = bare.init(jax.random.key(0))
    s = run(_with_balls(s0, {0: (22.0, 0.0), 1: (-240.0 + 0.0, -160.0 + 21.99)}))
    assert np.asarray(s.rules.in_hole).tolist() == [0, 1, 0, 0, 0, 0]
    assert int(s.scores[0]) == 1 and np.asarray(s.rules.in_hole_remaining).tolist() == [0, 599, 0, 0, 0, 0]
    assert np.all(np.asarray(s.fish.tail) == 0)  # the message box straightens the tails
    assert bare.mission_variables(s)["Ball1InHole"] == "1" and bare.mission_variables(s)["Ball0InHole"] == "0"
    s = run(s, 5)
    assert int(s.scores[0]) == 1 and int(s.rules.last_remaining) == 599


def test_hole__only_its_own_ball_counts(bare, run):
    """Ball 0 resting on hole 4 and ball 4 on hole 0 score nothing."""
    s0 = bare.init(jax.random.key(0))
    s = run(_with_balls(s0, {0: tuple(hole_positions()[4]), 4: (0.0, 0.0)}), 3)
    assert int(s.scores[0]) == 0


def test_hole__six_balls_end_the_match_at_once(bare, run):
    """All six balls in their holes in cycle 1: score 6, the clock goes to 0, done, measure 6 + 599/601."""
    s0 = bare.init(jax.random.key(0))
    s = run(_with_balls(s0, {k: tuple(p) for k, p in enumerate(hole_positions())}))
    assert (int(s.scores[0]), int(s.remaining_cycles), bool(s.done)) == (6, 0, True)
    np.testing.assert_allclose(np.asarray(bare.measure(s)), [6 + 599 / 601], rtol=1e-6)
    s2 = run(s, 4)
    assert int(s2.remaining_cycles) == 0 and int(s2.scores[0]) == 6  # absorbing


def test_time_up__one_more_cycle_at_minus_one(bare, run):
    """Time-up leaves IsRunning set: the cycle at RemainingCycles 0 shows the box (tails straight) and runs on;
    the server plays one more cycle at -1, where a ball still scores (its stamp -1, tie-break 0), and stops."""
    s = run(bare.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(2, jnp.int32)))
    s = run(s)
    assert (int(s.remaining_cycles), bool(s.done)) == (0, False) and np.all(np.asarray(s.fish.tail) == 0)
    s = run(_with_balls(s, {2: tuple(hole_positions()[2])}))
    assert (int(s.remaining_cycles), bool(s.done), int(s.scores[0])) == (-1, True, 1)
    assert int(s.rules.last_remaining) == -1
    np.testing.assert_allclose(np.asarray(bare.measure(s)), [1.0])
    s2 = run(s, 3)
    assert int(s2.remaining_cycles) == -1  # absorbing


def test_ball_moving__variables_round_trip(bare, run):
    """public_info equals info_from_variables(mission_variables) ("0"/"1" strings)."""
    s = run(_with_balls(bare.init(jax.random.key(0)), {2: tuple(hole_positions()[2])}))
    np.testing.assert_array_equal(np.asarray(bare.info_from_variables(bare.mission_variables(s))),
                                  np.asarray(bare.public_info(s)))
    assert np.asarray(bare.public_info(s)).tolist() == [0, 0, 1, 0, 0, 0]


def test_ball_moving__conformance(bare):
    """ball_moving passes the conformance checker."""
    check_mission(bare)


def test_ball_moving__scene_draws_the_holes(mission):
    """scene(): six pink balls of radius 58 and six 22-mm hole circles."""
    sc = mission.scene()
    assert [b["radius"] for b in sc["balls"]] == [58] * 6
    assert [z["center"] for z in sc["zones"]] == hole_positions().tolist()


# ------------------------------------------------------------------------------------------- strategies
def test_demo__twin_and_policy_play_the_same_match(bare):
    """The official sample (the bare template: every fish V0/T0): IStrategy twin and JAX policy agree."""
    from urwpg_jax.commands import compat

    assert strategies.demo_for("ball_moving") == "demo_ball_moving"
    assert strategies.istrategy("demo_ball_moving")().GetTeamName() == "水中搬运 Test Team"
    report = compat.check("demo_ball_moving", mission=bare, seeds=(0,), cycles=30)
    assert report.identical, str(report)


def test_match__plays_from_a_given_placement(bare):
    """reference.Match(mission, hole_pusher, initial=...) starts from the placement: ball 0 on its hole counts
    in the first cycle (measure: balls in holes)."""
    s0 = bare.init(jax.random.key(0))
    fish = np.concatenate([np.asarray(s0.fish.pos) + 50, np.asarray(s0.fish.theta)[:, None] + 0.5], 1)
    balls = np.asarray(s0.balls.pos).copy()
    balls[0] = hole_positions()[0]
    result, _ = placed_match(bare, ["hole_pusher"], fish.tolist(), balls.tolist())
    assert result.cycles == 3 and result.scores == (1,) and result.measure[0] > 1


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 水中搬运 hole_pusher --seconds 1`` plays the 10 cycles and prints the result
    with the mission's measure."""
    out = play_cli(capsys, "水中搬运", ["hole_pusher"])
    assert "ball_moving: " in out and "balls in holes: " in out and "after 10 cycles" in out


@pytest.mark.slow
def test_parametric__puts_balls_in_holes(mission):
    """hole_pusher with its default gains gets balls into holes in a 60-s match (noise off); the same policy
    with every speed gain 0 (doing nothing) gets none."""
    from strategies import hole_pusher

    assert strategies.parametric_for("ball_moving") == "hole_pusher"
    pol = strategies.get("hole_pusher", mission=mission)
    lo, hi = hole_pusher.bounds()
    assert all(bool(a <= d <= b) for a, d, b in zip(jax.tree_util.tree_leaves(lo), jax.tree_util.tree_leaves(
        pol.default_params), jax.tree_util.tree_leaves(hi), strict=True))
    key = jax.random.key(0)
    act = R.play(mission, (pol,), (pol.default_params,), key, 600)
    idle = R.play(mission, (pol,), (hole_pusher.idle_gains(),), key, 600)
    got = [float(mission.measure(jax.tree_util.tree_map(lambda a: a[-1], t))[0]) for t in (act, idle)]
    assert got[1] == 0 and got[0] >= 1, got
