"""A parametric 障碍越野 baseline: fetch ball 0 and push it along z = -1200 through the gate between the
rectangles at x = 0 to (1900, -1200), then ball 1 along z = +1200 to (1900, 1200).

Phases (policy state): 0 ball 0, 1 ball 1. In each, the fish first follows a route round the round obstacles
(row z = 0 at x = -1000, 0, 1000) at ``lane_mm`` from the row, to the waypoint ``behind_mm`` behind its ball,
then pushes it at the target (:func:`strategies.pushing.strike`); the route is skipped once the fish is within
``engage_mm`` of its ball. The phase moves on when the ball is within ``done_mm`` of its target (or past it in
x). The stages are the referee's private flags, not visible to strategies, so this works from positions only.
Gains: :data:`GAINS` (the push gains of :mod:`strategies.pushing` plus the route's); ``bounds()`` for tuning.
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp

from urwpg_jax.helpers import fish_of
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from .pushing import PUSH_GAINS, gains_table, goto, length, make_gains_class, route_point, strike

NAME = "obstacle_racer"
TARGETS = ((1900.0, -1200.0), (1900.0, 1200.0))
GAINS = gains_table(PUSH_GAINS, {
    "lane_mm": (650.0, 300.0, 950.0),  # the route keeps this far from the row of round obstacles (z = 0)
    "engage_mm": (600.0, 250.0, 1500.0),  # within this of its ball the fish pushes instead of routing
    "done_mm": (15.0, 5.0, 40.0),  # a ball this close to its target (or past it) is done
    "push_vcode": (6.0, 2.0, 14.0),
})
RacerGains = make_gains_class("RacerGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return RacerGains.bounds()


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array]:
    """(phase () int32, route index () int32)."""
    del fish_per_team
    return jnp.zeros((), I32), jnp.zeros((), I32)


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(1, 2) int32 decisions and the next (phase, route index)."""
    phase, idx = state
    fish = fish_of(obs.own, 0)
    target = jnp.asarray(TARGETS, F32)
    tgt = target[jnp.clip(phase, 0, 1)]
    ball = obs.ball_pos[jnp.clip(phase, 0, 1)]
    done = (length(ball - tgt) < g.done_mm) | (ball[0] > tgt[0] + g.done_mm)
    nxt = jnp.where(done & (phase < 2), phase + 1, phase)
    idx = jnp.where(nxt != phase, 0, idx)
    phase = nxt
    k = jnp.clip(phase, 0, 1)
    tgt, ball = target[k], obs.ball_pos[k]
    zs = jnp.where(k == 0, F32(-1), F32(1))
    lane = zs * g.lane_mm
    behind = ball - jnp.stack([g.behind_mm, F32(0)])
    route = jnp.stack([jnp.stack([F32(1500), lane]), jnp.stack([F32(-1000), lane]),
                       jnp.stack([behind[0] - F32(150), ball[1]])])
    wp, idx = route_point(fish.pos, idx, route, g.reach_mm)
    sv, st, _ = strike(g, fish, ball, tgt)
    near = length(fish.pos - ball) < g.engage_mm
    rv, rt = goto(g, fish, wp, g.approach_vcode)
    use_push = near | (idx >= route.shape[0])
    v = jnp.where(phase >= 2, 0, jnp.where(use_push, sv, rv))
    t = jnp.where(phase >= 2, 7, jnp.where(use_push, st, rt))
    return jnp.stack([v, t])[None].astype(I32), (phase.astype(I32), idx.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=RacerGains.defaults())
