"""Shared pieces of the one-team mission baselines (obstacle_racer, dribbler, relay_runner, pocketer): gains
dataclasses built from a (default, lower, upper) table, going to a point with Dribble, and pushing a ball
towards a target the way a striker does (get behind the ball on the ball -> target line, then swim through
it), all for one fish in JAX.

Pushing: while the fish is inside a cone behind the ball as seen from the target (``cone_deg`` half-angle,
``cone_slack_mm`` of slack at the ball), it steers at the point ``lead_mm`` beyond the ball on the
ball -> target line at ``push_vcode``; otherwise it goes to the waypoint ``behind_mm`` behind the ball on that
line at ``approach_vcode`` (``near_vcode`` within 200 mm of it), first ``detour_k * behind_mm`` to the side
when it is level with or ahead of the ball (so it does not push the ball backwards). Every fresh fish-ball
contact stops the ball (spec 5.3), so the ball only travels while the fish keeps pushing; to keep it on its
nose the push over-corrects like the water-polo striker's: heading = aim direction + ``push_gain`` x (head ->
lead point - aim direction) + ``push_bias_deg``, so a ball sliding off one side is followed. The steering
(:func:`steer`) is proportional: TCode 7 + ``turn_gain`` x heading error (clipped; the sharpest turn beyond
2.3 rad), and a gear that drops with the heading error (2 above 1 rad, 4 above 0.5, 8 above 0.2).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.helpers import dribble, get_angle_degree, to_radians
from urwpg_jax.observe import TeamView
from urwpg_jax.state import F32

# name: (default, lower, upper); angles in degrees, distances in mm, codes rounded to integers.
PUSH_GAINS: dict[str, tuple[float, float, float]] = {
    "behind_mm": (180.0, 80.0, 400.0),  # the approach waypoint this far behind the ball
    "lead_mm": (60.0, 0.0, 300.0),  # the push aims this far beyond the ball
    "cone_deg": (24.0, 5.0, 60.0),  # half-angle of the push cone behind the ball
    "cone_slack_mm": (25.0, 0.0, 120.0),  # lateral slack of the cone at the ball
    "detour_k": (1.2, 0.5, 2.5),  # sideways detour (x behind_mm) when level with or ahead of the ball
    "push_vcode": (8.0, 2.0, 14.0),  # VCode while pushing
    "approach_vcode": (10.0, 3.0, 14.0),  # VCode on the way to the waypoint
    "near_vcode": (6.0, 1.0, 14.0),  # VCode near the approach waypoint (and Dribble VCode2)
    "theta1_deg": (12.0, 2.0, 45.0),  # Dribble angleTheta1
    "theta2_deg": (70.0, 20.0, 150.0),  # Dribble angleTheta2
    "dis_mm": (150.0, 30.0, 600.0),  # Dribble disThreshold
    "cycles": (8.0, 3.0, 20.0),  # Dribble cycles
    "reach_mm": (120.0, 40.0, 400.0),  # a waypoint counts as reached this close
    "turn_gain": (7.0, 2.0, 14.0),  # steer: TCode 7 + this x heading error [rad]
    "push_gain": (3.0, 0.5, 6.0),  # push heading = aim dir + this x (head -> lead point - aim dir)
    "push_bias_deg": (-10.0, -20.0, 20.0),  # ... plus this (contacts only ever turn a fish to +theta)
}


def gains_table(*tables: dict[str, tuple[float, float, float]]) -> dict[str, tuple[float, float, float]]:
    """Merge gain tables (later ones override)."""
    out: dict[str, tuple[float, float, float]] = {}
    for t in tables:
        out.update(t)
    return out


def make_gains_class(name: str, table: dict[str, tuple[float, float, float]]) -> type:
    """A frozen dataclass registered as a pytree with one () float32 field per gain, with ``from_values``,
    ``defaults`` and ``bounds`` (the CMA-ES box)."""
    cls = dataclasses.make_dataclass(name, [(k, jax.Array) for k in table], frozen=True)
    cls = jax.tree_util.register_dataclass(cls)

    def from_values(values: dict[str, float]) -> Any:
        unknown = set(values) - set(table)
        if unknown:
            raise ValueError(f"unknown {name} gains {sorted(unknown)}; known: {sorted(table)}")
        return cls(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in table.items()})

    cls.from_values = staticmethod(from_values)
    cls.defaults = staticmethod(lambda: from_values({}))
    cls.bounds = staticmethod(lambda: (cls(**{k: jnp.asarray(v[1], F32) for k, v in table.items()}),
                                       cls(**{k: jnp.asarray(v[2], F32) for k, v in table.items()})))
    cls.__doc__ = f"{name}: the tunable gains (all () float32), " + ", ".join(table) + "."
    return cls


def length(v: jax.Array) -> jax.Array:
    """(...) length of (..., 2) vectors (written out: a sum over the size-2 axis is slow under vmap)."""
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def unit(v: jax.Array) -> jax.Array:
    n = length(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def heading_to(src: jax.Array, dst: jax.Array) -> jax.Array:
    """() float32 [rad] direction of dst - src, as the original's helpers compute it."""
    return to_radians(get_angle_degree(dst - src))


def goto(g: Any, fish: TeamView, point: jax.Array, vcode: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Dribble the fish centre to ``point`` at ``vcode`` (``near_vcode`` within ``dis_mm``)."""
    return dribble(fish, point, heading_to(fish.pos, point), g.theta1_deg, g.theta2_deg, g.dis_mm, vcode,
                   g.near_vcode, g.cycles)


def steer(g: Any, fish: TeamView, point: jax.Array, vcode: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Proportional steering of the fish centre at ``point`` with ``vcode`` on a straight course (see the
    module docstring): (vcode, tcode)."""
    d = point - fish.pos
    err = jnp.arctan2(d[1], d[0]) - fish.theta
    err = jnp.mod(err + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    k = jnp.clip(jnp.round(err * g.turn_gain), -7, 7)
    t = jnp.where(err > F32(2.3), 15, jnp.where(err < F32(-2.3), 0, 7 + k))
    a = jnp.abs(err)
    v = jnp.where(a > F32(1.0), 2, jnp.where(a > F32(0.5), 4, jnp.where(a > F32(0.2), 8, jnp.round(vcode))))
    v = jnp.where((length(d) < F32(150)) & (v > 8), 8, v)
    return jnp.clip(v, 0, 15).astype(jnp.int32), t.astype(jnp.int32)


def strike(g: Any, fish: TeamView, ball: jax.Array, target: jax.Array
           ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Push ``ball`` towards ``target``: (vcode, tcode, pushing () bool)."""
    u = unit(target - ball)
    p = fish.pos - ball
    along = p[0] * u[0] + p[1] * u[1]  # < 0: behind the ball
    lat = -p[0] * u[1] + p[1] * u[0]
    tan_c = jnp.tan(g.cone_deg * F32(np.pi / 180))
    pushing = (along < F32(-60)) & (jnp.abs(lat) < tan_c * (-along) + g.cone_slack_mm)
    side = jnp.where(lat >= 0, F32(1), F32(-1))
    perp = jnp.stack([-u[1], u[0]])
    behind = ball - u * g.behind_mm
    detour = behind + perp * side * g.detour_k * g.behind_mm
    approach = jnp.where(along > F32(-40), detour, behind)
    aim = jnp.arctan2(u[1], u[0])
    to_lead = ball + u * g.lead_mm - fish.hull[0]
    off = jnp.mod(jnp.arctan2(to_lead[1], to_lead[0]) - aim + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    want = aim + g.push_gain * off + g.push_bias_deg * F32(np.pi / 180)
    push_pt = fish.pos + F32(1000) * jnp.stack([jnp.cos(want), jnp.sin(want)])
    dest = jnp.where(pushing, push_pt, approach)
    close = length(approach - fish.pos) < F32(200)
    v_app = jnp.where(close, jnp.minimum(g.approach_vcode, g.near_vcode), g.approach_vcode)
    v, t = steer(g, fish, dest, jnp.where(pushing, g.push_vcode, v_app))
    return v, t, pushing


def route_point(pos: jax.Array, idx: jax.Array, route: jax.Array, reach: jax.Array
                ) -> tuple[jax.Array, jax.Array]:
    """The current waypoint of a route (K, 2) and its index, advanced past a reached one (one a cycle)."""
    k = route.shape[0]
    cur = route[jnp.clip(idx, 0, k - 1)]
    reached = (length(cur - pos) < reach) & (idx < k)
    idx = jnp.where(reached, idx + 1, idx)
    return route[jnp.clip(idx, 0, k - 1)], idx
