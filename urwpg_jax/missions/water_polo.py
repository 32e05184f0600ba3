"""The water-polo missions' shared plug-in (水球1VS1, 水球3VS3, 水球5VS5): one ball, goals, fouls, dead ball,
clutch time, half-court exchange (rules in :mod:`urwpg_jax.rules.water_polo`)."""

from __future__ import annotations

import abc
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..match_state import MatchState
from ..rules.common import PI_F
from ..rules.water_polo import Layouts, RuleConfig, RulesState, apply_water_polo_rules
from .base import Mission


@dataclasses.dataclass(frozen=True, eq=False)
class WaterPoloMission(Mission):
    """A water-polo match. Subclasses provide :meth:`layouts` and ``rule_config``.

    HtMissionVariables: ``{"CompetitionPeriod": "0" | "3" | "4"}``.
    """

    rule_config: RuleConfig = RuleConfig()

    @abc.abstractmethod
    def layouts(self) -> Layouts:
        """Kick-off placements (left team, right team), each (F, 2) [mm]."""

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: kick-off layout, ball at the centre, all at rest (VDir 0), V0/T7, scores 0."""
        del key  # the placement is deterministic
        f = self.fish_per_team
        left, right = self.layouts().kickoff
        pos = np.concatenate([left, right]).astype(np.float32)
        theta = np.concatenate([np.zeros(f, np.float32), np.full(f, PI_F, np.float32)])
        return self.initial_state(pos, theta, RulesState.zeros(2 * f))

    def apply_rules(self, state: MatchState) -> MatchState:
        return apply_water_polo_rules(self.params, self.rule_config, self.layouts(), state)

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"CompetitionPeriod": str(int(state.period))}

    def progress(self, state: MatchState) -> jax.Array:
        """Ball advance per slot: ball 0's x towards the goal the slot attacks over half the pool length, in
        [-1, 1] (the LEFT team attacks +x; the sides swap at the half-court exchange)."""
        x = state.balls.pos[0, 0] / jnp.float32(self.field.length_x / 2)
        slot0_left = ~state.exchanged
        adv0 = jnp.where(slot0_left, x, -x)
        return jnp.stack([adv0, -adv0]).astype(jnp.float32)
