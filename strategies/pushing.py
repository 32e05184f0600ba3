"""Shared pieces of the parametric ball-pushing baselines (:mod:`strategies.pocket_pusher`,
:mod:`strategies.rescuer`): push a ball along a direction (the striker's push), and go round a wall.

The push (:func:`push_plan`, the striker's of :mod:`strategies.striker`, towards a point instead of a goal): the
fish steers to the waypoint ``behind_mm`` behind the ball on the ball -> destination line (``detour_mm`` to the
side first when it is level with or ahead of the ball); it pushes once within ``reach_mm`` of the waypoint, or
once the ball lies within ``line_deg`` of the line as seen from the fish (``keep_deg`` while its head is within
``keep_mm`` of the ball). Pushing, it steers its head at the point ``lead_mm`` beyond the ball, over-correcting
by ``push_gain`` and biased by ``push_bias_deg``, at ``push_vcode`` (``charge_vcode`` while the head is farther
than ``charge_mm``). Every fresh fish-ball contact stops the ball dead (spec 5.3), so a ball only travels while
a fish keeps its nose on it. Steering is the striker's bang-bang :func:`strategies.striker.steer_codes` from
the heading ``turn_lead_cycles`` ahead, on the noise-free hull pose. The same logic, written in C#, scored in
the original (the recording harness's prototype of these baselines).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.state import F32, I32

from .striker import steer_codes

DEG = np.float32(np.pi / 180)
MS_PER_CYCLE = 100

# name: (default, lower, upper); distances [mm], angles [deg], codes rounded to integers
PUSH_GAINS: dict[str, tuple[float, float, float]] = {
    "behind_mm": (200.0, 80.0, 500.0),  # the waypoint this far behind the ball on its line
    "reach_mm": (90.0, 20.0, 300.0),  # push once the centre is this close to the waypoint ...
    "line_deg": (7.2, 2.0, 45.0),  # ... or the ball is within this angle of the line seen from the fish
    "keep_deg": (45.0, 10.0, 80.0),  # ... or within this angle while the head is within keep_mm of the ball
    "keep_mm": (300.0, 120.0, 600.0),
    "detour_mm": (300.0, 100.0, 600.0),  # a fish level with or ahead of the ball goes this far beside it first
    "lead_mm": (15.0, 0.0, 300.0),  # the push steers the head at the point this far beyond the ball ...
    "push_gain": (3.0, 0.5, 6.0),  # ... heading = line + this x (head -> that point - line) ...
    "push_bias_deg": (-10.0, -20.0, 20.0),  # ... + this
    "push_vcode": (9.0, 3.0, 14.0),
    "charge_vcode": (10.0, 3.0, 14.0),  # the push's VCode while the head is farther than charge_mm
    "charge_mm": (380.0, 0.0, 1000.0),
    "approach_vcode": (10.0, 3.0, 14.0),
    "push_slow_deg": (40.0, 10.0, 90.0),  # V1 (turn nearly in place) above this heading error, pushing ...
    "approach_slow_deg": (69.0, 20.0, 120.0),  # ... and approaching
    "turn_lead_cycles": (5.0, 0.0, 20.0),  # steer from the heading the fish will have after this many cycles
    "turn_scale": (0.41, 0.2, 4.0),  # steer_codes turn thresholds x this
}


def length(v: jax.Array) -> jax.Array:
    """(...,) length of (..., 2) vectors (written out: sums over the size-2 axis are slow under vmap)."""
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def unit(v: jax.Array) -> jax.Array:
    """(..., 2) unit vectors (zero stays zero)."""
    n = length(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def _wrap(a: jax.Array) -> jax.Array:
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def push_plan(g: object, pos: jax.Array, theta: jax.Array, head: jax.Array, ball: jax.Array,
              ball_dest: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Where each fish steers to push its ball towards ``ball_dest`` (the striker's push, module docstring).

    Args: g: gains with the :data:`PUSH_GAINS` fields (() float32 each); pos, head, ball, ball_dest (F, 2) [mm];
      theta (F,) [rad].
    Returns: (dest (F, 2) [mm] the point to steer the centre at, vcode (F,) float32, slow_deg (F,) float32).
    """
    d = unit(ball_dest - ball)
    rel = pos - ball
    along = rel[:, 0] * d[:, 0] + rel[:, 1] * d[:, 1]  # < 0: behind the ball
    lat = -rel[:, 0] * d[:, 1] + rel[:, 1] * d[:, 0]
    line = jnp.arctan2(d[:, 1], d[:, 0])
    to_ball = ball - pos
    off = jnp.abs(_wrap(jnp.arctan2(to_ball[:, 1], to_ball[:, 0]) - line))
    head_ball = length(head - ball)
    way = ball - d * g.behind_mm
    reach = length(way - pos) < g.reach_mm
    pushing = (along < 0) & (reach | (off < g.line_deg * DEG) | ((head_ball < g.keep_mm) & (off < g.keep_deg * DEG)))
    side = jnp.where(lat >= 0, F32(1), F32(-1))[:, None]
    perp = jnp.stack([-d[:, 1], d[:, 0]], -1)
    way = jnp.where(((along > -40) & ~pushing)[:, None], way + perp * side * g.detour_mm, way)
    q = ball + d * g.lead_mm
    aim = jnp.arctan2(q[:, 1] - head[:, 1], q[:, 0] - head[:, 0])
    h = line + g.push_gain * _wrap(aim - line) + g.push_bias_deg * DEG
    push_dest = pos + F32(1000) * jnp.stack([jnp.cos(h), jnp.sin(h)], -1)
    dest = jnp.where(pushing[:, None], push_dest, way)
    vcode = jnp.where(pushing, jnp.where(head_ball > g.charge_mm, g.charge_vcode, g.push_vcode), g.approach_vcode)
    slow = jnp.where(pushing, g.push_slow_deg, g.approach_slow_deg)
    return dest, vcode, slow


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


def codes(g: object, pos: jax.Array, theta: jax.Array, omega: jax.Array, dest: jax.Array, vcode: jax.Array,
          slow_deg: jax.Array) -> jax.Array:
    """(F, 2) int32 [VCode, TCode] steering each fish centre at ``dest`` from the heading ``turn_lead_cycles``
    ahead (the striker's ``steer_codes``)."""
    ahead = theta + omega * g.turn_lead_cycles * F32(MS_PER_CYCLE / 1000)
    v, t = steer_codes(pos, ahead, dest, vcode, slow_deg, g.turn_scale)
    return jnp.stack([v, t], -1).astype(I32)


def gains_class(name: str, extra: dict[str, tuple[float, float, float]], doc: str) -> tuple[type, dict]:
    """A frozen, pytree-registered gains dataclass with the :data:`PUSH_GAINS` fields then ``extra`` (all ()
    float32 arrays), and the merged ``name -> (default, lower, upper)`` table."""
    table = {**PUSH_GAINS, **extra}
    cls = dataclasses.make_dataclass(name, [(k, jax.Array) for k in table], frozen=True)
    cls.__doc__ = doc
    return jax.tree_util.register_dataclass(cls), table


def from_values(cls: type, table: dict, values: dict[str, float], what: str) -> object:
    """Gains from a name -> value dict (missing names keep their defaults; unknown names are refused)."""
    unknown = set(values) - set(table)
    if unknown:
        raise ValueError(f"unknown {what} gains {sorted(unknown)}; known: {sorted(table)}")
    return cls(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in table.items()})


def bounds_of(cls: type, table: dict) -> tuple[object, object]:
    """(lower, upper) gains of a :func:`gains_class` table."""
    return (cls(**{k: jnp.asarray(v[1], F32) for k, v in table.items()}),
            cls(**{k: jnp.asarray(v[2], F32) for k, v in table.items()}))
