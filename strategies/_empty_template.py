"""The official sample strategies of 生存挑战, 花样游泳, 协作过孔, 水中搬运, 带球接力, 水球斯诺克, 抢球博弈 (and
the 抢球大作战 backup template) are the bare template: their
``GetDecision`` allocates ``new Decision[FishCntPerTeam]`` once and returns it unfilled, so every fish gets the
C# struct default V0/T0 every cycle (no speed, the sharpest left turn code). This builds the batch policy and
the ``IStrategy`` twin of such a template for one team name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy

from ._demo import fill

DEFAULT_DECISION = (0, 0)  # Decision's C# default: VCode 0, TCode 0


def make(name: str, team_name: str) -> tuple[Policy, Callable[[], type]]:
    """(the batch Policy, a factory of the twin ``Strategy`` class) of the empty template named ``team_name``."""

    def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        """(F, 2) int32: every fish V0/T0."""
        return fill(obs.own.pos.shape[0], *DEFAULT_DECISION), state

    policy = Policy(name=name, decide=decide)
    cache: list[type] = []

    def istrategy_class() -> type:
        if cache:
            return cache[0]
        from urwpg_jax.reference import Decision, IStrategy

        class Strategy(IStrategy):  # type: ignore[misc, valid-type]
            """``URWPGSim2D.Strategy.Strategy`` of the template: one unfilled decision array, kept."""

            def __init__(self) -> None:
                self.decisions: list[Any] | None = None

            def GetTeamName(self) -> str:  # noqa: N802
                return team_name

            def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
                if self.decisions is None:
                    self.decisions = [Decision() for _ in range(mission.CommonPara.FishCntPerTeam)]
                return self.decisions

        Strategy.__qualname__ = f"{name}.Strategy"
        cache.append(Strategy)
        return Strategy

    return policy, istrategy_class
