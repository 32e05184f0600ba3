"""A parametric 带球接力 baseline: fish 0 carries the ball left -> right through the upper channel (trips 1
and 3), fish 1 right -> left through the lower channel (trips 2 and 4); the other fish waits off the route.

Each trip is the same task in the active fish's frame: trips 1 and 3 as they are, trips 2 and 4 turned by
pi ((x, z) -> (-x, -z)), so the ball always goes from the left bay (between the channel walls, left of the
centre block) out to the left, up, right along the upper channel (z = -``lane_z_mm``), down beyond the right
end of the channel and left into the right bay. Where the ball lies picks where it is pushed (no route
memory; :func:`ball_goal`), and the push is :func:`strategies.pushing.push_plan` (the push that scores in
水中搬运) steered by :func:`strategies.striker.steer_codes` from the exact hull pose.

In a bay the ball is pushed into its nearer wall, slanted towards the bay's mouth (the wall turns the push
into a slide along it): steep beside the centre block, where the fish's tail must clear the block (the
start spot and the foul spots lie in the corners between the block and a wall), flatter as the gap grows.
The idle fish waits in its own channel's far corner (fish 0 top left, fish 1 bottom right), reached round
the channel wall, so it keeps out of the other fish's channel (foul 1) and out of the ball's way.
Gains: :data:`GAINS` (``urwpg tune`` searches their box, :func:`bounds`).
"""

from __future__ import annotations

import functools
from types import SimpleNamespace
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import portable_math as pm
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from . import pushing
from .pushing import gains_table, length, make_gains_class, push_plan
from .striker import hull_pose

NAME = "relay_runner"
# where the idle fish waits, in its own frame (fish 0's = the pool's; fish 1's turned by pi): the far
# corner of its own channel's end, top left
WAIT = np.float32([-1200.0, -700.0])
CHANNEL_Z = 800.0  # the channels' centre line |z| (between the pool wall and a channel wall)
BLOCK_X = -258.0  # in a bay, the ball's x when it touches the centre block (-200 - r58)
GAINS = gains_table({
    "behind_mm": (180.0, 80.0, 400.0),  # push_plan: the approach point this far behind the ball
    "lead_mm": (60.0, 0.0, 300.0),  # push_plan: the push aims this far beyond the ball
    "cone_deg": (24.0, 5.0, 60.0),  # push_plan: half-angle of the push cone behind the ball
    "cone_slack_mm": (25.0, 0.0, 120.0),  # push_plan: lateral slack of the cone at the ball
    "detour_k": (1.2, 0.5, 2.5),  # push_plan: sideways detour (x behind_mm) when level with or ahead
    "push_gain": (3.0, 0.5, 6.0),  # push_plan: heading over-correction of the push
    "push_vcode": (11.0, 2.0, 14.0),  # VCode while pushing
    "approach_vcode": (12.0, 3.0, 14.0),  # VCode on the way to the approach point
    "wait_vcode": (8.0, 1.0, 14.0),  # VCode of the idle fish on its way to its waiting point
    "reach_mm": (120.0, 40.0, 400.0),  # the idle fish stops this close to its waiting point
    "turn_gain": (7.0, 2.0, 14.0),  # pushing.codes: TCode 7 + this x heading error [rad]
    "lane_z_mm": (640.0, 600.0, 1000.0),  # the line |z| the ball is pushed along in the channel
    "ahead_mm": (400.0, 150.0, 900.0),
    "lane_half_mm": (130.0, 40.0, 180.0),  # in the channel the fish's destination stays this close to its
    # centre line
    "slide_c0_mm": (40.0, 0.0, 200.0),  # in a bay: cos(slant) = (gap to the block + this) / slide_len_mm,
    "slide_len_mm": (350.0, 200.0, 600.0),  # ... clipped to [0.17, 0.94] (slant 80 .. 20 deg off the wall)
    "turn_x_mm": (650.0, 0.0, 750.0),  # ... from this x on the ball leaves the wall for the drop point
    "drop_x_mm": (1150.0, 950.0, 1350.0),
    "drop_z_mm": (350.0, 100.0, 550.0),
    "exit_x_mm": (1000.0, 850.0, 1200.0),  # out of a bay the ball goes up / down at |x| = this
    "deliver_x_mm": (450.0, 250.0, 650.0),  # ... and into the far bay towards x = this
})
RelayGains = make_gains_class("RelayGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return RelayGains.bounds()


def ball_goal(g: Any, b: jax.Array) -> jax.Array:
    """(2,) [mm] where the ball at ``b`` (2,) [mm] is pushed, both in the active fish's frame (the ball
    goes from the left bay to the right one through the upper channel, see the module docstring)."""
    bx, bz = b[0], b[1]
    # in the left bay: into the nearer wall (the upper one unless the ball lies low), slanted to the mouth
    sz = jnp.where(bz > F32(150), F32(1), F32(-1))
    gap = jnp.maximum(F32(BLOCK_X) - bx, F32(0))
    c = jnp.clip((gap + g.slide_c0_mm) / g.slide_len_mm, F32(0.17), F32(0.94))
    s = jnp.sqrt(F32(1) - c * c)
    bay = b + F32(1000) * jnp.stack([-c, sz * s])
    # out of the left bay: up to the channel's left end (-exit_x_mm, -CHANNEL_Z); along the channel at the
    # lane point ahead_mm on (lane_z_mm below 658 presses it onto the channel wall's face: a ball pushed along
    # a wall stays on it, and the fish has the channel's width above it), and from turn_x_mm on slanting
    # down past the channel wall's right end to the drop point
    lane = jnp.stack([bx + g.ahead_mm, -g.lane_z_mm])
    drop = jnp.stack([g.drop_x_mm, -g.drop_z_mm])
    along = jnp.where(bx < g.turn_x_mm, lane, drop)
    up = jnp.stack([-g.exit_x_mm, F32(-CHANNEL_Z)])
    # right of the walls: down to the bay's mouth, then into the bay
    down = jnp.stack([g.exit_x_mm, F32(0)])
    into = jnp.stack([g.deliver_x_mm, F32(0)])
    in_channel = bz < F32(-560)
    goal = jnp.where(bx < F32(-808), jnp.where(in_channel, along, up),
                     jnp.where(bx >= F32(808), jnp.where(jnp.abs(bz) > F32(300), down, into),
                               jnp.where(in_channel, along, jnp.where(bx < F32(0), bay, into))))
    return goal


def wait_point(g: Any, p: jax.Array) -> jax.Array:
    """(2,) [mm] where an idle fish at ``p`` (its own frame) swims: to :data:`WAIT` through its own channel
    (first to the channel's right end, (``exit_x_mm``, -``CHANNEL_Z``), when it is right of the
    channel's left end and below the channel)."""
    round_wall = (p[0] > F32(-760)) & (p[1] > F32(-560))
    return jnp.where(round_wall, jnp.stack([g.exit_x_mm, F32(-CHANNEL_Z)]), jnp.asarray(WAIT, F32))


def round_channel_wall(g: Any, p: jax.Array, dest: jax.Array) -> jax.Array:
    """(2,) [mm] where a fish at ``p`` swims instead of ``dest`` (both in its frame) when the upper channel
    wall lies between them: out of the channel (or out of the bays) at the channel's end on ``dest``'s side
    first, (-+ ``exit_x_mm``, -``CHANNEL_Z``)."""
    fish_in = (p[1] < F32(-560)) & (jnp.abs(p[0]) < F32(780))
    dest_in = (dest[1] < F32(-560)) & (jnp.abs(dest[0]) < F32(780))
    fish_bay = (jnp.abs(p[1]) < F32(420)) & (jnp.abs(p[0]) < F32(780))
    dest_bay = (jnp.abs(dest[1]) < F32(420)) & (jnp.abs(dest[0]) < F32(780))
    cross = (fish_in & dest_bay) | (fish_bay & dest_in)
    end = jnp.stack([jnp.where(dest[0] < F32(0), -g.exit_x_mm, g.exit_x_mm), F32(-CHANNEL_Z)])
    return jnp.where(cross, end, dest)


def push_gains(g: Any) -> Any:
    """push_plan's gain names for the relay gains."""
    return SimpleNamespace(approach_mm=g.behind_mm, detour_mm=g.detour_k * g.behind_mm,
                           cone_k=pm.tan(g.cone_deg * F32(np.pi / 180)), cone_mm=g.cone_slack_mm,
                           lead_mm=g.lead_mm, push_gain=g.push_gain, push_vcode=g.push_vcode,
                           approach_vcode=g.approach_vcode)


def decide(g: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(2, 2) int32 decisions (the state is passed through)."""
    trips = jnp.asarray(obs.info, I32)
    parity = trips % 2  # 0: rightward (fish 0), 1: leftward (fish 1)
    pos, theta = hull_pose(obs.own)
    head = obs.own.hull[:, 0]
    ball = obs.ball_pos[0]
    pg = push_gains(g)
    dests, vs = [], []
    for j in range(2):
        sign = F32(1) if j == 0 else F32(-1)  # fish j's frame: (x, z) -> sign (x, z)
        p, h, b = sign * pos[j], sign * head[j], sign * ball
        dest, v, _ = push_plan(pg, p, theta[j], h, b, ball_goal(g, b))
        # a fish with its nose at the frame's top wall (the upper channel's outer wall) turns in place:
        # swimming on, it stays pinned there
        v = jnp.where(h[1] < F32(-965), F32(0), v)
        # in the channel the detours and approach points stay in it (a fish turning against its walls jams)
        lane = (b[1] < F32(-560)) & (jnp.abs(b[0]) < F32(800))
        dz = jnp.clip(dest[1], F32(-CHANNEL_Z) - g.lane_half_mm, F32(-CHANNEL_Z) + g.lane_half_mm)
        dest = jnp.where(lane, jnp.stack([dest[0], dz]), dest)
        dest = round_channel_wall(g, p, dest)
        active = parity == j
        w = wait_point(g, p)
        dest = jnp.where(active, dest, w)
        v = jnp.where(active, v, g.wait_vcode)
        dests.append(sign * dest)
        vs.append(v)
    dec = pushing.codes(pos, theta, jnp.stack(dests), jnp.stack(vs), g.turn_gain)
    vc, tc = dec[:, 0], dec[:, 1]
    # the idle fish stops at its waiting point
    idle_at = jnp.stack([(parity != j) & (length(pos[j] - dests[j]) < g.reach_mm) for j in range(2)])
    vc, tc = jnp.where(idle_at, 0, vc), jnp.where(idle_at, 7, tc)
    dec = jnp.stack([vc, tc], -1).astype(I32)
    dec = jnp.where(trips >= 4, jnp.array([[0, 7], [0, 7]], I32), dec)
    return dec, state


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, default_params=RelayGains.defaults())
