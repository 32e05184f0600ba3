"""Referee pieces every mission shares (``MatchHelper`` and the parts each ``Match/*.cs`` repeats).

Written once for one match; missions compose them in their own ``ProcessControlRules`` order. Fish are
addressed by flat index ``slot * F + j``; ``Teams[i]`` of the original is strategy slot ``i``, ``TeamsRef[0]``
is the team on the LEFT half.

- :func:`reset_locomotion`: ``ResetSomeLocomotionPara`` (V, omega and VDir to 0, gears V0/T7, tails straight;
  ball speeds and directions to 0).
- :func:`set_fish`, :func:`place_fish`: re-place fish (``PositionMm``/``BodyDirectionRad`` only).
- :func:`set_clock`, :func:`is_half_time`, :func:`exchange_half_court`: the clock and the half-court exchange
  (``IsExchangedHalfCourt`` toggled, ``TeamsRef.Reverse()``).
- :func:`message_box`: ``MatchHelper.MissionMessageBox`` (sets ``IsPauseNeeded``: the tails straighten once).
- :func:`circle_contains`, :func:`box_contains`: the zone tests the missions write inline.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ..match_state import MatchState
from ..ops import where
from ..state import F32, I32

PI_F = np.float32(np.pi)  # MathHelper.Pi / (float)Math.PI
HALF_PI_F = np.float32(PI_F / np.float32(2))  # (float)Math.PI / 2 in float32

# MatchHelper.CompetitionPeriod
NORMAL_TIME, EXTRA_TIME, PENALTY_KICK_TIME, CLUTCH_SHOT_TIME, SHOOTOUT_TIME = 0, 1, 2, 3, 4


def team_of(n: int, f: int) -> jax.Array:
    """(N,) int32 strategy slot of each fish."""
    return jnp.arange(n, dtype=I32) // f


def fish_j(n: int, f: int) -> jax.Array:
    """(N,) int32 index of each fish within its team."""
    return jnp.arange(n, dtype=I32) % f


def left_slot(state: MatchState) -> jax.Array:
    """() int32 the strategy slot on the LEFT half (``TeamsRef[0]``)."""
    return where(state.exchanged, 1, 0).astype(I32)


def fish_is_left(state: MatchState, f: int) -> jax.Array:
    """(N,) bool: the fish's team plays on the LEFT half (``TeamsRef[0]``)."""
    n = state.fish.pos.shape[0]
    return team_of(n, f) == left_slot(state)


def select(cond: jax.Array, a: Any, b: Any) -> Any:
    """``a`` where ``cond`` else ``b``, leaf by leaf (a rule fired or not)."""
    return jax.tree_util.tree_map(lambda x, y: where(cond, x, y), a, b)


def set_fish(state: MatchState, mask: jax.Array, pos: jax.Array | None = None, x: jax.Array | None = None,
             z: jax.Array | None = None, theta: jax.Array | None = None) -> MatchState:
    """Overwrite PositionMm components / BodyDirectionRad of the fish in ``mask`` (N,) (nothing else changes)."""
    fish = state.fish
    p = fish.pos
    if pos is not None:
        p = where(mask[:, None], jnp.asarray(pos).astype(F32), p)
    if x is not None:
        p = p.at[:, 0].set(where(mask, jnp.asarray(x, F32), p[:, 0]))
    if z is not None:
        p = p.at[:, 1].set(where(mask, jnp.asarray(z, F32), p[:, 1]))
    th = fish.theta if theta is None else where(mask, jnp.asarray(theta, F32), fish.theta)
    return state.replace(fish=fish.replace(pos=p, theta=th))


def place_fish(state: MatchState, pos: np.ndarray | jax.Array, theta: np.ndarray | jax.Array) -> MatchState:
    """Re-place every fish: pos (N, 2) [mm], theta (N,) [rad] (``PositionMm`` and ``BodyDirectionRad``)."""
    n = state.fish.pos.shape[0]
    return set_fish(state, jnp.ones((n,), bool), pos=jnp.asarray(pos, F32),
                    theta=jnp.broadcast_to(jnp.asarray(theta, F32), (n,)))


def reset_locomotion(state: MatchState, fish_mask: jax.Array | None = None,
                     ball_mask: jax.Array | None = None) -> MatchState:
    """``ResetSomeLocomotionPara``: fish V, omega and VDir 0, every gear V0/T7, tails straight; balls at rest.

    Positions and headings are left alone (and ``PrePositionMm``/``PreBodyDirectionRad``). The masks limit it
    to some fish (N,) / balls (M,); None means all.
    """
    fish, balls = state.fish, state.balls
    n, m = fish.pos.shape[0], balls.pos.shape[0]
    fm = jnp.ones((n,), bool) if fish_mask is None else fish_mask
    bm = jnp.ones((m,), bool) if ball_mask is None else ball_mask
    zf, v0, t7 = F32(0), jnp.zeros((), I32), jnp.full((), 7, I32)

    def z(a: jax.Array, v: Any) -> jax.Array:
        return where(fm.reshape((n,) + (1,) * (a.ndim - 1)), v, a).astype(a.dtype)

    fish = fish.replace(v=z(fish.v, zf), vdir=z(fish.vdir, zf), omega=z(fish.omega, zf), vcode=z(fish.vcode, v0),
                        pre_vcode=z(fish.pre_vcode, v0), target_vcode=z(fish.target_vcode, v0),
                        tcode=z(fish.tcode, t7), pre_tcode=z(fish.pre_tcode, t7),
                        target_tcode=z(fish.target_tcode, t7), tail=z(fish.tail, zf))
    balls = balls.replace(v=where(bm, zf, balls.v).astype(F32), vdir=where(bm, zf, balls.vdir).astype(F32))
    return state.replace(fish=fish, balls=balls)


def set_clock(state: MatchState, seconds: int, ms_per_cycle: int) -> MatchState:
    """``TotalSeconds = s; RemainingCycles = s * 1000 / MsPerCycle``."""
    return state.replace(total_seconds=jnp.asarray(seconds, I32),
                         remaining_cycles=jnp.asarray(seconds * 1000 // ms_per_cycle, I32))


def is_half_time(state: MatchState, ms_per_cycle: int) -> jax.Array:
    """() bool ``RemainingCycles == TotalSeconds * 1000 / MsPerCycle / 2`` (the half-court exchange test)."""
    return state.remaining_cycles == state.total_seconds * 1000 // ms_per_cycle // 2


def message_box(state: MatchState, shown: jax.Array | bool = True) -> MatchState:
    """``MatchHelper.MissionMessageBox``: ``IsPauseNeeded`` set (the tails straighten for one frame)."""
    return state.replace(pause_needed=state.pause_needed | jnp.asarray(shown, bool))


def exchange_half_court(state: MatchState) -> MatchState:
    """Toggle ``IsExchangedHalfCourt`` (``TeamsRef.Reverse()``) and show the exchange message box."""
    return message_box(state.replace(exchanged=~state.exchanged))


def circle_contains(pos: jax.Array, center: Any, radius_sq: float) -> jax.Array:
    """(...,) bool ``dx*dx + dz*dz < radius_sq`` in float32 (the missions' hole and pocket tests).

    Args: pos (..., 2) [mm]; center (2,) [mm]; radius_sq [mm^2] (strict, as ``!(dist >= r2)``).
    """
    c = jnp.asarray(center, F32)
    dx, dz = pos[..., 0] - c[0], pos[..., 1] - c[1]
    return dx * dx + dz * dz < F32(radius_sq)


def box_contains(pos: jax.Array, x_min: Any, x_max: Any, z_min: Any, z_max: Any) -> jax.Array:
    """(...,) bool ``x_min <= x <= x_max && z_min <= z <= z_max`` in float32 (inclusive, as most rules)."""
    x, z = pos[..., 0], pos[..., 1]
    return (x >= F32(x_min)) & (x <= F32(x_max)) & (z >= F32(z_min)) & (z <= F32(z_max))
