"""The official sample strategy of 花样游泳 (``synchronised_swimming``), "StrategySynchronisedSwimming Test Team"
(GKK ``Strategy/StrategySynchronisedSwimming/StrategySynchronisedSwimming.cs (and its copy in Strategy/Backup)``).

The shipped template fills no decision: every fish gets the C# default V0/T0 every cycle (see
:mod:`strategies._empty_template`). Shipped in both forms: the batch :data:`POLICY` and the ``IStrategy``
twin from :func:`istrategy_class`.
"""

from __future__ import annotations

from ._empty_template import make

NAME = "demo_synchronised_swimming"
TEAM_NAME = "StrategySynchronisedSwimming Test Team"

POLICY, istrategy_class = make(NAME, TEAM_NAME)
