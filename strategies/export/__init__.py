"""C# exports of the built-in strategies: one exporter per strategy, next to the strategies it mirrors.

An exporter is ``export(name, mission, params, origin) -> urwpg_jax.csharp.export.CSharpExport``: ``name`` the
strategy, ``mission`` the mission object it plays, ``params`` the policy's parameter pytree (None: its defaults), ``origin``
the file they came from (or None). Its C# text lives beside it as ``<name>.cs.in`` with ``@NAME@``
placeholders that the exporter fills with constants (:func:`fill`). :func:`csharp_source` is what the
strategy providers call (``strategies._provider``, ``search.provider``); ``urwpg export`` and
:func:`urwpg_jax.csharp.export.export_strategy` put the header on.

The C# side must decide as the JAX policy does, so an exporter mirrors its policy operation by operation
(float32 where the policy is float32, float64 where it is float64, transcendental functions through
:mod:`urwpg_jax.portable_math`), and ``tests/test_export.py`` plays every exporter's file against its policy
with ``urwpg compat`` over whole matches, noise off and on.
"""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent

# the official samples that are the bare template (strategies._empty_template), exported by ``demos``
TEMPLATE_DEMOS = ("demo_ball_moving", "demo_ball_race", "demo_channel_push", "demo_rainbow_ball_race",
                  "demo_relay", "demo_snooker", "demo_survival", "demo_synchronised_swimming")

# strategy name -> module of this package holding its ``export`` (imported when needed)
_EXPORTERS: dict[str, str] = {
    "striker": "striker",
    "demo_1v1": "demos",
    "demo_3v3": "demos",
    "demo_5v5": "demos",
    **{name: "demos" for name in TEMPLATE_DEMOS},
    "mlp": "learned",
    "mlp-pose": "learned",
    "obstacle_racer": "pushers",
    "relay_runner": "pushers",
    "pocketer": "pushers",
    "dribbler": "pushers",
    "hole_pusher": "pushers",
    "channel_pusher": "pushers",
    "synchro_formation": "pushers",
    "pocket_pusher": "pushers",
    "rescuer": "pushers",
    "survival_hunter": "survival_hunter",
}


def exportable(mission: str | None = None) -> tuple[str, ...]:
    """The built-in strategies with a C# export (those that play ``mission`` when given), sorted."""
    import strategies

    names = set(_EXPORTERS) & set(strategies.names(mission) if mission else strategies.names())
    learned = {"mlp", "mlp-pose"}  # every mission with the generic features (export.learned.check_mission)
    return tuple(sorted(names | learned))


def template(name: str) -> str:
    """The text of ``strategies/export/<name>``."""
    return (HERE / name).read_text(encoding="utf-8")


def fill(text: str, **values: str) -> str:
    """Replace every ``@KEY@`` of ``text`` by ``values[KEY]``; a placeholder left unfilled is an error."""
    for k, v in values.items():
        text = text.replace(f"@{k}@", v)
    left = re.findall(r"@[A-Z_]+@", text)
    if left:
        raise AssertionError(f"unfilled placeholders {sorted(set(left))}")
    return text


def precheck(name: str, mission: Any) -> None:
    """Refuse early (before a policy file is loaded) what exporter ``name`` cannot export for ``mission``.

    Raises: ValueError naming why."""
    if name in _EXPORTERS:
        mod = importlib.import_module(f"{__name__}.{_EXPORTERS[name]}")
        check = getattr(mod, "check_mission", None)
        if check is not None:
            check(mission)


def csharp_source(name: str, mission: Any, params: Any = None, origin: str | None = None) -> Any:
    """The :class:`~urwpg_jax.csharp.export.CSharpExport` of built-in strategy ``name`` for ``mission``.

    Raises: ValueError when ``name`` has no C# export, or does not play ``mission``.
    """
    import strategies

    if name not in _EXPORTERS:
        raise ValueError(f"strategy {name!r} has no C# export yet; exportable for {mission.name}: "
                         f"{', '.join(exportable(mission.name)) or 'none'}")
    if name in strategies.names() and mission.name not in strategies.entry(name).missions:
        raise ValueError(f"strategy {name!r} does not play {mission.name}; it plays "
                         f"{', '.join(strategies.entry(name).missions)}")
    mod = importlib.import_module(f"{__name__}.{_EXPORTERS[name]}")
    fn: Callable[..., Any] = mod.export
    return fn(name, mission, params, origin)


__all__ = ["TEMPLATE_DEMOS", "csharp_source", "exportable", "fill", "precheck", "template"]
