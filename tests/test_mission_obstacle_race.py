"""障碍越野 (``obstacle_race``): recorded runs of the original replayed bit for bit, the course's stages, the
round-obstacle exception, conformance and the parametric baseline.

Pool (4500 x 3000, +Z down), as recorded (``inputs.obstacles``)::

      o ball 0 (-1600,-1200)   [obs5 (0,-1350)] [obs6 (0,-1050)]    * target 0 (1900,-1200)
          (obs2 -1000,0)         (obs1 0,0)       (obs3 1000,0)   <-F (1600,0)
      o ball 1 (-1600, 1200)   [obs7 (0, 1050)] [obs4 (0, 1350)]    * target 1 (1900, 1200)

Recorded runs (tests/golden/README.md): the harness's scripted run (600 cycles, no stage reached), four
scenes against the round obstacles (head-on, offset, from below while turning, diagonal with a tail sweep;
the offset, below and diagonal ones throw ArgumentOutOfRangeException in 18, 17 and 2 cycles) and the four
stages of the course (touch ball 0 at cycle 96, ball 0 home at 97, touch ball 1 at 377, ball 1 home at
378: RemainingCycles 0, game over).
"""

from __future__ import annotations

import _mission_replay as R  # noqa: N812
from _mission_replay import play_cli
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.obstacle_race import RaceRules
from urwpg_jax.reference import Decision, Match
from urwpg_jax.rollout import rollout
from urwpg_jax.testing import check_mission

NAME = "obstacle_race"
TRACES = ["obstacle_race_scripted_600", "obstacle_race_headon", "obstacle_race_offset", "obstacle_race_below",
          "obstacle_race_diag", "obstacle_race_goals"]


def rules_from(pv: dict) -> RaceRules:
    return RaceRules(touch=jnp.asarray(pv["touch"], jnp.int32), goal=jnp.asarray(pv["goal"], jnp.int32),
                     finished_cycle=jnp.zeros((), jnp.int32))


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make(NAME, noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replayed(mission):
    """Every recorded run replayed open-loop from its row 0 (one compile, shared with the Match test)."""
    recs, gs, trajs = R.replay_all(mission, TRACES, rules_from)
    return recs, gs, trajs, R.stack(trajs)


def _pv_checks(st, row, c):
    pv = {"touch": row["pv"][0], "goal": row["pv"][1]}
    got = {"touch": np.asarray(st.rules.touch).tolist(), "goal": np.asarray(st.rules.goal).tolist()}
    return [] if got == pv else [f"cycle {c} rules: ours {got} original {pv}"]


@pytest.mark.parametrize("trace", TRACES)
def test_replay__bit_exact(mission, replayed, trace):
    """Every cycle of the recorded run: fish, balls, flags, tails, clock, IsRunning, the stage flags."""
    _, gs, trajs, _ = replayed
    i = TRACES.index(trace)
    bad = R.compare(mission, trajs[i], gs[i], ball_obstacle=True, ht_row0=False, done="stopped",
                    checks=_pv_checks)
    assert not bad, bad


def test_replay__throws_where_the_original_threw(replayed):
    """``contacts.aborted`` in exactly the cycles the original's round-obstacle routine threw (37 in all)."""
    recs, _, _, traj = replayed
    total = 0
    for i, rec in enumerate(recs):
        n = len(rec["trace"])
        ours = np.flatnonzero(np.asarray(traj.contacts.aborted[i, :n])).tolist()
        assert ours == R.aborted_cycles(rec), TRACES[i]
        total += len(ours)
    assert total == 37


def test_replay__the_course_stages_and_game_over(replayed):
    """The goals scene: the stage flags rise one cycle apart, each with a message box; stage 4 sets
    RemainingCycles to 0 and ends the match in the same cycle."""
    recs, _, _, traj = replayed
    i = TRACES.index("obstacle_race_goals")
    touch, goal = np.asarray(traj.rules.touch[i]), np.asarray(traj.rules.goal[i])
    first = [int(np.argmax(a)) for a in (touch[:, 0], goal[:, 0], touch[:, 1], goal[:, 1])]
    assert first == [96, 97, 377, 378]
    assert int(traj.remaining_cycles[i, 378]) == 0 and bool(traj.done[i, 378]) and not bool(traj.done[i, 377])
    assert np.asarray(traj.rules.finished_cycle[i, 378]) == 378


class _Recorded:
    """An IStrategy replaying a recorded run's decisions: after cycle k (RemainingCycles = rem0 - k) it
    returns row k's ``dec``, and it notes the cycles it was called in."""

    def __init__(self, rec: dict) -> None:
        self.rows, self.rem0, self.called = rec["trace"], rec["trace"][0]["rem"], []

    def GetTeamName(self) -> str:  # noqa: N802
        return "Recorded"

    def GetDecision(self, mission, teamId):  # noqa: N802, N803
        k = self.rem0 - mission.CommonPara.RemainingCycles
        self.called.append(k)
        return [Decision(*self.rows[k]["fish"][0][10:12])]


def test_reference_match__throws_and_skips_the_strategy_call(mission):
    """Through ``reference.Match`` (the server's loop): the offset scene against the round obstacle obs3,
    placed with ``initial=``, throws in exactly the recorded cycles; in those the strategy is not called (its
    last decision stays in force), in every other cycle it is; the fish follows the recorded path."""
    rec = R.load("obstacle_race_offset")
    row0 = rec["trace"][0]
    strategy = _Recorded(rec)
    match = Match(mission, strategy, initial={"fish": [row0["fish"][0][:3]]})
    n = len(rec["trace"]) - 1
    result, traj = match.run(cycles=n)
    thrown = R.aborted_cycles(rec)
    assert len(thrown) == 18 and result.aborted_cycles == thrown
    assert strategy.called == [c for c in range(1, n + 1) if c not in thrown]
    assert "threw in 18 cycle(s)" in result.summary()
    want = R.f32([[r["fish"][0][0], r["fish"][0][1]] for r in rec["trace"]])
    np.testing.assert_array_equal(np.asarray(traj.states.fish.pos[:, 0]), want)


def test_obstacles__as_recorded(mission):
    """The rectangles' vertices and the round obstacles' centres and radii equal the recorded ones."""
    rec = R.load(TRACES[0])["inputs"]["obstacles"]
    ob = mission.obstacles
    rects, rounds = rec["ObstaclesRect"], rec["ObstaclesRound"]
    np.testing.assert_array_equal(np.asarray(ob.rect), R.f32([r["PolygonVertices"] for r in rects]))
    np.testing.assert_array_equal(np.asarray(ob.round_center), R.f32([r["PositionMm"] for r in rounds]))
    assert np.asarray(ob.round_radius).tolist() == [r["RadiusMm"] for r in rounds]
    assert np.asarray(ob.rect_radius).tolist() == [r["CircumcircleRadiusMm"] for r in rects]


@pytest.fixture(scope="module")
def rules_only():
    """One cycle with the collision pass off (the rules alone), jitted once."""
    m = urwpg_jax.make(NAME, noise=False, collide=no_collisions, total_seconds=60)
    rest = jnp.array([[[0, 7]]], jnp.int32)
    return m, jax.jit(lambda s: m.step(jax.random.key(0), s, rest))


def test_stage__a_ball_at_its_target_counts_only_after_its_touch(rules_only):
    """Ball 0 placed 22 mm from (1900,-1200) (the limit: dx^2+dz^2 <= 484): nothing while untouched; with
    ``touch[0]`` set, stage 2 in the next cycle; 23 mm away never."""
    m, step = rules_only
    s0 = m.place(m.init(jax.random.key(0)), balls=[[1878.0, -1200.0], [-1600.0, 1200.0]])
    assert np.asarray(step(s0).rules.goal).tolist() == [0, 0]
    s1 = s0.replace(rules=s0.rules.replace(touch=jnp.array([1, 0], jnp.int32)))
    out = step(s1)
    assert np.asarray(out.rules.goal).tolist() == [1, 0]
    assert np.all(np.asarray(out.fish.tail) == 0)  # the stage's message box straightens the tail
    far = s1.replace(balls=s1.balls.replace(pos=s1.balls.pos.at[0].set(jnp.array([1877.0, -1200.0],
                                                                                  jnp.float32))))
    assert np.asarray(step(far).rules.goal).tolist() == [0, 0]


def test_stage__time_up_ends_the_race(rules_only):
    """RemainingCycles reaching 0 ends the match (IsRunning = false) with the stages where they are."""
    m, step = rules_only
    s = step(m.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32)))
    assert bool(s.done) and int(s.remaining_cycles) == 0 and float(m.measure(s)[0]) == 0.0


def test_obstacle_race__conformance():
    """obstacle_race passes the conformance checker (rules with the collision pass off: compile time)."""
    check_mission(urwpg_jax.make(NAME, collide=no_collisions))


@pytest.mark.slow
def test_parametric__does_better_than_idling():
    """The obstacle_racer baseline reaches at least the first stage (touching ball 0) in 3 minutes, where
    an idle fish (nothing ever moves) stays at 0."""
    m = urwpg_jax.make(NAME, noise=False, minutes=3)
    pol = strategies.get(strategies.parametric_for(NAME), mission=m)
    res = rollout(m, (pol,), keys=jax.random.split(jax.random.key(0), 1))
    assert float(res.measure[0, 0]) >= 1.0, np.asarray(res.measure).tolist()


@pytest.mark.slow
def test_obstacle_race__names_and_cli(capsys):
    """make() by registry, class and menu name; ``urwpg play --mission 障碍越野 obstacle_racer`` plays a short
    match through reference.Match and prints the mission's measure."""
    for n in (NAME, "MatchObstacleRacing", "障碍越野", f"{NAME}-v0"):
        assert urwpg_jax.make(n).name == NAME
    out = play_cli(capsys, "障碍越野", ["obstacle_racer"], seconds=3)
    assert f"{NAME}: " in out and "after 30 cycles" in out and "stages of the course done" in out
