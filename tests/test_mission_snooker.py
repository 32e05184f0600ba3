"""水球斯诺克 (``snooker``): recorded runs of the original replayed bit for bit (pots of reds and colours,
disallowed pots, re-spotting, the colours in order, game over, time-up), conformance, the demo twin and the
parametric baseline.

Pool (4500 x 3000, +Z down); pockets where the rectangles leave gaps along the top and bottom walls::

      |LP|=========obs1=========|MP|=========obs2=========|RP|   z -1500..-1350, pocket if z <= -1408
      |      o8                                               |
      |   F  o7  o6        reds 0-5 (triangle, x 368..569)     |
      |      o9                                               |
      |LP|=========obs3=========|MP|=========obs4=========|RP|   z 1350..1500, pocket if z >= 1408
      LP: -2192 < x < -2158, MP: |x| <= 17, RP: 2158 <= x <= 2192

Recorded runs (tests/golden/README.md): the harness's scripted run (600 cycles, no pot) and scenes with balls
placed in the pockets before row 0 (one handled per cycle, by id): a valid first red, two disallowed reds, a
valid colour after a red (re-spotted), a colour after a colour (disallowed, re-spotted); red then colour;
with no red left (``BallsInFieldFlag`` 0x3C0 by reflection) the colours in order 6, 7, 8, 9 to game over,
and out of order; and a red pushed into the top-middle pocket by the fish, then the clock running out.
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
from urwpg_jax.missions.snooker import rules_from_private
from urwpg_jax.reference import Match
from urwpg_jax.rollout import rollout
from urwpg_jax.testing import check_mission

NAME = "snooker"
TRACES = ["snooker_scripted_600", "snooker_pots", "snooker_alternate", "snooker_endgame", "snooker_badorder",
          "snooker_push"]
PV = ("BallsInFieldFlag", "RemainingCycles", "LastGoaledBallId", "RedBallsGoaledTopHolls",
      "RedBallsGoaledBottomHolls", "ColorBallsGoaledTopHolls", "ColorBallsGoaledBottomHolls")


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
        got = [int(x) for x in (r.flag, r.remaining, r.last, r.red_top, r.red_bottom, r.color_top,
                                r.color_bottom)]
        want = [pv[k] for k in PV]
        return [] if got == want else [f"cycle {c} rules: ours {got} original {want}"]
    return check


@pytest.mark.parametrize("trace", TRACES)
def test_replay__bit_exact(mission, replayed, trace):
    """Every cycle: fish, 10 balls, flags, tails, score, clock, IsRunning, BallsInFieldFlag, the counters."""
    recs, gs, trajs, _ = replayed
    i = TRACES.index(trace)
    bad = R.compare(mission, trajs[i], gs[i], ball_obstacle=True, ht_row0=False, done="stopped",
                    checks=_pv_checks(recs[i]))
    assert not bad, bad


def test_replay__scores_and_game_over(replayed):
    """The scores the scenes were recorded for: 1 then 3 (red, then yellow), 1 then 5 (red, brown), 14 at
    the end of the colours (game over in cycle 4), 0 for colours out of order, 1 for the pushed red."""
    recs, _, _, traj = replayed
    final = {t: int(traj.scores[i, len(recs[i]["trace"]) - 1, 0]) for i, t in enumerate(TRACES)}
    assert final == {"snooker_scripted_600": 0, "snooker_pots": 3, "snooker_alternate": 5,
                     "snooker_endgame": 14, "snooker_badorder": 0, "snooker_push": 1}
    i = TRACES.index("snooker_endgame")
    assert len(recs[i]["trace"]) == 5 and bool(traj.done[i, 4]) and not bool(traj.done[i, 3])
    i = TRACES.index("snooker_push")
    assert int(traj.remaining_cycles[i, len(recs[i]["trace"]) - 1]) == -1  # one cycle at RemainingCycles -1


@pytest.fixture(scope="module")
def rules_only():
    m = urwpg_jax.make(NAME, noise=False, collide=no_collisions, total_seconds=60)
    rest = jnp.array([[[0, 7]]], jnp.int32)
    return m, jax.jit(lambda s: m.step(jax.random.key(0), s, rest))


@pytest.mark.parametrize("x, z, potted", [
    (-2191.0, -1408.0, True), (-2192.0, -1420.0, False), (-2158.0, -1420.0, False), (17.0, -1408.0, True),
    (18.0, -1420.0, False), (2158.0, 1408.0, True), (2192.0, 1450.0, True), (0.0, -1407.0, False)])
def test_pocket__limits(rules_only, x, z, potted):
    """Pocket tests: left open (-2192, -2158), middle |x| <= 17, right closed [2158, 2192]; z <= -1408 or
    z >= 1408. A first red potted scores 1 and is parked outside the pool."""
    m, step = rules_only
    balls = np.asarray(m.spots()).copy()
    balls[0] = (x, z)
    out = step(m.place(m.init(jax.random.key(0)), balls=balls))
    assert int(out.scores[0]) == int(potted)
    assert m.mission_variables(out) == {"BallsInFieldFlag": str(1022 if potted else 1023)}
    if potted:
        assert abs(float(out.balls.pos[0, 1])) == 1587.0


def test_snooker__conformance():
    """snooker passes the conformance checker (rules with the collision pass off: compile time)."""
    check_mission(urwpg_jax.make(NAME, collide=no_collisions))


def test_demo__twin_matches_its_policy():
    """The template twin (V0/T0) and its JAX policy agree in every cycle and field."""
    m = urwpg_jax.make(NAME, collide=no_collisions, total_seconds=60)
    report = compat.check("demo_snooker", mission=m, seeds=(0,), cycles=30)
    assert report.identical, report


@pytest.mark.slow
def test_parametric__does_better_than_idling():
    """The pocketer baseline pots at least one ball in 5 minutes; an idle fish pots none (score 0)."""
    m = urwpg_jax.make(NAME, noise=False, minutes=5)
    pol = strategies.get(strategies.parametric_for(NAME), mission=m)
    res = rollout(m, (pol,), keys=jax.random.split(jax.random.key(0), 1))
    assert float(res.measure[0, 0]) >= 1.0, np.asarray(res.measure).tolist()


def test_reference_match__initial_placement(mission):
    """reference.Match(..., initial=...) starts from the given fish and the ten balls; one strategy plays."""
    balls = np.asarray(mission.spots()).copy()
    balls[0] = (-300.0, 400.0)
    fish = [-1500.0, 200.0, 0.25]
    initial = {"fish": [fish], "balls": balls.tolist()}
    result, traj = Match(mission, "pocketer", initial=initial).run(cycles=10)
    st = traj.states
    np.testing.assert_array_equal(np.asarray(st.fish.pos[0, 0]), np.float32(fish[:2]))
    np.testing.assert_array_equal(np.asarray(st.balls.pos[0]), balls.astype(np.float32))
    assert result.cycles == 10 and len(result.measure) == 1


@pytest.mark.slow
def test_snooker__names_and_cli(capsys):
    """make() by registry, class and menu name; ``urwpg play --mission 水球斯诺克 pocketer`` plays a short
    match and prints the measure. At time-up the original only shows a message box, so the server's loop
    plays one more cycle (RemainingCycles -1): 31 cycles in a 3 s match."""
    for n in (NAME, "MatchSnooker", "水球斯诺克", f"{NAME}-v0"):
        assert urwpg_jax.make(n).name == NAME
    out = play_cli(capsys, "水球斯诺克", ["pocketer"], seconds=3)
    assert f"{NAME}: " in out and "after 31 cycles" in out and "score (red 1, colours 2-5)" in out


def test_layout__as_recorded(mission):
    """The obstacles' vertices and circumcircle radii, the balls' starts and radii equal the recorded ones."""
    R.check_layout(mission, R.load("snooker_scripted_600"))
