"""Mission registry: ``urwpg_jax.make(name, **overrides)`` and :func:`names`.

Every mission is known by its registry name (``"match3v3"``), the original's class name (``"Match3V3"``),
its menu name (``"水球3VS3"``) and a versioned alias (``"match3v3-v0"``; a version is bumped only when
behaviour changes). :func:`names` lists the registry names; :func:`info` the three names of each.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from ..params import Params
from .ball_moving import Match1V1Moving
from .ball_race import BallRace
from .base import MATCH_MINUTES, Mission, line_up
from .channel_push import TwoFishPushBallViaChannel
from .match1v1 import Match1V1
from .match3v3 import Match3V3
from .match5v5 import Match5V5
from .obstacle_dribble import ObstacleDribble
from .obstacle_race import ObstacleRace
from .rainbow_ball_race import RainbowBallRace
from .relay import Relay
from .rescue import Rescue
from .snooker import Snooker
from .survival import MatchTransfer
from .synchronised_swimming import MatchSynchronisedSwimming
from .water_polo import WaterPoloMission

__all__ = ["BallRace", "Match1V1", "Match1V1Moving", "Match3V3", "Match5V5", "MatchSynchronisedSwimming",
           "MatchTransfer", "Mission", "MissionInfo", "ObstacleDribble", "ObstacleRace", "RainbowBallRace", "Relay",
           "Rescue", "Snooker", "TwoFishPushBallViaChannel", "WaterPoloMission", "info", "line_up", "make", "names",
           "register", "resolve_name"]


@dataclasses.dataclass(frozen=True)
class MissionInfo:
    """A registered mission: its names and how to build it.

    Attributes: name (registry), class_name (the original's class), menu_name (its menu entry), cls (the
    plug-in class), fixed (constructor arguments fixed by the original: fish per team, balls, teams).
    """

    name: str
    class_name: str
    menu_name: str
    cls: type[Mission]
    fixed: dict[str, Any]


_REGISTRY: dict[str, MissionInfo] = {}
_ALIASES: dict[str, str] = {}


def register(name: str, cls: type[Mission], **fixed: Any) -> None:
    """Register mission class ``cls`` as ``name`` (aliases: its class name, menu name and ``name-v0``).

    ``fixed`` are constructor arguments the original fixes (``fish_per_team``, ``num_balls``, ``num_teams``).
    Duplicate names are refused.
    """
    entry = MissionInfo(name, cls.class_name or name, cls.menu_name or name, cls, dict(fixed))
    aliases = {a for a in (f"{name}-v0", entry.class_name, entry.menu_name) if a != name}
    for n in (name, *aliases):
        if n in _REGISTRY or n in _ALIASES:
            raise ValueError(f"mission name {n!r} is already registered")
    _REGISTRY[name] = entry
    for a in aliases:
        _ALIASES[a] = name


def names() -> list[str]:
    """The registered mission names, in menu order of the original (aliases not included)."""
    return list(_REGISTRY)


def info(name: str) -> MissionInfo:
    """The :class:`MissionInfo` of a mission name, class name, menu name or alias."""
    return _REGISTRY[resolve_name(name)]


def resolve_name(name: str) -> str:
    """The registry name for any of a mission's names.

    Raises: ValueError listing the known missions and their names.
    """
    if name in _REGISTRY:
        return name
    if name in _ALIASES:
        return _ALIASES[name]
    listing = "; ".join(f"{e.name} ({e.class_name}, {e.menu_name})" for e in _REGISTRY.values())
    raise ValueError(f"unknown mission {name!r}; known missions (registry name, class, menu name): {listing}")


def make(name: str, *, params: Params | None = None, noise: bool | None = None, pose_noise: bool | None = None,
         obs_noise: bool | None = None, physics: str | None = None, total_seconds: int | None = None,
         minutes: int | None = None, **overrides: Any) -> Mission:
    """Build a frozen mission.

    Args:
      name: a registry name (see :func:`names`), the original's class name, its menu name, or an alias.
      params: base :class:`~urwpg_jax.params.Params` (default: the mission's own field).
      noise: False turns off pose and observation noise (``pose_noise``/``obs_noise`` set them one by one).
      physics: "urwpg" (the original) or "clean".
      total_seconds / minutes: match length (the original offers 10, 5, 3 or 1 minutes; default: the
        mission's own, 10 minutes for most).
      overrides: other mission fields, e.g. ``collide=`` or ``rule_config=``.
    """
    entry = info(name)
    if minutes is not None and total_seconds is not None:
        raise ValueError("make: give total_seconds or minutes, not both")
    if minutes is not None:
        if not isinstance(minutes, int) or minutes <= 0:
            raise ValueError(f"make: minutes={minutes!r} must be a positive int (the original offers "
                             f"{MATCH_MINUTES})")
        total_seconds = minutes * 60
    p = params if params is not None else Params.default(field=entry.cls.default_field)
    changes: dict[str, Any] = {}
    if noise is not None:
        changes.update(pose_noise=bool(noise), obs_noise=bool(noise))
    if pose_noise is not None:
        changes["pose_noise"] = bool(pose_noise)
    if obs_noise is not None:
        changes["obs_noise"] = bool(obs_noise)
    if physics is not None:
        changes["physics"] = physics
    if changes:
        p = p.replace(**changes)
    if total_seconds is not None:
        overrides["total_seconds"] = total_seconds
    clash = set(overrides) & set(entry.fixed)
    if clash:
        raise ValueError(f"make: {sorted(clash)} of {entry.name} are fixed by the original "
                         f"({', '.join(f'{k}={v}' for k, v in entry.fixed.items())})")
    return entry.cls(name=entry.name, params=p, **entry.fixed, **overrides)


# The original's menu (Sim2DSvr/MissionSvr.cs), water polo first.
register("match1v1", Match1V1, fish_per_team=1, num_balls=1)
register("match3v3", Match3V3, fish_per_team=3, num_balls=1)
register("match5v5", Match5V5, fish_per_team=5, num_balls=1)
register("ball_race", BallRace, fish_per_team=2, num_balls=9)  # 抢球大作战
register("rainbow_ball_race", RainbowBallRace, fish_per_team=2, num_balls=9)  # 抢球博弈
register("survival", MatchTransfer, fish_per_team=4, num_balls=0)  # 生存挑战
register("rescue", Rescue, fish_per_team=2, num_balls=2)  # 急速救援
register("obstacle_race", ObstacleRace, fish_per_team=1, num_balls=2, num_teams=1)  # 障碍越野
register("ball_moving", Match1V1Moving, fish_per_team=2, num_balls=6, num_teams=1)  # 水中搬运
register("snooker", Snooker, fish_per_team=1, num_balls=10, num_teams=1)  # 水球斯诺克
register("channel_push", TwoFishPushBallViaChannel, fish_per_team=2, num_balls=1, num_teams=1)  # 协作过孔
register("synchronised_swimming", MatchSynchronisedSwimming, fish_per_team=10, num_balls=0,  # 花样游泳
         num_teams=1)
register("relay", Relay, fish_per_team=2, num_balls=1, num_teams=1)  # 带球接力
register("obstacle_dribble", ObstacleDribble, fish_per_team=1, num_balls=1, num_teams=1)  # 带球避障

