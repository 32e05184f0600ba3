"""The official 5v5 demo template, "水球5VS5 Test Team 1" (GKK ``Strategy/Backup/Strategy5VS5``, spec 9).

The template fills nothing in: it returns its freshly allocated ``Decision[]``, whose C# struct default is
VCode 0, **TCode 0** (not the straight TCode 7). So every fish asks for no speed and the sharpest left turn;
at V0 a fish never picks up the 2 mm/s it needs to turn, so in practice it stays where it is.
Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy`` twin from :func:`istrategy_class`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy

from ._demo import fill

NAME = "demo_5v5"
TEAM_NAME = "水球5VS5 Test Team 1"
VCODE, TCODE = 0, 0  # default(Decision)


def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(F, 2) int32: V0/T0 for every fish (the untouched ``Decision[]``)."""
    return fill(obs.own.pos.shape[0], VCODE, TCODE), state


POLICY = Policy(name=NAME, decide=decide)


@functools.cache
def istrategy_class() -> type:
    """The twin ``Strategy`` class on the reference object model (imported lazily: ``urwpg_jax.reference``)."""
    from urwpg_jax.reference import Decision, IStrategy

    class Strategy(IStrategy):  # type: ignore[misc, valid-type]
        """``URWPGSim2D.Strategy.Strategy`` of the 5v5 template."""

        def GetTeamName(self) -> str:  # noqa: N802
            return TEAM_NAME

        def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
            n = mission.CommonPara.FishCntPerTeam
            return [Decision(VCode=VCODE, TCode=TCODE) for _ in range(n)]

    return Strategy
