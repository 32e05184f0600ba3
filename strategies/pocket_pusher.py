"""A parametric baseline for the two ball races (抢球大作战, 抢球博弈): carry balls into the own pocket.

The own pocket is behind the wall on the own half (``obs.is_left``: the left pocket on the LEFT half) and
opens only towards the side wall, so each ball goes along a route, in the own frame (u = distance towards the
own side wall, x = -u on the left half; w = z; s_w the side the ball is on):

1. *out*: a ball in front of the wall (u < ``strip_u_mm`` - 100 and |w| < ``side_w_mm`` - 150) is pushed to
   (min(u, 850), s_w x ``side_w_mm``), beyond the wall end;
2. *along*: a ball beyond the wall end is pushed along the side lane to (``strip_u_mm``, s_w x ``side_w_mm``);
3. *in*: a ball in the outer strip (u >= ``strip_u_mm`` - 100) is pushed towards the aim point
   (``aim_u_mm``, -s_w x ``aim_w_mm``) inside the pocket, but never flatter than ``min_push_deg`` from the
   x axis (the fish behind it must fit between the ball and the side wall).

Each fish keeps a target ball (policy state) while the ball is worth it: not in a pocket (with its own
radius), and in 抢球博弈 not yet scored in this pocket (``obs.info``). A new target maximises value x
``value_weight`` - distance / 1000 (ball 4 is worth 3 in 抢球大作战; 3/2/1 by size in 抢球博弈), never the
team mate's. The push is :func:`strategies.pushing.push_codes` (hole_pusher's push, steered by
``steer_codes`` from the hull pose), its steering points kept ``edge_x_mm`` / ``edge_z_mm`` inside the pool;
a fish that would swim through a wall goes round its end first (:func:`strategies.pushing.round_walls`).
Known gap: it pockets no ball yet (balls pushed along the side lane drift onto the pool's side walls, where
no fish fits behind them). The gains
(:class:`PocketGains`, bounds from :func:`bounds`) are the ``urwpg tune`` search space; the defaults are
hand-set.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from . import pushing
from .striker import hull_pose, steer_codes

NAME = "pocket_pusher"
MISSIONS = ("ball_race", "rainbow_ball_race")
WALL_X, WALL_HALF_Z = 964.0, 555.0  # obs5/obs6 (r = 58 on the 3000 pool)
POCKET_U = (978.0, 1152.0)  # the pocket between the blocks, own frame
POCKET_W = 507.0
FIELD_HALF_X = 1500.0
FISH_REACH_MM = 512.0  # ball centre to tail end of the fish pushing it (58 + 110 + 344)

_GAINS: dict[str, tuple[float, float, float]] = {
    "behind_mm": (170.0, 80.0, 400.0),  # approach point this far behind the ball on its route
    "lead_mm": (60.0, 0.0, 300.0),  # a push steers at the point this far beyond the ball
    "cone": (0.45, 0.1, 1.5),  # push while the lateral offset < cone x distance behind + 25 mm
    "push_vcode": (8.0, 3.0, 14.0),
    "approach_vcode": (10.0, 3.0, 14.0),
    "near_vcode": (6.0, 1.0, 14.0),  # approach VCode within 200 mm of the approach point
    "side_w_mm": (800.0, 680.0, 930.0),  # the side lane beyond the wall end
    "strip_u_mm": (1290.0, 1230.0, 1380.0),  # where the ball turns in
    "aim_u_mm": (1040.0, 1000.0, 1090.0),  # the aim point inside the pocket ...
    "aim_w_mm": (0.0, -300.0, 300.0),  # ... and its offset across it (towards the far side when > 0)
    "min_push_deg": (55.0, 25.0, 80.0),  # the final push is at least this steep
    "pass_z_mm": (870.0, 700.0, 950.0),  # fish go round a wall end at this |z|
    "value_weight": (1.0, 0.0, 5.0),  # target score = value x this - distance [m]
    "detour_mm": (260.0, 100.0, 600.0),  # push_plan: sideways detour when level with or ahead of the ball
    "cone_mm": (25.0, 0.0, 120.0),  # push_plan: push-cone slack at the ball
    "push_gain": (2.0, 0.5, 6.0),  # push_plan: heading over-correction of the push
    "slow_deg": (50.0, 15.0, 120.0),  # steer_codes: heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # steer_codes: scales the turn thresholds
    "edge_x_mm": (1380.0, 1200.0, 1450.0),  # steering points are kept within |x| <= this ...
    "edge_z_mm": (880.0, 700.0, 950.0),  # ... and |z| <= this
}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PocketGains:
    """The tunable gains, () float32 each (meaning and bounds: ``_GAINS`` in the source)."""

    behind_mm: jax.Array
    lead_mm: jax.Array
    cone: jax.Array
    push_vcode: jax.Array
    approach_vcode: jax.Array
    near_vcode: jax.Array
    side_w_mm: jax.Array
    strip_u_mm: jax.Array
    aim_u_mm: jax.Array
    aim_w_mm: jax.Array
    min_push_deg: jax.Array
    pass_z_mm: jax.Array
    value_weight: jax.Array
    detour_mm: jax.Array
    cone_mm: jax.Array
    push_gain: jax.Array
    slow_deg: jax.Array
    turn_scale: jax.Array
    edge_x_mm: jax.Array
    edge_z_mm: jax.Array

    @property
    def approach_mm(self) -> jax.Array:
        return self.behind_mm

    @property
    def cone_k(self) -> jax.Array:
        return self.cone

    @staticmethod
    def from_values(values: dict[str, float]) -> PocketGains:
        """Gains from a name -> value dict (missing names keep their defaults; unknown names are refused)."""
        unknown = set(values) - set(_GAINS)
        if unknown:
            raise ValueError(f"unknown pocket_pusher gains {sorted(unknown)}; known: {sorted(_GAINS)}")
        return PocketGains(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in _GAINS.items()})


def default_gains() -> PocketGains:
    return PocketGains.from_values({})


def bounds() -> tuple[PocketGains, PocketGains]:
    """(lower, upper) gains: the box of the search space."""
    lo = PocketGains(**{k: jnp.asarray(v[1], F32) for k, v in _GAINS.items()})
    hi = PocketGains(**{k: jnp.asarray(v[2], F32) for k, v in _GAINS.items()})
    return lo, hi


def in_pocket(ball: jax.Array, radii: jax.Array) -> jax.Array:
    """(M,) bool: the ball circle lies in either pocket (IsBallInSpecialGoal). ball (M, 2), radii (M,) [mm]."""
    u, w = jnp.abs(ball[:, 0]), jnp.abs(ball[:, 1])
    return (u - radii >= F32(POCKET_U[0])) & (u + radii <= F32(POCKET_U[1])) & (w + radii <= F32(POCKET_W))


def ball_route(g: PocketGains, ball: jax.Array, s: jax.Array) -> jax.Array:
    """(F, 2) [mm] where each fish's ball should go next (world frame). ball (F, 2); s () +1 if the own
    pocket is at x > 0, else -1."""
    u, w = s * ball[:, 0], ball[:, 1]
    sw = jnp.where(w >= 0, F32(1), F32(-1))
    strip = u >= g.strip_u_mm - F32(100)
    beyond = jnp.abs(w) >= g.side_w_mm - F32(150)
    # 3. in: towards the aim point, at least min_push_deg steep (phi from the -u axis)
    du, dw = u - g.aim_u_mm, jnp.abs(w + sw * g.aim_w_mm)
    phi = jnp.arctan2(dw, jnp.maximum(du, F32(1)))
    room = jnp.clip((F32(FIELD_HALF_X - 15) - u) / F32(FISH_REACH_MM), F32(-1), F32(1))
    phi = jnp.maximum(phi, jnp.maximum(jnp.arccos(room), g.min_push_deg * F32(np.pi / 180)))
    in_u, in_w = u - F32(400) * jnp.cos(phi), w - sw * F32(400) * jnp.sin(phi)
    # 2. along the side lane; 1. out beyond the wall end
    along_u, along_w = g.strip_u_mm, sw * g.side_w_mm
    out_u, out_w = jnp.minimum(u, F32(850)), sw * g.side_w_mm
    tu = jnp.where(strip, in_u, jnp.where(beyond, along_u, out_u))
    tw = jnp.where(strip, in_w, jnp.where(beyond, along_w, out_w))
    return jnp.stack([s * tu, tw], -1)


def choose(g: PocketGains, pos: jax.Array, ball: jax.Array, worth: jax.Array, value: jax.Array,
           current: jax.Array) -> jax.Array:
    """(F,) int32 target ball per fish (-1: none): the current one while worth it, else the best by value
    x value_weight - distance [m], never the team mate's (fish in order)."""
    f = pos.shape[0]
    d = pushing.length(pos[:, None, :] - ball[None, :, :])  # (F, M)
    score = value[None, :] * g.value_weight - d / F32(1000)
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
        target = choose(g, pos, ball, worth, jnp.asarray(val), state)
        has = target >= 0
        b = ball[jnp.clip(target, 0, None)]
        bd = ball_route(g, b, s)
        dest, _, pushing_now, near = pushing.push_codes(g, pos, theta, obs.own.head, b, bd)
        # an approach or detour point beyond the pool walls would pin the fish against them: keep it inside
        dest = jnp.stack([jnp.clip(dest[:, 0], -g.edge_x_mm, g.edge_x_mm),
                          jnp.clip(dest[:, 1], -g.edge_z_mm, g.edge_z_mm)], -1)
        dest = pushing.round_walls(pos, dest, (-WALL_X, WALL_X), WALL_HALF_Z, g.pass_z_mm)
        v = jnp.where(pushing_now, g.push_vcode, jnp.where(near, g.near_vcode, g.approach_vcode))
        vc, tc = steer_codes(pos, theta, dest, v, jnp.broadcast_to(g.slow_deg, v.shape), g.turn_scale)
        dec = jnp.stack([vc, tc], -1)
        dec = jnp.where(has[:, None], dec, jnp.array([0, 7], I32))
        return dec, target

    return Policy(name=f"{NAME}_{name}", decide=decide, init_state=init_state, default_params=default_gains())


def init_state(fish_per_team: int) -> jax.Array:
    """(F,) int32 target ball of each fish, -1 (none yet)."""
    return jnp.full((fish_per_team,), -1, I32)
