"""水球1VS1 and 水球5VS5 on the shared rule machinery (collisions off: irrelevant to these rules)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import urwpg_jax
from urwpg_jax.engine import no_collisions
from urwpg_jax.rules.water_polo import FOUL2, FOUL3, HALF_PI_F
from urwpg_jax.testing import check_mission


def _runner(m):
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (2, m.fish_per_team, 1))

    @jax.jit
    def run(state, n):
        return jax.lax.fori_loop(0, n, lambda i, s: m.step(jax.random.key(0), s, rest), state)

    return lambda s, n=1: run(s, jnp.asarray(n, jnp.int32))


def test_match1v1__foul2_penalty_is_8_seconds():
    """1v1: a keeper in its mouth 51 cycles is fouled; the penalty (TimesFouled 8000 ms) ends at cycle 80."""
    m = urwpg_jax.make("match1v1", noise=False, collide=no_collisions, minutes=1)
    run = _runner(m)
    s = m.init(jax.random.key(0))
    s = s.replace(fish=s.fish.replace(pos=s.fish.pos.at[0].set(jnp.array([-1400.0, 0.0], jnp.float32))),
                  balls=s.balls.replace(pos=jnp.array([[-1100.0, 300.0]], jnp.float32)))
    s = run(s, 51)
    assert np.asarray(s.rules.foul_flag).tolist() == [FOUL2, 0]
    np.testing.assert_array_equal(np.asarray(s.fish.pos[0]), [-45 * 2, -1080])
    s = run(s, 78)
    assert int(s.rules.foul_flag[0]) == FOUL2
    assert int(run(s).rules.foul_flag[0]) == 0


def test_match5v5__foul3_and_alternating_penalty_spots():
    """5v5: left defenders 1 and 2 beyond x=+500 are fouled (foul 3) and sit at x = 0, +90 on the top line.

    (0.25 + 0.5(k-0.5)(-1)^k) * 2BW for k = 1, 2; the original parks its first FOUL3 fish at x = 0 in the
    recorded match5v5_chase_600.)"""
    m = urwpg_jax.make("match5v5", noise=False, collide=no_collisions, minutes=1)
    run = _runner(m)
    s = m.init(jax.random.key(0))
    np.testing.assert_array_equal(np.asarray(s.fish.pos[3:5]), [[-320, 90], [-320, -90]])
    s = s.replace(fish=s.fish.replace(pos=s.fish.pos.at[1].set(jnp.array([600.0, 300.0], jnp.float32))
                                      .at[2].set(jnp.array([700.0, -300.0], jnp.float32))))
    s = run(s)
    assert np.asarray(s.rules.foul_flag).tolist() == [0, FOUL3, FOUL3] + [0] * 7
    np.testing.assert_array_equal(np.asarray(s.fish.pos[1:3]), [[0, -1580], [90, -1580]])
    assert np.all(np.asarray(s.fish.theta[1:3]) == HALF_PI_F)
    assert np.asarray(s.rules.fouls).tolist() == [2, 0]


def test_match5v5__tied_clutch_goes_to_shootout():
    """5v5: a tie at the end of clutch time starts shoot-out time (period 4, 180 s, shoot-out layout)."""
    m = urwpg_jax.make("match5v5", noise=False, collide=no_collisions, minutes=1)
    s = m.init(jax.random.key(0)).replace(period=jnp.asarray(3, jnp.int32), remaining_cycles=jnp.asarray(1, jnp.int32))
    s = _runner(m)(s)
    assert (int(s.period), int(s.remaining_cycles), bool(s.done)) == (4, 1800, False)
    assert m.mission_variables(s) == {"CompetitionPeriod": "4"}
    np.testing.assert_array_equal(np.asarray(s.fish.pos[5:8, 1]), [1440, 1305, 1170])


def test_match1v1__conformance():
    """match1v1 passes the conformance checker."""
    check_mission(urwpg_jax.make("match1v1", collide=no_collisions))


def test_match5v5__conformance():
    """match5v5 passes the conformance checker."""
    check_mission(urwpg_jax.make("match5v5", collide=no_collisions))
