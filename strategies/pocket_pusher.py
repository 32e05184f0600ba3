"""A parametric baseline for the two ball races (抢球大作战, 抢球博弈): carry balls into the own pocket.

The own pocket is behind the wall on the own half (``obs.is_left``: the left pocket on the LEFT half) and
opens only towards the end wall, so each ball goes along a route, in the own frame (u = distance towards the
own end wall, x = -u on the left half; w = z; s_w the side the ball is on). The geometry decides the route:
the pocket's mouth (u = 1152) faces a strip only 348 mm wide, and a fish pushing a ball reaches
``FISH_REACH_MM`` = 512 mm behind the ball's centre (head 110 + ball R + tail 344, the caudal fin another
~50 mm aside), so the final push into the pocket must be steep (at least acos((1500 - u) / 512) from the u
axis), and a ball can only be that far down (|w| < ~480) with the fish above it; above the block tops
(|w| >= 557 + R) there are only ~385 mm to the side wall, so a ball there cannot be pushed straight down
either: it has to come down a curve, steeper as it gets lower. By where the ball is:

1. *out*: a ball in front of the wall (|w| below the lane) goes up to the lane, to (820, s_w x lane) or
   straight up when nearer the wall; s_w is the world-top side (z < 0) for a ball in front of the wall
   (u < WALL_X - 150) with z < ``top_w_mm``, low enough to cross over: a bounce off a wall or block always
   sends a ball towards +z (spec 5.6), down towards the pocket's rows on the top lane, back up (onto the end
   wall) on the bottom one;
2. *lane*: a ball at the lane height or over a block top goes along the lane, |w| = 557 + R + ``lane_mm``
   (just above the block tops), to ``desc_u_mm``;
3. *descent*: beyond ``desc_u_mm`` and above ``in_w_mm`` it goes down and outwards at the steepest angle the
   side wall leaves the fish's tail (asin((1000 - ``tail_mm`` - |w|) / 512), 20..76 deg), a curve that
   ends near (1270, 450);
4. *in*: below ``in_w_mm`` beyond ``in_u_mm`` (or in the pocket's slot) it goes towards the aim point
   (``aim_u_mm``, -s_w x ``aim_w_mm``), at least ``min_push_deg`` and acos(room) steep. The fish does this
   push as the recording harness's RoundAndPush that scored in the original (:func:`final_push`): to the
   point ``standoff_mm`` behind the ball on that line, a turn on the spot (TCode 0/14) to the line's
   heading, then the push through the ball; a turn while pushing would sweep the tail into the walls. The
   turn keeps a crawl (``spin_vcode``, V1 = 10 mm/s): a fish slower than 2 mm/s does not turn at all (spec
   2.2), so the harness's V0 turn froze a fish that had come to rest at its standoff point.

The descent uses the narrower push cone ``end_cone`` and the slower ``end_vcode`` (so does the final push).
Each fish keeps a target ball (policy state) while the ball is worth it: not in a pocket (with its own
radius), and in 抢球博弈 not yet scored in this pocket (``obs.info``). A new target maximises value x
``value_weight`` - distance / 1000 - ``stuck_penalty`` for a ball no fish gets behind (:func:`stuck`)
(ball 4 is worth 3 in 抢球大作战; 3/2/1 by size in 抢球博弈), never the team mate's. The out, lane and
descent pushes are :func:`strategies.pushing.push_codes` (hole_pusher's push, steered by ``steer_codes``
from the hull pose), its steering points kept ``edge_x_mm`` / ``edge_z_mm`` inside the pool; a fish that
would swim through a wall goes round its end first (:func:`strategies.pushing.round_walls`).

Measured (issue #13, round 7, noise on, the batch simulator on the shared 2-core CPU, 10-minute matches of
6000 cycles): (round 6) from the harness's placed scene (ball at (-1200, -350), fish on its line) it scores
within ~45 cycles. Whole matches, 16 seeds split from key 0 (key 1): a goal in 14 (11) of 16 against
抢球博弈's sample and 14 of 16 against 抢球大作战's template (first goals from cycle ~2000, medians ~3300 and
~3600); with the V0 turn and push_gain 2 (round 6) 7 of 16 against the sample. Of the 8 seeds from key 0: 7
against the sample, 6 against the template; against itself slots 0/1 score in 1/4 of 8 in 抢球博弈 (round 6:
2/1), 4/7 in 抢球大作战 (5/4). Still slow: a ball travels ~1 mm per cycle from the centre to the lane, so most
goals come after cycle 2000; the final push's line, recomputed each cycle towards the nearby aim point, swings
as the ball comes off the fish's nose, so the fish often re-aligns at the standoff point in the corner. The
gains (:class:`PocketGains`, bounds from :func:`bounds`) are the ``urwpg tune`` search space; the defaults are
hand-set (push_gain from a 16-seed sweep, not a search).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import portable_math as pm
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from . import pushing
from .pushing import PUSH_PLAN_ALIASES, make_gains_class
from .striker import hull_pose, steer_codes

NAME = "pocket_pusher"
MISSIONS = ("ball_race", "rainbow_ball_race")
WALL_X, WALL_HALF_Z = 964.0, 555.0  # obs5/obs6 (r = 58 on the 3000 pool)
BLOCK_TOP = 557.0  # |z| of the outer faces of the blocks obs1..obs4
POCKET_U = (978.0, 1152.0)  # the pocket between the blocks, own frame
POCKET_W = 507.0
FIELD_HALF_X, FIELD_HALF_Z = 1500.0, 1000.0
OUT_U = 820.0  # a ball in front of the wall goes up to the lane here (or straight up nearer the wall)
FISH_REACH_MM = 512.0  # ball centre to tail end of the fish pushing it (58 + 110 + 344)

_GAINS: dict[str, tuple[float, float, float]] = {
    "behind_mm": (170.0, 80.0, 400.0),  # approach point this far behind the ball on its route
    "lead_mm": (60.0, 0.0, 300.0),  # a push steers at the point this far beyond the ball
    "cone": (0.45, 0.1, 1.5),  # push while the lateral offset < cone x distance behind + cone_mm
    "push_vcode": (8.0, 3.0, 14.0),
    "approach_vcode": (10.0, 3.0, 14.0),
    "near_vcode": (6.0, 1.0, 14.0),  # approach VCode within 200 mm of the approach point
    "end_vcode": (5.0, 2.0, 14.0),  # push VCode in the descent and the final push ...
    "end_cone": (0.2, 0.05, 1.0),  # ... and their push-cone (cone of the out and lane pushes: ``cone``)
    "lane_mm": (45.0, 15.0, 120.0),  # the lane runs this far above the block tops (ball edge to block)
    "desc_u_mm": (1175.0, 1000.0, 1260.0),  # a ball on the lane starts its descent beyond this u
    "in_w_mm": (480.0, 380.0, 540.0),  # ... and turns in below this |w| (u >= in_u_mm)
    "in_u_mm": (1200.0, 1160.0, 1300.0),
    "aim_u_mm": (1045.0, 1000.0, 1090.0),  # the aim point inside the pocket ...
    "aim_w_mm": (0.0, -300.0, 300.0),  # ... and its offset across it (towards the far side when > 0)
    "min_push_deg": (45.0, 20.0, 80.0),  # the final push is at least this steep
    "tail_mm": (20.0, 5.0, 120.0),  # the pushing fish's tail end (and fin) stays this far inside the pool
    "pass_z_mm": (770.0, 680.0, 950.0),  # fish go round a wall end at this |z|
    "top_w_mm": (450.0, 0.0, 700.0),  # a ball in front of the wall with z below this takes the top lane
    "standoff_mm": (250.0, 180.0, 450.0),  # final push: the fish's centre goes this far behind the ball ...
    "arrive_mm": (60.0, 20.0, 200.0),  # ... to within this, turns on the spot to the push line ...
    "align_deg": (12.0, 3.0, 40.0),  # ... until its heading is within this, then pushes ...
    "spin_vcode": (1.0, 1.0, 4.0),  # ... turning at this VCode (a fish below 2 mm/s does not turn: spec 2.2)
    "final_lead_mm": (120.0, 0.0, 300.0),  # ... steering at the point this far beyond the ball
    "value_weight": (1.0, 0.0, 5.0),  # target score = value x this - distance [m] - stuck_penalty if stuck
    "stuck_penalty": (3.0, 0.0, 10.0),  # a ball on the own end wall or a side wall (see :func:`stuck`)
    "detour_mm": (260.0, 100.0, 600.0),  # push_plan: sideways detour when level with or ahead of the ball
    "cone_mm": (25.0, 0.0, 120.0),  # push_plan: push-cone slack at the ball
    "push_gain": (1.0, 0.5, 6.0),  # push_plan: heading over-correction (1 scores more often than 2, #13)
    "slow_deg": (50.0, 15.0, 120.0),  # steer_codes: heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # steer_codes: scales the turn thresholds
    "edge_x_mm": (1400.0, 1200.0, 1450.0),  # steering points are kept within |x| <= this ...
    "edge_z_mm": (900.0, 700.0, 950.0),  # ... and |z| <= this
}


PocketGains = make_gains_class("PocketGains", _GAINS, "pocket_pusher", aliases=PUSH_PLAN_ALIASES)


def default_gains() -> Any:
    return PocketGains.defaults()


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains: the box of the search space."""
    return PocketGains.bounds()


def in_pocket(ball: jax.Array, radii: jax.Array) -> jax.Array:
    """(M,) bool: the ball circle lies in either pocket (IsBallInSpecialGoal). ball (M, 2), radii (M,) [mm]."""
    u, w = jnp.abs(ball[:, 0]), jnp.abs(ball[:, 1])
    return (u - radii >= F32(POCKET_U[0])) & (u + radii <= F32(POCKET_U[1])) & (w + radii <= F32(POCKET_W))


def _asin(x: jax.Array) -> jax.Array:
    """arcsin of x in [-1, 1] from portable_math's arctan2 (bit-for-bit in a C# export)."""
    return pm.arctan2(x, jnp.sqrt(jnp.maximum(F32(1) - x * x, F32(0))))


def _acos(x: jax.Array) -> jax.Array:
    """arccos of x in [-1, 1] from portable_math's arctan2."""
    return pm.arctan2(jnp.sqrt(jnp.maximum(F32(1) - x * x, F32(0))), x)


def lane_w(g: PocketGains, radius: jax.Array) -> jax.Array:
    """(F,) |w| [mm] of the side lane for balls of ``radius``: ``lane_mm`` above the block tops."""
    return F32(BLOCK_TOP) + radius + g.lane_mm


def ball_route(g: PocketGains, ball: jax.Array, radius: jax.Array, s: jax.Array
               ) -> tuple[jax.Array, jax.Array]:
    """Where each fish's ball should go next: ((F, 2) [mm] world frame, (F,) bool in the descent or the final
    push), by where the ball is (module docstring: out, lane, descent, in). ball (F, 2) [mm]; radius (F,)
    [mm]; s () +1 if the own pocket is at x > 0, else -1."""
    u, w = s * ball[:, 0], ball[:, 1]
    aw = jnp.abs(w)
    sw = jnp.where(w >= 0, F32(1), F32(-1))
    # the out and lane legs take the world-top lane (z < 0) for a ball in front of the wall low enough to
    # cross over: a bounce off a wall or block sends a ball towards +z (spec 5.6), down towards the pocket's
    # rows there, back up on the bottom lane
    top = (w < F32(0)) | ((u < F32(WALL_X - 150)) & (w < g.top_w_mm))
    sr = jnp.where(top, F32(-1), sw)
    lane = lane_w(g, radius)
    edge_u, edge_w = F32(FIELD_HALF_X) - g.tail_mm, F32(FIELD_HALF_Z) - g.tail_mm
    reach = F32(FISH_REACH_MM)
    # 4. in: towards the aim point, steep enough for the fish's tail to clear the end wall
    pocket = (u >= F32(WALL_X + 15)) & (u < g.in_u_mm) & (aw < F32(POCKET_W))
    is_in = ((u >= g.in_u_mm) & (aw <= g.in_w_mm)) | pocket
    du, dw = u - g.aim_u_mm, jnp.abs(w + sw * g.aim_w_mm)
    phi = pm.arctan2(dw, jnp.maximum(du, F32(1)))
    room = jnp.clip((edge_u - u) / reach, F32(0), F32(1))
    phi = jnp.maximum(phi, jnp.maximum(_acos(room), g.min_push_deg * F32(np.pi / 180)))
    phi = jnp.where(pocket & (u < F32(POCKET_U[1]) - radius), pm.arctan2(dw, jnp.maximum(du, F32(1))), phi)
    in_u, in_w = u - F32(400) * pm.cos(phi), w - sw * F32(400) * pm.sin(phi)
    # 3. descent: down and outwards from the lane, as steep as the side wall lets the fish's tail be
    is_desc = ~is_in & (u >= g.desc_u_mm)
    a = _asin(jnp.clip((edge_w - aw) / reach, F32(0.34), F32(0.97)))
    desc_u, desc_w = u + F32(400) * pm.cos(a), w - sw * F32(400) * pm.sin(a)
    # 2. lane: along the lane to beyond the descent start; 1. out: up to the lane in front of the wall
    over_block = (aw >= F32(BLOCK_TOP)) & (u >= F32(WALL_X) - radius)  # on the lane whatever its height
    is_lane = ~is_in & ~is_desc & ((aw >= lane - F32(40)) | over_block)
    lane_u = g.desc_u_mm + F32(20)
    lane_at = jnp.clip(aw, F32(BLOCK_TOP + 5) + radius, lane)  # a ball below the lane height keeps it
    out_u = jnp.where(u < F32(OUT_U), F32(OUT_U), u)
    tu = jnp.where(is_in, in_u, jnp.where(is_desc, desc_u, jnp.where(is_lane, lane_u, out_u)))
    tw = jnp.where(is_in, in_w, jnp.where(is_desc, desc_w, jnp.where(is_lane, sr * lane_at, sr * lane)))
    return jnp.stack([s * tu, tw], -1), is_in | is_desc


def is_final(g: PocketGains, ball: jax.Array, radius: jax.Array, s: jax.Array) -> jax.Array:
    """(F,) bool: the ball is in the final push's region of :func:`ball_route` (phase 4, *in*). Args as
    :func:`ball_route`."""
    u, aw = s * ball[:, 0], jnp.abs(ball[:, 1])
    pocket = (u >= F32(WALL_X + 15)) & (u < g.in_u_mm) & (aw < F32(POCKET_W))
    return ((u >= g.in_u_mm) & (aw <= g.in_w_mm)) | pocket


def final_push(g: PocketGains, pos: jax.Array, theta: jax.Array, ball: jax.Array, ball_dest: jax.Array
               ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The final push as the harness's RoundAndPush that scored in the original: go to the point
    ``standoff_mm`` behind the ball on its line (to the side first when level with or ahead of it), turn on
    the spot (TCode 0/14, at ``spin_vcode``: see the module docstring) to the line's heading, then push
    through the ball. Leaves room for the tail
    in the corner, where a turn while pushing sweeps it into the walls.

    Args: pos, ball, ball_dest (F, 2) [mm]; theta (F,) [rad].
    Returns: (dest (F, 2) [mm], vcode (F,) float32 (-1 where the fish turns on the spot), spin_tc (F,) int32
      TCode of the turn on the spot).
    """
    d = pushing.unit(ball_dest - ball)
    n = jnp.stack([-d[:, 1], d[:, 0]], -1)
    rel = pos - ball
    along = rel[:, 0] * d[:, 0] + rel[:, 1] * d[:, 1]
    lat = rel[:, 0] * n[:, 0] + rel[:, 1] * n[:, 1]
    err = pushing.wrap(pm.arctan2(d[:, 1], d[:, 0]) - theta)
    spot = ball - g.standoff_mm * d
    at_spot = pushing.length(spot - pos) < g.arrive_mm
    aligned = jnp.abs(err) < g.align_deg * F32(np.pi / 180)
    push = (along < F32(-100)) & (jnp.abs(lat) < g.arrive_mm) & aligned
    spin = ~push & at_spot
    side = jnp.where(lat >= 0, F32(1), F32(-1))[:, None]
    way = jnp.where((along > -g.standoff_mm * F32(0.5))[:, None], spot + side * g.detour_mm * n, spot)
    dest = jnp.where(push[:, None], ball + g.final_lead_mm * d, way)
    near = pushing.length(way - pos) < F32(200)
    go = jnp.where(near, g.near_vcode, g.approach_vcode)
    v = jnp.where(push, g.end_vcode, jnp.where(spin, F32(-1), go))
    return dest, v, jnp.where(err > 0, I32(14), I32(0))


def stuck(ball: jax.Array, s: jax.Array) -> jax.Array:
    """(M,) bool: balls that no push gets into the own pocket (no fish fits behind them): on the own end
    wall, on a side wall, or behind the other team's wall. ball (M, 2) [mm]; s as :func:`ball_route`."""
    u, aw = s * ball[:, 0], jnp.abs(ball[:, 1])
    return (u > F32(1410)) | (aw > F32(900)) | ((u < -F32(WALL_X)) & (aw < F32(BLOCK_TOP + 40)))


def choose(pos: jax.Array, ball: jax.Array, worth: jax.Array, value: jax.Array, current: jax.Array
           ) -> jax.Array:
    """(F,) int32 target ball per fish (-1: none): the current one while worth it, else the best by ``value``
    (M,) - distance [m], never the team mate's (fish in order)."""
    f = pos.shape[0]
    d = pushing.length(pos[:, None, :] - ball[None, :, :])  # (F, M)
    score = value[None, :] - d / F32(1000)
    taken = jnp.zeros(ball.shape[:1], bool)
    out = []
    for j in range(f):
        cur = current[j]
        keep = (cur >= 0) & worth[jnp.clip(cur, 0, None)] & ~taken[jnp.clip(cur, 0, None)]
        ok = worth & ~taken
        best = jnp.argmax(jnp.where(ok, score[j], -jnp.inf)).astype(I32)
        t = jnp.where(keep, cur, jnp.where(jnp.any(ok), best, I32(-1)))
        taken = taken | ((jnp.arange(ball.shape[0]) == t) & (t >= 0))
        out.append(t)
    return jnp.stack(out).astype(I32)


def make_policy(mission: Any) -> Policy:
    """The pocket pusher for 抢球大作战 or 抢球博弈 (ball radii and values from the mission)."""
    if mission is None or mission.name not in MISSIONS:
        raise ValueError(f"pocket_pusher plays {MISSIONS} and needs the mission object (ball radii and values): "
                         "strategies.get('pocket_pusher', mission=urwpg_jax.make('rainbow_ball_race'))")
    if mission.name == "ball_race":
        from urwpg_jax.missions.ball_race import BALL_RACE_WEIGHTS as values
    else:
        from urwpg_jax.missions.rainbow_ball_race import BALL_VALUES as values
    return _make(mission.name, tuple(mission.ball_radii), tuple(values))


@functools.cache
def _make(name: str, radii: tuple[int, ...], values: tuple[int, ...]) -> Policy:
    rad = np.asarray(radii, np.float32)
    val = np.asarray(values, np.float32)
    rainbow = name == "rainbow_ball_race"

    def decide(g: PocketGains, obs: Observation, key: jax.Array, state: jax.Array) -> tuple[jax.Array, Any]:
        """(F, 2) int32 decisions and the next target balls."""
        pos, theta = hull_pose(obs.own)
        ball = obs.ball_pos
        s = jnp.where(obs.is_left, F32(-1), F32(1))
        worth = ~in_pocket(ball, jnp.asarray(rad)) & (jnp.abs(ball[:, 0]) < F32(FIELD_HALF_X))
        if rainbow:  # a ball scores once per pocket: skip the ones already scored in ours
            mine = jnp.where(obs.is_left, obs.info.left, obs.info.right)
            worth = worth & (mine == 0)
        value = jnp.asarray(val) * g.value_weight - jnp.where(stuck(ball, s), g.stuck_penalty, F32(0))
        target = choose(pos, ball, worth, value, state)
        has = target >= 0
        b = ball[jnp.clip(target, 0, None)]
        bd, end = ball_route(g, b, jnp.asarray(rad)[jnp.clip(target, 0, None)], s)
        wide = pushing.push_codes(g, pos, theta, obs.own.head, b, bd)
        narrow = pushing.push_codes(dataclasses.replace(g, cone=g.end_cone), pos, theta, obs.own.head, b, bd)
        dest, _, pushing_now, near = (jnp.where(end[:, None] if w.ndim == 2 else end, n, w)
                                      for w, n in zip(wide, narrow, strict=True))
        fin = is_final(g, b, jnp.asarray(rad)[jnp.clip(target, 0, None)], s)
        fdest, fv, spin_tc = final_push(g, pos, theta, b, bd)
        dest = jnp.where(fin[:, None], fdest, dest)
        # an approach or detour point beyond the pool walls would pin the fish against them: keep it inside
        dest = jnp.stack([jnp.clip(dest[:, 0], -g.edge_x_mm, g.edge_x_mm),
                          jnp.clip(dest[:, 1], -g.edge_z_mm, g.edge_z_mm)], -1)
        dest = pushing.round_walls(pos, dest, (-WALL_X, WALL_X), WALL_HALF_Z, g.pass_z_mm)
        v = jnp.where(pushing_now, jnp.where(end, g.end_vcode, g.push_vcode),
                      jnp.where(near, g.near_vcode, g.approach_vcode))
        v = jnp.where(fin, fv, v)
        spin = v < F32(0)
        vc, tc = steer_codes(pos, theta, dest, jnp.maximum(v, F32(0)), jnp.broadcast_to(g.slow_deg, v.shape),
                             g.turn_scale)
        # the turn on the spot keeps a crawl: a fish slower than 2 mm/s does not turn at all (spec 2.2), so a
        # V0 turn froze the fish at its standoff point for good once its speed had ramped down
        spin_vc = jnp.clip(jnp.round(g.spin_vcode), 0, 14).astype(I32)
        dec = jnp.stack([jnp.where(spin, spin_vc, vc), jnp.where(spin, spin_tc, tc)], -1)
        dec = jnp.where(has[:, None], dec, jnp.array([0, 7], I32))
        return dec, target

    return Policy(name=f"{NAME}_{name}", decide=decide, init_state=init_state, default_params=default_gains())


def init_state(fish_per_team: int) -> jax.Array:
    """(F,) int32 target ball of each fish, -1 (none yet)."""
    return jnp.full((fish_per_team,), -1, I32)
