"""The official 带球接力 sample, "RelayRaceDribbling12M Test Team" (GKK
``Strategy/Backup/StrategyRelayRaceDribbling12M``, spec 9).

The shipped template fills no decision: every fish gets the C# default V0/T0 every cycle (see
:mod:`strategies._empty_template`). Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_relay"
TEAM_NAME = "RelayRaceDribbling12M Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
