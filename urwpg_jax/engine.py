"""One server cycle of the original (``MissionSvr.NextStepProcessDetail``, spec 2.1), for one match.

Order: ``RemainingCycles--`` -> ``SetDecisionsToFishes`` (clamped 0..15) -> fish locomotion (pose, then speeds,
with ``GlobalInterference`` pose noise) -> ball locomotion -> collisions (``collisions.resolve``, fish in
TeamsRef order) -> the mission's control rules -> the tail animation that ``RoboFish.Draw`` would run
(``DeflectionAngleOfJoint1`` of the TargetTactic at the post-rules clock, straightened when a message box was
shown), after which ``pause_needed`` is cleared as the server does. A finished match (``done``) is an absorbing
no-op. The strategies' next decisions are not part of the step (see :mod:`urwpg_jax.rollout`).

Noise: one ``GlobalInterference`` draw per fish and per ball from ``key`` (the original shares one
tick-seeded draw between everything computed in the same millisecond; a seeded port cannot reproduce that).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import jax
import jax.numpy as jnp

from .ball import update_ball
from .fish import locomotion, pose_noise, set_decisions
from .match_state import MatchState, teams_ref_order
from .shapes import tail_angles
from .state import F32

if TYPE_CHECKING:
    from .missions.base import Mission

CollideFn = Callable[..., tuple[Any, Any, Any]]

USE_FAST_COLLISIONS = True  # the batch-last kernel (collisions_fast): bit-identical, tests/test_collisions_fast.py


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class NoContacts:
    """Contacts of :func:`no_collisions`. fish_ball: (N,) bool, all False."""

    fish_ball: jax.Array


def no_collisions(params: Any, fish: Any, balls: Any, order: jax.Array, obstacles: Any = None
                  ) -> tuple[Any, Any, NoContacts]:
    """An identity collision pass (for rule tests where collisions are irrelevant)."""
    return fish, balls, NoContacts(fish_ball=jnp.zeros((fish.pos.shape[0],), bool))


def default_collide() -> CollideFn:
    """``urwpg_jax.collisions.resolve`` (imported lazily so the engine loads without it)."""
    from . import collisions  # noqa: PLC0415

    return collisions.resolve


def _check_decisions(mission: Mission, decisions: jax.Array, batch: tuple[int, ...] = ()) -> jax.Array:
    f = mission.fish_per_team
    decisions = jnp.asarray(decisions)
    if decisions.shape != (*batch, 2, f, 2):
        raise ValueError(f"decisions: expected shape {(*batch, 2, f, 2)} [slot, fish, VCode/TCode], got "
                         f"{decisions.shape}; pass one [VCode, TCode] per fish of both strategy slots")
    return decisions


def before_collisions(mission: Mission, key: jax.Array, state: MatchState, decisions: jax.Array
                      ) -> tuple[MatchState, jax.Array]:
    """Clock, decisions, fish and ball locomotion of one match; returns (state, TeamsRef fish order (N,))."""
    params = mission.params
    f = mission.fish_per_team
    k_fish, k_ball = jax.random.split(key)
    s = state.replace(remaining_cycles=state.remaining_cycles - 1)
    fish = set_decisions(s.fish, decisions.reshape(2 * f, 2))
    fish = locomotion(params, fish, pose_noise(params, k_fish, fish.v, fish.omega))
    m = s.balls.pos.shape[0]
    zero_m = jnp.zeros((m,), F32)
    balls = update_ball(params, s.balls, pose_noise(params, k_ball, zero_m, zero_m)[:, 2])
    return s.replace(fish=fish, balls=balls), teams_ref_order(s.exchanged, f)


def after_collisions(mission: Mission, state: MatchState, fish_ball_contact: jax.Array) -> MatchState:
    """The mission's rules, then the tail animation, for one match after its collision pass."""
    params = mission.params
    s = mission.apply_rules(state.replace(fish_ball_contact=jnp.asarray(fish_ball_contact, bool)))
    fs = s.fish
    tail = tail_angles(fs.target_vcode, fs.target_tcode, s.cycle(params.ms_per_cycle), params.ms_per_cycle,
                       fs.init_phase, clear=s.pause_needed)
    # RoboFish.Draw animates the tail only while the mission runs: the cycle that ends the match keeps the
    # previous angles (recorded in match3v3_goal_600 and match3v3_rules_clutch).
    tail = jnp.where(s.done, fs.tail, tail)
    return s.replace(fish=fs.replace(tail=tail), pause_needed=jnp.zeros((), bool))


def step(mission: Mission, key: jax.Array, state: MatchState, decisions: jax.Array) -> MatchState:
    """Advance one match by one cycle.

    Args:
      mission: the (static) mission; supplies params, rules, obstacles and the collision function.
      key: PRNG key for this cycle's pose noise (unused when ``params.pose_noise`` is off).
      state: the match.
      decisions: (2, F, 2) integer [VCode, TCode] by strategy slot, the decisions in force this cycle
        (out-of-range gears are clamped to 0..15 as ``SetDecisionsToFishes`` does).
    Returns: the state after the cycle (unchanged if ``state.done``).
    """
    decisions = _check_decisions(mission, decisions)
    collide = mission.collide if mission.collide is not None else default_collide()

    def live(s: MatchState) -> MatchState:
        s, order = before_collisions(mission, key, s, decisions)
        fish, balls, contacts = collide(mission.params, s.fish, s.balls, order, mission.obstacles)
        return after_collisions(mission, s.replace(fish=fish, balls=balls), contacts.fish_ball)

    return jax.lax.cond(state.done, lambda s: s, live, state)


def default_collide_batch() -> CollideFn:
    """The batched collision pass: the fast batch-last kernel when present, else ``vmap(collisions.resolve)``."""
    if USE_FAST_COLLISIONS:
        from .collisions_fast import resolve_batch_fast  # noqa: PLC0415

        return resolve_batch_fast
    from . import collisions  # noqa: PLC0415

    return jax.vmap(collisions.resolve, in_axes=(None, 0, 0, 0, None))


def step_batch(mission: Mission, keys: jax.Array, states: MatchState, decisions: jax.Array) -> MatchState:
    """Advance B matches by one cycle: ``vmap`` of :func:`step` with the collision pass batched as a whole.

    The collision narrow phase dominates a faithful step, and runs far faster written across the batch than
    vmapped per match (spec/performance.md), so the step is split around it. Results equal ``vmap(step)``.

    Args: keys: (B,) keys. states: MatchState with leading axis B. decisions: (B, 2, F, 2).
    """
    b = keys.shape[0]
    decisions = _check_decisions(mission, decisions, (b,))
    if mission.collide is not None:  # a custom per-match collision function: plain vmap
        return jax.vmap(lambda k, s, d: step(mission, k, s, d))(keys, states, decisions)
    collide = default_collide_batch()
    s, order = jax.vmap(lambda k, st, d: before_collisions(mission, k, st, d))(keys, states, decisions)
    fish, balls, contacts = collide(mission.params, s.fish, s.balls, order, mission.obstacles)
    new = jax.vmap(lambda st, c: after_collisions(mission, st, c))(s.replace(fish=fish, balls=balls),
                                                                    contacts.fish_ball)
    done = states.done

    def keep(old: jax.Array, nw: jax.Array) -> jax.Array:  # a finished match absorbs the step
        return jnp.where(done.reshape((b,) + (1,) * (old.ndim - 1)), old, nw)

    return jax.tree_util.tree_map(keep, states, new)
