"""The official 带球接力 sample, "RelayRaceDribbling12M Test Team" (GKK
``Strategy/Backup/StrategyRelayRaceDribbling12M``, spec 9).

The template allocates its decision array once (``new Decision[FishCntPerTeam]``) and returns it without
filling it in, so every fish gets the default ``Decision`` struct: VCode 0, TCode 0 (no speed, the sharpest
left turn, i.e. turning on the spot). Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy

from ._demo import fill

NAME = "demo_relay"
TEAM_NAME = "RelayRaceDribbling12M Test Team"
DEFAULT_DECISION = (0, 0)  # default(Decision): VCode 0, TCode 0


def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(F, 2) int32: every fish V0/T0."""
    return fill(obs.own.pos.shape[0], *DEFAULT_DECISION), state


POLICY = Policy(name=NAME, decide=decide)


@functools.cache
def istrategy_class() -> type:
    """The twin ``Strategy`` class on the reference object model (imported lazily)."""
    from urwpg_jax.reference import Decision, IStrategy

    class Strategy(IStrategy):  # type: ignore[misc, valid-type]
        """``URWPGSim2D.Strategy.Strategy`` of the 带球接力 template."""

        def __init__(self) -> None:
            self.decisions: list[Any] | None = None

        def GetTeamName(self) -> str:  # noqa: N802
            return TEAM_NAME

        def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
            if self.decisions is None:  # allocated once, never filled in: default structs
                self.decisions = [Decision() for _ in range(mission.CommonPara.FishCntPerTeam)]
            return self.decisions

    return Strategy
