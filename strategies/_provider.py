"""The built-in strategies as a :class:`urwpg_jax.plugins.StrategyProvider`: the hand-written IStrategy twins
of the official sample strategies (a strategy without a twin is left to the search's provider, which runs
its JAX policy)."""

from __future__ import annotations

from typing import Any


class BuiltinProvider:
    """Names: every built-in strategy. ``istrategy(name)``: a new twin instance, or None without a twin."""

    priority = 10

    def names(self) -> list[str]:
        import strategies

        return list(strategies.names())

    def istrategy(self, spec: str) -> Any | None:
        import strategies

        if spec not in strategies.names():
            return None
        cls = strategies.istrategy(spec)
        return cls() if isinstance(cls, type) else cls

    def export_csharp(self, spec: str, mission: Any) -> Any | None:
        """The C# export of a built-in strategy name (aliases and files are the search provider's)."""
        import strategies
        from strategies.export import csharp_source

        if spec not in strategies.names():
            return None
        return csharp_source(spec, mission)

    def exportable(self, mission: Any) -> list[str]:
        from strategies.export import exportable

        return list(exportable(mission.name))
