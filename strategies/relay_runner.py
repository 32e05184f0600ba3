"""A parametric 带球接力 baseline: fish 0 carries the ball left -> right through the upper channel (trips 1
and 3), fish 1 right -> left through the lower channel (trips 2 and 4); the other fish waits on its side.

The ball follows a route of waypoints (``BALL_ROUTES``: out of the centre, into the channel, along it, down at
the far end and into the far zone) and the active fish pushes it at the current one (:func:`carry_codes`:
the push of 水中搬运's hole_pusher); the route index (policy state) moves on when the ball is within
``reach_mm`` of its waypoint and restarts with each trip (``FinishedSingleTripCount`` from ``obs.info``).
Each fish keeps out of the other's channel (the rules' foul 1), and the ball goes through the channel its
trip allows (foul 2). Along a channel a ball past its waypoint's x counts as there (no pushing it back), and
the carry uses its own gains (``chan_*``: a coarse turn gear, so the fish does not swing at the pool wall). A ball
beside the centre block (where it starts, and the foul spots) is first kicked out (:func:`kick_codes`, the
recording harness's wedge kick): the fish comes along the block's face, nose into the ball's block-side flank,
steep at the block and flatter further out, so the ball slides out along the channel wall's face (a ball pushed
into the corner, as before, jammed there or ran down the block's face into the far corner). The idle fish waits
off the routes (``WAIT``); fish 1 waits for trip 2 inside the right pocket, below the ball's way in, so it is
already on the ball's inner side when trip 1 ends. Gains: :data:`GAINS`.

Measured (10-minute matches, pose and observation noise on, keys ``jax.random.split(jax.random.key(0), 16)``,
2-core Intel Xeon VM, shared): trip 1 in 14 of 16 matches (at 296-489 s, median 363 s), no second trip, no
foul; trip 2 gets the ball out of the right pocket (x > 750) in a median 20 s (13-72 s, all 14) and into the
lower channel in a median 129 s after trip 1; on the keys of ``jax.random.key(1)``: 12 of 16 (median 371 s),
one of them a second trip (at 600 s), no foul. Noise-free: trip 1 at 267 s, trip 2 at 581 s. With fish 1
waiting outside the pocket at (1250, 200) (round 6): key(0) the same trip 1 (296-513 s), the pocket left in a
median 37 s (18-97 s, 13 of 14), the channel reached in 151 s. Before the coarse turn gear along the channel
(``chan_turn_scale`` 3, was 0.6) and ``push_gain`` 2.5 (was 3): 14 of 16 (346-549 s, median 403 s), no foul;
key(1): 11 of 16 (median 443 s); noise-free 298 s. Along the channel the fine gear had the fish swing
nose-first into the pool wall behind the ball. Before the kick along the face: trip 1 in 5 of 16 (342-573 s).
Where the time goes (key(0), trip 1): getting the ball out of the start corner, ~115 s (the kick moves it
100-200 mm a push, then the fish slips past it along the wall and takes ~20 s to come back round below it to
the block's face); the climb into the channel, 50-120 s; the channel, 25-110 s; the far end, down and into the
zone, 30-125 s (a ball pushed up against the pool's wall at the channel's end cannot be pushed down off it).
Trip 2: the descent from the right pocket to the lower channel, ~110 s (every wall bounce sends the ball
towards +z: in the lower channel it sticks to the pool wall, where the carry's detour point lies beyond the
wall and pins the fish nose-first on it).
Gains tried (key(0), 8 or 16 matches each; none better beyond the +-40 s noise, and the one that was,
approach_vcode 14, key(0) median 308 s, gave key(1) 396-410 s and up to 6 fouls): approach_vcode 12/14,
push_vcode and chan_push_vcode 11-14, push_gain 2/3, slow_deg 35/70, turn_scale 1, behind_mm 130/250, cone_deg
30, reach_mm 160/200, lane_z_mm 700-850, chan_clamp_mm 150, every kick gain, the route's corner waypoints
+-100 mm, a level push by the pool wall and the detour kept inside the pool. Round 6's key(1): 12 of 16
(median 371 s), one second trip (488 s), 1 foul.
"""

from __future__ import annotations

import functools
from types import SimpleNamespace
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import portable_math as pm
from urwpg_jax.helpers import fish_of
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from . import pushing
from .pushing import PUSH_GAINS, gains_table, goto, length, make_gains_class, push_plan
from .striker import hull_pose, steer_codes

NAME = "relay_runner"
# (trip parity, waypoint, [x, z]): the rightward route (trips 1, 3) uses the upper channel (z < 0); the
# leftward route (trips 2, 4) mirrors it through the lower channel.
_RIGHT = np.float32([[-1000, -250], [-1050, -800], [0, -800], [950, -800], [950, -150], [480, -80]])
BALL_ROUTES = np.stack([_RIGHT, -_RIGHT])  # (2, K, 2)
# where the idle fish waits: fish 0 after delivering to the right zone (top right, off every route); fish 1
# before its first trip inside the right pocket, below the ball's way in (the ball ends trip 1 at x ~ 690, z ~
# -120, and fish 1 is then already on its inner side: from (1250, 200) outside the pocket it went round the
# ball, towards the upper channel, and took twice as long to get it out), and after delivering to the left
# zone (bottom left)
WAIT = np.float32([[[1250, -650], [400, 150]], [[1250, -650], [-1250, 650]]])  # [trips > 0][fish]
GAINS = gains_table(PUSH_GAINS, {
    "push_gain": (2.5, 0.5, 6.0),  # PUSH_GAINS' (3): the climb out to the channel and the far end faster
    "lane_z_mm": (800.0, 700.0, 900.0),  # the channel's centre line |z|
    "wait_vcode": (6.0, 1.0, 14.0),  # VCode of the idle fish on its way to its waiting point
    "slow_deg": (50.0, 15.0, 120.0),  # carry: heading error above which the pushing fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # carry: scales steer_codes' turn thresholds
    "corner_x_mm": (600.0, 270.0, 650.0),  # a ball with 200 < |x| < this (beside the centre block) is kicked:
    "kick_deg": (15.0, 5.0, 60.0),  # ... pushed this far off the z axis, away from the block, at the block,
    "kick_far_deg": (60.0, 20.0, 89.0),  # ... this far at |x| = corner_x_mm (linear in between)
    "kick_split_z_mm": (200.0, -300.0, 300.0),  # ... towards the upper wall above this z, else the lower one
    "kick_behind_mm": (200.0, 100.0, 350.0),  # ... approach point of the kick
    "kick_clear_mm": (235.0, 215.0, 300.0),  # ... but at least this far from the block's centre line (|x|)
    "kick_vcode": (14.0, 6.0, 14.0),
    # along a channel (route waypoints 2, 3) the carry uses these instead of push_gain, turn_scale, push_vcode
    "chan_push_gain": (3.0, 0.5, 6.0),
    "chan_turn_scale": (3.0, 0.3, 5.0),  # a coarse turn gear: no swing nose-first into the pool wall
    "chan_push_vcode": (8.0, 2.0, 14.0),
    # ... and, while not yet behind the ball, keeps its way point within this of the channel's centre line (z)
    "chan_clamp_mm": (1000.0, 50.0, 1000.0),
})
RelayGains = make_gains_class("RelayGains", GAINS)


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains (the CMA-ES box)."""
    return RelayGains.bounds()


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array]:
    """(trips seen () int32, ball-route index () int32)."""
    del fish_per_team
    return jnp.zeros((), I32), jnp.zeros((), I32)


def kick_codes(g: Any, fish: Any, ball: jax.Array, up: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(vcode, tcode) getting a ball beside the centre block out into the open: the harness's wedge kick
    (HStrike at ``kick_vcode``, approach ``kick_behind_mm``) at the point 300 mm from the ball in the direction
    ``kick_deg`` off the z axis, away from the block (sx, the sign of the ball's x) and towards the channel wall
    beside it (sz -1 above ``kick_split_z_mm``, else +1; the split mirrored to -z when the trip uses the lower
    channel, ``up`` false). The fish comes along the block's face, nose into the
    ball's block-side flank: a ball against the wall slides along its face away from the block (a bounce only
    keeps the tangential speed), a ball off the wall goes out diagonally, and none is pushed into the block
    (whose bounces send it down its face, spec 5.6)."""
    sx = jnp.where(ball[0] >= 0, F32(1), F32(-1))
    sz = jnp.where(jnp.where(up, ball[1] < g.kick_split_z_mm, ball[1] < -g.kick_split_z_mm), F32(-1), F32(1))
    # steep at the block (the fish has only the face's width beside the ball), flatter further out, where
    # the fish fits beside the ball and a steep push only pins it nose-first on the wall
    t = jnp.clip((jnp.abs(ball[0]) - F32(258)) / (g.corner_x_mm - F32(258)), F32(0), F32(1))
    a = (g.kick_deg + t * (g.kick_far_deg - g.kick_deg)) * F32(np.pi / 180)
    aim = ball + F32(300) * jnp.stack([sx * pm.sin(a), sz * pm.cos(a)])
    dest, push, near = pushing.push_target(fish.pos[None], ball[None], aim[None], g.kick_behind_mm,
                                           jnp.asarray(60.0, F32), jnp.asarray(0.45, F32))
    # the approach point behind the ball lies in the block for a ball on its face: the fish goes to the face
    # instead (its centre kick_clear_mm off it), below (above) the ball, and comes up (down) along it
    dest = dest.at[0, 0].set(jnp.where(push[0], dest[0, 0], sx * jnp.maximum(sx * dest[0, 0], g.kick_clear_mm)))
    along = (fish.pos - ball) @ pushing.unit(aim - ball)
    v = jnp.where(push[0], jnp.where(along < F32(-250), g.kick_vcode, jnp.minimum(g.kick_vcode, F32(10))),
                  jnp.where(near[0], jnp.minimum(g.kick_vcode, F32(6)), g.kick_vcode))
    dec = pushing.codes(fish.pos[None], fish.theta[None], dest, v, jnp.asarray(7.0, F32))[0]
    return dec[0], dec[1]


def carry_codes(g: Any, fish: Any, ball: jax.Array, wp: jax.Array, chan: jax.Array | bool = False,
                lane: jax.Array | float = 0.0) -> tuple[jax.Array, jax.Array]:
    """(vcode, tcode) pushing the ball at the waypoint ``wp``: :func:`strategies.pushing.push_plan`
    (the push that scores in 水中搬运) steered by :func:`strategies.striker.steer_codes`, from the exact hull
    pose; along a channel (``chan``, centre line z = ``lane``) with the gains chan_push_gain, chan_turn_scale,
    chan_push_vcode, and the approach (detour) point kept within chan_clamp_mm of the centre line."""
    pos, theta = hull_pose(jax.tree_util.tree_map(lambda a: a[None], fish))
    pg = SimpleNamespace(approach_mm=g.behind_mm, detour_mm=g.detour_k * g.behind_mm,
                         cone_k=pm.tan(g.cone_deg * F32(np.pi / 180)), cone_mm=g.cone_slack_mm,
                         lead_mm=g.lead_mm,
                         push_gain=jnp.where(chan, g.chan_push_gain, g.push_gain),
                         push_vcode=jnp.where(chan, g.chan_push_vcode, g.push_vcode),
                         approach_vcode=g.approach_vcode)
    dest, v, behind = push_plan(pg, pos[0], theta[0], fish.hull[0], ball, wp)
    clamped = jnp.clip(dest[1], lane - g.chan_clamp_mm, lane + g.chan_clamp_mm)
    dest = dest.at[1].set(jnp.where(chan & ~behind, clamped, dest[1]))
    ts = jnp.where(chan, g.chan_turn_scale, g.turn_scale)
    vc, tc = steer_codes(pos, theta, dest[None], v, g.slow_deg, ts)
    return vc[0], tc[0]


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
    # along a channel (waypoints 2, 3) a ball past its waypoint's x counts as there: one that passed it more
    # than reach_mm off it would otherwise be pushed back, the fish circling it in the narrow channel
    sdir = jnp.where(parity == 0, F32(1), F32(-1))
    passed = (idx >= 2) & (idx <= 3) & (sdir * ball[0] > sdir * cur[0])
    idx = jnp.where(((length(cur - ball) < g.reach_mm) | passed) & (idx < k - 1), idx + 1, idx)
    wp = route[jnp.clip(idx, 0, k - 1)]
    # along a channel, a ball on the channel wall's outer face (|z| < 700) is pushed level, at its own depth:
    # every wall bounce sends a ball towards +z, so it stays on the face, and an aim off the face would put
    # the approach point inside the wall
    in_channel = (idx >= 2) & (idx <= 3) & (jnp.abs(ball[1]) < F32(700))
    wp = jnp.where(in_channel, jnp.stack([wp[0], ball[1]]), wp)
    # A ball beside the centre block (its start and its foul spots lie in the corners between the block and
    # a channel wall) cannot be pushed away from the block: the fish would have to be inside it. It is
    # kicked into the corner instead (kick_codes), which squeezes it out along the wall.
    ax, az = jnp.abs(ball[0]), jnp.abs(ball[1])
    corner = (ax > F32(200)) & (ax < g.corner_x_mm) & (az < F32(360)) & (idx == 0)
    out = []
    for j in range(2):
        fish = fish_of(obs.own, j)
        sv, st = carry_codes(g, fish, ball, wp, (idx >= 2) & (idx <= 3), lane)
        uv, ut = kick_codes(g, fish, ball, parity == 0)
        sv, st = jnp.where(corner, uv, sv), jnp.where(corner, ut, st)
        wait = jnp.asarray(WAIT, F32)[jnp.minimum(trips, 1), j]
        wv, wt = goto(g, fish, wait, g.wait_vcode)
        near = length(fish.pos - wait) < g.reach_mm
        wv, wt = jnp.where(near, 0, wv), jnp.where(near, 7, wt)
        active = parity == j
        out.append(jnp.stack([jnp.where(active, sv, wv), jnp.where(active, st, wt)]))
    done = trips >= 4
    dec = jnp.where(done, jnp.array([[0, 7], [0, 7]], I32), jnp.stack(out).astype(I32))
    return dec, (trips, idx.astype(I32))


@functools.cache
def make_policy() -> Policy:
    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=RelayGains.defaults())
