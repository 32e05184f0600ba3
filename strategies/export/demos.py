"""The C# exports of the official demos: the water-polo demos are the C# files of ``strategies/csharp/``
(written for urwpg-jax from the behaviour of their Python twins); the other missions' samples are the bare
template (:mod:`strategies._empty_template`), ``empty_template.cs.in`` with the sample's team name."""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from urwpg_jax.csharp.export import CSharpExport

from . import TEMPLATE_DEMOS, fill, template

CSHARP = Path(__file__).resolve().parent.parent / "csharp"
WATER_POLO_DEMOS = ("demo_1v1", "demo_3v3", "demo_5v5")


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    if params is not None and origin is not None:
        raise ValueError(f"strategy {name!r} has no parameters, so {origin} cannot be exported with it")
    if name in WATER_POLO_DEMOS:
        return CSharpExport(source=(CSHARP / f"{name}.cs").read_text(encoding="utf-8"), strategy=name)
    if name not in TEMPLATE_DEMOS:
        raise ValueError(f"no demo export for {name!r}")
    team = importlib.import_module(f"strategies.{name}").TEAM_NAME
    source = fill(template("empty_template.cs.in"), TEAM=team, MISSION=f"{mission.menu_name} ({mission.name})")
    return CSharpExport(source=source, strategy=name)
