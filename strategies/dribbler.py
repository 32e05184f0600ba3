"""A parametric 带球避障 baseline, built for the original's quirk that strategies are only called in cycles in
which the fish touches something.

The shipped rules read ``Fishes[0].Collision[0]`` every cycle and throw when the fish touched nothing; the
server then skips the strategy calls (spec: ``contacts.aborted``), so a decision stays in force until the
next contact (a wall, an obstacle - a foul -, or the ball). The fish's tail starts overlapping the left wall,
so the first cycle (the server's V0/T7) is a contact and the strategy is called after it, as in the
original. This baseline plans from contact to contact along the walls, by where the fish is:

1. near the start (x < -700, |z| < 600): a left-turning circle (``arc_vcode`` / ``arc_tcode``, V8/T0) that
   meets the left wall at about (-1260, -841) without touching obs4/obs5;
2. on the left wall (centre within ``left_mm``): climb it, aiming ``wall_aim_mm`` into it (the contact holds);
3. on the top wall (within ``top_mm``), left of ``dive_x_mm``: follow it to the right the same way (past
   x = -320 that is the first one-way trip); right of it: turn right at ``turn_vcode`` / ``turn_tcode_r``
   (the tail sweeping the wall keeps the contacts coming) until a contact finds the fish facing at least
   ``dive_deg`` below the horizontal, then dive on a gentle right arc (``dive_vcode``, ``dive_tcode``: V8/T9)
   that holds until the bottom wall, clear of obs9 and obs1;
4. on the bottom wall, left of ``ball_x_mm``: follow it to the right (the second trip at x > 640); right of
   it: turn to face the ball and swim straight at it;
5. at the ball (or anywhere else): push it (:func:`strategies.pushing.strike`) along :data:`BALL_ROUTE`,
   back through the right and left passages and over the black line.
With the default gains the fish finishes the first one-way trip at about cycle 300 and the second at about
530, without a foul; reaching the ball from the bottom wall (the decision holds between contacts, so the fish
must leave a wall already facing it) rarely works yet, so pushing it home is left to tuning (``urwpg tune``).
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

from .pushing import PUSH_GAINS, gains_table, goto, heading_to, length, make_gains_class, strike

NAME = "dribbler"
BALL_ROUTE = np.float32([[900, 780], [0, 780], [0, -780], [-1000, -780]])  # the ball's way home
GAINS = gains_table(PUSH_GAINS, {
    "left_mm": (300.0, 150.0, 450.0),  # a fish centre this close to the left wall is on it
    "arc_vcode": (8.0, 1.0, 14.0),  # the decision at the start (after the first cycle's contact): a circle
    # that meets the left wall at (-1260, -841) in 105 cycles, clear of obs4/obs5
    "arc_tcode": (0.0, 0.0, 6.0),
    "wall_mm": (140.0, 60.0, 300.0),  # a fish centre this close to a wall is on it
    "top_mm": (250.0, 100.0, 400.0),  # a fish centre this close to the top wall is on it (turning there
    # to dive, the tail touches the wall from further away)
    "wall_aim_mm": (120.0, 0.0, 400.0),  # wall following aims this far into the wall
    "follow_vcode": (6.0, 1.0, 14.0),
    "dive_x_mm": (-380.0, -400.0, 300.0),  # leave the top wall right of this
    "face_deg": (8.0, 1.0, 30.0),  # heading error under which the fish swims straight
    "dive_deg": (45.0, 20.0, 85.0),  # the dive starts at a contact facing this far below the horizontal
    "dive_vcode": (8.0, 1.0, 14.0),  # the dive's arc: from (-50, -760) facing 57 deg, V8/T9 meets the
    "dive_tcode": (9.0, 7.0, 11.0),  # bottom wall at (269, 887) in 106 cycles, clear of obs9 and obs1
    "turn_vcode": (2.0, 0.0, 6.0),  # VCode while turning to a new heading (V0 at a wall can pin the tail)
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
    """(called before () bool (a statistic), ball-route index () int32)."""
    del fish_per_team
    return jnp.asarray(False), jnp.zeros((), I32)


def _code(x: jax.Array) -> jax.Array:
    return jnp.clip(jnp.round(x), 0, 15).astype(I32)


def _face(g: Any, theta: jax.Array, want: jax.Array, vcode: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Straight at ``vcode`` once within ``face_deg`` of ``want``, else turn towards it at ``turn_vcode``."""
    d = jnp.mod(want - theta + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    ok = jnp.abs(d) < g.face_deg * F32(np.pi / 180)
    turn = jnp.where(d > 0, _code(g.turn_tcode_r), _code(g.turn_tcode_l))
    return jnp.where(ok, _code(vcode), _code(g.turn_vcode)), jnp.where(ok, 7, turn)


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(1, 2) int32 decisions and the next (called, ball-route index)."""
    _, idx = state  # the plan depends on where the fish is, not on the calls so far
    fish = fish_of(obs.own, 0)
    p, th, ball = fish.pos, fish.theta, obs.ball_pos[0]
    top = p[1] < F32(-1000) + g.top_mm
    bottom = p[1] > F32(1000) - g.wall_mm
    at_ball = length(ball - p) < g.ball_near_mm
    # 5. the ball's route
    route = jnp.asarray(BALL_ROUTE, F32)
    k = route.shape[0]
    cur = route[jnp.clip(idx, 0, k - 1)]
    idx = jnp.where((length(cur - ball) < g.reach_mm) & (idx < k - 1), idx + 1, idx)
    bv, bt, _ = strike(g, fish, ball, route[jnp.clip(idx, 0, k - 1)])
    # 3. the top wall
    fv, ft = goto(g, fish, jnp.stack([p[0] + F32(400), F32(-1000) - g.wall_aim_mm]), g.follow_vcode)
    # the dive: turn right at the wall until a contact finds the fish facing dive_deg or more below the
    # horizontal, then a gentle right arc (it holds until the next contact) down to the bottom wall
    deg = th * F32(180 / np.pi)
    arc = (deg >= g.dive_deg) & (deg <= F32(135))
    dv = jnp.where(arc, _code(g.dive_vcode), _code(g.turn_vcode))
    dt = jnp.where(arc, _code(g.dive_tcode), _code(g.turn_tcode_r))
    tv, tt = jnp.where(p[0] < g.dive_x_mm, fv, dv), jnp.where(p[0] < g.dive_x_mm, ft, dt)
    # 4. the bottom wall
    gv, gt = goto(g, fish, jnp.stack([p[0] + F32(400), F32(1000) + g.wall_aim_mm]), g.follow_vcode)
    uv, ut = _face(g, th, heading_to(p, ball), g.dive_vcode)
    wv, wt = jnp.where(p[0] < g.ball_x_mm, gv, uv), jnp.where(p[0] < g.ball_x_mm, gt, ut)
    # 2. the left wall: climb it (aiming into it) to the top wall; 1. the start
    lv, lt = goto(g, fish, jnp.stack([F32(-1500) - g.wall_aim_mm, p[1] - F32(400)]), g.follow_vcode)
    left = p[0] < F32(-1500) + g.left_mm
    start = (p[0] < F32(-700)) & (jnp.abs(p[1]) < F32(600))
    v = jnp.where(at_ball, bv, jnp.where(top, tv, jnp.where(bottom, wv, jnp.where(
        left, lv, jnp.where(start, _code(g.arc_vcode), bv)))))
    t = jnp.where(at_ball, bt, jnp.where(top, tt, jnp.where(bottom, wt, jnp.where(
        left, lt, jnp.where(start, _code(g.arc_tcode), bt)))))
    return jnp.stack([v, t])[None].astype(I32), (jnp.asarray(True), idx.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=DribblerGains.defaults())
