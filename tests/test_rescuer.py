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
