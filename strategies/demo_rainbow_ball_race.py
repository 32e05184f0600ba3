"""The official 抢球博弈 sample, "抢球博弈 Test Team" (GKK ``Strategy/StrategyNew2V2/StrategyNew2V2.cs``): every
fish V0/T0, every cycle.

The template (and its 抢球大作战 sibling, :mod:`strategies.demo_ball_race`) allocates
``new Decision[FishCntPerTeam]`` on the first call and returns it without filling it in, so every fish gets
the default struct: VCode 0, TCode 0 (not the V0/T7 of ``ResetDecision``, which only the first cycle runs).
At VCode 0 the fish neither moves nor turns. Recorded inside the original in self-play
(tests/golden/missions/demo_rainbow_ball_race_selfplay: V0/T0 from cycle 2 on). The bare template of
:mod:`strategies._empty_template`: the batch :data:`POLICY` and the ``IStrategy`` twin :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_rainbow_ball_race"
TEAM_NAME = "抢球博弈 Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
