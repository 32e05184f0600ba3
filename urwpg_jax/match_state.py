"""The state of one match: fish, balls, clock, score and the mission's own rule counters.

Team-indexed arrays are indexed by *strategy slot* (0 = the strategy given first, 1 = second), fixed for the
whole match; a mission has 1 or 2 teams (slots). The original's ``TeamsRef`` order is slot order before the
half-court exchange and reversed after it; :func:`teams_ref_order` maps between them. Slot s plays on the
LEFT half iff ``(s == 0) != exchanged``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp

from .state import I32, BallState, Contacts, FishState


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MatchState:
    """One match. T = number of teams (1 or 2), F = fish per team, N = T * F, M = balls.

    Attributes:
      fish: FishState with N fish, index = slot * F + j.
      balls: BallState with M balls.
      remaining_cycles: () int32 ``CommonPara.RemainingCycles``.
      total_seconds: () int32 ``CommonPara.TotalSeconds`` (300 after a tie goes to clutch-shot time).
      exchanged: () bool ``IsExchangedHalfCourt``.
      period: () int32 ``CompetitionPeriod`` (0 normal, 3 clutch shot, 4 shootout).
      scores: (T,) int32 ``TeamsRef[i].Para.Score`` per strategy slot.
      done: () bool the match is over (``IsRunning`` went false); further steps leave the state unchanged.
      pause_needed: () bool ``IsPauseNeeded``: a message box was shown this cycle (tails straighten once).
      contacts: :class:`~urwpg_jax.state.Contacts` of this cycle's collision pass (collision flags, the pose
        the collision polygons were built at, whether the original's step threw).
      rules: the mission's own counters (a pytree of arrays; see each mission).
    """

    fish: FishState
    balls: BallState
    remaining_cycles: jax.Array
    total_seconds: jax.Array
    exchanged: jax.Array
    period: jax.Array
    scores: jax.Array
    done: jax.Array
    pause_needed: jax.Array
    contacts: Contacts
    rules: Any

    def replace(self, **changes: Any) -> MatchState:
        return dataclasses.replace(self, **changes)

    @property
    def fish_ball_contact(self) -> jax.Array:
        """(N,) bool ``FISH_BALL`` of this cycle (``contacts.fish_ball``)."""
        return self.contacts.fish_ball

    @property
    def aborted(self) -> jax.Array:
        """() bool the original's step threw this cycle (the strategies were not called after it)."""
        return self.contacts.aborted

    @property
    def num_teams(self) -> int:
        return int(self.scores.shape[-1])

    def cycle(self, ms_per_cycle: int) -> jax.Array:
        """() int32 cycles played, ``TotalSeconds*1000/MsPerCycle - RemainingCycles`` (the tail clock)."""
        return self.total_seconds * 1000 // ms_per_cycle - self.remaining_cycles


def slot_is_left(exchanged: jax.Array, slot: int | jax.Array) -> jax.Array:
    """() bool: does strategy slot ``slot`` play on the LEFT half (``MyHalfCourt == LEFT``)?"""
    return (jnp.asarray(slot) == 0) != exchanged


def teams_ref_index(exchanged: jax.Array, slot: int | jax.Array, num_teams: int = 2) -> jax.Array:
    """() int32 the slot's index in ``TeamsRef`` (the ``teamId`` its strategy is called with)."""
    if num_teams == 1:
        return jnp.zeros((), I32)
    return jnp.where(exchanged, 1 - jnp.asarray(slot), jnp.asarray(slot)).astype(I32)


def teams_ref_order(exchanged: jax.Array, fish_per_team: int, num_teams: int = 2) -> jax.Array:
    """(T F,) int32 fish indices in ``TeamsRef`` team order, fish order (the collision pass order)."""
    f = fish_per_team
    straight = jnp.arange(num_teams * f, dtype=I32)
    if num_teams == 1:
        return straight
    swapped = jnp.concatenate([straight[f:], straight[:f]])
    return jnp.where(exchanged, swapped, straight)
