"""A parametric strategy for 花样游泳 (``synchronised_swimming``): fish 1-9 swim a rotating ring formation.

Fish 0 is the server's (it swims at random inside the pool's inner box); the nine others hold evenly spaced
slots on a circle of ``radius_mm`` around the pool centre that turns at ``omega`` rad/s (clockwise on screen
for omega > 0). Slots are handed out once, at the first call, by the order of the fish's angles around the
centre (policy state), so nobody crosses the ring to reach its slot. Each fish steers
(``striker.steer_codes``) at its slot ``lead_s`` seconds ahead, at ``base_vcode`` plus ``along_gain`` codes
per 100 mm it lags its slot (clipped to +-3 codes). This is what the mission's "clean swimming" measure
rewards: every fish moving, none touching another or the wall.

Geometry by closure (the pool centre is the origin); the gains are the search space (:func:`bounds`).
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

from .striker import hull_pose, steer_codes

NAME = "synchro_formation"

_GAINS: dict[str, tuple[float, float, float]] = {
    "radius_mm": (1050.0, 500.0, 1250.0),  # the ring's radius
    "omega": (0.12, -0.3, 0.3),  # its turn rate [rad/s]
    "base_vcode": (6.0, 0.0, 12.0),  # cruising VCode
    "along_gain": (1.5, 0.0, 5.0),  # extra codes per 100 mm behind the slot
    "lead_s": (2.0, 0.2, 8.0),  # steer at the slot this many seconds ahead
    "slow_deg": (70.0, 15.0, 150.0),  # heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # scales steer_codes' turn thresholds
}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FormationGains:
    """The tunable gains (all () float32; see ``_GAINS`` in the source for meaning and bounds)."""

    radius_mm: jax.Array
    omega: jax.Array
    base_vcode: jax.Array
    along_gain: jax.Array
    lead_s: jax.Array
    slow_deg: jax.Array
    turn_scale: jax.Array

    @staticmethod
    def from_values(values: dict[str, float]) -> FormationGains:
        """Gains from a name -> value dict (missing names keep their defaults; unknown names are refused)."""
        unknown = set(values) - set(_GAINS)
        if unknown:
            raise ValueError(f"unknown synchro_formation gains {sorted(unknown)}; known: {sorted(_GAINS)}")
        return FormationGains(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in _GAINS.items()})


def default_gains() -> FormationGains:
    return FormationGains.from_values({})


def idle_gains() -> FormationGains:
    """No speed: every fish stays put (the baseline the defaults must beat)."""
    return FormationGains.from_values({"base_vcode": 0.0, "along_gain": 0.0})


def bounds() -> tuple[FormationGains, FormationGains]:
    """(lower, upper) gains: the box of the CMA-ES search space."""
    return (FormationGains(**{k: jnp.asarray(v[1], F32) for k, v in _GAINS.items()}),
            FormationGains(**{k: jnp.asarray(v[2], F32) for k, v in _GAINS.items()}))


def _wrap(a: jax.Array) -> jax.Array:
    return pm.arctan2(pm.sin(a), pm.cos(a))


@functools.cache
def _make() -> Policy:
    def decide(g: FormationGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        phase0, seen = state
        f = obs.own.pos.shape[0]
        pos, theta = hull_pose(obs.own)
        t = (obs.total_seconds * 10 - obs.remaining_cycles).astype(F32) * F32(0.1)  # seconds played
        ang = pm.arctan2(pos[1:, 1], pos[1:, 0])
        # slots in the order of the fish's angles around the centre, fixed at the first call
        rank = jnp.argsort(jnp.argsort(_wrap(ang - g.omega * t)))
        first = _wrap(ang[jnp.argmin(rank)] - g.omega * t)
        fresh = first + rank.astype(F32) * F32(2 * np.pi / (f - 1))
        phase0 = jnp.where(seen, phase0, fresh)
        phi = phase0 + g.omega * t
        slot = g.radius_mm * jnp.stack([pm.cos(phi), pm.sin(phi)], -1)
        ahead = phi + g.omega * g.lead_s
        dest = g.radius_mm * jnp.stack([pm.cos(ahead), pm.sin(ahead)], -1)
        tangent = jnp.sign(g.omega) * jnp.stack([-pm.sin(phi), pm.cos(phi)], -1)
        lag = ((slot - pos[1:]) * tangent).sum(-1)  # > 0: behind the slot
        v = g.base_vcode + jnp.clip(g.along_gain * lag / F32(100), -3, 3)
        v = jnp.where(g.base_vcode <= 0, F32(0), jnp.maximum(v, F32(1)))
        slow = jnp.broadcast_to(g.slow_deg, (f - 1,))
        vc, tc = steer_codes(pos[1:], theta[1:], dest, v, slow, g.turn_scale)
        vc = jnp.where(v <= 0, 0, vc)  # a zero speed gain: stay put (the idle baseline)
        dec = jnp.concatenate([jnp.array([[0, 7]], I32), jnp.stack([vc, tc], -1).astype(I32)], 0)
        return dec, (phase0, jnp.asarray(True))

    def init_state(f: int) -> tuple[jax.Array, jax.Array]:
        return jnp.zeros((f - 1,), F32), jnp.asarray(False)

    return Policy(name=NAME, decide=decide, init_state=init_state, default_params=default_gains())


def make_policy(mission: Any = None) -> Policy:
    """The policy for 花样游泳 (the pool centre is the origin; fish 0 holds V0/T7, which the server overrides)."""
    return _make()
