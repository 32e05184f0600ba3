"""抢球博弈 (rainbow_ball_race): recorded runs of the original replayed bit for bit (with its private records),
the once-per-pocket scoring and the game-over tie-break on hand-built scenes, the conformance checker, the
official sample and the parametric baseline.

The pocket field of 抢球大作战 (tests/test_mission_ball_race.py) with nine balls of three sizes::

    ball  0  1  2 | 3    4    5    6  | 7    8
    R    38 38 38 | 78   78   78   78 | 58   58
    pts   3  3  3 | 1    1    1    1  | 2    2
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
from urwpg_jax.missions.rainbow_ball_race import BALL_RADII, BALL_VALUES, RainbowInfo
from urwpg_jax.testing import check_mission

TRACES = ("rainbow_ball_race_600", "rainbow_ball_race_tiebreak", "rainbow_ball_race_score",
          "demo_rainbow_ball_race_selfplay")


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make("rainbow_ball_race", noise=False, minutes=1)


@pytest.fixture(scope="module")
def runner(mission):
    """The compiled chunk runner (collisions on): slot 0 the parametric baseline, slot 1 the official sample."""
    return Runner(mission, (strategies.get("pocket_pusher", mission=mission),
                            strategies.get("demo_rainbow_ball_race")))


@pytest.fixture(scope="module")
def replays(runner):
    out = {}
    for name in TRACES:
        g = arrays(load(name))
        out[name] = (g, runner.replay(g))
    return out


# ------------------------------------------------------------------------------ recorded runs of the original
@pytest.mark.parametrize("name", TRACES)
def test_rainbow__recorded_run_replays_bit_exact(mission, replays, name):
    """Every cycle: fish, balls (three radii, ball-ball contacts), scores, clock, exchange, running,
    HtMissionVariables (19 keys) and FISH_BALL bits."""
    g, traj = replays[name]
    assert compare(mission, traj, g, fish_bits=FISH_BALL, ball_fish=True) == []


@pytest.mark.parametrize("name", TRACES)
def test_rainbow__private_records_follow_the_original(replays, name):
    """ballleft, ballright, countl, countr (the original's static fields) equal ours in every cycle."""
    g, traj = replays[name]
    for c, pv in enumerate(g["pv"]):
        _, _, left, right, _, countl, countr, _ = pv
        r = traj.rules
        got = (r.ball_left[c].tolist(), r.ball_right[c].tolist(), int(r.count_left[c]), int(r.count_right[c]))
        assert got == (left, right, countl, countr), f"cycle {c}"


def test_rainbow__recorded_runs_fire_every_rule(mission, replays):
    """What the recordings cover: a 3-, a 2- and a 1-point ball (r38, r58, r78) scored, the records swapped
    at the exchange, game over 3:3 (tie-break), 3:2 (score) and 0:0 (draw); the sample's V0/T0."""
    def last(traj):
        return jax.tree_util.tree_map(lambda a: a[-1], traj)

    g, traj = replays["rainbow_ball_race_tiebreak"]
    assert g["score"][29].tolist() == [3, 0] and g["score"][37].tolist() == [3, 3]
    assert g["ht"][37]["Ball_7_Right_Status"] == "1" and g["ht"][37]["Ball_4_Right_Status"] == "1"
    assert g["ht"][300]["Ball_7_Left_Status"] == "1" and g["ht"][300]["Ball_0_Right_Status"] == "1"
    assert g["run"][-1] == 0 and int(mission.winner(last(traj))) == 0  # countl -463 > countr -471
    g2, traj2 = replays["rainbow_ball_race_score"]
    assert g2["score"][-1].tolist() == [3, 2] and int(mission.winner(last(traj2))) == 0
    g3, traj3 = replays["rainbow_ball_race_600"]
    assert g3["score"][-1].tolist() == [0, 0] and int(mission.winner(last(traj3))) == -1
    d, _ = replays["demo_rainbow_ball_race_selfplay"]
    assert {tuple(x) for x in d["dec"][1:].reshape(-1, 2).tolist()} == {(0, 0)}


# ------------------------------------------------------------------------------ rules on hand-built scenes
@pytest.fixture(scope="module")
def still(mission):
    m = mission.replace(collide=no_collisions)
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (2, 2, 1))

    @jax.jit
    def run(s, n):
        return jax.lax.fori_loop(0, n, lambda i, st: m.step(jax.random.key(0), st, rest), s)

    return m, lambda s, n=1: run(s, jnp.asarray(n, jnp.int32))


def _move(state, placed: dict[int, tuple[float, float]]):
    pos = state.balls.pos
    for k, p in placed.items():
        pos = pos.at[k].set(jnp.asarray(p, jnp.float32))
    return state.replace(balls=state.balls.replace(pos=pos))


def test_init__three_sizes_and_kickoff(mission):
    """SetMission: balls 0-2 (r38) at (0, -120/0/120), 3-6 (r78) in the corners (+-1420, +-920), 7-8 (r58) at
    (0, -+920); 19 HtMissionVariables all "0"."""
    s = mission.init(jax.random.key(0))
    assert mission.ball_radii == BALL_RADII == (38, 38, 38, 78, 78, 78, 78, 58, 58)
    np.testing.assert_array_equal(np.asarray(s.balls.pos), [[0, -120], [0, 0], [0, 120], [-1420, -920],
                                                           [1420, -920], [1420, 920], [-1420, 920], [0, -920],
                                                           [0, 920]])
    ht = mission.mission_variables(s)
    assert len(ht) == 19 and set(ht.values()) == {"0"}
    assert {f"Ball_{k}_{side}_Status" for k in range(9) for side in ("Left", "Right")} < set(ht)


@pytest.mark.parametrize("ball, pos, scores", [
    (0, (-1065.0, 0.0), [3, 0]), (7, (1065.0, 0.0), [0, 2]), (3, (-1065.0, 300.0), [1, 0]),
    (3, (-1074.0, 0.0), [1, 0]), (3, (-1075.0, 0.0), [0, 0]),   # r78: x - R >= -1152 is the limit
    (1, (-1114.0, 469.0), [3, 0]), (1, (-1115.0, 469.0), [0, 0]),  # r38: the pocket is wider for it
])
def test_score__value_and_radius_of_each_ball(still, ball, pos, scores):
    """Each ball scores its value (3/2/1) once its own circle (R = 38/58/78) lies inside the pocket."""
    m, run = still
    assert np.asarray(run(_move(m.init(jax.random.key(0)), {ball: pos})).scores).tolist() == scores


def test_score__once_per_pocket_for_each_team(still):
    """A ball scores once per pocket: leaving and re-entering scores nothing more; the other pocket scores it
    once for the other team; the exchange swaps the records with the mirrored balls (no re-scoring)."""
    m, run = still
    s = run(_move(m.init(jax.random.key(0)), {0: (-1065.0, 0.0)}))
    assert np.asarray(s.scores).tolist() == [3, 0] and m.mission_variables(s)["Ball_0_Left_Status"] == "1"
    s = run(_move(s, {0: (-1300.0, 0.0)}))
    s = run(_move(s, {0: (-1065.0, 100.0)}), 5)
    assert np.asarray(s.scores).tolist() == [3, 0]
    s = run(_move(s, {0: (1065.0, 100.0)}))  # the other pocket: once for the right team
    assert np.asarray(s.scores).tolist() == [3, 3] and m.mission_variables(s)["Ball_0_Right_Status"] == "1"
    s = run(_move(s, {0: (1300.0, 0.0), 8: (-1065.0, -100.0)}).replace(remaining_cycles=jnp.asarray(301, jnp.int32)))
    assert bool(s.exchanged) and np.asarray(s.scores).tolist() == [5, 3]
    np.testing.assert_array_equal(np.asarray(s.balls.pos[8]), [1065, 100])  # now in the right pocket: slot 0's
    ht = m.mission_variables(s)
    assert (ht["Ball_8_Right_Status"], ht["Ball_8_Left_Status"], ht["Ball_0_Left_Status"]) == ("1", "0", "1")
    assert np.asarray(run(s, 3).scores).tolist() == [5, 3]


def test_score__first_goal_clock_and_its_swap(still):
    """countl/countr = 100 - RemainingCycles when a half's team first scores; swapped at the exchange."""
    m, run = still
    s = run(_move(m.init(jax.random.key(0)), {7: (1065.0, 0.0)}), 10)
    assert (int(s.rules.count_left), int(s.rules.count_right)) == (0, 100 - 599)
    s = run(_move(s, {1: (-1065.0, 0.0)}))
    assert int(s.rules.count_left) == 100 - 589
    s = run(_move(s, {2: (-1065.0, 200.0)}))  # a second left goal keeps the first clock
    assert int(s.rules.count_left) == 100 - 589
    s = run(s.replace(remaining_cycles=jnp.asarray(301, jnp.int32)))
    assert (int(s.rules.count_left), int(s.rules.count_right)) == (100 - 599, 100 - 589)


@pytest.mark.parametrize("scores, counts, winner", [
    ([3, 1], (0, 0), 0), ([1, 2], (0, 0), 1), ([0, 0], (0, 0), -1),
    ([3, 3], (-400, -500), 0), ([3, 3], (-500, -400), 1), ([3, 3], (-450, -450), 1),
])
def test_game_over__always_ends_with_the_first_goal_tie_break(still, scores, counts, winner):
    """At the whistle the match ends (no clutch time): the score decides, equal non-zero scores go to slot 0
    iff countl > countr (the original's comparison), 0:0 is a draw."""
    m, run = still
    s0 = m.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32),
                                           scores=jnp.asarray(scores, jnp.int32))
    s0 = s0.replace(rules=s0.rules.replace(count_left=jnp.asarray(counts[0], jnp.int32),
                                           count_right=jnp.asarray(counts[1], jnp.int32)))
    s = run(s0)
    assert bool(s.done) and int(s.period) == 0 and int(m.winner(s)) == winner


def test_public_info__equals_the_variables(still):
    """obs.info (RainbowInfo) is what the HtMissionVariables strings say."""
    m, run = still
    s = run(_move(m.init(jax.random.key(0)), {4: (-1065.0, 0.0), 8: (1065.0, 0.0)}))
    info, back = m.public_info(s), m.info_from_variables(m.mission_variables(s))
    assert isinstance(info, RainbowInfo)
    np.testing.assert_array_equal(info.left, back.left)
    np.testing.assert_array_equal(info.right, back.right)
    assert info.left.tolist() == [0, 0, 0, 0, 1, 0, 0, 0, 0] and info.right.tolist()[8] == 1


def test_rainbow__conformance(mission):
    """rainbow_ball_race passes the conformance checker (collisions off: the replays above cover them)."""
    check_mission(mission.replace(collide=no_collisions))


def test_rainbow__names(mission):
    for n in ("rainbow_ball_race", "TheNewMatch2V2BallRace", "抢球博弈"):
        assert urwpg_jax.make(n).name == "rainbow_ball_race"
    assert BALL_VALUES == (3, 3, 3, 1, 1, 1, 1, 2, 2)
    assert [b["radius"] for b in mission.scene()["balls"]] == list(BALL_RADII)


# ------------------------------------------------------------------------------ strategies
@pytest.fixture(scope="module")
def bare(mission):
    """The mission without collisions, one object for the reference Match tests (compiled once)."""
    return mission.replace(collide=no_collisions)


def test_demo__twin_plays_as_the_policy(bare):
    """The 抢球博弈 sample's IStrategy twin and JAX policy give the same match (urwpg compat)."""
    from urwpg_jax.commands.compat import check

    rep = check("demo_rainbow_ball_race", strategies.get("demo_rainbow_ball_race"), mission=bare, seeds=(0,),
                cycles=30)
    assert rep.identical, rep.difference


def test_match__plays_from_a_given_placement(bare):
    """reference.Match(mission, [pocket_pusher, sample], initial=...) starts from the placement; ball 8 (R 58,
    2 points) lies in the right pocket, so the RIGHT team (slot 1) scores 2 in the first cycle."""
    fish = [[-900.0, 600.0, 1.0], [-300.0, -200.0, 0.0], [700.0, 100.0, 3.0], [400.0, -500.0, -2.0]]
    balls = [[-400.0 + 100.0 * k, 800.0] for k in range(8)] + [[1065.0, 0.0]]
    result, _ = placed_match(bare, ["pocket_pusher", "demo_rainbow_ball_race"], fish, balls)
    assert result.cycles == 3 and result.scores == (0, 2)


@pytest.mark.slow  # the CLI compiles the full cycle: nine radii unroll the ball loops (~4 CPU-minutes)
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 抢球博弈 pocket_pusher demo_rainbow_ball_race --seconds 1`` plays the 10 cycles
    and prints the result (0 : 0 is a draw: no clutch-shot time in 抢球博弈)."""
    out = play_cli(capsys, "抢球博弈", ["pocket_pusher", "demo_rainbow_ball_race"])
    assert "rainbow_ball_race: " in out and " 0 : 0 " in out and "winner: none (tie)" in out


@pytest.mark.slow
def test_parametric__scores_against_the_sample():
    """pocket_pusher (slot 0) against the V0/T0 sample, noise on, 8 seeds of a 10-minute match: it scores in
    at least 5 (measured: 7 of these 8, first goals at cycles 3202..5499; 2 before the turn on the spot kept
    a crawl; see its docstring)."""
    from urwpg_jax.rollout import rollout

    m = urwpg_jax.make("rainbow_ball_race")
    pol = strategies.get("pocket_pusher", mission=m)
    r = rollout(m, (pol, strategies.get("demo_rainbow_ball_race")), keys=jax.random.split(jax.random.key(0), 8))
    scored = (np.asarray(r.goal_slots) == 0).any(axis=1)
    assert int(scored.sum()) >= 5, np.asarray(r.scores).tolist()
    assert np.all(np.asarray(r.scores)[:, 1] == 0)  # the sample never scores
