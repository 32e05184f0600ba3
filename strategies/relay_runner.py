"""A parametric 带球接力 baseline: fish 0 carries the ball left -> right through the upper channel (trips 1
and 3), fish 1 right -> left through the lower channel (trips 2 and 4); the other fish waits on its side.

The ball follows a route of waypoints (``BALL_ROUTES``: out of the centre, into the channel, along it, out and
into the far zone) and the active fish pushes it at the current one (:func:`strategies._pusher.strike`); the
route index (policy state) moves on when the ball is within ``reach_mm`` of its waypoint and restarts with
each trip (``FinishedSingleTripCount`` from ``obs.info``). Each fish keeps out of the other's channel (the
rules' foul 1), and the ball goes through the channel its trip allows (foul 2). A ball wedged between a
channel wall and the centre block (where it starts) is first pushed into the corner, which squeezes it out
along the wall. Gains: :data:`GAINS`.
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

from ._pusher import PUSH_GAINS, gains_table, goto, length, make_gains_class, strike

NAME = "relay_runner"
# (trip parity, waypoint, [x, z]): the rightward route (trips 1, 3) uses the upper channel (z < 0); the
# leftward route (trips 2, 4) mirrors it through the lower channel.
_RIGHT = np.float32([[-900, -300], [-950, -800], [0, -800], [900, -800], [950, -300], [480, -80]])
BALL_ROUTES = np.stack([_RIGHT, -_RIGHT])  # (2, K, 2)
WAIT = np.float32([[-1250, -200], [1250, 200]])  # where the idle fish waits
GAINS = gains_table(PUSH_GAINS, {
    "lane_z_mm": (800.0, 700.0, 900.0),  # the channel's centre line |z|
    "wait_vcode": (6.0, 1.0, 14.0),  # VCode of the idle fish on its way to its waiting point
    "wedge_x_mm": (340.0, 260.0, 450.0),  # a ball beside the centre block (200 < |x| < this) is squeezed out
})
RelayGains = make_gains_class("RelayGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return RelayGains.bounds()


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array]:
    """(trips seen () int32, ball-route index () int32)."""
    del fish_per_team
    return jnp.zeros((), I32), jnp.zeros((), I32)


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(2, 2) int32 decisions and the next (trips seen, route index)."""
    seen, idx = state
    trips = jnp.asarray(obs.info, I32)
    idx = jnp.where(trips != seen, 0, idx)
    parity = trips % 2  # 0: rightward (fish 0), 1: leftward (fish 1)
    route = jnp.asarray(BALL_ROUTES, F32)[parity]
    lane = jnp.where(parity == 0, -g.lane_z_mm, g.lane_z_mm)
    route = route.at[1:4, 1].set(lane)
    ball = obs.ball_pos[0]
    k = route.shape[0]
    cur = route[jnp.clip(idx, 0, k - 1)]
    idx = jnp.where((length(cur - ball) < g.reach_mm) & (idx < k - 1), idx + 1, idx)
    wp = route[jnp.clip(idx, 0, k - 1)]
    # A ball wedged under a channel wall beside the centre block (its start and its foul spots) cannot be
    # pushed away from the block by a fish (it would have to be inside it); pushed into the corner, the
    # collision pass squeezes it out along the wall (recorded in the harness's relay run).
    ax, az = jnp.abs(ball[0]), jnp.abs(ball[1])
    wedged = (ax > F32(200)) & (ax < g.wedge_x_mm) & (az < F32(375)) & (idx == 0)
    corner = jnp.stack([jnp.sign(ball[0]) * F32(140), jnp.sign(lane) * F32(430)])
    wp = jnp.where(wedged, corner, wp)
    out = []
    for j in range(2):
        fish = fish_of(obs.own, j)
        sv, st, _ = strike(g, fish, ball, wp)
        wv, wt = goto(g, fish, jnp.asarray(WAIT[j], F32), g.wait_vcode)
        near = length(fish.pos - jnp.asarray(WAIT[j], F32)) < g.reach_mm
        wv, wt = jnp.where(near, 0, wv), jnp.where(near, 7, wt)
        active = parity == j
        out.append(jnp.stack([jnp.where(active, sv, wv), jnp.where(active, st, wt)]))
    done = trips >= 4
    dec = jnp.where(done, jnp.array([[0, 7], [0, 7]], I32), jnp.stack(out).astype(I32))
    return dec, (trips, idx.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=RelayGains.defaults())
