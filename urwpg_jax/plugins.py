"""Strategy providers: the packages built on the simulator that turn a strategy spec into a strategy.

The simulator never imports the packages built on top of it (the built-in strategies, the search); they
declare themselves as entry points of the group ``urwpg_jax.strategies`` in their ``pyproject.toml``::

    [project.entry-points."urwpg_jax.strategies"]
    builtin = "strategies:provider"
    search = "search.provider:provider"

An entry point is a zero-argument callable returning a :class:`StrategyProvider`. The reference adapter asks
the providers in ``priority`` order (lower first) for a strategy name or spec it does not handle itself
(files are handled by :mod:`urwpg_jax.reference.loader`), and ``urwpg export`` asks them, in the same order,
for the C# source of a spec (``export_csharp``; the C# code of a strategy lives with the strategy).
"""

from __future__ import annotations

import functools
from importlib import metadata
from typing import Any, Protocol

GROUP = "urwpg_jax.strategies"


class StrategyProvider(Protocol):
    """What a strategy provider offers.

    Attributes: priority (lower is asked first).
    """

    priority: int

    def names(self) -> list[str]:
        """The strategy names (and aliases) it knows, for error messages and listings."""

    def istrategy(self, spec: str) -> Any | None:
        """A new IStrategy object for ``spec``, or None when ``spec`` is not one of its specs."""

    # Optional (``urwpg export``, :mod:`urwpg_jax.csharp.export`); a provider without them exports nothing.
    def export_csharp(self, spec: str, mission: Any) -> Any | None:
        """The :class:`urwpg_jax.csharp.export.CSharpExport` (the C# ``Strategy.cs`` without its header) of
        ``spec`` playing the mission object ``mission``, or None when ``spec`` is not one of its specs.
        Raises ValueError for one of its specs that cannot be exported (naming why)."""

    def exportable(self, mission: Any) -> list[str]:
        """The names it can export for ``mission`` (for error messages and listings)."""


@functools.cache
def providers() -> tuple[StrategyProvider, ...]:
    """The installed providers, in priority order (cached; an entry point that fails to load is skipped with
    a warning naming it)."""
    import warnings

    found = []
    for ep in metadata.entry_points(group=GROUP):
        try:
            found.append(ep.load()())
        except Exception as exc:  # a broken plug-in must not take the simulator down
            warnings.warn(f"urwpg_jax: strategy provider {ep.name!r} ({ep.value}) failed to load: "
                          f"{type(exc).__name__}: {exc}", RuntimeWarning, stacklevel=2)
    return tuple(sorted(found, key=lambda p: getattr(p, "priority", 100)))


def provided_names() -> list[str]:
    """Every name the installed providers know, sorted and without duplicates."""
    return sorted({n for p in providers() for n in p.names()})
