"""水球5VS5 (``Match/Match5V5.cs``): 2 x 5 fish, one ball, 4500 x 3000 pool (goal blocks drawn at 6 mm/px).

On top of the 3v3 rules: foul 3 (fish 1-2 may not pass x > +500 toward the opponent, fish 3-4 may not pass
x < -500 toward their own goal, seen from each team's side), penalty spots alternating about x = 0 (-45, +90, -135, ...) on the
team's own touch line, a dead ball that only moves fish in the ball's half, a reset after every goal (the
team that conceded kicks off after a right-goal), and shoot-out time (period 4, 180 s) after a tied clutch time.

Layouts (BL 160, BW 45; the left team facing 0, the right facing pi):
- kick-off (``ResetTeamsAndFishes``): left (L+3BL, 0/+3BW/-3BW), (-2BL, +2BW), (-2BL, -2BW);
  right (R-3BL, 0/+3BW/-3BW), (2BL, +10BW), (2BL, -10BW).
- after a right-goal (``ResetGoalHandler``): the same but left fish 3-4 at (-2BL, +-10BW), right at (2BL, +-2BW).
- shoot-out (``ResetShootout``): left as kick-off; right (R-3BL, 32BW / 29BW / 26BW), (2BL, +-32BW).
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np

from ..params import FIELD_4500, FieldGeometry, Params
from ..rules.water_polo import Layouts, RuleConfig
from .water_polo import WaterPoloMission


def _pts(rows: list[tuple[float, float]]) -> np.ndarray:
    return np.array(rows, np.float32)


@dataclasses.dataclass(frozen=True, eq=False)
class Match5V5(WaterPoloMission):
    """水球5VS5. HtMissionVariables: ``{"CompetitionPeriod": "0" | "3" | "4"}``."""

    class_name: ClassVar[str] = "Match5V5"
    menu_name: ClassVar[str] = "水球5VS5"
    default_field: ClassVar[FieldGeometry] = FIELD_4500

    rule_config: RuleConfig = RuleConfig(foul1=True, foul3=True, fouled_ms=10000, style="5v5")

    def layouts(self) -> Layouts:
        fd, g = self.params.field, self.params.fish
        bl, bw = g.body_length, g.body_width
        lx, rx = fd.left + 3 * bl, fd.right - 3 * bl
        back_l = [(lx, 0), (lx, 3 * bw), (lx, -3 * bw)]
        back_r = [(rx, 0), (rx, 3 * bw), (rx, -3 * bw)]
        kickoff = (_pts(back_l + [(-2 * bl, 2 * bw), (-2 * bl, -2 * bw)]),
                   _pts(back_r + [(2 * bl, 10 * bw), (2 * bl, -10 * bw)]))
        after_right = (_pts(back_l + [(-2 * bl, 10 * bw), (-2 * bl, -10 * bw)]),
                       _pts(back_r + [(2 * bl, 2 * bw), (2 * bl, -2 * bw)]))
        shootout = (kickoff[0], _pts([(rx, 32 * bw), (rx, 29 * bw), (rx, 26 * bw), (2 * bl, 32 * bw),
                                      (2 * bl, -32 * bw)]))
        return Layouts(kickoff=kickoff, after_right_goal=after_right, shootout=shootout)


def default_params_5v5(**overrides: object) -> Params:
    """Params on the 4500 x 3000 pool."""
    return Params.default(field=FIELD_4500, **overrides)
