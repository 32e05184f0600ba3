"""水球3VS3 (``Match/Match3V3.cs``): 2 x 3 fish, one ball, 3000 x 2000 pool (spec 6.1).

Rules: dead ball, foul 1 (three defenders in their forbidden zone), foul 2 (a defender in its goal mouth),
10 s penalties, goals, game over, clutch-shot (golden-goal) time on a tie, half-court exchange; see
:mod:`urwpg_jax.rules`. Kick-off: the left team at (Left + 3 BL, 0 / +3 BW / -3 BW) = (-1020, 0 / 135 / -135)
facing 0, the right team mirrored facing pi.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

from ..rules.water_polo import Layouts, RuleConfig
from .base import line_up
from .water_polo import WaterPoloMission


@dataclasses.dataclass(frozen=True, eq=False)
class Match3V3(WaterPoloMission):
    """水球3VS3. HtMissionVariables: ``{"CompetitionPeriod": "0" | "3"}``."""

    class_name: ClassVar[str] = "Match3V3"
    menu_name: ClassVar[str] = "水球3VS3"

    rule_config: RuleConfig = RuleConfig(foul1=True, foul3=False, fouled_ms=10000, style="3v3")

    def layouts(self) -> Layouts:
        fd, g = self.params.field, self.params.fish
        bl, bw = g.body_length, g.body_width
        zs = [0, 3 * bw, -3 * bw]
        return Layouts(kickoff=(line_up(fd.left + 3 * bl, zs), line_up(fd.right - 3 * bl, zs)))
