"""The official sample strategy of 水中搬运 (``ball_moving``), "水中搬运 Test Team"
(GKK ``Strategy/StrategyBallMoving/StrategyBallMoving.cs``).

The shipped template fills no decision: every fish gets the C# default V0/T0 every cycle (see
:mod:`strategies._empty_template`). Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_ball_moving"
TEAM_NAME = "水中搬运 Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
