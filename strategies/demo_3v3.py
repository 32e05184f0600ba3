"""The official 3v3 demo template, "水球3VS3 Test Team" (GKK ``Strategy/Backup/Strategy3VS3``, spec 9).

All fish V0/T7 (still, straight) except fish 0: V12/T8 (fast, gentle right) while its team plays the LEFT half
(``Para.MyHalfCourt``), V3/T6 (slow, gentle left) on the RIGHT half, so its behaviour flips at the half-court
exchange. The template also computes a goal point and the ball's edge point, which it never uses; they do not
affect the decisions and are left out. Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import I32

from ._demo import fill

NAME = "demo_3v3"
TEAM_NAME = "水球3VS3 Test Team"
REST = (0, 7)
FISH0_LEFT = (12, 8)
FISH0_RIGHT = (3, 6)


def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(F, 2) int32: fish 0 by half (V12/T8 LEFT, V3/T6 RIGHT), the others V0/T7."""
    out = fill(obs.own.pos.shape[0], *REST)
    fish0 = jnp.where(obs.is_left, jnp.array(FISH0_LEFT, I32), jnp.array(FISH0_RIGHT, I32))
    return out.at[0].set(fish0), state


POLICY = Policy(name=NAME, decide=decide)


@functools.cache
def istrategy_class() -> type:
    """The twin ``Strategy`` class on the reference object model (imported lazily: ``urwpg_jax.reference``)."""
    from urwpg_jax.reference import Decision, HalfCourt, IStrategy

    class Strategy(IStrategy):  # type: ignore[misc, valid-type]
        """``URWPGSim2D.Strategy.Strategy`` of the 3v3 template."""

        def GetTeamName(self) -> str:  # noqa: N802
            return TEAM_NAME

        def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
            n = mission.CommonPara.FishCntPerTeam
            decisions = [Decision(VCode=REST[0], TCode=REST[1]) for _ in range(n)]
            if mission.TeamsRef[teamId].Para.MyHalfCourt == HalfCourt.LEFT:
                decisions[0] = Decision(VCode=FISH0_LEFT[0], TCode=FISH0_LEFT[1])
            else:
                decisions[0] = Decision(VCode=FISH0_RIGHT[0], TCode=FISH0_RIGHT[1])
            return decisions

    return Strategy
