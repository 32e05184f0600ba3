"""水球1VS1 (``Match/Match1V1.cs``), the original's default mission: 2 x 1 fish, one ball, 3000 x 2000 pool.

The 3v3 machinery without foul 1 (one fish cannot make three in the zone); foul 2 penalties last 8 s
(``TimesFouled`` 8000). Kick-off: (Left + 3 BL, 0) = (-1020, 0) facing 0 and the mirror facing pi. Dead-ball
placement puts the fish at z = point.z - 3 BW.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from ..rules.water_polo import Layouts, RuleConfig
from .base import line_up
from .water_polo import WaterPoloMission


@dataclasses.dataclass(frozen=True, eq=False)
class Match1V1(WaterPoloMission):
    """水球1VS1. HtMissionVariables: ``{"CompetitionPeriod": "0" | "3"}``."""

    class_name: ClassVar[str] = "Match1V1"
    menu_name: ClassVar[str] = "水球1VS1"

    rule_config: RuleConfig = RuleConfig(foul1=False, foul3=False, fouled_ms=8000, style="3v3")

    def layouts(self) -> Layouts:
        fd, bl = self.params.field, self.params.fish.body_length
        return Layouts(kickoff=(line_up(fd.left + 3 * bl, [0]), line_up(fd.right - 3 * bl, [0])))
