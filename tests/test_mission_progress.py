"""Missions' dense progress signals (``Mission.progress``), which shaped search and training climb when the
mission's measure is flat (no ball in a hole yet)."""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import numpy as np

from urwpg_jax.missions.ball_moving import hole_positions


def test_ball_moving__progress_rises_as_balls_near_their_holes():
    """0.8 x the balls' closeness to their own holes + 0.2 x the fish's closeness to the nearest ball not in
    a hole: 1 with every ball in its hole; lower the farther they are; a ball on another's hole is not on its
    own; a fish nearer the balls scores more."""
    m = urwpg_jax.make("ball_moving", noise=False)
    s = m.init(jax.random.key(0))
    holes = hole_positions()
    on = m.place(s, balls=holes.tolist())
    on = on.replace(rules=on.rules.replace(in_hole=jax.numpy.ones_like(on.rules.in_hole)))
    far = m.place(s, balls=(holes + np.float32([600.0, 0.0])).tolist())
    swapped = m.place(s, balls=holes[::-1].tolist())
    p_on, p_far, p_sw, p0 = (float(m.progress(x)[0]) for x in (on, far, swapped, s))
    assert p_on == 1.0
    assert 0.0 <= p_far < p_on and p_sw < p_on
    diag = np.hypot(3000.0, 2000.0)
    assert p0 < p_on
    balls = np.asarray(s.balls.pos)
    fish = np.asarray(s.fish.pos)
    near = m.place(s, fish=[[*(balls[k] + np.float32([150.0, 0.0])), 0.0] for k in (0, 1)])
    before = np.min(np.hypot(*(fish[:, None, :] - balls[None]).transpose(2, 0, 1)), axis=1)
    assert before.min() > 150.0 and float(m.progress(near)[0]) > p0  # the fish moved nearer the balls
