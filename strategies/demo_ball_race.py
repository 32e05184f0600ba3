"""The 抢球大作战 template, "强求大作战 Test Team" (sic; GKK ``Strategy/Backup/Strategy2VS2Scrimmage``): every
fish V0/T0, every cycle.

The original ships no sample for 抢球大作战 under ``Strategy/``; this backup 2v2 "scrimmage" template names the
mission in its team name and is the same never-filled ``new Decision[FishCntPerTeam]`` as the 抢球博弈 sample
(:mod:`strategies.demo_rainbow_ball_race`), so every fish gets ``default(Decision)`` = V0/T0. Recorded inside
the original in self-play (tests/golden/missions/demo_ball_race_selfplay). The bare template of
:mod:`strategies._empty_template`: :data:`POLICY` and the twin :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_ball_race"
TEAM_NAME = "强求大作战 Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
