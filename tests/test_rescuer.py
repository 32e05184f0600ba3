"""rescuer (急速救援's parametric baseline) in whole matches with noise on, and its ball routing.

Measured (strategies/rescuer.py against itself, pose and observation noise on, keys
``jax.random.split(jax.random.key(0), N)``, 2-core Intel Xeon VM, shared): in 2-minute matches (8 seeds, 16
halves) the rescuing team touches a ball in every half. In 10-minute matches (16 seeds, 32 halves) it rescues
a ball in 27 halves (both balls in 5; 32 balls in all), the first 186-298 s into the half, 10 of them before
250 s. Before the straight lines through the gates, the slide of balls pinned to a wall face and the slower
push (push_vcode 12) it rescued in 7 of those halves (both in 1, 8 balls, 250-299 s in; 2 halves before the
gate approach points). The thresholds below leave margin under what it does now and fail the previous version.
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
    rescue time ``ltime[1]`` / ``rtime[1]`` is noted) in at least 20 of the 32 halves (measured 27; 7 before),
    both balls (``ltime[2]``) in at least 2 (measured 5; 1 before), the first ball within 250 s in at least 5
    (measured 10; 0 before), each within its half and after the team's first touch."""
    m = urwpg_jax.make("rescue", noise=True, total_seconds=600)
    pol = strategies.get("rescuer", mission=m)
    res = rollout(m, (pol, pol), keys=jax.random.split(jax.random.key(0), 16))
    times = np.asarray(res.final.rules.times)  # (B, 2, 3) [ms]: first touch, first and second rescue
    rescued, both = times[:, :, 1] > 0, times[:, :, 2] > 0
    assert int(rescued.sum()) >= 20, times.tolist()
    assert int(both.sum()) >= 2, times.tolist()
    assert int((rescued & (times[:, :, 1] < 250_000)).sum()) >= 5, times.tolist()
    assert (times[:, :, 1:] <= 300_000).all() and (times[:, :, 0][rescued] < times[:, :, 1][rescued]).all(), \
        times.tolist()
    assert (times[:, :, 1][both] <= times[:, :, 2][both]).all(), times.tolist()


def _goal(ball: tuple[float, float], side: float = 1.0, **gains: float) -> np.ndarray:
    from strategies import rescuer

    g = rescuer.RescueGains.from_values(gains)
    b, s = jnp.asarray([ball], jnp.float32), jnp.asarray([side], jnp.float32)
    return np.asarray(rescuer.ball_goal(g, b, s))[0]


def test_ball_goal__straight_through_a_gate_when_the_line_clears_the_wall_end():
    """From its start (-1350, 1050) ball 0's line through the gate point (-550, 150) meets x = -658 at
    |z| 271.5 < line_clear_mm 300: it is pushed on that line to 200 mm past the gate point; the mirrored
    ball 1 mirrored; with line_clear_mm 0 it goes to the approach point (-750, 150) first, as before."""
    d = np.asarray([800.0, -900.0]) / np.hypot(800.0, 900.0)
    np.testing.assert_allclose(_goal((-1350, 1050)), np.asarray([-550.0, 150.0]) + 200 * d, atol=1e-3)
    np.testing.assert_allclose(_goal((-1350, -1050), -1.0), (np.asarray([-550.0, -150.0])
                                                              + 200 * d * [1, -1]), atol=1e-3)
    np.testing.assert_allclose(_goal((-1350, 1050), line_clear_mm=0.0), [-750.0, 150.0])


def test_ball_goal__approach_point_when_the_line_clips_the_wall_end():
    """A ball close before a -+550 gate and far off its line (|z| 978 at the wall) goes to the approach point;
    one within gate_tol_mm of the line goes past the gate on it; in the middle bay a ball at (-350, 150)
    passes x = -108 at z 703 > 608 + 50: straight through (0, 950); at (-250, 150) (z 561 there) first to
    (-200, 950)."""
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
