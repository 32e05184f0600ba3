"""The search's strategy specs as a :class:`urwpg_jax.plugins.StrategyProvider`: any spec
:func:`search.loading.load_strategy` resolves (built-in names, the aliases ``demo``/``parametric``, tuned
gains files ``runs/x/mean.json`` or ``striker@runs/x/best.json``, learned policies ``runs/r1/policy.npz``)
plays in the reference adapter as its JAX policy
(:class:`urwpg_jax.reference.policy_strategy.PolicyStrategy`), bound to the mission it is handed."""

from __future__ import annotations

import os
from typing import Any

from .loading import ALIASES, learned_families, load_strategy, strategy_names


def _is_search_spec(spec: str) -> bool:
    s = spec.strip()
    if "=" in s and not os.path.exists(s):  # label=spec
        s = s.split("=", 1)[1]
    return (s.endswith((".json", ".npz")) or "@" in s or s in ALIASES or s in strategy_names()
            or s in learned_families())


class SearchProvider:
    """Names: the aliases (the built-in names come from the strategies package)."""

    priority = 20

    def names(self) -> list[str]:
        return list(ALIASES)

    def istrategy(self, spec: str) -> Any | None:
        if not _is_search_spec(spec):
            return None
        from urwpg_jax.reference.policy_strategy import PolicyStrategy

        def bind(mission: Any) -> tuple[Any, Any, str]:
            c = load_strategy(spec, mission=mission)
            return c.policy, c.params, c.label

        return PolicyStrategy(None, spec=spec, binder=bind)


    def export_csharp(self, spec: str, mission: Any) -> Any | None:
        """The C# export of any spec :func:`load_strategy` resolves: the registered strategy's exporter with
        the spec's parameters (tuned gains, learned weights), the file they came from named."""
        if not _is_search_spec(spec):
            return None
        from strategies.export import csharp_source, precheck

        rest = spec.strip()
        if "=" in rest and not os.path.exists(rest):
            rest = rest.split("=", 1)[1]
        origin = rest.split("@", 1)[1] if "@" in rest else (rest if rest.endswith((".json", ".npz")) else None)
        if rest.endswith(".npz") or rest.split("@", 1)[0] in learned_families():
            precheck(learned_families()[0], mission)  # the learned export's limits, before the file is read
        c = load_strategy(spec, mission=mission)
        return csharp_source(c.base, mission, c.params if origin is not None or c.base in learned_families()
                             else None, origin=origin)

    def exportable(self, mission: Any) -> list[str]:
        return [*ALIASES, "STRATEGY@TUNED.json", "POLICY.npz"]


def provider() -> SearchProvider:
    """The entry point of the search in the ``urwpg_jax.strategies`` group."""
    return SearchProvider()
