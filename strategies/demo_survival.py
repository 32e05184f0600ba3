"""The official sample strategy of 生存挑战 (``survival``), "生存挑战 Test Team"
(GKK ``Strategy/StrategyFightForLive/StrategyFightForLive.cs``).

The shipped template fills no decision: every fish gets the C# default V0/T0 every cycle (see
:mod:`strategies._empty_template`). Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_survival"
TEAM_NAME = "生存挑战 Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
