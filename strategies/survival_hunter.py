"""A parametric strategy for 生存挑战 (``survival``): hunt when attacking, block and flee when defending.

The attacking team is the one on the LEFT half (``TeamsRef[0]``; slot 0 in the first half, slot 1 after the
exchange): its fish 0 scores by touching the other team's fish 1-3, its own fish 1-3 are parked outside.

* **hunter** (own fish 0, attacking): of the opponent's fish 1-3 not yet caught (``obs.info``: caught flags by
  slot) it chases the nearest, aiming ``lead_cycles`` of the prey's velocity ahead, at ``hunt_vcode``
  (``striker.steer_codes``). The three 400 x 400 squares stand on x = 0 (z in -900..-500, -200..200,
  500..900): when hunter and prey are on opposite sides of the line x = 0 (more than ``cross_mm`` from it) it
  first steers through the gap nearest to the middle of the two (z = -1200, -350, +350, +1200).
* **blocker** (own fish 0, defending): holds the point ``block_frac`` of the way from its most threatened fish
  (the nearest to the hunter) towards the hunter, at ``block_vcode``.
* **prey** (own fish 1-3, defending; the server caps them at V8): while the hunter is farther than
  ``safe_mm`` they hold still; closer, they swim away from it (``flee_mm`` ahead, pushed ``wall_mm`` off the walls).

Geometry by closure (the 4500 x 3000 pool); the gains are the search space (:func:`bounds`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp

from urwpg_jax import portable_math as pm
from urwpg_jax.observe import Observation
from urwpg_jax.params import FIELD_4500_NO_GOALS, FieldGeometry
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from .striker import hull_pose, steer_codes

NAME = "survival_hunter"
GAPS_Z = (-1200.0, -350.0, 350.0, 1200.0)  # the ways past the squares on x = 0
PARKED_Z = 1450.0  # fish beyond this are parked out of the pool

_GAINS: dict[str, tuple[float, float, float]] = {
    "hunt_vcode": (14.0, 0.0, 15.0),  # the hunter's VCode
    "lead_cycles": (5.0, 0.0, 20.0),  # aim at the prey's position this many cycles ahead
    "cross_mm": (260.0, 100.0, 600.0),  # go through a gap while both are farther than this from x = 0
    "block_vcode": (8.0, 0.0, 15.0),  # the blocker's VCode
    "block_frac": (0.4, 0.1, 0.9),  # blocking point: this fraction from the threatened fish to the hunter
    "flee_vcode": (8.0, 0.0, 8.0),  # the prey's VCode (capped at 8 by the server)
    "safe_mm": (900.0, 200.0, 3000.0),  # prey hold still while the hunter is farther than this
    "flee_mm": (500.0, 100.0, 1500.0),  # prey steer to the point this far away from the hunter ...
    "wall_mm": (350.0, 100.0, 800.0),  # ... kept this far inside the walls
    "slow_deg": (60.0, 15.0, 150.0),  # heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # scales steer_codes' turn thresholds
}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class HunterGains:
    """The tunable gains (all () float32; see ``_GAINS`` in the source for meaning and bounds)."""

    hunt_vcode: jax.Array
    lead_cycles: jax.Array
    cross_mm: jax.Array
    block_vcode: jax.Array
    block_frac: jax.Array
    flee_vcode: jax.Array
    safe_mm: jax.Array
    flee_mm: jax.Array
    wall_mm: jax.Array
    slow_deg: jax.Array
    turn_scale: jax.Array

    @staticmethod
    def from_values(values: dict[str, float]) -> HunterGains:
        """Gains from a name -> value dict (missing names keep their defaults; unknown names are refused)."""
        unknown = set(values) - set(_GAINS)
        if unknown:
            raise ValueError(f"unknown survival_hunter gains {sorted(unknown)}; known: {sorted(_GAINS)}")
        return HunterGains(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in _GAINS.items()})


def default_gains() -> HunterGains:
    return HunterGains.from_values({})


def idle_gains() -> HunterGains:
    """Every speed 0: the team does nothing (the baseline the defaults must beat)."""
    return HunterGains.from_values({"hunt_vcode": 0.0, "block_vcode": 0.0, "flee_vcode": 0.0})


def bounds() -> tuple[HunterGains, HunterGains]:
    """(lower, upper) gains: the box of the CMA-ES search space."""
    return (HunterGains(**{k: jnp.asarray(v[1], F32) for k, v in _GAINS.items()}),
            HunterGains(**{k: jnp.asarray(v[2], F32) for k, v in _GAINS.items()}))


def _len(v: jax.Array) -> jax.Array:
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def _unit(v: jax.Array) -> jax.Array:
    n = _len(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def route(g: HunterGains, src: jax.Array, dst: jax.Array) -> jax.Array:
    """(2,) the next point on the way from src to dst past the squares on x = 0 (a gap, or dst itself)."""
    cross = (src[0] * dst[0] < 0) & (jnp.abs(src[0]) > g.cross_mm) & (jnp.abs(dst[0]) > g.cross_mm * F32(0.5))
    mid = F32(0.5) * (src[1] + dst[1])
    gaps = jnp.asarray(GAPS_Z, F32)
    gz = gaps[jnp.argmin(jnp.abs(gaps - mid))]
    return jnp.where(cross, jnp.stack([F32(0), gz]), dst)


@functools.cache
def _make(field: FieldGeometry) -> Policy:
    lx, lz = F32(field.length_x / 2), F32(field.length_z / 2)

    def decide(g: HunterGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        f = obs.own.pos.shape[0]
        pos, theta = hull_pose(obs.own)
        opp, _ = hull_pose(obs.opp)
        attacking = obs.is_left
        slot = jnp.where(obs.exchanged, 1 - obs.team_id, obs.team_id)
        caught = jnp.asarray(obs.info)  # (2, 3) by slot
        opp_caught = caught[1 - slot] == 1
        # hunter: nearest free prey, led by its velocity
        prey = opp[1:]
        ov, od = obs.opp.v[1:], obs.opp.vdir[1:]
        vel = jnp.stack([ov * pm.cos(od), ov * pm.sin(od)], -1)  # portable: the C# export's trig
        free = ~opp_caught & (prey[:, 1] < F32(PARKED_Z))
        d = _len(prey - pos[0])
        k = jnp.argmin(jnp.where(free, d, F32(jnp.inf)))
        aim = prey[k] + vel[k] * g.lead_cycles * F32(0.1)
        hunt = route(g, pos[0], aim)
        # blocker: between the hunter and the own fish it is nearest to
        hunter = opp[0]
        mine = pos[1:]
        dh = _len(mine - hunter)
        threatened = mine[jnp.argmin(jnp.where(mine[:, 1] < F32(PARKED_Z), dh, F32(jnp.inf)))]
        block = threatened + g.block_frac * (hunter - threatened)
        # prey: away from the hunter, inside the walls
        away = mine + g.flee_mm * _unit(mine - hunter)
        away = jnp.stack([jnp.clip(away[:, 0], -lx + g.wall_mm, lx - g.wall_mm),
                          jnp.clip(away[:, 1], -lz + g.wall_mm, lz - g.wall_mm)], -1)
        flee = jax.vmap(lambda s, t: route(g, s, t))(mine, away)
        dest0 = jnp.where(attacking, hunt, route(g, pos[0], block))
        v0 = jnp.where(attacking, g.hunt_vcode, g.block_vcode)
        dest = jnp.concatenate([dest0[None], flee], 0)
        v = jnp.concatenate([v0[None], jnp.broadcast_to(g.flee_vcode, (f - 1,))])
        vc, tc = steer_codes(pos, theta, dest, v, jnp.broadcast_to(g.slow_deg, (f,)), g.turn_scale)
        vc = jnp.where(jnp.round(v) <= 0, 0, vc)  # a zero speed gain: stay put (the idle baseline)
        still = jnp.concatenate([jnp.zeros((1,), bool), attacking | (dh > g.safe_mm)])
        vc = jnp.where(still, 0, vc)
        tc = jnp.where(still, 7, tc)
        return jnp.stack([vc, tc], -1).astype(I32), state

    return Policy(name=NAME, decide=decide, default_params=default_gains())


def make_policy(field: FieldGeometry | None = None) -> Policy:
    """The policy for the 生存挑战 pool (default: 4500 x 3000)."""
    return _make(FIELD_4500_NO_GOALS if field is None else field)
