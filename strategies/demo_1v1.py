"""The official 1v1 demo template, "水球1VS1 Test Team" (GKK ``Strategy/Backup/Strategy1VS1``, spec 9).

Every fish, every cycle: VCode 1, TCode 8 (slow, gentle right turn), whatever the half or the ball.
Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy`` twin from :func:`istrategy_class`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy

from ._demo import fill

NAME = "demo_1v1"
TEAM_NAME = "水球1VS1 Test Team"
VCODE, TCODE = 1, 8


def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(F, 2) int32: V1/T8 for every fish."""
    return fill(obs.own.pos.shape[0], VCODE, TCODE), state


POLICY = Policy(name=NAME, decide=decide)


@functools.cache
def istrategy_class() -> type:
    """The twin ``Strategy`` class on the reference object model (imported lazily: ``urwpg_jax.reference``)."""
    from urwpg_jax.reference import Decision, IStrategy

    class Strategy(IStrategy):  # type: ignore[misc, valid-type]
        """``URWPGSim2D.Strategy.Strategy`` of the 1v1 template."""

        def GetTeamName(self) -> str:  # noqa: N802  (the original's member names)
            return TEAM_NAME

        def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
            n = mission.CommonPara.FishCntPerTeam
            return [Decision(VCode=VCODE, TCode=TCODE) for _ in range(n)]

    return Strategy
