"""Registry and the 3v3 referee rules on hand-built scenes (collisions off: they are irrelevant here).

Pitch (3000 x 2000, +Z down), left half shown; the right half mirrors it::

    x=-1500  -1350(-1348 block)  -950       0
      +--------+------------------+---------+  z=-1000
      | corner |                  |         |
      +--+     |  forbidden zone  |         |  z=-500
      |G |     |  x <= -950       |         |
      |O |mouth|  |z| <= 500      |    o    |  ball at kick-off
      |A |x<=-1350, |z|<=200      |         |
      +--+     |                  |         |  z=+500
      | corner |                  |         |
      +--------+------------------+---------+  z=+1000
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax
from urwpg_jax import missions
from urwpg_jax.engine import no_collisions
from urwpg_jax.rules.water_polo import FOUL1, FOUL2, HALF_PI_F, PI_F

F = 3
REST = jnp.tile(jnp.array([0, 7], jnp.int32), (2, F, 1))


@pytest.fixture(scope="module")
def m3() -> missions.Mission:
    return urwpg_jax.make("match3v3", noise=False, collide=no_collisions, minutes=1)


@pytest.fixture(scope="module")
def run(m3: missions.Mission):
    """run(state, n) -> state after n cycles of V0/T7 decisions (one compile for every n)."""

    @jax.jit
    def _run(state, n):
        return jax.lax.fori_loop(0, n, lambda i, s: m3.step(jax.random.key(0), s, REST), state)

    return lambda state, n=1: _run(state, jnp.asarray(n, jnp.int32))


def place(state, fish: dict[int, tuple[float, float]] | None = None, ball: tuple[float, float] | None = None,
          **fields):
    """A copy of ``state`` with fish (flat index -> (x, z)) and ball 0 moved; other fields replaced."""
    pos = np.asarray(state.fish.pos).copy()
    for i, p in (fish or {}).items():
        pos[i] = p
    s = state.replace(fish=state.fish.replace(pos=jnp.asarray(pos, jnp.float32)), **fields)
    if ball is not None:
        s = s.replace(balls=s.balls.replace(pos=s.balls.pos.at[0].set(jnp.asarray(ball, jnp.float32))))
    return s


def test_registry__names_and_unknown_name_lists_known():
    """names() lists the three water-polo missions; an unknown name is an error naming them."""
    assert {"match1v1", "match3v3", "match5v5"} <= set(missions.names())
    with pytest.raises(ValueError, match="match1v1.*match3v3.*match5v5"):
        urwpg_jax.make("match4v4")


def test_make__overrides_length_noise_and_physics():
    """make() sets the match length, the noise flags and the physics variant; bad lengths are refused."""
    m = urwpg_jax.make("match3v3-v0", minutes=3, noise=False, physics="clean")
    assert (m.name, m.total_seconds, m.total_cycles) == ("match3v3", 180, 1800)
    assert not m.params.pose_noise and not m.params.obs_noise and m.params.physics == "clean"
    assert urwpg_jax.make("match1v1").total_seconds == 600
    assert urwpg_jax.make("match5v5").field.length_x == 4500
    with pytest.raises(ValueError, match="total_seconds"):
        urwpg_jax.make("match3v3", total_seconds=-5)


def test_match3v3__init_is_the_kickoff_layout(m3):
    """SetMission: (-1020, 0/135/-135) facing 0, mirror facing pi, ball at 0, VDir 0, clock full."""
    s = m3.init(jax.random.key(0))
    np.testing.assert_array_equal(np.asarray(s.fish.pos), [[-1020, 0], [-1020, 135], [-1020, -135],
                                                           [1020, 0], [1020, 135], [1020, -135]])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), [0, 0, 0, PI_F, PI_F, PI_F])
    assert np.all(np.asarray(s.fish.vdir) == 0) and int(s.remaining_cycles) == 600
    np.testing.assert_array_equal(np.asarray(s.fish.init_phase), [0, 5, 10, 5, 10, 15])
    assert m3.mission_variables(s) == {"CompetitionPeriod": "0"}


@pytest.mark.parametrize("exchanged, left_goal, scorer", [
    (False, True, 1), (False, False, 0), (True, True, 0), (True, False, 1)])
def test_goal__ball_in_goal_scores_once_for_the_other_half(m3, run, exchanged, left_goal, scorer):
    """A ball placed in a goal gives exactly one goal to the team on the other half, then a kick-off reset."""
    s0 = m3.init(jax.random.key(0)).replace(exchanged=jnp.asarray(exchanged))
    s = run(place(s0, ball=(-1420.0 if left_goal else 1420.0, 100.0)))
    expect = [0, 0]
    expect[scorer] = 1
    assert np.asarray(s.scores).tolist() == expect
    np.testing.assert_array_equal(np.asarray(s.balls.pos[0]), [0, 0])
    left = np.asarray(s.fish.pos[:, 0]) < 0
    assert left.tolist() == ([False] * 3 + [True] * 3 if exchanged else [True] * 3 + [False] * 3)
    assert np.all(np.asarray(s.fish.tail) == 0)  # the goal message box straightens the tails
    s2 = run(s, 5)
    assert np.asarray(s2.scores).tolist() == expect  # no second goal


def test_goal__edge_of_the_mouth(m3, run):
    """Goal test thresholds: x <= -1408 and |z| <= 142 score; one mm outside does not."""
    s0 = m3.init(jax.random.key(0))
    assert int(run(place(s0, ball=(-1408.0, 142.0))).scores[1]) == 1
    assert int(run(place(s0, ball=(-1407.0, 0.0))).scores.sum()) == 0
    assert int(run(place(s0, ball=(-1420.0, 143.0))).scores.sum()) == 0


def test_foul1__three_defenders_51_cycles(m3, run):
    """Three defenders in their forbidden zone with the ball there: no foul after 50 cycles, a foul at 51."""
    s0 = place(m3.init(jax.random.key(0)), fish={0: (-1200.0, -300.0), 1: (-1200.0, 0.0), 2: (-1200.0, 300.0)},
               ball=(-1100.0, 0.0))
    s50 = run(s0, 50)
    assert np.all(np.asarray(s50.rules.foul_flag) == 0)
    assert np.asarray(s50.rules.forbidden_count).tolist() == [50, 50, 50, 0, 0, 0]
    s51 = run(s50)
    assert np.asarray(s51.rules.foul_flag).tolist() == [FOUL1, 0, 0, 0, 0, 0]  # equal counts: the first
    assert np.asarray(s51.rules.fouls).tolist() == [1, 0]
    # 10 s penalty spot: x = -1 * 1 * 2 * BW, z = Top - BL/2, heading pi/2
    np.testing.assert_array_equal(np.asarray(s51.fish.pos[0]), [-90, -1080])
    assert np.float32(s51.fish.theta[0]) == HALF_PI_F
    assert np.all(np.asarray(s51.fish.tail) == 0)


def test_foul1__minimum_bug_picks_last_below_first(m3, run):
    """Counts 60/55/58: the original picks fish 2 (last below the first's count), not fish 1 (the minimum)."""
    s0 = place(m3.init(jax.random.key(0)), fish={0: (-1200.0, -300.0), 1: (-1200.0, 0.0), 2: (-1200.0, 300.0)},
               ball=(-1100.0, 0.0))
    s0 = s0.replace(rules=s0.rules.replace(forbidden_count=jnp.array([59, 54, 57, 0, 0, 0], jnp.int32)))
    assert np.asarray(run(s0).rules.foul_flag).tolist() == [0, 0, FOUL1, 0, 0, 0]


def test_foul1__two_defenders_never_foul(m3, run):
    """Two defenders may stay in the zone (the rule needs three)."""
    s0 = place(m3.init(jax.random.key(0)), fish={0: (-1200.0, -300.0), 1: (-1200.0, 0.0), 2: (-900.0, -135.0)},
               ball=(-1100.0, 0.0))  # fish 2 just outside (the kick-off spot x=-1020 is inside the zone)
    assert np.all(np.asarray(run(s0, 80).rules.foul_flag) == 0)


def test_foul2__goalkeeper_in_mouth_and_penalty_length(m3, run):
    """A defender in its goal mouth for 51 cycles is fouled, re-placed for 99 cycles, released at the 100th."""
    s0 = place(m3.init(jax.random.key(0)), fish={3: (1400.0, 0.0), 4: (800.0, 135.0), 5: (800.0, -135.0)},
               ball=(1100.0, 300.0))  # fish 4, 5 out of the zone so foul 1 stays quiet
    s50 = run(s0, 50)
    assert np.all(np.asarray(s50.rules.foul_flag) == 0)
    s51 = run(s50)
    assert np.asarray(s51.rules.foul_flag).tolist() == [0, 0, 0, FOUL2, 0, 0]
    np.testing.assert_array_equal(np.asarray(s51.fish.pos[3]), [90, -1080])  # right team: flag +1
    s149 = run(s51, 98)
    assert int(s149.rules.foul_flag[3]) == FOUL2 and int(s149.rules.fouled_cycles[3]) == 99
    s150 = run(s149)
    assert int(s150.rules.foul_flag[3]) == 0


def test_dead_ball__corner_scramble(m3, run):
    """Both teams by the ball in a corner: the counter rises per fish iteration; dead ball in cycle 18."""
    s0 = place(m3.init(jax.random.key(0)), fish={0: (-1300.0, -850.0), 3: (-1200.0, -930.0)},
               ball=(-1300.0, -930.0))
    s1 = run(s0)
    assert int(s1.rules.dead_ball_duration) == 3  # both touched from fish 3 on: fish 3, 4, 5
    s17 = run(s1, 16)
    assert int(s17.rules.dead_ball_duration) == 99 and int(s17.rules.dead_balls) == 0
    s18 = run(s17)
    assert int(s18.rules.dead_balls) == 1
    np.testing.assert_array_equal(np.asarray(s18.balls.pos[0]), [-750, -500])
    assert float(s18.balls.v[0]) == 0
    np.testing.assert_array_equal(np.asarray(s18.fish.pos), [[-968, -635], [-968, -500], [-968, -365],
                                                             [-532, -635], [-532, -500], [-532, -365]])
    np.testing.assert_array_equal(np.asarray(s18.fish.theta), [0, 0, 0, PI_F, PI_F, PI_F])
    assert int(run(s18).rules.dead_ball_duration) == 0


def test_game_over__tie_goes_to_clutch_time_and_first_goal_ends(m3, run):
    """A tie at the whistle starts clutch-shot time (period 3, 300 s); the first goal then ends the match."""
    s0 = m3.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32),
                                           scores=jnp.array([2, 2], jnp.int32))
    s = run(s0)
    assert (int(s.period), int(s.total_seconds), int(s.remaining_cycles), bool(s.done)) == (3, 300, 3000, False)
    assert m3.mission_variables(s) == {"CompetitionPeriod": "3"}
    s = run(place(s, ball=(1420.0, 0.0)))
    assert np.asarray(s.scores).tolist() == [3, 2] and bool(s.done)
    np.testing.assert_array_equal(np.asarray(s.balls.pos[0]), [1420, 0])  # no reset after the golden goal
    frozen = run(s, 5)
    assert int(frozen.remaining_cycles) == int(s.remaining_cycles)  # a finished match absorbs steps


def test_game_over__winner_ends_and_tied_clutch_is_a_draw(m3, run):
    """Different scores at the whistle end the match; a tie at the end of clutch time ends it as a draw."""
    s0 = m3.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(1, jnp.int32))
    assert bool(run(s0.replace(scores=jnp.array([1, 0], jnp.int32))).done)
    s = run(s0.replace(period=jnp.asarray(3, jnp.int32)))
    assert bool(s.done) and np.asarray(s.scores).tolist() == [0, 0]


def test_half_court_exchange__swaps_sides_at_half_time(m3, run):
    """At RemainingCycles == 300 of 600 the halves swap: slot 1 starts on the left facing 0."""
    s0 = m3.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(301, jnp.int32))
    s = run(place(s0, fish={0: (100.0, 100.0)}))
    assert bool(s.exchanged) and int(s.remaining_cycles) == 300
    np.testing.assert_array_equal(np.asarray(s.fish.pos[:, 0]), [1020, 1020, 1020, -1020, -1020, -1020])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), [PI_F, PI_F, PI_F, 0, 0, 0])
    assert bool(run(s, 3).exchanged)  # fires once: no toggle back


def test_match3v3__conformance(m3):
    """match3v3 passes the library conformance checker (jit, vmap, dtypes, absorbing, keys)."""
    from urwpg_jax.testing import check_mission

    check_mission(urwpg_jax.make("match3v3", collide=no_collisions))
