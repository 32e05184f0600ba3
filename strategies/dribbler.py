"""A parametric 带球避障 baseline, built for the original's quirk that strategies are only called in cycles in
which the fish touches something.

The shipped rules read ``Fishes[0].Collision[0]`` every cycle and throw when the fish touched nothing; the
server then skips the strategy calls (spec: ``contacts.aborted``), so a decision stays in force until the
next contact (a wall, an obstacle - a foul -, or the ball). With the server's V0/T7 first cycle the fish never
moves at all; a rollout with ``initial_decisions="observe"`` lets the first decision act. This baseline plans
from contact to contact along the walls:

1. first call: a left-turning arc (``arc_vcode`` / ``arc_tcode``) from the start to the top wall;
2. on the top wall, left of ``dive_x_mm``: follow the wall to the right, aiming ``wall_aim_mm`` into it so the
   contact holds (past x = -320 that is the first one-way trip); right of it: turn to face the bottom wall
   and, once within ``face_deg`` of straight down, swim straight at ``dive_vcode`` (T7);
3. on the bottom wall, left of ``ball_x_mm``: follow it to the right (the second trip at x > 640); right of
   it: turn to face the ball and swim straight at it;
4. at the ball: push it (:func:`strategies._pusher.strike`) along :data:`BALL_ROUTE`, back through the right
   and left passages and over the black line.
Gains: :data:`GAINS`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.helpers import fish_of
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from ._pusher import PUSH_GAINS, gains_table, goto, heading_to, length, make_gains_class, strike

NAME = "dribbler"
BALL_ROUTE = np.float32([[900, 780], [0, 780], [0, -780], [-1000, -780]])  # the ball's way home
GAINS = gains_table(PUSH_GAINS, {
    "arc_vcode": (8.0, 1.0, 14.0),  # the first decision (from the start to the top wall): a circle that
    # reaches z = -960 in 93 cycles, never right of x = -579 (obs4 is at x = -485)
    "arc_tcode": (1.0, 0.0, 6.0),
    "wall_mm": (140.0, 60.0, 300.0),  # a fish centre this close to a wall is on it
    "wall_aim_mm": (120.0, 0.0, 400.0),  # wall following aims this far into the wall
    "follow_vcode": (6.0, 1.0, 14.0),
    "dive_x_mm": (-100.0, -300.0, 300.0),  # leave the top wall right of this
    "face_deg": (6.0, 1.0, 30.0),  # heading error under which the fish swims straight
    "dive_vcode": (8.0, 1.0, 14.0),
    "turn_tcode_r": (12.0, 8.0, 15.0),  # turning right in place (toward +z)
    "turn_tcode_l": (2.0, 0.0, 6.0),  # turning left in place (toward -z)
    "ball_x_mm": (1030.0, 800.0, 1300.0),  # leave the bottom wall right of this (below the ball)
    "ball_near_mm": (320.0, 150.0, 600.0),  # a ball this close to the fish centre is being handled
})
DribblerGains = make_gains_class("DribblerGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return DribblerGains.bounds()


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array]:
    """(called before () bool, ball-route index () int32)."""
    del fish_per_team
    return jnp.asarray(False), jnp.zeros((), I32)


def _code(x: jax.Array) -> jax.Array:
    return jnp.clip(jnp.round(x), 0, 15).astype(I32)


def _face(g: Any, theta: jax.Array, want: jax.Array, vcode: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Straight at ``vcode`` once within ``face_deg`` of ``want``, else turn in place towards it (V0)."""
    d = jnp.mod(want - theta + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    ok = jnp.abs(d) < g.face_deg * F32(np.pi / 180)
    return jnp.where(ok, _code(vcode), 0), jnp.where(ok, 7, jnp.where(d > 0, _code(g.turn_tcode_r),
                                                                     _code(g.turn_tcode_l)))


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(1, 2) int32 decisions and the next (called, ball-route index)."""
    called, idx = state
    fish = fish_of(obs.own, 0)
    p, th, ball = fish.pos, fish.theta, obs.ball_pos[0]
    top = p[1] < F32(-1000) + g.wall_mm
    bottom = p[1] > F32(1000) - g.wall_mm
    at_ball = length(ball - p) < g.ball_near_mm
    # 4. the ball's route
    route = jnp.asarray(BALL_ROUTE, F32)
    k = route.shape[0]
    cur = route[jnp.clip(idx, 0, k - 1)]
    idx = jnp.where((length(cur - ball) < g.reach_mm) & (idx < k - 1), idx + 1, idx)
    bv, bt, _ = strike(g, fish, ball, route[jnp.clip(idx, 0, k - 1)])
    # 2. the top wall
    fv, ft = goto(g, fish, jnp.stack([p[0] + F32(400), F32(-1000) - g.wall_aim_mm]), g.follow_vcode)
    dv, dt = _face(g, th, F32(np.pi / 2), g.dive_vcode)
    tv, tt = jnp.where(p[0] < g.dive_x_mm, fv, dv), jnp.where(p[0] < g.dive_x_mm, ft, dt)
    # 3. the bottom wall
    gv, gt = goto(g, fish, jnp.stack([p[0] + F32(400), F32(1000) + g.wall_aim_mm]), g.follow_vcode)
    uv, ut = _face(g, th, heading_to(p, ball), g.dive_vcode)
    wv, wt = jnp.where(p[0] < g.ball_x_mm, gv, uv), jnp.where(p[0] < g.ball_x_mm, gt, ut)
    v = jnp.where(at_ball, bv, jnp.where(top, tv, jnp.where(bottom, wv, bv)))
    t = jnp.where(at_ball, bt, jnp.where(top, tt, jnp.where(bottom, wt, bt)))
    v, t = jnp.where(called, v, _code(g.arc_vcode)), jnp.where(called, t, _code(g.arc_tcode))
    return jnp.stack([v, t])[None].astype(I32), (jnp.asarray(True), idx.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=DribblerGains.defaults())
