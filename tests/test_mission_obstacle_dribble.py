"""带球避障 (``obstacle_dribble``): recorded runs of the original replayed bit for bit, including the
ArgumentOutOfRangeException of ``JudgeFoulingOnPushingBall`` in every cycle the fish touches nothing (the rest
of that cycle is skipped), the one-way trips, the fish and ball fouls with their time jumps, the black line
and time-up; conformance and the parametric baseline.

Pool (3000 x 2000, +Z down): walls of thin rectangles at x = -480 (passage at z < -510) and x = +480
(passage at z > 510); the fish starts at (-1180, 0), the ball at (1030, 0); the black line is x = -500.

Recorded runs (tests/golden/README.md): the harness's scripted run (the fish fouls every ~15 cycles, time
runs out after 9 fouls at cycle 184) and scenes with placements before row 0 (``finishedCountOneWay`` set by
reflection in some): trips 1 and 2 along the course; fish fouls in one-way counts 1, 2 and 3 (and their
repeats after the one-second grace); ball fouls (the ball resting on obs10, the last obstacle) in counts 0
(ball back to (1030, 0), then time-up) and 3 (ball to (0, 0)); the count 2 -> 3 trip; the ball pushed over
the black line.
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
from urwpg_jax.missions.obstacle_dribble import rules_from_private
from urwpg_jax.reference import Match
from urwpg_jax.rollout import rollout
from urwpg_jax.testing import check_mission

NAME = "obstacle_dribble"
TRACES = ["obstacle_dribble_scripted_600", "obstacle_dribble_trips", "obstacle_dribble_foul1",
          "obstacle_dribble_foul2", "obstacle_dribble_foul3", "obstacle_dribble_ballfoul",
          "obstacle_dribble_ballfoul3", "obstacle_dribble_count2", "obstacle_dribble_blackline"]
PV = ("finishedCountOneWay", "finshedTimeOneWay", "presentCollisionCycle", "collisionFlag")


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make(NAME, noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replayed(mission):
    """Every recorded run replayed open-loop from its row 0 (one compile, shared with the Match test)."""
    recs, gs, trajs = R.replay_all(mission, TRACES, rules_from_private)
    return recs, gs, trajs, R.stack(trajs)


def _pv_checks(rec):
    def check(st, row, c):
        pv = R.private(rec, row)
        r = st.rules
        got = [int(r.count), np.asarray(r.times).tolist(), int(r.present), bool(r.flag)]
        want = [pv[k] for k in PV]
        return [] if got == want else [f"cycle {c} rules: ours {got} original {want}"]
    return check


@pytest.mark.parametrize("trace", TRACES)
def test_replay__bit_exact(mission, replayed, trace):
    """Every cycle: fish, ball, flags, tails, clock (with the foul jumps), IsRunning, the counters."""
    recs, gs, trajs, _ = replayed
    i = TRACES.index(trace)
    bad = R.compare(mission, trajs[i], gs[i], ball_obstacle=True, ht_row0=False, done="stopped",
                    checks=_pv_checks(recs[i]))
    assert not bad, bad


def test_replay__throws_where_the_original_threw(replayed):
    """``contacts.aborted`` exactly in the cycles whose rules threw (every cycle without a fish collision)."""
    recs, _, _, traj = replayed
    for i, rec in enumerate(recs):
        n = len(rec["trace"])
        ours = np.flatnonzero(np.asarray(traj.contacts.aborted[i, :n])).tolist()
        assert ours == R.aborted_cycles(rec), TRACES[i]
    assert sum(len(R.aborted_cycles(r)) for r in recs) > 900


def test_replay__fouls_and_endings(replayed):
    """Fish fouls cost 50 cycles and ball fouls 30; the scripted run ends by time after 9 fish fouls, the
    black-line scene by the ball over x = -500."""
    recs, _, _, traj = replayed

    def jumps(i):
        return [e["event"]["from"] - e["event"]["to"] for e in recs[i]["events"]
                if e["event"]["type"] == "remaining_jump"]
    assert jumps(0) == [50] * 9 and int(traj.rules.fouls[0, 184, 0]) == 9
    i = TRACES.index("obstacle_dribble_ballfoul")
    assert jumps(i) == [30] and bool(traj.done[i, 30])
    np.testing.assert_array_equal(np.asarray(traj.balls.pos[i, 8, 0]), [1030, 0])
    i = TRACES.index("obstacle_dribble_ballfoul3")
    np.testing.assert_array_equal(np.asarray(traj.balls.pos[i, 8, 0]), [0, 0])
    i = TRACES.index("obstacle_dribble_blackline")
    assert bool(traj.rules.over_line[i, 30]) and bool(traj.done[i, 30]) and not bool(traj.done[i, 29])


@pytest.fixture(scope="module")
def rules_only():
    """``apply_rules`` alone (given the pass's contacts), jitted once."""
    m = urwpg_jax.make(NAME, noise=False, collide=no_collisions, total_seconds=60)
    return m, jax.jit(lambda s, c: m.apply_rules(s.replace(contacts=c)))


def test_rules__no_collision_throws_and_keeps_only_the_trip(rules_only):
    """With no collision flag the rules stop at ``Collision[0]`` (aborted): a trip before it still counts,
    nothing after it happens (no game over even with the ball over the line and the clock at 0)."""
    m, apply = rules_only
    s = m.place(m.init(jax.random.key(0)), fish=[[-300.0, -760.0, 0.0]], balls=[[-600.0, 0.0]])
    s = s.replace(remaining_cycles=jnp.asarray(0, jnp.int32))
    out = apply(s, s.contacts)
    assert bool(out.contacts.aborted) and int(out.rules.count) == 1 and not bool(out.done)
    touching = s.contacts.replace(fish_pool=jnp.array([True]))
    out = apply(s, touching)
    assert not bool(out.contacts.aborted) and bool(out.done) and bool(out.rules.over_line)


def test_rules__fish_foul_spot_by_count(rules_only):
    """A first flag FISH_OBSTACLE: -50 cycles and the fish to its one-way start (speed kept, VDir 0).
    The fish stands at x = -900, where no one-way trip completes in that cycle (the trip check runs first)."""
    m, apply = rules_only
    spots = {0: (-860, -468, 0.0), 1: (-170, -462, 0.0), 2: (790, 558, np.pi), 3: (-790, -462, np.pi)}
    for count, (x, z, th) in spots.items():
        s = m.place(m.init(jax.random.key(0)), fish=[[-900.0, 0.0, 1.0]])
        s = s.replace(rules=s.rules.replace(count=jnp.asarray(count, jnp.int32)),
                      fish=s.fish.replace(v=jnp.array([100.0], jnp.float32),
                                          vdir=jnp.array([1.0], jnp.float32)))
        out = apply(s, s.contacts.replace(fish_obstacle=jnp.array([True])))
        assert int(out.remaining_cycles) == 600 - 50 and bool(out.rules.flag)
        np.testing.assert_array_equal(np.asarray(out.fish.pos[0]), np.float32([x, z]))
        assert np.float32(out.fish.theta[0]) == np.float32(th) and float(out.fish.vdir[0]) == 0.0
        assert float(out.fish.v[0]) == 100.0


def test_obstacle_dribble__conformance():
    """obstacle_dribble passes the conformance checker (rules with the collision pass off: compile time)."""
    check_mission(urwpg_jax.make(NAME, collide=no_collisions))


@pytest.mark.slow
def test_parametric__does_better_than_idling():
    """With the original's rules the strategy is only called in cycles where the fish touches something. The
    fish's tail starts overlapping the left wall, so the server's V0/T7 first cycle is a contact (as recorded:
    row 1 of every run from the start has the FISH_POOL flag) and the strategy is called after it. From there
    the dribbler baseline goes from contact to contact (an arc to the left wall, up it, right along the top
    wall, an arc down to the bottom wall, right along it) and finishes the first two one-way trips (x > -320
    through the left passage, x > 640 through the right one) within 60 s without a foul; an idle fish never
    moves (measure 0)."""
    rec = R.load("obstacle_dribble_scripted_600")
    assert rec["trace"][1]["fish"][0][12] & R.FISH_POOL and 1 not in R.aborted_cycles(rec)
    m = urwpg_jax.make(NAME, noise=False, total_seconds=60)
    pol = strategies.get(strategies.parametric_for(NAME), mission=m)
    res = rollout(m, (pol,), keys=jax.random.split(jax.random.key(0), 1))
    assert float(res.measure[0, 0]) >= 2.0, np.asarray(res.measure).tolist()
    assert int(res.final.rules.fouls[0, 0]) == 0  # along the walls, clear of every obstacle


def test_reference_match__initial_placement(mission):
    """reference.Match(..., initial=...) starts from the given fish and ball; one strategy plays; the cycles
    without a fish collision are reported as thrown (no strategy call in them)."""
    fish, ball = [-600.0, -700.0, 0.5], [800.0, 300.0]
    result, traj = Match(mission, "dribbler", initial={"fish": [fish], "balls": [ball]}).run(cycles=20)
    st = traj.states
    np.testing.assert_array_equal(np.asarray(st.fish.pos[0, 0]), np.float32(fish[:2]))
    assert np.float32(st.fish.theta[0, 0]) == np.float32(fish[2])
    np.testing.assert_array_equal(np.asarray(st.balls.pos[0, 0]), np.float32(ball))
    aborted = np.flatnonzero(np.asarray(st.contacts.aborted)).tolist()
    assert result.cycles == 20 and result.aborted_cycles == aborted and len(aborted) > 0
    # a thrown cycle keeps the decision in force: what was issued after it is what was issued before it
    for c in aborted:
        if c >= 2:
            np.testing.assert_array_equal(traj.issued[c - 1], traj.issued[c - 2])


@pytest.mark.slow
def test_obstacle_dribble__names_and_cli(capsys):
    """make() by registry, class and menu name; ``urwpg play --mission 带球避障 dribbler`` plays a short match
    and prints the measure and the thrown cycles. The fish touches nothing in cycle 30 (RemainingCycles 0), so
    the time-up test is skipped there and the server's loop stops after cycle 31 (RemainingCycles -1)."""
    for n in (NAME, "SingleFishPushBallAvoidObstacles", "带球避障", f"{NAME}-v0"):
        assert urwpg_jax.make(n).name == NAME
    out = play_cli(capsys, "带球避障", ["dribbler"], seconds=3)
    assert f"{NAME}: " in out and "after 31 cycles" in out and "one-way trips" in out and "threw in 30" in out


def test_layout__as_recorded(mission):
    """The obstacles' vertices and circumcircle radii, the balls' starts and radii equal the recorded ones."""
    R.check_layout(mission, R.load("obstacle_dribble_scripted_600"))
