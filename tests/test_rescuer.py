"""rescuer (急速救援's parametric baseline) in whole matches with noise on.

Measured (strategies/rescuer.py against itself, pose and observation noise on, keys
``jax.random.split(jax.random.key(0), N)``, 2-core CPU): in 2-minute matches (8 seeds, 16 halves) the rescuing
team touches a ball in every half, 30.9-44.5 s after the half starts, and rescues none; in 10-minute matches
(16 seeds, 32 halves) it touches in every half (29-45 s) and rescues one ball in 2 halves, both balls in none.
So it reaches its balls through the gates but does not yet bring them home; the threshold below leaves margin
under what it does, and says nothing of rescues.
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
