"""Built-in strategies: the official demo templates and a parametric striker/defender team.

Each entry is a batch :class:`~urwpg_jax.policy.Policy` (``decide(params, obs, key, state)``) and, for the
templates, an ``IStrategy`` twin class on the reference object model (``urwpg_jax.reference``), written with the
original's member names, so the two can be checked against each other.

>>> import strategies
>>> strategies.names()
('demo_1v1', 'demo_3v3', 'demo_5v5', 'striker')
>>> policy = strategies.get("striker")            # 3000x2000 pool
>>> from urwpg_jax.params import FIELD_4500
>>> policy5 = strategies.get("striker", field=FIELD_4500)   # 5v5 pool
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

from urwpg_jax.params import FieldGeometry
from urwpg_jax.policy import Policy

from . import demo_1v1, demo_3v3, demo_5v5, striker

# name -> (policy factory taking the pool geometry, module with the IStrategy twin or None)
_REGISTRY: dict[str, tuple[Callable[[FieldGeometry | None], Policy], ModuleType | None]] = {
    demo_1v1.NAME: (lambda field: demo_1v1.POLICY, demo_1v1),
    demo_3v3.NAME: (lambda field: demo_3v3.POLICY, demo_3v3),
    demo_5v5.NAME: (lambda field: demo_5v5.POLICY, demo_5v5),
    striker.NAME: (striker.make_policy, None),
}


def names() -> tuple[str, ...]:
    """The names of the built-in strategies, sorted."""
    return tuple(sorted(_REGISTRY))


def _entry(name: str) -> tuple[Callable[[FieldGeometry | None], Policy], ModuleType | None]:
    if name not in _REGISTRY:
        raise KeyError(f"unknown strategy {name!r}; the built-in strategies are {', '.join(names())}")
    return _REGISTRY[name]


def get(name: str, field: FieldGeometry | None = None) -> Policy:
    """The batch policy ``name``.

    Args:
      name: one of :func:`names`.
      field: the pool geometry the policy is closed over (``Params.field``; default the 3000x2000 pool of
        1v1/3v3; pass ``urwpg_jax.params.FIELD_4500`` for 5v5). The demo templates ignore it. The same
        (name, field) always gives the same Policy object, so jitted rollouts are not recompiled.
    Raises:
      KeyError: for an unknown name (the message lists the known names).
    """
    factory, _ = _entry(name)
    return factory(field)


def istrategy(name: str) -> type | None:
    """The ``IStrategy`` twin class of strategy ``name``, or None when it has none.

    Needs the reference object model (``urwpg_jax.reference``); raises ImportError if it is missing.
    """
    _, module = _entry(name)
    return None if module is None else module.istrategy_class()


__all__ = ["get", "istrategy", "names"]
