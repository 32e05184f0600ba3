"""rescuer (急速救援's parametric baseline) in whole matches with noise on.

Measured (strategies/rescuer.py against itself, pose and observation noise on, keys
``jax.random.split(jax.random.key(0), N)``, 2-core CPU): in 2-minute matches (8 seeds, 16 halves) the
rescuing team touches a ball in every half (a ball needs most of a 5-minute half to cross the three gates).
In 10-minute matches (16 seeds, 32 halves) it rescues a ball in 7 halves (both balls in 1; 8 balls in all,
250-299 s into the half), and at the end of the second halves 30 of the 32 balls are past the x = 0 gate
(15 past x = 550). Before the gate approach points and the wider push cone (the route straight past each
gate, cone 0.45 / 25 mm) it rescued in 2 of those 32 halves (25 and 10 balls), balls sticking on the wall
ends beside the -+550 gates. The thresholds below leave margin under what it does now and fail the old route.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
import urwpg_jax
from urwpg_jax.rollout import rollout

SEEDS = 8


@pytest.mark.slow
def test_rescuer_reaches_its_balls_with_noise():
    """In 8 noisy 2-minute matches (60-s halves; each team rescues in one half) the rescuing team touches a
    ball (its first-touch time ``ltime[0]`` / ``rtime[0]`` is noted) in at least 14 of the 16 halves (measured
    16)."""
    m = urwpg_jax.make("rescue", noise=True, total_seconds=120)
    pol = strategies.get("rescuer", mission=m)
    res = rollout(m, (pol, pol), keys=jax.random.split(jax.random.key(0), SEEDS))
    first_touch = np.asarray(res.final.rules.times)[:, :, 0]  # (B, 2) [ms], 0: never
    assert int((first_touch > 0).sum()) >= 14, first_touch.tolist()
    assert (first_touch <= 60_000).all(), first_touch.tolist()


@pytest.mark.slow
def test_rescuer_rescues_with_noise():
    """In 16 noisy 10-minute matches (300-s halves) the rescuing team brings a ball into the zone (its first
    rescue time ``ltime[1]`` / ``rtime[1]`` is noted) in at least 4 of the 32 halves (measured 7; 2 before the
    gate approach points), each within its half."""
    m = urwpg_jax.make("rescue", noise=True, total_seconds=600)
    pol = strategies.get("rescuer", mission=m)
    res = rollout(m, (pol, pol), keys=jax.random.split(jax.random.key(0), 16))
    times = np.asarray(res.final.rules.times)  # (B, 2, 3) [ms]: first touch, first and second rescue
    rescued = times[:, :, 1] > 0
    assert int(rescued.sum()) >= 4, times.tolist()
    assert (times[:, :, 1] <= 300_000).all() and (times[:, :, 0][rescued] < times[:, :, 1][rescued]).all(), \
        times.tolist()


def _goal(ball: tuple[float, float], side: float = 1.0, **gains: float) -> np.ndarray:
    from strategies import rescuer

    g = rescuer.RescueGains.from_values(gains)
    return np.asarray(rescuer.ball_goal(g, jnp.asarray([ball], jnp.float32), jnp.asarray([side], jnp.float32)))[0]


def test_ball_goal__straight_through_a_gate_when_the_line_clears_the_wall_end():
    """From its start (-1350, 1050) ball 0's line through the gate point (-550, 150) meets x = -658 at
    |z| 271.5 < line_clear_mm 300: it is pushed on that line to 200 mm past the gate point; the mirrored ball 1
    mirrored; with line_clear_mm 0 it goes to the approach point (-750, 150) first, as before."""
    d = np.asarray([800.0, -900.0]) / np.hypot(800.0, 900.0)
    np.testing.assert_allclose(_goal((-1350, 1050)), np.asarray([-550.0, 150.0]) + 200 * d, atol=1e-3)
    np.testing.assert_allclose(_goal((-1350, -1050), -1.0), (np.asarray([-550.0, -150.0])
                                                              + 200 * d * [1, -1]), atol=1e-3)
    np.testing.assert_allclose(_goal((-1350, 1050), line_clear_mm=0.0), [-750.0, 150.0])


def test_ball_goal__approach_point_when_the_line_clips_the_wall_end():
    """A ball close before a -+550 gate and far off its line (|z| 978 at the wall) goes to the approach point;
    one within gate_tol_mm of the line goes past the gate on it; in the middle bay a ball at (-350, 150) passes
    x = -108 at z 703 > 608 + 50: straight through (0, 950); at (-250, 150) (z 561 there) first to (-200, 950)."""
    np.testing.assert_allclose(_goal((-700, 1300)), [-750.0, 150.0])
    np.testing.assert_allclose(_goal((-900, 250)), [-350.0, 150.0])
    d = np.asarray([350.0, 800.0]) / np.hypot(350.0, 800.0)
    np.testing.assert_allclose(_goal((-350, 150)), np.asarray([0.0, 950.0]) + 200 * d, atol=1e-3)
    np.testing.assert_allclose(_goal((-250, 150)), [-200.0, 950.0])
    np.testing.assert_allclose(_goal((-100, 1000)), [200.0, 950.0])  # lined: past the gate


def test_ball_goal__a_ball_pinned_to_the_wall_behind_it_slides_along_the_face():
    """A ball within pin_gap_mm (40) of the face of the wall behind it (x = 0's right face at 108 for its
    centre) is slid to 100 mm off the face, 100 mm past the open end (|z| 550 + 100) on its side of z; at the
    -+550 walls (|z| > 400) towards the gate (|z| 400 - 100); farther off the face it goes on normally."""
    np.testing.assert_allclose(_goal((130, 300)), [208.0, 650.0])
    np.testing.assert_allclose(_goal((130, -20)), [208.0, -650.0])
    np.testing.assert_allclose(_goal((-440, -665), -1.0), [-342.0, -300.0])
    np.testing.assert_allclose(_goal((690, 900)), [758.0, 300.0])
    assert _goal((200, 300))[0] > 500  # 92 mm off the face: towards the gate at x = 550
