"""Built-in strategies: the official sample strategies of every mission and parametric baselines.

Each entry is a batch :class:`~urwpg_jax.policy.Policy` (``decide(params, obs, key, state)``) and, for the
official samples, an ``IStrategy`` twin class on the reference object model (``urwpg_jax.reference``), written
with the original's member names, so the two can be checked against each other. Every entry names the missions
it plays; per mission, ``demo`` is the official sample strategy and ``parametric`` the tunable PoseToPose /
Dribble baseline (:func:`demo_for`, :func:`parametric_for`).

>>> import strategies
>>> strategies.names("match3v3")
('demo_3v3', 'striker')
>>> policy = strategies.get("striker")            # 3000x2000 pool
>>> from urwpg_jax.params import FIELD_4500
>>> policy5 = strategies.get("striker", field=FIELD_4500)   # 5v5 pool
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from types import ModuleType
from typing import Any

from urwpg_jax.params import FieldGeometry
from urwpg_jax.policy import Policy

from . import (
    channel_pusher,
    demo_1v1,
    demo_3v3,
    demo_5v5,
    demo_ball_moving,
    demo_ball_race,
    demo_channel_push,
    demo_rainbow_ball_race,
    demo_relay,
    demo_snooker,
    demo_survival,
    demo_synchronised_swimming,
    dribbler,
    hole_pusher,
    obstacle_racer,
    pocket_pusher,
    pocketer,
    relay_runner,
    rescuer,
    striker,
    survival_hunter,
    synchro_formation,
)

WATER_POLO = ("match1v1", "match3v3", "match5v5")


@dataclasses.dataclass(frozen=True)
class Entry:
    """A built-in strategy.

    Attributes:
      name: its name. factory: ``factory(mission, field) -> Policy``; ``mission`` is the mission object (or
        None) and ``field`` its pool (or None: the 3000 x 2000 pool); the same arguments must give the same
        Policy object (rollouts are compiled per policy). twin: the module holding ``istrategy_class()``, or
        None. missions: registry names of the missions it plays. role: "demo" (the mission's official sample),
        "parametric" (its tunable baseline) or None.
    """

    name: str
    factory: Callable[[Any, FieldGeometry | None], Policy]
    twin: ModuleType | None
    missions: tuple[str, ...]
    role: str | None = None


_REGISTRY: dict[str, Entry] = {}


def register(name: str, factory: Callable[[Any, FieldGeometry | None], Policy], twin: ModuleType | None = None,
             missions: tuple[str, ...] = WATER_POLO, role: str | None = None) -> None:
    """Add a built-in strategy (duplicates are refused; at most one demo and one parametric per mission)."""
    if name in _REGISTRY:
        raise ValueError(f"strategy {name!r} is already registered")
    if role not in (None, "demo", "parametric"):
        raise ValueError(f"strategy {name!r}: role={role!r} must be 'demo', 'parametric' or None")
    _REGISTRY[name] = Entry(name, factory, twin, tuple(missions), role)


def names(mission: str | None = None) -> tuple[str, ...]:
    """The names of the built-in strategies (those that play ``mission`` when given), sorted."""
    return tuple(sorted(n for n, e in _REGISTRY.items() if mission is None or mission in e.missions))


def entry(name: str) -> Entry:
    if name not in _REGISTRY:
        raise KeyError(f"unknown strategy {name!r}; the built-in strategies are {', '.join(names())}")
    return _REGISTRY[name]


def _role(role: str, mission: str) -> str | None:
    """The built-in strategy with ``role`` for mission ``mission`` (the one that plays the fewest missions)."""
    found = sorted((len(e.missions), e.name) for e in _REGISTRY.values() if e.role == role and mission in e.missions)
    return found[0][1] if found else None


def demo_for(mission: str) -> str | None:
    """The official sample strategy of mission ``mission`` (registry name), or None."""
    return _role("demo", mission)


def parametric_for(mission: str) -> str | None:
    """The tunable parametric baseline of mission ``mission`` (registry name), or None."""
    return _role("parametric", mission)


def get(name: str, field: FieldGeometry | None = None, mission: Any = None) -> Policy:
    """The batch policy ``name``.

    Args:
      name: one of :func:`names`.
      field: the pool geometry the policy is closed over (``Params.field``; default the 3000x2000 pool of
        1v1/3v3; pass ``urwpg_jax.params.FIELD_4500`` for 5v5).
      mission: the mission object (policies of the other missions close over its constants; its field wins
        over ``field``). The same arguments always give the same Policy object, so jitted rollouts are not
        recompiled.
    Raises:
      KeyError: for an unknown name (the message lists the known names).
    """
    e = entry(name)
    if mission is not None:
        field = mission.params.field
        if mission.name not in e.missions:
            raise KeyError(f"strategy {name!r} does not play {mission.name}; it plays {', '.join(e.missions)} "
                           f"(strategies for {mission.name}: {', '.join(names(mission.name)) or 'none'})")
    return e.factory(mission, field)


def istrategy(name: str) -> type | None:
    """The ``IStrategy`` twin class of strategy ``name``, or None when it has none.

    Needs the reference object model (``urwpg_jax.reference``); raises ImportError if it is missing.
    """
    e = entry(name)
    return None if e.twin is None else e.twin.istrategy_class()


def _by_field(make: Callable[[FieldGeometry | None], Policy]) -> Callable[[Any, FieldGeometry | None], Policy]:
    """A factory for a strategy that closes over the pool only (``make`` caches one Policy per field)."""
    return lambda mission, field: make(field)


def _constant(policy: Policy) -> Callable[[Any, FieldGeometry | None], Policy]:
    return lambda mission, field: policy


register(demo_1v1.NAME, _constant(demo_1v1.POLICY), demo_1v1, missions=("match1v1",), role="demo")
register(demo_3v3.NAME, _constant(demo_3v3.POLICY), demo_3v3, missions=("match3v3",), role="demo")
register(demo_5v5.NAME, _constant(demo_5v5.POLICY), demo_5v5, missions=("match5v5",), role="demo")
register(striker.NAME, _by_field(striker.make_policy), None, missions=WATER_POLO, role="parametric")
register(demo_ball_race.NAME, _constant(demo_ball_race.POLICY), demo_ball_race, missions=("ball_race",), role="demo")
register(demo_rainbow_ball_race.NAME, _constant(demo_rainbow_ball_race.POLICY), demo_rainbow_ball_race,
         missions=("rainbow_ball_race",), role="demo")
register(pocket_pusher.NAME, lambda mission, field: pocket_pusher.make_policy(mission), None,
         missions=pocket_pusher.MISSIONS, role="parametric")
register(rescuer.NAME, lambda mission, field: rescuer.make_policy(mission), None, missions=rescuer.MISSIONS,
         role="parametric")


def _made(make: Callable[[], Policy]) -> Callable[[Any, FieldGeometry | None], Policy]:
    """A factory for a strategy of one mission (``make`` caches its one Policy)."""
    return lambda mission, field: make()


register(obstacle_racer.NAME, _made(obstacle_racer.make_policy), None, missions=("obstacle_race",),
         role="parametric")
register(demo_snooker.NAME, _constant(demo_snooker.POLICY), demo_snooker, missions=("snooker",), role="demo")
register(pocketer.NAME, _made(pocketer.make_policy), None, missions=("snooker",), role="parametric")
register(demo_relay.NAME, _constant(demo_relay.POLICY), demo_relay, missions=("relay",), role="demo")
register(relay_runner.NAME, _made(relay_runner.make_policy), None, missions=("relay",), role="parametric")
register(dribbler.NAME, _made(dribbler.make_policy), None, missions=("obstacle_dribble",), role="parametric")
# 生存挑战, 水中搬运, 协作过孔, 花样游泳 (their official samples are the bare template: every fish V0/T0)
register(demo_survival.NAME, _constant(demo_survival.POLICY), demo_survival, missions=("survival",), role="demo")
register(survival_hunter.NAME, lambda mission, field: survival_hunter.make_policy(field), None,
         missions=("survival",), role="parametric")
register(demo_ball_moving.NAME, _constant(demo_ball_moving.POLICY), demo_ball_moving, missions=("ball_moving",),
         role="demo")
register(hole_pusher.NAME, lambda mission, field: hole_pusher.make_policy(mission), None, missions=("ball_moving",),
         role="parametric")
register(demo_channel_push.NAME, _constant(demo_channel_push.POLICY), demo_channel_push,
         missions=("channel_push",), role="demo")
register(channel_pusher.NAME, lambda mission, field: channel_pusher.make_policy(mission), None,
         missions=("channel_push",), role="parametric")
register(demo_synchronised_swimming.NAME, _constant(demo_synchronised_swimming.POLICY), demo_synchronised_swimming,
         missions=("synchronised_swimming",), role="demo")
register(synchro_formation.NAME, lambda mission, field: synchro_formation.make_policy(mission), None,
         missions=("synchronised_swimming",), role="parametric")


def provider() -> Any:
    """The entry point of this package in the ``urwpg_jax.strategies`` group (:mod:`urwpg_jax.plugins`)."""
    from ._provider import BuiltinProvider  # noqa: PLC0415

    return BuiltinProvider()


__all__ = ["Entry", "demo_for", "entry", "get", "istrategy", "names", "parametric_for", "provider", "register"]
