"""The original's 5V5 strategy template (GKK ``Strategy/Backup/Strategy5VS5``), ported line by line.

The template computes nothing: it returns its freshly allocated decision array, whose C# struct defaults are
VCode 0 and TCode 0. So every fish holds still with the sharpest-left turn gear requested (no turning
happens below 2 mm/s).
"""
# C# member names are kept on purpose (line-by-line port).
# ruff: noqa: N802, N803

from __future__ import annotations

from urwpg_jax.reference import Decision, Mission


class Strategy:
    """``URWPGSim2D.Strategy.Strategy`` of the 5V5 template."""

    def __init__(self) -> None:
        # The team's decision array, allocated on the first GetDecision call.
        self.decisions: list[Decision] | None = None

    def GetTeamName(self) -> str:
        return "水球5VS5 Test Team 1"

    def GetDecision(self, mission: Mission, teamId: int) -> list[Decision]:
        if self.decisions is None:
            self.decisions = [Decision() for _ in range(mission.CommonPara.FishCntPerTeam)]
        return self.decisions
