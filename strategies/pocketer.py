"""A parametric 水球斯诺克 baseline: pot a red, then a colour, and so on, each into its nearest pocket.

Which kind is wanted comes from the policy's memory of the last pot (a score rise of 1 is a red, of 2-5 a
colour; the first pot must be a red); once no red is left (``BallsInFieldFlag`` from ``obs.info``) the colours
go in order 6, 7, 8, 9. The fish keeps one target ball (policy state) while it stays eligible: on the table
(|z| < ``table_z_mm``) and of the wanted kind; otherwise it picks the eligible ball nearest to a pocket mouth
(distance to the fish weighted by ``fish_w``). It pushes the ball (:func:`strategies.pushing.strike`) first at
the point ``mouth_mm`` in front of the pocket (along the wall towards the pocket's x once the ball is beyond
that line), then, once within ``align_mm`` of the pocket's x, into it.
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

from .pushing import PUSH_GAINS, gains_table, length, make_gains_class, strike

NAME = "pocketer"
POCKET_X = np.float32([-2175, 0, 2175])
POCKETS = np.float32([[x, z] for x in POCKET_X for z in (-1480, 1480)])  # (6, 2) pocket centres
GAINS = gains_table(PUSH_GAINS, {
    "mouth_mm": (230.0, 100.0, 500.0),  # first aim: this far in front of the pocket (towards the table)
    "align_mm": (45.0, 10.0, 120.0),  # then straight in once the ball is this close to the pocket's x
    "fish_w": (0.5, 0.0, 2.0),  # ball choice: pocket distance + this x fish distance
    "table_z_mm": (1380.0, 1300.0, 1420.0),  # balls beyond |z| are parked (potted)
})
PocketGains = make_gains_class("PocketGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return PocketGains.bounds()


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(target ball () int32 or -1, want red () bool, last score seen () int32)."""
    del fish_per_team
    return jnp.asarray(-1, I32), jnp.asarray(True), jnp.zeros((), I32)


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(1, 2) int32 decisions and the next (target, want red, score seen)."""
    target, want_red, seen = state
    flag = jnp.asarray(obs.info, I32)
    gain = obs.own_score - seen
    want_red = jnp.where(gain == 1, False, jnp.where(gain >= 2, True, want_red))
    reds_left = (flag & 0x3F) > 0
    ids = jnp.arange(10, dtype=I32)
    in_play = ((flag >> ids) & 1) == 1
    balls = obs.ball_pos
    on_table = jnp.abs(balls[:, 1]) < g.table_z_mm
    lowest_colour = jnp.argmax(in_play & (ids >= 6))  # with no red left the colours go in order
    kind_ok = jnp.where(reds_left, jnp.where(want_red, ids <= 5, ids >= 6), ids == lowest_colour)
    eligible = in_play & on_table & kind_ok
    fish = fish_of(obs.own, 0)
    pockets = jnp.asarray(POCKETS, F32)
    dx, dz = balls[:, None, 0] - pockets[None, :, 0], balls[:, None, 1] - pockets[None, :, 1]
    pd = jnp.sqrt(jnp.min(dx * dx + dz * dz, 1))  # each ball's distance to its nearest pocket
    cost = pd + g.fish_w * length(balls - fish.pos)
    best = jnp.argmin(jnp.where(eligible, cost, jnp.inf)).astype(I32)
    keep = (target >= 0) & eligible[jnp.clip(target, 0, 9)]
    target = jnp.where(keep, target, jnp.where(jnp.any(eligible), best, -1))
    ball = balls[jnp.clip(target, 0, 9)]
    d2 = (ball[0] - pockets[:, 0]) ** 2 + (ball[1] - pockets[:, 1]) ** 2
    pocket = pockets[jnp.argmin(d2)]
    zs = jnp.sign(pocket[1])
    mouth = jnp.stack([pocket[0], pocket[1] - zs * g.mouth_mm])
    past = jnp.abs(ball[1]) >= jnp.abs(mouth[1]) - F32(10)  # beyond the mouth line: slide along the wall
    aim = jnp.where(jnp.abs(ball[0] - pocket[0]) < g.align_mm, pocket,
                    jnp.where(past, jnp.stack([pocket[0], ball[1]]), mouth))
    v, t, _ = strike(g, fish, ball, aim)
    idle = target < 0
    dec = jnp.stack([jnp.where(idle, 0, v), jnp.where(idle, 7, t)])[None].astype(I32)
    return dec, (target.astype(I32), want_red, obs.own_score.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=PocketGains.defaults())
