"""The original's 1V1 strategy template (GKK ``Strategy/Backup/Strategy1VS1``), ported line by line.

Every fish swims slowly while turning gently right (V1/T8). Load it with
``urwpg play --mission match1v1 strategies/templates/strategy1v1.py ...`` or
``Match(mission, ["strategies/templates/strategy1v1.py", ...])``.
"""
# C# member names are kept on purpose (line-by-line port).
# ruff: noqa: N802, N803

from __future__ import annotations

from urwpg_jax.reference import Decision, Mission


class Strategy:
    """``URWPGSim2D.Strategy.Strategy`` of the 1V1 template."""

    def __init__(self) -> None:
        # The team's decision array, allocated on the first GetDecision call.
        self.decisions: list[Decision] | None = None

    def GetTeamName(self) -> str:
        return "水球1VS1 Test Team"

    def GetDecision(self, mission: Mission, teamId: int) -> list[Decision]:
        if self.decisions is None:
            self.decisions = [Decision() for _ in range(mission.CommonPara.FishCntPerTeam)]
        decisions = self.decisions
        for i in range(mission.CommonPara.FishCntPerTeam):
            decisions[i].TCode = 8
            decisions[i].VCode = 1
        return decisions
