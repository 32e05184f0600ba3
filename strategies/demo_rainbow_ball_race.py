"""The official 抢球博弈 sample, "抢球博弈 Test Team" (GKK ``Strategy/StrategyNew2V2/StrategyNew2V2.cs``): every
fish V0/T0, every cycle.

The template (and its 抢球大作战 sibling, :mod:`strategies.demo_ball_race`) allocates
``new Decision[FishCntPerTeam]`` on the first call and returns it without filling it in, so every fish gets
the default struct: VCode 0, TCode 0 (not the V0/T7 of ``ResetDecision``, which only the first cycle runs).
At VCode 0 the fish neither moves nor turns. Recorded inside the original in self-play
(tests/golden/missions/demo_rainbow_ball_race_selfplay: V0/T0 from cycle 2 on). Shipped as the batch policy
:data:`POLICY` and the ``IStrategy`` twin :func:`istrategy_class`.
"""

from __future__ import annotations

import functools
from typing import Any

import jax

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy

from ._demo import fill

NAME = "demo_rainbow_ball_race"
TEAM_NAME = "抢球博弈 Test Team"
DEFAULT_DECISION = (0, 0)  # C#'s default(Decision)


def decide(params: Any, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
    """(F, 2) int32: every fish ``default(Decision)`` = V0/T0."""
    return fill(obs.own.pos.shape[0], *DEFAULT_DECISION), state


POLICY = Policy(name=NAME, decide=decide)


def template_twin(team_name: str) -> type:
    """The ``IStrategy`` class of a 2v2 template that returns its never-filled decision array."""
    from urwpg_jax.reference import Decision, IStrategy

    class Strategy(IStrategy):  # type: ignore[misc, valid-type]
        """``URWPGSim2D.Strategy.Strategy`` of the template: a decision array allocated once, never filled."""

        def __init__(self) -> None:
            self.decisions: list[Any] | None = None

        def GetTeamName(self) -> str:  # noqa: N802
            return team_name

        def GetDecision(self, mission: Any, teamId: int) -> list[Any]:  # noqa: N802, N803
            if self.decisions is None:
                self.decisions = [Decision(VCode=DEFAULT_DECISION[0], TCode=DEFAULT_DECISION[1])
                                  for _ in range(mission.CommonPara.FishCntPerTeam)]
            return self.decisions

    return Strategy


@functools.cache
def istrategy_class() -> type:
    """The twin of the 抢球博弈 template (imported lazily: ``urwpg_jax.reference``)."""
    return template_twin(TEAM_NAME)
