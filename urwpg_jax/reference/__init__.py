"""The original's object model and a single-match adapter for IStrategy classes (spec 2.1, 8).

* :mod:`.model`: ``Mission``, ``RoboFish``, ``Vector3``, ``Decision``, ``HalfCourt``, the ``IStrategy``
protocol
  and ``xna`` (``xna.Vector3``, ``xna.MathHelper``), with the original member names (developer guide Table
  4-1), so a C# strategy ports line by line.
* :mod:`.helpers`: ``Helpers.PoseToPose`` / ``Helpers.Dribble`` with the original signatures.
* :mod:`.loader`: strategy files (``path/to/my_strategy.py`` holding a class ``Strategy``).
* :mod:`.match`: ``Match``, one match between IStrategy objects, stepped as the original server does.
"""

from __future__ import annotations

from typing import Any

from .helpers import Helpers, StrategyHelper
from .loader import StrategyLoadError, load_file, load_strategy
from .model import (
    Ball,
    CollisionType,
    Decision,
    Field,
    HalfCourt,
    IStrategy,
    MathHelper,
    Mission,
    MissionCommonPara,
    RectangularObstacle,
    RoboFish,
    RoundedObstacle,
    SimEnvironment,
    Team,
    TeamCommonPara,
    Vector3,
    xna,
)

__all__ = [
    "Ball", "CollisionType", "Decision", "Field", "HalfCourt", "Helpers", "IStrategy", "MathHelper", "Match",
    "MatchResult", "Mission", "MissionCommonPara", "RectangularObstacle", "RoboFish", "RoundedObstacle",
    "SimEnvironment", "StrategyError", "StrategyFault", "StrategyHelper", "StrategyLoadError", "Team",
    "TeamCommonPara", "Trajectory", "Vector3", "load_file", "load_strategy", "xna",
]

_LAZY = {"Match", "MatchResult", "StrategyError", "StrategyFault", "Trajectory"}


def __getattr__(name: str) -> Any:  # the Match machinery imports JAX; keep `import reference` light
    if name in _LAZY:
        from . import match

        return getattr(match, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
