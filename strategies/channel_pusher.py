"""A parametric strategy for 协作过孔 (``channel_push``): push the ball through the three gaps and into the goal,
with both fish touching it in every stage.

The walls stand at x = +675, 0, -675 with their gaps at z < -600, z > +600 and z < -600 (the pool is split
into four compartments by them). The ball is led from compartment to compartment along waypoints: into the
obs1 gap at (``gate_x1``, -``gate_z``) from the start side, out of it to (``exit_x``, -``gate_z``), diagonally to
the obs2 gap at (``exit_x``/2, +``gate_z``), through it, diagonally to the obs3 gap and on into the left goal
(-1600, 0). The waypoint is chosen from the ball's compartment and its z (no memory).

Who pushes: a fish that has not touched the ball yet in the current stage (``obs.info``: the flags and
``ExecutingTaskNo``), fish 0 first; once both have, the one nearer to the ball. The pusher uses
:func:`strategies.pushing.push_plan` (approach behind the ball, push through it over-correcting by
``push_gain``), or, when the ball lies against a wall, slides along the wall between the two
(:func:`wedge_dest`); the other follows ``follow_mm`` behind the ball on its line, ``side_mm`` aside. A fish in
another compartment than the ball first swims through the gap between them (to the gap's mouth, then through).

Geometry by closure (the 3000 x 2000 pool's walls); the gains are the search space (:func:`bounds`).
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from .pushing import length, make_gains_class, push_plan, unit
from .striker import hull_pose, steer_codes

NAME = "channel_pusher"
WALL_X = (-675.0, 0.0, 675.0)  # compartment borders (wall centres), left to right
GAP_SIGN = (-1.0, 1.0, -1.0)  # the gap of each wall: z < -600, z > 600, z < -600
GOAL = (-1600.0, 0.0)

_GAINS: dict[str, tuple[float, float, float]] = {
    "gate_z": (800.0, 700.0, 900.0),  # |z| of the ball's route through the gaps
    "gate_x1": (900.0, 780.0, 1200.0),  # the ball is first brought to (gate_x1, -gate_z)
    "exit_x": (420.0, 250.0, 520.0),  # ... then through the gap to (exit_x, -gate_z)
    "reach_mm": (120.0, 40.0, 300.0),  # a waypoint counts as reached this close
    "approach_mm": (180.0, 80.0, 500.0),  # push_plan: approach point behind the ball
    "detour_mm": (260.0, 100.0, 600.0),  # push_plan: detour beside the ball
    "cone_k": (0.45, 0.1, 1.5),  # push_plan: push cone
    "cone_mm": (25.0, 0.0, 120.0),
    "lead_mm": (40.0, 0.0, 300.0),  # push_plan: aim point beyond the ball
    "push_gain": (2.0, 0.5, 6.0),  # push_plan: heading over-correction
    "push_vcode": (7.0, 0.0, 12.0),  # VCode of the push
    "approach_vcode": (9.0, 0.0, 14.0),  # VCode of the approach and of the gap transfers
    "follow_mm": (450.0, 200.0, 900.0),  # the other fish follows this far behind the ball ...
    "side_mm": (200.0, 0.0, 500.0),  # ... this far aside
    "wedge_mm": (110.0, 60.0, 250.0),  # a ball this close to a wall is first pried off it
    "hug_mm": (30.0, 15.0, 80.0),  # ... by a fish sliding along the wall this far from it, between the two
    "slow_deg": (50.0, 15.0, 120.0),  # heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # scales steer_codes' turn thresholds
}


ChannelGains = make_gains_class("ChannelGains", _GAINS, "channel_pusher")


def default_gains() -> Any:
    return ChannelGains.defaults()


def idle_gains() -> Any:
    """No speed: both fish stay put (the baseline the defaults must beat)."""
    return ChannelGains.from_values({"push_vcode": 0.0, "approach_vcode": 0.0})


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains: the box of the CMA-ES search space."""
    return ChannelGains.bounds()


def compartment(x: jax.Array) -> jax.Array:
    """(...) int32 0 (goal side) .. 3 (start side): which side of the walls x is on."""
    walls = jnp.asarray(WALL_X, F32)
    return jnp.sum(x[..., None] >= walls, -1).astype(I32)


def ball_waypoint(g: ChannelGains, ball: jax.Array) -> jax.Array:
    """(2,) where the ball should go next (see the module docstring)."""
    c = compartment(ball[0])
    gz = g.gate_z
    right = jnp.where((ball[1] > -gz + g.reach_mm) & (ball[0] > g.exit_x + F32(250)),
                      jnp.stack([g.gate_x1, -gz]), jnp.stack([g.exit_x, -gz]))
    mid_r = jnp.where(ball[1] < gz - g.reach_mm, jnp.stack([g.exit_x * F32(0.5), gz]),
                      jnp.stack([-g.exit_x * F32(0.7), gz]))
    mid_l = jnp.where(ball[1] > -gz + g.reach_mm, jnp.stack([-g.exit_x, -gz]),
                      jnp.stack([-F32(675) - g.exit_x * F32(0.7), -gz]))
    goal = jnp.where(ball[1] < F32(-250), jnp.stack([F32(-1150), F32(-100)]), jnp.asarray(GOAL, F32))
    return jnp.select([c == 3, c == 2, c == 1], [right, mid_r, mid_l], goal)


def gap_point(fish: jax.Array, ball_x: jax.Array) -> jax.Array:
    """(2,) where a fish in another compartment than the ball swims first: in front of the gap between its
    compartment and the ball's, then (once within 120 mm of the gap's z) 170 mm beyond it."""
    cf, cb = compartment(fish[0]), compartment(ball_x)
    k = jnp.clip(jnp.where(cf < cb, cf, cf - 1), 0, 2)  # the wall between compartments k and k + 1
    wx = jnp.asarray(WALL_X, F32)[k]
    wz = jnp.asarray(GAP_SIGN, F32)[k] * F32(820)
    step = jnp.where(cf < cb, F32(170), F32(-170))
    aligned = jnp.abs(fish[1] - wz) < F32(120)
    return jnp.stack([wx + jnp.where(aligned, step, -step), wz])


def wedge_dest(g: ChannelGains, pos: jax.Array, ball: jax.Array, wp: jax.Array, field_x: float, field_z: float
               ) -> tuple[jax.Array, jax.Array]:
    """A ball against a wall cannot be pushed off it head-on; a fish swimming along the wall past it slips
    between the two and shoves it off. Returns ((2,) where the pusher steers, () bool the ball is at a wall).

    The nearest wall; the fish slides along it towards the waypoint's side: first to the point 350 mm before the
    ball on the wall line (``hug_mm`` from the wall), then to the point 300 mm beyond it.
    """
    lx, lz = F32(field_x), F32(field_z)
    gaps = jnp.stack([ball[0] + lx, lx - ball[0], ball[1] + lz, lz - ball[1]])  # left, right, top, bottom
    w = jnp.argmin(gaps)
    inward = jnp.asarray([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]], F32)[w]
    tangent = jnp.stack([-inward[1], inward[0]])
    s = jnp.where(((wp - ball) * tangent).sum() >= 0, F32(1), F32(-1))
    wall_pt = ball - inward * (gaps[w] - g.hug_mm - F32(5))  # on the hugging line, level with the ball
    before = wall_pt - s * F32(350) * tangent
    after = wall_pt + s * F32(300) * tangent
    progress = ((pos - ball) * tangent).sum() * s  # > 0: past the ball
    started = (progress > F32(-220)) & (jnp.abs(((pos - wall_pt) * inward).sum()) < F32(80))
    return jnp.where(started, after, before), gaps[w] < g.wedge_mm


@functools.cache
def _make() -> Policy:
    def decide(g: ChannelGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        f = obs.own.pos.shape[0]
        pos, theta = hull_pose(obs.own)
        head = obs.own.head
        ball = obs.ball_pos[0]
        touched, task = obs.info
        stage = jnp.clip(task - 1, 0, 3)
        mine = touched[stage]  # (2,) touched in the current stage
        wp = ball_waypoint(g, ball)
        approach = ball - g.approach_mm * unit(wp - ball)
        near = jnp.argmin(length(approach[None] - pos))
        pusher = jnp.where(~mine[0], 0, jnp.where(~mine[1], 1, near))
        is_p = jnp.arange(f) == pusher
        dest_p, v_p, _ = jax.vmap(lambda p, t, h: push_plan(g, p, t, h, ball, wp))(pos, theta, head)
        wedge, at_wall = jax.vmap(lambda p: wedge_dest(g, p, ball, wp, 1500.0, 1000.0))(pos)
        dest_p = jnp.where(at_wall[:, None], wedge, dest_p)
        v_p = jnp.where(at_wall, g.approach_vcode, v_p)
        u = unit(wp - ball)
        n = jnp.stack([-u[1], u[0]])
        follow = ball - g.follow_mm * u + g.side_mm * n
        dest = jnp.where(is_p[:, None], dest_p, follow[None])
        v = jnp.where(is_p, v_p, g.approach_vcode)
        other = compartment(pos[:, 0]) != compartment(ball[0])
        gap = jax.vmap(lambda p: gap_point(p, ball[0]))(pos)
        dest = jnp.where(other[:, None], gap, dest)
        v = jnp.where(other, g.approach_vcode, v)
        vc, tc = steer_codes(pos, theta, dest, v, jnp.broadcast_to(g.slow_deg, (f,)), g.turn_scale)
        vc = jnp.where(jnp.round(v) <= 0, 0, vc)  # a zero speed gain: stay put (the idle baseline)
        waiting = ~is_p & ~other & (length(follow[None] - pos) < F32(100))
        vc = jnp.where(waiting, 0, vc)
        tc = jnp.where(waiting, 7, tc)
        return jnp.stack([vc, tc], -1).astype(I32), state

    return Policy(name=NAME, decide=decide, default_params=default_gains())


def make_policy(mission: Any = None) -> Policy:
    """The policy for 协作过孔 (the walls of ``TwoFishPushBallViaChannel`` on the 3000 x 2000 pool)."""
    return _make()
