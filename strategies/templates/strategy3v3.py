"""The original's 3V3 strategy template (GKK ``Strategy/Backup/Strategy3VS3``), ported line by line.

All fish stop (V0/T7) except fish 0: on the LEFT half it swims fast turning right (V12/T8), on the RIGHT half
slowly turning left (V3/T6). The goal point and ball edge point are computed and unused, as in the template
(they show how to read the ball and the field). This is the strategy of the recorded golden match
``tests/golden/match3v3_demo_600.json``.
"""
# C# member names are kept on purpose (line-by-line port).
# ruff: noqa: N802, N803, N806

from __future__ import annotations

import math

import numpy as np

from urwpg_jax.reference import Decision, HalfCourt, Mission, xna


class Strategy:
    """``URWPGSim2D.Strategy.Strategy`` of the 3V3 template."""

    def __init__(self) -> None:
        # The team's decision array, allocated on the first GetDecision call.
        self.decisions: list[Decision] | None = None

    def GetTeamName(self) -> str:
        return "水球3VS3 Test Team"

    def GetDecision(self, mission: Mission, teamId: int) -> list[Decision]:
        if self.decisions is None:
            self.decisions = [Decision() for _ in range(mission.CommonPara.FishCntPerTeam)]
        decisions = self.decisions

        t = mission.TeamsRef[teamId]
        b = mission.EnvRef.Balls[0]
        f = mission.EnvRef.FieldInfo
        # Half-court flag: 1 on the left half, -1 on the right, for symmetric computations.
        flag = 1 if t.Para.MyHalfCourt == HalfCourt.LEFT else -1
        # Shooting point: the middle of the opponent's goal line, a ball radius inside (C# int arithmetic).
        goalPtMm = xna.Vector3(flag * (f.FieldLengthXMm // 2 - f.ForbiddenZoneLengthXMm + b.RadiusMm), 0, 0)
        # Direction from the ball centre to the shooting point, and the ball-edge point behind the ball.
        dirBallToGoalRad = xna.MathHelper.ToRadians(self.GetAngleDegree(goalPtMm - b.PositionMm))
        ballEdgePtMm = xna.Vector3(
            np.float32(float(b.PositionMm.X) - b.RadiusMm * math.cos(dirBallToGoalRad)), 0,
            np.float32(float(b.PositionMm.Z) - b.RadiusMm * math.sin(dirBallToGoalRad)))
        del ballEdgePtMm  # computed and unused, as in the template

        for i in range(mission.CommonPara.FishCntPerTeam):  # every fish stops
            decisions[i].TCode = 7
            decisions[i].VCode = 0

        if mission.TeamsRef[teamId].Para.MyHalfCourt == HalfCourt.LEFT:
            decisions[0].TCode = 8  # left half: fast, turning right
            decisions[0].VCode = 12
        else:
            decisions[0].TCode = 6  # right half: slow, turning left
            decisions[0].VCode = 3
        return decisions

    @staticmethod
    def GetAngleDegree(v: xna.Vector3) -> np.float32:
        """Direction of v (X, Z) in degrees in (-180, 180], 0 for the zero vector (the template's helper)."""
        x = v.X
        y = v.Z
        angle = np.float32(0)
        eps = np.float32(1.401298e-45)  # float.Epsilon
        if abs(x) < eps:  # x = 0: the arctangent does not exist
            if abs(y) < eps:
                angle = np.float32(0.0)
            elif y > 0:
                angle = np.float32(90.0)
            elif y < 0:
                angle = np.float32(-90.0)
        elif x < 0:  # (90, 180] or (-180, -90)
            if y >= 0:
                angle = np.float32(180 * math.atan(y / x) / math.pi) + np.float32(180.0)
            else:
                angle = np.float32(180 * math.atan(y / x) / math.pi) - np.float32(180.0)
        else:  # x > 0: (-90, 90)
            angle = np.float32(180 * math.atan(y / x) / math.pi)
        return angle
