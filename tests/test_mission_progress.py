"""Missions' dense progress signals (``Mission.progress``), which shaped search and training climb when the
mission's measure is flat (no ball in a hole yet)."""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import numpy as np

from urwpg_jax.missions.ball_moving import hole_positions


def test_ball_moving__progress_rises_as_balls_near_their_holes():
    """1 with every ball on its own hole; lower the farther they are; a ball on another's hole does not
    count as on its own."""
    m = urwpg_jax.make("ball_moving", noise=False)
    s = m.init(jax.random.key(0))
    holes = hole_positions()
    on = m.place(s, balls=holes.tolist())
    far = m.place(s, balls=(holes + np.float32([600.0, 0.0])).tolist())
    swapped = m.place(s, balls=holes[::-1].tolist())
    p_on, p_far, p_sw, p0 = (float(m.progress(x)[0]) for x in (on, far, swapped, s))
    assert p_on == 1.0
    assert 0.0 <= p_far < p_on and p_sw < p_on
    diag = np.hypot(3000.0, 2000.0)
    assert abs(p_far - (1 - 600.0 / diag)) < 1e-6
    assert p0 < p_on
