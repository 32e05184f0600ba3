"""A parametric strategy for 水中搬运 (``ball_moving``): each fish pushes balls, one at a time, over their holes.

Every fresh fish-ball contact stops the ball dead (spec 5.3), so a ball only travels while a fish keeps its
nose on it; ball k scores the first cycle its centre is within 22 mm of hole k, so a push along the line
ball -> hole that passes over the hole scores even if the ball rolls on.

Per fish (F = 2), with ``b`` its ball (filtered observation), ``h`` its hole and ``u`` the unit vector b -> h:

* **target**: sticky in the policy state; when the fish has none (or its ball went in) it takes, of the balls
  not yet in (``Ball{k}InHole``, ``obs.info``) and not its mate's, the one with the lowest
  ``|fish - approach point| + hole_w x |ball - hole|``.
* **approach**: steer (``striker.steer_codes``) to the point ``approach_mm`` behind the ball on the hole -> ball
  line, or first to a point ``detour_mm`` beside it when the fish is level with or ahead of the ball.
* **push** once the fish is behind the ball inside a cone (half-width ``cone_k`` x distance behind +
  ``cone_mm``): steer the head at the point ``lead_mm`` beyond the ball on the ball -> hole line, with the
  heading over-corrected by ``push_gain`` (so a ball sliding off one side of the nose is followed), at
  ``push_vcode``, or ``slow_vcode`` once the ball is within ``slow_mm`` of its hole.
* a fish without a ball left waits at its parking point.

What the strategy sees: own poses from the hulls (exact), ball positions with the observation noise, smoothed
in the policy state (estimate += ``ball_filter`` x (observed - estimate), reset on a jump of 200 mm).
Geometry (the holes) comes by closure from the mission; the gains are the CMA-ES search space (:func:`bounds`).
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.missions.ball_moving import hole_positions
from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from .pushing import length, make_gains_class, push_plan, unit
from .striker import hull_pose, steer_codes

NAME = "hole_pusher"
NO_TARGET = -1
BALL_SNAP_MM = 200.0
PARK = ((-1000.0, 700.0), (-1000.0, -700.0))  # where a fish with nothing left to push waits

# name: (default, lower, upper); distances in mm, angles in degrees, codes rounded.
_GAINS: dict[str, tuple[float, float, float]] = {
    "approach_mm": (180.0, 80.0, 500.0),  # approach point behind the ball
    "detour_mm": (260.0, 100.0, 600.0),  # sideways detour when level with or ahead of the ball
    "cone_k": (0.45, 0.1, 1.5),  # push cone half-width per mm behind the ball ...
    "cone_mm": (25.0, 0.0, 120.0),  # ... plus this
    "lead_mm": (40.0, 0.0, 300.0),  # the head aims this far beyond the ball on the ball -> hole line
    "push_gain": (2.0, 0.5, 6.0),  # heading over-correction of the push
    "push_vcode": (6.0, 2.0, 12.0),  # VCode of a push ...
    "slow_vcode": (3.0, 1.0, 10.0),  # ... within slow_mm of the hole
    "slow_mm": (150.0, 0.0, 600.0),
    "approach_vcode": (9.0, 3.0, 14.0),  # VCode of the approach
    "slow_deg": (50.0, 15.0, 120.0),  # heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # scales steer_codes' turn thresholds
    "turn_lead_cycles": (4.0, 0.0, 15.0),  # steer from the heading the fish will have this many cycles ahead
    "hole_w": (0.5, 0.0, 3.0),  # target choice: weight of the ball's distance to its hole
    "ball_filter": (0.4, 0.05, 1.0),  # ball estimate smoothing (1: none)
}


PusherGains = make_gains_class("PusherGains", _GAINS, "hole_pusher")


def default_gains() -> Any:
    return PusherGains.defaults()


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains: the box of the CMA-ES search space."""
    return PusherGains.bounds()


@functools.cache
def _make(holes: tuple[tuple[float, float], ...]) -> Policy:
    hole_arr = np.asarray(holes, np.float32)
    m = hole_arr.shape[0]
    park = jnp.asarray(PARK, F32)

    def decide(g: PusherGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        target, est, seen = state
        f = obs.own.pos.shape[0]
        raw = obs.ball_pos
        snap = ~seen | (length(raw - est) > F32(BALL_SNAP_MM))
        ball = jnp.where(snap[:, None], raw, est + g.ball_filter * (raw - est))
        pos, theta = hull_pose(obs.own)
        head = obs.own.head
        holes_j = jnp.asarray(hole_arr)
        free = jnp.asarray(obs.info) == 0  # (M,) not in yet
        u = unit(holes_j - ball)
        approach = ball - g.approach_mm * u  # (M, 2)
        # sticky targets: keep while the ball is out; otherwise choose (fish 0 first, then fish 1)
        for i in range(f):
            keep = (target[i] >= 0) & free[jnp.maximum(target[i], 0)]
            mate = target[1 - i] if f == 2 else jnp.asarray(NO_TARGET, I32)
            ok = free & (jnp.arange(m) != mate)
            cost = length(approach - pos[i]) + g.hole_w * length(ball - holes_j)
            pick = jnp.argmin(jnp.where(ok, cost, F32(jnp.inf))).astype(I32)
            new = jnp.where(keep, target[i], jnp.where(jnp.any(ok), pick, NO_TARGET))
            target = target.at[i].set(new)
        has = target >= 0
        tb = ball[jnp.maximum(target, 0)]
        th = holes_j[jnp.maximum(target, 0)]
        plan = jax.vmap(lambda p, t, hd, b, h: push_plan(g, p, t, hd, b, h))
        dest, v, pushing = plan(pos, theta, head, tb, th)
        near = length(tb - th) < g.slow_mm
        v = jnp.where(pushing & near, g.slow_vcode, v)
        dest = jnp.where(has[:, None], dest, park[:f])
        ahead = theta + obs.own.omega * g.turn_lead_cycles * F32(0.1)
        vc, tc = steer_codes(pos, ahead, dest, v, jnp.broadcast_to(g.slow_deg, (f,)), g.turn_scale)
        vc = jnp.where(jnp.round(v) <= 0, 0, vc)  # a zero speed gain: stay put (the idle baseline)
        at_park = ~has & (length(park[:f] - pos) < F32(150))
        vc = jnp.where(at_park, 0, vc)
        tc = jnp.where(at_park, 7, tc)
        return jnp.stack([vc, tc], -1).astype(I32), (target, ball, jnp.asarray(True))

    def init_state(f: int) -> tuple[jax.Array, jax.Array, jax.Array]:
        return jnp.full((f,), NO_TARGET, I32), jnp.zeros((m, 2), F32), jnp.asarray(False)

    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=default_gains())


def make_policy(mission: Any = None) -> Policy:
    """The policy for 水中搬运 (the holes of ``Match1V1Moving``)."""
    return _make(tuple(map(tuple, hole_positions().tolist())))


def idle_gains() -> Any:
    """Every speed 0: the team does nothing (the baseline the defaults must beat)."""
    return PusherGains.from_values({"push_vcode": 0.0, "slow_vcode": 0.0, "approach_vcode": 0.0})
