"""Mission registry: ``urwpg_jax.make(name, **overrides)`` and :func:`names`.

Names: ``"match1v1"`` (水球1VS1, the original's default), ``"match3v3"`` (水球3VS3), ``"match5v5"``
(水球5VS5), with versioned aliases ``"<name>-v0"``. A version is bumped only when behaviour changes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..params import FIELD_4500, Params
from .base import MATCH_MINUTES, Mission, WaterPoloMission
from .match1v1 import Match1V1
from .match3v3 import Match3V3
from .match5v5 import Match5V5

__all__ = ["Match1V1", "Match3V3", "Match5V5", "Mission", "WaterPoloMission", "make", "names", "register"]

_REGISTRY: dict[str, Callable[..., Mission]] = {}
_ALIASES: dict[str, str] = {}


def register(name: str, factory: Callable[..., Mission], aliases: tuple[str, ...] = ()) -> None:
    """Add a mission factory ``factory(name=..., params=..., **overrides) -> Mission``; duplicates are refused."""
    for n in (name, *aliases):
        if n in _REGISTRY or n in _ALIASES:
            raise ValueError(f"mission name {n!r} is already registered")
    _REGISTRY[name] = factory
    for a in aliases:
        _ALIASES[a] = name


def names() -> list[str]:
    """The registered mission names (aliases not included)."""
    return sorted(_REGISTRY)


def make(name: str, *, params: Params | None = None, noise: bool | None = None, pose_noise: bool | None = None,
         obs_noise: bool | None = None, physics: str | None = None, total_seconds: int | None = None,
         minutes: int | None = None, **overrides: Any) -> Mission:
    """Build a frozen mission.

    Args:
      name: a registered name (see :func:`names`) or alias.
      params: base :class:`~urwpg_jax.params.Params` (default: the mission's own field).
      noise: False turns off pose and observation noise (``pose_noise``/``obs_noise`` set them one by one).
      physics: "urwpg" (the original) or "clean".
      total_seconds / minutes: match length (the original offers 10, 5, 3 or 1 minutes; default 10).
      overrides: other mission fields, e.g. ``collide=`` or ``rule_config=``.
    """
    key = _ALIASES.get(name, name)
    if key not in _REGISTRY:
        raise ValueError(f"unknown mission {name!r}; known missions: {', '.join(names())} "
                         f"(aliases: {', '.join(sorted(_ALIASES))})")
    if minutes is not None and total_seconds is not None:
        raise ValueError("make: give total_seconds or minutes, not both")
    if minutes is not None:
        if not isinstance(minutes, int) or minutes <= 0:
            raise ValueError(f"make: minutes={minutes!r} must be a positive int (the original offers "
                             f"{MATCH_MINUTES})")
        total_seconds = minutes * 60
    p = params if params is not None else (Params.default(field=FIELD_4500) if key == "match5v5"
                                           else Params.default())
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
    return _REGISTRY[key](name=key, params=p, **overrides)


register("match1v1", lambda **kw: Match1V1(fish_per_team=1, num_balls=1, **kw), aliases=("match1v1-v0",))
register("match3v3", lambda **kw: Match3V3(fish_per_team=3, num_balls=1, **kw), aliases=("match3v3-v0",))
register("match5v5", lambda **kw: Match5V5(fish_per_team=5, num_balls=1, **kw), aliases=("match5v5-v0",))
