"""急速救援 (rescue): recorded runs of the original replayed bit for bit (with its private records), the
touch / rescue / half-end / tie-break rules on hand-built scenes, the conformance checker and the parametric
baseline.

4500 x 3000 pool, walls 100 x 1100 at x = 0 (|z| <= 550) and x = +-550 (|z| >= 400)::

    x=-2250   -1350       -550   0    550        1350     1850   2250
      +---------------------+----+----+------------------+------+  z=-1500
      |  o ball 1 (-1350,-1050)   |    |        fish (1350,-700) | zone |
      |                     |    ||    |                  |      |
      |  blocker (-1350, 0)     |obs1|       <  rescuers   | x 1850..2250
      |                     |    ||    |                  | |z|<=500
      |  o ball 0 (-1350, 1050)   |    |        fish (1350, 700) |      |
      +---------------------+----+----+------------------+------+  z=+1500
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
from urwpg_jax.policy import constant_policy
from urwpg_jax.rules.common import PI_F
from urwpg_jax.testing import check_mission

TRACES = ("rescue_600", "rescue_half_at_two", "rescue_touch")


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make("rescue", noise=False, minutes=1)


@pytest.fixture(scope="module")
def runner(mission):
    """The compiled chunk runner (collisions on): slot 0 the parametric rescuer, slot 1 idle (V0/T7)."""
    return Runner(mission, (strategies.get("rescuer", mission=mission), constant_policy(0, 7)))


@pytest.fixture(scope="module")
def replays(runner):
    out = {}
    for name in TRACES:
        g = arrays(load(name))
        out[name] = (g, runner.replay(g))
    return out


# ------------------------------------------------------------------------------ recorded runs of the original
@pytest.mark.parametrize("name", TRACES)
def test_rescue__recorded_run_replays_bit_exact(mission, replays, name):
    """Every cycle: fish (the parked one included), balls, scores, clock (the half-end jump), exchange,
    running, HtMissionVariables (none) and FISH_BALL bits (the rules' own detections set them too)."""
    g, traj = replays[name]
    assert compare(mission, traj, g, fish_bits=FISH_BALL, ball_fish=True) == []


@pytest.mark.parametrize("name", TRACES)
def test_rescue__private_records_follow_the_original(replays, name):
    """gool, goor, touchL, touchR, ltime, rtime equal ours in every cycle."""
    g, traj = replays[name]
    for c, pv in enumerate(g["pv"]):
        gool, goor, touch_l, touch_r, ltime, rtime, _ = pv
        r = traj.rules
        assert (r.rescued[c].tolist(), r.touched[c].tolist(), r.times[c].tolist()) == \
            ([gool, goor], [touch_l, touch_r], [ltime, rtime]), f"cycle {c}"


def test_rescue__recorded_runs_fire_every_rule(mission, replays):
    """Two rescues end the first half at once (RemainingCycles 1734 -> 900, the exchange in the same cycle);
    a touch in the rules' own detection; a 0:0 decided by the first-touch times (Team2, which never touched)."""
    g, _ = replays["rescue_half_at_two"]
    jumps = [(c, e["from"], e["to"]) for c, e in g["events"] if e["type"] == "remaining_jump"]
    assert jumps == [(66, 1734, 900)] and g["exch"][66] == 1 and g["pv"][66][4] == [0, 6600, 6600]
    assert g["pv"][-1][3] is True and g["run"][-1] == 0  # Team2 touched in the second half
    t, traj = replays["rescue_touch"]
    assert t["pv"][16][2] is True and t["pv"][16][4][0] == 1600
    last = jax.tree_util.tree_map(lambda a: a[-1], traj)
    assert bool(last.done) and np.asarray(last.scores).tolist() == [0, 0] and int(mission.winner(last)) == 1


# ------------------------------------------------------------------------------ rules on hand-built scenes
@pytest.fixture(scope="module")
def still(mission):
    m = mission.replace(collide=no_collisions)
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (2, 2, 1))

    @jax.jit
    def run(s, n):
        return jax.lax.fori_loop(0, n, lambda i, st: m.step(jax.random.key(0), st, rest), s)

    return m, lambda s, n=1: run(s, jnp.asarray(n, jnp.int32))


def _balls(state, *pos):
    return state.replace(balls=state.balls.replace(pos=jnp.asarray(pos, jnp.float32)))


def test_init__layout(mission):
    """SetMission: rescuers (1350, +-700) facing pi, blocker (-1350, 0) and the parked (-2115, 1591) facing 0,
    balls (-1350, +-1050); no HtMissionVariables."""
    s = mission.init(jax.random.key(0))
    np.testing.assert_array_equal(np.asarray(s.fish.pos), [[1350, 700], [1350, -700], [-1350, 0], [-2115, 1591]])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), [PI_F, PI_F, 0, 0])
    np.testing.assert_array_equal(np.asarray(s.balls.pos), [[-1350, 1050], [-1350, -1050]])
    assert mission.mission_variables(s) == {} and mission.field.length_x == 4500


@pytest.mark.parametrize("pos, scored", [((1850.0, 500.0), True), ((2000.0, -500.0), True),
                                         ((1849.0, 0.0), False), ((2000.0, 501.0), False)])
def test_rescue__zone_edges(still, pos, scored):
    """The zone is x in [1850, 2250], |z| <= 500, edges included."""
    m, run = still
    s = run(_balls(m.init(jax.random.key(0)), pos, (-1350.0, -1050.0)))
    assert int(s.scores[0]) == int(scored)


def test_rescue__once_per_ball_and_two_end_the_half(still):
    """Ball 0 rescued: 1 point (time noted in ms, a message box); kept in the zone it scores no more; ball 1
    too: the half ends at once (the exchange follows in the same cycle, balls and fish reset)."""
    m, run = still
    s = run(_balls(m.init(jax.random.key(0)), (2000.0, 0.0), (-1350.0, -1050.0)), 3)
    assert np.asarray(s.scores).tolist() == [1, 0] and np.asarray(s.rules.times[0]).tolist() == [0, 100, 0]
    s = run(_balls(s, (2000.0, 0.0), (2000.0, 200.0)))
    assert np.asarray(s.scores).tolist() == [2, 0] and bool(s.exchanged) and int(s.remaining_cycles) == 300
    assert np.asarray(s.rules.times[0]).tolist() == [0, 100, 400]
    np.testing.assert_array_equal(np.asarray(s.balls.pos), [[-1350, 1050], [-1350, -1050]])
    np.testing.assert_array_equal(np.asarray(s.fish.pos), [[-1350, 0], [-2115, 1591], [1350, 700], [1350, -700]])
    # second half: slot 1 rescues; its two rescues end the match at once
    s = run(_balls(s, (2000.0, 0.0), (2100.0, 100.0)))
    assert np.asarray(s.scores).tolist() == [2, 2] and bool(s.done) and int(s.remaining_cycles) == 0
    assert np.asarray(s.rules.times[1]).tolist() == [0, 100, 100]  # ms since half time
    assert int(m.winner(s)) == 1  # 2:2, decided by the second rescues: 400 ms (slot 0) vs 100 ms (slot 1)


def test_rescue__parked_fish_is_held(still):
    """Every cycle the right team's fish 1 is put back at (-2115, 1591) heading 0 with V = omega = 0."""
    m, run = still
    s0 = m.init(jax.random.key(0))
    fish = s0.fish.replace(pos=s0.fish.pos.at[3].set(jnp.array([0.0, 0.0], jnp.float32)),
                           v=s0.fish.v.at[3].set(100.0), theta=s0.fish.theta.at[3].set(1.0))
    s = run(s0.replace(fish=fish))
    np.testing.assert_array_equal(np.asarray(s.fish.pos[3]), [-2115, 1591])
    assert float(s.fish.theta[3]) == 0 and float(s.fish.v[3]) == 0 and float(s.fish.omega[3]) == 0


@pytest.mark.parametrize("scores, times, winner", [
    ([1, 0], [[0, 0, 0], [0, 0, 0]], 0), ([0, 2], [[0, 0, 0], [0, 0, 0]], 1),
    ([1, 1], [[0, 900, 0], [0, 800, 0]], 1), ([2, 2], [[5, 9, 20], [9, 8, 10]], 1),
    ([0, 0], [[1600, 0, 0], [0, 0, 0]], 1), ([0, 0], [[0, 0, 0], [0, 0, 0]], -1),
])
def test_game_over__scores_then_times_from_the_last_rescue(still, scores, times, winner):
    """At the whistle (in the second half: the clock only runs out after the exchange; before it, a score of 2
    for Teams[0] sends the clock back to half time every cycle, as the original's GoalHandler does): the score
    decides, else the smaller time at the first differing index of 2, 1, 0 (0 for a time never noted: a team
    that never touched wins a 0:0 against one that did)."""
    m, run = still
    s0 = m.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32),
                                           exchanged=jnp.asarray(True), scores=jnp.asarray(scores, jnp.int32))
    s0 = s0.replace(rules=s0.rules.replace(times=jnp.asarray(times, jnp.int32)))
    s = run(s0)
    assert bool(s.done) and int(m.winner(s)) == winner


def test_rescue__conformance(mission):
    """rescue passes the conformance checker (collisions off: the replays above cover them)."""
    check_mission(mission.replace(collide=no_collisions))


def test_match__plays_from_a_given_placement(mission):
    """reference.Match(mission, [rescuer, rescuer], initial=...) starts from the placement; ball 0 lies in the
    zone, so slot 0 (the rescuers) scores 1 in the first cycle. (The module's mission: its compiled cycle is the
    replays' one, no compile of its own.)"""
    fish = [[1300.0, 600.0, 3.0], [1200.0, -650.0, 3.1], [-1350.0, 0.0, 0.0], [-2115.0, 1591.0, 0.0]]
    balls = [[2000.0, 0.0], [-1350.0, -1050.0]]
    result, _ = placed_match(mission, ["rescuer", "rescuer"], fish, balls)
    assert result.cycles == 3 and result.scores == (1, 0)


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 急速救援 rescuer rescuer --seconds 1`` plays the 10 cycles and prints the result
    (0 : 0, no rescue times noted: a draw)."""
    out = play_cli(capsys, "急速救援", ["rescuer", "rescuer"])
    assert "rescue: " in out and " 0 : 0 " in out and "winner: none (tie)" in out


def test_rescue__names_and_scene(mission):
    for n in ("rescue", "MatchRescue", "急速救援"):
        assert urwpg_jax.make(n).name == "rescue"
    sc = mission.scene()
    assert len(sc["rect_obstacles"]) == 5 and sc["zones"][0]["label"] == "rescue zone"


# ------------------------------------------------------------------------------ strategies
def test_parametric__rescues_balls_pushed_from_near_the_zone(mission, runner):
    """The rescuer brings both balls, placed in the right bay, into the zone and so ends the half before its
    clock does (idle opponent; balls left alone there are never rescued). A 3-minute match (the menu's shortest
    but one; the clock is match state, so the module's compiled runner plays it): the half would end at cycle
    900. Default tier: the runner is compiled anyway."""
    s0 = mission.place(mission.init(jax.random.key(0)), balls=[[1500.0, 500.0], [1300.0, -400.0]])
    s0 = s0.replace(total_seconds=jnp.asarray(180, jnp.int32), remaining_cycles=jnp.asarray(1800, jnp.int32))
    traj = runner.play(s0, 900)
    ex = np.asarray(traj.exchanged)
    assert ex.any(), np.asarray(traj.scores[-1]).tolist()
    c = int(np.argmax(ex))  # the cycle of the exchange: both rescued, the clock jumped to half time
    assert np.asarray(traj.scores[c]).tolist() == [2, 0] and c < 900
    assert int(traj.remaining_cycles[c]) == 900
