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
    params = mission.params
    f = mission.fish_per_team
    decisions = jnp.asarray(decisions)
    if decisions.shape != (2, f, 2):
        raise ValueError(f"decisions: expected shape (2, {f}, 2) [slot, fish, VCode/TCode], got "
                         f"{decisions.shape}; pass one [VCode, TCode] per fish of both strategy slots")
    collide = mission.collide if mission.collide is not None else default_collide()

    def live(s: MatchState) -> MatchState:
        k_fish, k_ball = jax.random.split(key)
        s = s.replace(remaining_cycles=s.remaining_cycles - 1)
        fish = set_decisions(s.fish, decisions.reshape(2 * f, 2))
        fish = locomotion(params, fish, pose_noise(params, k_fish, fish.v, fish.omega))
        m = s.balls.pos.shape[0]
        zero_m = jnp.zeros((m,), F32)
        balls = update_ball(params, s.balls, pose_noise(params, k_ball, zero_m, zero_m)[:, 2])
        order = teams_ref_order(s.exchanged, f)
        fish, balls, contacts = collide(params, fish, balls, order, mission.obstacles)
        s = s.replace(fish=fish, balls=balls, fish_ball_contact=jnp.asarray(contacts.fish_ball, bool))
        s = mission.apply_rules(s)
        fs = s.fish
        tail = tail_angles(fs.target_vcode, fs.target_tcode, s.cycle(params.ms_per_cycle), params.ms_per_cycle,
                           fs.init_phase, clear=s.pause_needed)
        return s.replace(fish=fs.replace(tail=tail), pause_needed=jnp.zeros((), bool))

    return jax.lax.cond(state.done, lambda s: s, live, state)
