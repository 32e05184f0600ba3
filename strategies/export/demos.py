"""The C# exports of the official water-polo demos: the C# files of ``strategies/csharp/`` (written for
urwpg-jax from the behaviour of their Python twins), which decide as the demos' JAX policies."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from urwpg_jax.csharp.export import CSharpExport

CSHARP = Path(__file__).resolve().parent.parent / "csharp"


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    if params is not None and origin is not None:
        raise ValueError(f"strategy {name!r} has no parameters, so {origin} cannot be exported with it")
    return CSharpExport(source=(CSHARP / f"{name}.cs").read_text(encoding="utf-8"), strategy=name)
