"""The mission plug-in interface and the shared water-polo mission.

A mission owns its field (``params.field``), its objects, its initial placement and its rules. Missions are
frozen and compared by identity, so a mission can be a static argument of ``jax.jit`` (changing anything means
making a new mission with :func:`urwpg_jax.make`, which compiles anew).
"""

from __future__ import annotations

import abc
import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .. import engine
from ..match_state import MatchState
from ..params import Params
from ..rules import PI_F, Layouts, RuleConfig, RulesState, apply_water_polo_rules
from ..state import F32, I32, BallState, FishState

MATCH_MINUTES: tuple[int, ...] = (10, 5, 3, 1)  # the original's UI choices (cmbCompetitionTime)


@dataclasses.dataclass(frozen=True, eq=False)
class Mission(abc.ABC):
    """A mission (``IMission``): static description plus pure ``init``/``step``/``apply_rules``.

    Attributes:
      name: registry name. fish_per_team: F. num_balls: M. params: physics/field constants.
      total_seconds: match length [s] (``CommonPara.TotalSeconds``; the original offers 600/300/180/60).
      collide: collision function ``(params, fish, balls, order, obstacles) -> (fish, balls, contacts)``;
        None means :func:`urwpg_jax.collisions.resolve`.
    """

    name: str
    fish_per_team: int
    num_balls: int
    params: Params
    total_seconds: int = 600
    collide: Any = None

    def __post_init__(self) -> None:
        if not (isinstance(self.total_seconds, int) and self.total_seconds > 0
                and (self.total_seconds * 1000) % (self.params.ms_per_cycle * 2) == 0):
            raise ValueError(
                f"{self.name}: total_seconds={self.total_seconds!r} must be a positive int whose cycle count is "
                f"even (the original offers {[m * 60 for m in MATCH_MINUTES]}); pass e.g. total_seconds=60"
            )

    @property
    def field(self) -> Any:
        """The pool geometry (:class:`~urwpg_jax.params.FieldGeometry`)."""
        return self.params.field

    @property
    def obstacles(self) -> Any:
        """Static obstacles handed to the collision pass (None: the water-polo pools have none)."""
        return None

    @property
    def total_cycles(self) -> int:
        return self.total_seconds * 1000 // self.params.ms_per_cycle

    @abc.abstractmethod
    def init(self, key: jax.Array) -> MatchState:
        """The state after ``SetMission`` (cycle 0)."""

    @abc.abstractmethod
    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules`` (called by the engine after collisions)."""

    def step(self, key: jax.Array, state: MatchState, decisions: jax.Array) -> MatchState:
        """One cycle (:func:`urwpg_jax.engine.step`); decisions (2, F, 2) by strategy slot."""
        return engine.step(self, key, state, decisions)

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        """``HtMissionVariables`` for a concrete (unbatched) state."""
        return {}

    def replace(self, **changes: Any) -> Mission:
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True, eq=False)
class WaterPoloMission(Mission):
    """A water-polo match (1v1, 3v3, 5v5): one ball, goals, fouls, dead ball, clutch time, half-court exchange.

    Subclasses provide :meth:`layouts` and ``rule_config``.
    """

    rule_config: RuleConfig = RuleConfig()

    @abc.abstractmethod
    def layouts(self) -> Layouts:
        """Kick-off placements (left team, right team), each (F, 2) [mm]."""

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: kick-off layout, ball at the centre, all at rest (VDir 0), V0/T7, scores 0."""
        del key  # the placement is deterministic
        f = self.fish_per_team
        n = 2 * f
        left, right = self.layouts().kickoff
        pos = np.concatenate([left, right]).astype(np.float32)
        theta = np.concatenate([np.zeros(f, np.float32), np.full(f, PI_F, np.float32)])
        slot = np.arange(n) // f
        j = np.arange(n) % f
        init_phase = (slot * 5 + j * 5).astype(np.float32)  # InitPhase = i*5 + j*5 (Teams index = slot)
        fish = FishState.at_rest(jnp.asarray(pos), jnp.asarray(theta), jnp.asarray(init_phase))
        fish = fish.replace(vdir=jnp.zeros((n,), F32))  # ResetSomeLocomotionPara zeroes VDir
        balls = BallState.at_rest(jnp.zeros((self.num_balls, 2), F32))
        return MatchState(
            fish=fish, balls=balls,
            remaining_cycles=jnp.asarray(self.total_cycles, I32),
            total_seconds=jnp.asarray(self.total_seconds, I32),
            exchanged=jnp.zeros((), bool), period=jnp.zeros((), I32), scores=jnp.zeros((2,), I32),
            done=jnp.zeros((), bool), pause_needed=jnp.zeros((), bool),
            fish_ball_contact=jnp.zeros((n,), bool), rules=RulesState.zeros(n),
        )

    def apply_rules(self, state: MatchState) -> MatchState:
        return apply_water_polo_rules(self.params, self.rule_config, self.layouts(), state)

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"CompetitionPeriod": str(int(state.period))}


def line_up(x0: float, zs: list[float]) -> np.ndarray:
    """(F, 2) float32 positions at x0 with the given z values."""
    return np.array([[x0, z] for z in zs], np.float32)
