"""带球接力 (``relay``): recorded runs of the original replayed bit for bit (trips, fouls, game over,
time-up), hand-built rule scenes, conformance, the demo twin and the parametric baseline.

Pool (3000 x 2000, +Z down)::

      +------------------------------------------------+ z=-1000
      |        upper channel (ball foul in trips 2, 4)  |  fish 1 may not enter (z < -658, |x| < 692)
      |            +==========obs1==========+           |
      | F0              [L zone]+obs2+[R zone]       F1 |  zones 0 < |x| < 692, |z| < 317
      |            +==========obs3==========+           |
      |        lower channel (ball foul in trip 3)      |  fish 0 may not enter (z > 658)
      +------------------------------------------------+ z=+1000

Recorded runs (tests/golden/README.md): the harness's scripted run (600 cycles, no trip) and scenes with
placements before row 0 (some with ``FinishedSingleTripCount`` set by reflection): trip 1 pushed in, then
the clock runs out (the server's loop stops after RemainingCycles -1); both fish fouled in the wrong channel;
the ball in the upper channel in trips 2 and 4 and in the lower one in trip 3; trips 2, 3 and 4 (game over).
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
from urwpg_jax.commands import compat
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.relay import rules_from_private
from urwpg_jax.reference import Match
from urwpg_jax.rollout import rollout
from urwpg_jax.testing import check_mission

NAME = "relay"
TRACES = ["relay_scripted_600", "relay_trip1", "relay_fouls", "relay_foul2up", "relay_trips",
          "relay_foul2low", "relay_trip3", "relay_foul2up3", "relay_final"]


@pytest.fixture(scope="module")
def mission():
    return urwpg_jax.make(NAME, noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replayed(mission):
    """Every recorded run replayed open-loop from its row 0 (one compile, shared with the Match test)."""
    recs, gs, trajs = R.replay_all(mission, TRACES, rules_from_private)
    return recs, gs, trajs, R.stack(trajs)


def _pv_checks(st, row, c):
    want = [row["pv"][0], row["pv"][1]]
    got = [int(st.rules.trips), np.asarray(st.rules.trip_remaining).tolist()]
    return [] if got == want else [f"cycle {c} rules: ours {got} original {want}"]


@pytest.mark.parametrize("trace", TRACES)
def test_replay__bit_exact(mission, replayed, trace):
    """Every cycle: fish, ball, flags, tails, score (= trips), clock, IsRunning, FinishedSingleTripCount."""
    recs, gs, trajs, _ = replayed
    i = TRACES.index(trace)
    bad = R.compare(mission, trajs[i], gs[i], ball_obstacle=True, ht_row0=False, done="stopped",
                    checks=_pv_checks)
    assert not bad, bad


def test_replay__events(replayed):
    """What the scenes were recorded for: trips in the expected cycles, fouls, the last cycle of each run."""
    recs, _, _, traj = replayed

    def trace(name):
        i = TRACES.index(name)
        return jax.tree_util.tree_map(lambda a: a[i, :len(recs[i]["trace"])], traj)

    t1 = trace("relay_trip1")
    assert int(np.argmax(np.asarray(t1.rules.trips) == 1)) == 42 and int(t1.remaining_cycles[-1]) == -1
    assert bool(t1.done[-1]) and not bool(t1.done[-2])  # the server's loop stops after RemainingCycles -1
    fo = trace("relay_fouls")
    np.testing.assert_array_equal(np.asarray(fo.fish.pos[1]), [[-1180, 0], [1180, 0]])  # both fouled at once
    assert int(fo.rules.fouls[-1, 0]) == 2
    fin = trace("relay_final")
    assert int(fin.scores[-1, 0]) == 4 and bool(fin.done[-1]) and len(fin.done) == 2


@pytest.fixture(scope="module")
def rules_only():
    m = urwpg_jax.make(NAME, noise=False, collide=no_collisions, total_seconds=60)
    rest = jnp.array([[[0, 7], [0, 7]]], jnp.int32)
    return m, jax.jit(lambda s: m.step(jax.random.key(0), s, rest))


@pytest.mark.parametrize("trips, ball, counted", [
    (0, (691.0, 316.0), True), (0, (692.0, 0.0), False), (0, (300.0, 317.0), False),
    (0, (-300.0, 0.0), False), (1, (-691.0, -316.0), True), (1, (300.0, 0.0), False), (2, (300.0, 0.0), True),
    (3, (-1.0, 0.0), True)])
def test_trip__zone_limits(rules_only, trips, ball, counted):
    """A trip ends with the ball strictly inside the far zone: 0 < x < 692 (or -692 < x < 0), |z| < 317."""
    m, step = rules_only
    s = m.init(jax.random.key(0))
    s = m.place(s, balls=[ball]).replace(rules=s.rules.replace(trips=jnp.asarray(trips, jnp.int32)))
    out = step(s)
    assert int(out.rules.trips) == trips + counted and int(out.scores[0]) == (trips + 1 if counted else 0)
    assert m.mission_variables(out) == {"FinishedSingleTripCount": str(trips + counted)}


def test_relay__conformance():
    """relay passes the conformance checker (rules with the collision pass off: compile time)."""
    check_mission(urwpg_jax.make(NAME, collide=no_collisions))


def test_demo__twin_matches_its_policy():
    """The template twin (every fish V0/T0) and its JAX policy agree in every cycle and field."""
    m = urwpg_jax.make(NAME, collide=no_collisions, total_seconds=60)
    report = compat.check("demo_relay", mission=m, seeds=(0,), cycles=30)
    assert report.identical, report


@pytest.mark.slow
def test_parametric__does_better_than_idling():
    """The relay_runner baseline finishes at least one trip in 5 minutes (the ball kicked out of its start
    corner beside the centre block, carried through the upper channel and into the right zone); an idle team
    (V0/T7) finishes none."""
    from urwpg_jax.policy import constant_policy

    m = urwpg_jax.make(NAME, noise=False, minutes=5)
    pol = strategies.get(strategies.parametric_for(NAME), mission=m)
    keys = jax.random.split(jax.random.key(0), 1)
    res = rollout(m, (pol,), keys=keys)
    assert float(res.measure[0, 0]) >= 1.0, np.asarray(res.measure).tolist()
    idle = rollout(m, (constant_policy(0, 7),), keys=keys)
    assert float(idle.measure[0, 0]) == 0.0, np.asarray(idle.measure).tolist()


def test_reference_match__initial_placement(mission):
    """reference.Match(..., initial=...) starts both fish and the ball where given; one strategy plays both
    fish; the result reports the trips."""
    fish, ball = [[-900.0, 100.0, 0.0], [900.0, -100.0, 3.0]], [-500.0, 200.0]
    result, traj = Match(mission, "relay_runner", initial={"fish": fish, "balls": [ball]}).run(cycles=10)
    st = traj.states
    np.testing.assert_array_equal(np.asarray(st.fish.pos[0]), np.float32([f[:2] for f in fish]))
    np.testing.assert_array_equal(np.asarray(st.fish.theta[0]), np.float32([f[2] for f in fish]))
    np.testing.assert_array_equal(np.asarray(st.balls.pos[0, 0]), np.float32(ball))
    assert result.cycles == 10 and traj.decisions.shape[1:] == (1, 2, 2) and len(result.measure) == 1


@pytest.mark.slow
def test_relay__names_and_cli(capsys):
    """make() by registry, class and menu name; ``urwpg play --mission 带球接力 relay_runner`` plays a short
    match and prints the measure. At time-up the original only shows a message box, so the server's loop
    plays one more cycle (RemainingCycles -1): 31 cycles in a 3 s match."""
    for n in (NAME, "SpeedRelayWithBallIn12Meter", "带球接力", f"{NAME}-v0"):
        assert urwpg_jax.make(n).name == NAME
    out = play_cli(capsys, "带球接力", ["relay_runner"], seconds=3)
    assert f"{NAME}: " in out and "after 31 cycles" in out and "one-way trips" in out


def test_layout__as_recorded(mission):
    """The obstacles' vertices and circumcircle radii, the balls' starts and radii equal the recorded ones."""
    R.check_layout(mission, R.load("relay_scripted_600"))
