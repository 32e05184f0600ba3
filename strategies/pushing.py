"""The one pushing module of the ball-pushing baselines: get behind a ball on the ball -> target line, then
swim through it, in three flavours, plus the shared steering and gains machinery.

* :func:`push_plan` + :func:`push_codes`: the push that scores in 水中搬运 (hole_pusher; also channel_pusher,
  rescuer, pocket_pusher, relay_runner's carry): inside a cone behind the ball (half-width ``cone_k`` x
  distance behind + ``cone_mm``) steer the centre along the ball -> target direction over-corrected by
  ``push_gain`` x (head -> lead point - that direction), else go to the approach point ``approach_mm`` behind
  the ball, or a point ``detour_mm`` beside it when level with or ahead of it; steered by
  :func:`strategies.striker.steer_codes` from the exact hull pose.
* :func:`push_target` + :func:`codes`: the recording harness's striker (``HStrike``, the C# prototype of these
  baselines): while the fish lies in a cone behind the ball as seen from the destination (more than 60 mm
  behind it, lateral offset < ``cone`` x distance behind + 25 mm) it steers at the point ``lead_mm`` beyond
  the ball; otherwise it goes to the approach point ``behind_mm`` behind the ball, first 1.2 ``behind_mm`` to
  the side when it is level with or ahead of the ball; steering (:func:`codes`) is the harness's proportional
  ``HGoTo``. relay_runner's wedge kick; :func:`round_walls` goes round a wall end.
* :func:`strike` + :func:`steer` (one fish, gains from :data:`PUSH_GAINS`): the one-team baselines'
  (obstacle_racer, dribbler, relay_runner, pocketer) push with the same cone, its heading over-corrected like
  the water-polo striker's, plus :func:`goto` (Dribble to a point) and :func:`route_point`.

Trigonometry is :mod:`urwpg_jax.portable_math`'s (float64, rounded to float32; ``tan`` as ``sin / cos``), so a
C# export of a strategy built on this module computes the same values (``strategies/export/pusher.cs.in``).

Every fresh fish-ball contact stops the ball dead (spec 5.3), so a ball only travels while a fish keeps its
nose on it. Gains dataclasses: :func:`make_gains_class` builds one from a (default, lower, upper) table.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import portable_math as pm
from urwpg_jax.helpers import dribble, get_angle_degree, to_radians
from urwpg_jax.observe import TeamView
from urwpg_jax.state import F32, I32


def length(v: jax.Array) -> jax.Array:
    """(...,) length of (..., 2) vectors (written out: sums over the size-2 axis are slow under vmap)."""
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def unit(v: jax.Array) -> jax.Array:
    """(..., 2) unit vectors (zero stays zero)."""
    n = length(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def wrap(a: jax.Array) -> jax.Array:
    """Angle [rad] wrapped to [-pi, pi] (atan2 of its sine and cosine)."""
    return pm.arctan2(pm.sin(a), pm.cos(a))


# ------------------------------------------------------------------------------ hole_pusher's push
def push_plan(g: Any, pos: jax.Array, theta: jax.Array, head: jax.Array, ball: jax.Array, goal: jax.Array
              ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """One fish pushing one ball towards ``goal``: (dest (2,) [mm], vcode () float32, pushing () bool).

    Shared with the other missions' pushers. ``g`` needs approach_mm, detour_mm, cone_k, cone_mm, lead_mm,
    push_gain, push_vcode, approach_vcode. dest is where steer_codes should take the fish's centre.
    """
    u = unit(goal - ball)
    n = jnp.stack([-u[1], u[0]])
    rel = pos - ball
    along, lateral = rel[0] * u[0] + rel[1] * u[1], rel[0] * n[0] + rel[1] * n[1]
    behind = (along < F32(-40)) & (jnp.abs(lateral) < g.cone_k * (-along) + g.cone_mm)
    dir_u = pm.arctan2(u[1], u[0])
    lead = ball + g.lead_mm * u
    dev = jnp.clip(g.push_gain * wrap(pm.arctan2(lead[1] - head[1], lead[0] - head[0]) - dir_u),
                   F32(-np.pi / 2), F32(np.pi / 2))
    push_h = dir_u + dev
    push_dest = pos + F32(1000) * jnp.stack([pm.cos(push_h), pm.sin(push_h)])
    side = jnp.where(lateral >= 0, F32(1), F32(-1))
    approach = ball - g.approach_mm * u
    detour = approach + side * g.detour_mm * n
    dest = jnp.where(behind, push_dest, jnp.where(along > -g.approach_mm * F32(0.5), detour, approach))
    v = jnp.where(behind, g.push_vcode, g.approach_vcode)
    return dest, v, behind


def push_codes(g: Any, pos: jax.Array, theta: jax.Array, head: jax.Array, ball: jax.Array, goal: jax.Array
               ) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """:func:`push_plan` for F fish at once, with the near flag the gear choices use.

    Args: pos, head, ball, goal (F, 2) [mm] (each fish's own ball and its goal); theta (F,) [rad]; ``g`` as
      :func:`push_plan` needs it.
    Returns: (dest (F, 2) [mm], push-plan vcode (F,) float32, pushing (F,) bool, near (F,) bool: not pushing
      and within 200 mm of the approach point ``approach_mm`` behind the ball).
    """
    plan = jax.vmap(lambda p, t, h, b, d: push_plan(g, p, t, h, b, d))
    dest, v, behind = plan(pos, theta, head, ball, goal)
    approach = ball - g.approach_mm * unit(goal - ball)
    near = ~behind & (length(approach - pos) < F32(200))
    return dest, v, behind, near


# ------------------------------------------------------------------------------ the harness's HStrike
def push_target(pos: jax.Array, ball: jax.Array, ball_dest: jax.Array, behind_mm: jax.Array,
                lead_mm: jax.Array, cone: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Where each fish steers to push its ball towards ``ball_dest`` (HStrike, see the module docstring).

    Args: pos, ball, ball_dest (F, 2) [mm]; behind_mm, lead_mm [mm] and cone (push-cone half-width per mm
      behind the ball) () float32.
    Returns: (dest (F, 2) [mm] the point to steer the centre at, pushing (F,) bool, near (F,) bool: not
      pushing and within 200 mm of the approach point).
    """
    d = unit(ball_dest - ball)
    rel = pos - ball
    along = rel[:, 0] * d[:, 0] + rel[:, 1] * d[:, 1]  # < 0: behind the ball
    lat = -rel[:, 0] * d[:, 1] + rel[:, 1] * d[:, 0]  # signed offset from the line
    pushing = (along < F32(-60)) & (jnp.abs(lat) < cone * (-along) + F32(25))
    side = jnp.where(lat >= 0, F32(1), F32(-1))[:, None]
    perp = jnp.stack([-d[:, 1], d[:, 0]], -1)
    way = ball - d * behind_mm
    # level with or ahead of the ball: to the side first, so the fish does not push the ball backwards
    way = jnp.where((along > F32(-40))[:, None], way + perp * side * F32(1.2) * behind_mm, way)
    near = ~pushing & (length(way - pos) < F32(200))
    dest = jnp.where(pushing[:, None], ball + d * lead_mm, way)
    return dest, pushing, near


def round_walls(pos: jax.Array, dest: jax.Array, walls_x: tuple[float, ...], half_z: float,
                pass_z: float | jax.Array, margin: float = 30.0) -> jax.Array:
    """(F, 2) where to steer instead of ``dest`` when one of the walls x = w, |z| <= half_z (``walls_x``) cuts
    the straight line from the fish to ``dest`` (with ``margin`` mm to spare): the point (w -+ 110, +-pass_z)
    on the fish's side of that wall, at the end the line crosses nearer to (the first wall in order wins).

    Args: pos, dest (F, 2) [mm]; walls_x: static wall positions [mm]; half_z, pass_z, margin [mm].
    """
    out = dest
    done = jnp.zeros(pos.shape[:1], bool)
    for w in walls_x:
        fx, dx = pos[:, 0] - F32(w), dest[:, 0] - F32(w)
        span = dest[:, 0] - pos[:, 0]
        t = jnp.where(span != 0, -fx / jnp.where(span != 0, span, F32(1)), F32(0))
        z_cross = pos[:, 1] + t * (dest[:, 1] - pos[:, 1])
        blocked = (fx * dx < 0) & (jnp.abs(z_cross) < F32(half_z + margin)) & ~done
        zs = jnp.where(z_cross >= 0, F32(1), F32(-1))
        wp = jnp.stack([F32(w) + jnp.where(fx < 0, F32(-110), F32(110)), zs * jnp.asarray(pass_z, F32)], -1)
        out = jnp.where(blocked[:, None], wp, out)
        done = done | blocked
    return out


def codes(pos: jax.Array, theta: jax.Array, dest: jax.Array, vcode: jax.Array, turn_gain: jax.Array
          ) -> jax.Array:
    """(F, 2) int32 [VCode, TCode] steering each fish centre at ``dest`` (the harness's ``HGoTo``).

    TCode 7 + ``turn_gain`` x heading error [rad] (rounded, clipped to 0..14), 15 / 0 beyond +-2.3 rad; VCode
    2 above 1 rad of heading error, 4 above 0.5, 8 above 0.2, else ``vcode`` (at most 8 within 150 mm).
    Proportional, unlike the striker's bang-bang :func:`strategies.striker.steer_codes`: with the 10-cycle
    turn ramp a bang-bang turn in place overshoots and a fish facing away from its point swings for ever.
    Args: pos, dest (F, 2) [mm]; theta (F,) [rad]; vcode (F,) or (); turn_gain () [codes / rad].
    """
    d = dest - pos
    err = pm.arctan2(d[:, 1], d[:, 0]) - theta
    err = jnp.mod(err + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    k = jnp.clip(jnp.round(err * turn_gain), -7, 7).astype(I32)
    t = jnp.where(err > F32(2.3), I32(15), jnp.where(err < F32(-2.3), I32(0), I32(7) + k))
    a = jnp.abs(err)
    v = jnp.where(a > F32(1.0), F32(2), jnp.where(a > F32(0.5), F32(4), jnp.where(a > F32(0.2), F32(8),
                                                                                   jnp.round(vcode))))
    v = jnp.where((length(d) < F32(150)) & (v > 8), F32(8), v)
    return jnp.stack([jnp.clip(v, 0, 14).astype(I32), t], -1)


# ------------------------------------------------------------------------------ one-fish strike and gains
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


# push_plan's names for the strike gains (approach point behind the ball, push-cone slope)
PUSH_PLAN_ALIASES = {"approach_mm": "behind_mm", "cone_k": "cone"}


def make_gains_class(name: str, table: dict[str, tuple[float, float, float]], label: str | None = None,
                     aliases: dict[str, str] | None = None) -> type:
    """A frozen dataclass registered as a pytree with one () float32 field per gain, with ``from_values``,
    ``defaults`` and ``bounds`` (the CMA-ES box); ``label`` (default ``name``) names it in errors.
    ``aliases`` maps extra read-only attribute names to gains (e.g. :data:`PUSH_PLAN_ALIASES`, so gains named
    for :func:`strike` also serve :func:`push_plan`)."""
    cls = dataclasses.make_dataclass(name, [(k, jax.Array) for k in table], frozen=True)
    cls = jax.tree_util.register_dataclass(cls)
    for alias, gain in (aliases or {}).items():
        setattr(cls, alias, property(lambda self, gain=gain: getattr(self, gain)))

    def from_values(values: dict[str, float]) -> Any:
        unknown = set(values) - set(table)
        if unknown:
            raise ValueError(f"unknown {label or name} gains {sorted(unknown)}; known: {sorted(table)}")
        return cls(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in table.items()})

    cls.from_values = staticmethod(from_values)
    cls.defaults = staticmethod(lambda: from_values({}))
    cls.bounds = staticmethod(lambda: (cls(**{k: jnp.asarray(v[1], F32) for k, v in table.items()}),
                                       cls(**{k: jnp.asarray(v[2], F32) for k, v in table.items()})))
    cls.__doc__ = f"{name}: the tunable gains (all () float32), " + ", ".join(table) + "."
    return cls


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
    err = pm.arctan2(d[1], d[0]) - fish.theta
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
    tan_c = pm.tan(g.cone_deg * F32(np.pi / 180))
    pushing = (along < F32(-60)) & (jnp.abs(lat) < tan_c * (-along) + g.cone_slack_mm)
    side = jnp.where(lat >= 0, F32(1), F32(-1))
    perp = jnp.stack([-u[1], u[0]])
    behind = ball - u * g.behind_mm
    detour = behind + perp * side * g.detour_k * g.behind_mm
    approach = jnp.where(along > F32(-40), detour, behind)
    aim = pm.arctan2(u[1], u[0])
    to_lead = ball + u * g.lead_mm - fish.hull[0]
    off = jnp.mod(pm.arctan2(to_lead[1], to_lead[0]) - aim + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    want = aim + g.push_gain * off + g.push_bias_deg * F32(np.pi / 180)
    push_pt = fish.pos + F32(1000) * jnp.stack([pm.cos(want), pm.sin(want)])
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
