"""Export a strategy spec as one self-contained C# ``Strategy.cs`` for the original platform (``urwpg export``).

The simulator knows no strategy: the installed strategy providers (:mod:`urwpg_jax.plugins`) do. Each may
offer ``export_csharp(spec, mission) -> CSharpExport | None``; the first (in priority order) that returns one
wins. A provider returns the C# file without its header; :func:`export_strategy` puts the header on (what it
was exported from: the spec, the strategy, the parameters and the file they came from with its SHA-256, the
mission, the urwpg-jax version, and how to check it), so every exported file says the same things the same
way. Nothing in the text depends on the time, the machine or the path of the working directory: the same spec
and mission give the same bytes.

The C# code itself belongs to the strategies (``strategies/export/``); this module holds what every exporter
needs: :class:`CSharpExport`, float32/float64 literals that parse back to the same bits
(:func:`float_literal`, :func:`double_literal`, :func:`float_array`), and the header.

What the file may use: the C# 3 / .NET 3.5 language level of the original's tool chain (no optional
arguments, no ``dynamic``, no string interpolation), and only the assemblies a strategy of the original
references: ``URWPGSim2D.Common``, ``URWPGSim2D.StrategyLoader``, ``URWPGSim2D.StrategyHelper``,
``Microsoft.Xna.Framework`` (and ``System``/``System.Core``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from typing import Any

import numpy as np

ASSEMBLIES = ("URWPGSim2D.Common", "URWPGSim2D.StrategyLoader", "URWPGSim2D.StrategyHelper",
              "Microsoft.Xna.Framework")


@dataclasses.dataclass(frozen=True)
class CSharpExport:
    """What a provider's ``export_csharp`` returns.

    Attributes:
      source: the C# file below the header (``using`` lines, ``namespace URWPGSim2D.Strategy``, the class
        ``Strategy : MarshalByRefObject, IStrategy``).
      strategy: the registered strategy it implements (e.g. ``striker``, ``mlp-pose``, ``demo_3v3``).
      params: a one-line-per-item description of the parameters it was exported with, in order (e.g. the
        gains, or the network's architecture), or () for a strategy without parameters.
      origin: the file the parameters came from (a tuned gains ``.json``, a policy ``.npz``), or None.
      notes: extra header lines (what the export guarantees, what it does not).
    """

    source: str
    strategy: str
    params: tuple[str, ...] = ()
    origin: str | None = None
    notes: tuple[str, ...] = ()


def float_literal(x: float) -> str:
    """A C# ``float`` literal (``1.5f``, ``-0.6666667f``, ``float.PositiveInfinity``) denoting exactly the
    float32 value of ``x``: the shortest decimal that reads back as those bits, whether a compiler parses it
    straight to float or through double.

    Raises: ValueError for NaN (an exported policy has no NaN constant).
    """
    v = np.float32(x)
    if np.isnan(v):
        raise ValueError("float_literal: NaN has no place in an exported strategy")
    if np.isinf(v):
        return "float.PositiveInfinity" if v > 0 else "float.NegativeInfinity"
    for digits in (None, 9):
        s = (np.format_float_positional(v, unique=True, trim="-") if digits is None
             else np.format_float_scientific(v, precision=digits - 1, unique=False))
        if "e" not in s and len(s.lstrip("-").replace(".", "").lstrip("0")) > 12:  # tiny or huge: scientific
            s = np.format_float_scientific(v, unique=True, trim="-")
        if np.float32(s) == v and np.float32(float(s)) == v and math.copysign(1.0, float(s)) == math.copysign(1.0, float(v)):
            return f"{s}f"
    raise AssertionError(f"no exact float literal for {x!r}")  # pragma: no cover - %.9g always round-trips


def double_literal(x: float) -> str:
    """A C# ``double`` literal denoting exactly ``x`` (Python's shortest repr, which round-trips)."""
    v = float(x)
    if math.isnan(v):
        raise ValueError("double_literal: NaN has no place in an exported strategy")
    if math.isinf(v):
        return "double.PositiveInfinity" if v > 0 else "double.NegativeInfinity"
    s = repr(v)
    return s if ("." in s or "e" in s) else f"{s}.0"


def float_array(values: Any, per_line: int = 8, indent: str = "") -> str:
    """The body of a C# float array initialiser, ``per_line`` literals a line (no braces)."""
    lits = [float_literal(v) for v in np.asarray(values, np.float32).ravel()]
    lines = [", ".join(lits[i:i + per_line]) for i in range(0, len(lits), per_line)]
    return (",\n" + indent).join(lines)


def sha256_of(path: str) -> str:
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _comment(lines: list[str]) -> str:
    return "".join(f"// {line}".rstrip() + "\n" for line in lines)


def header(spec: str, mission: Any, exp: CSharpExport) -> str:
    """The comment block every exported file starts with."""
    from .. import __version__

    lines = [
        f"Strategy.cs exported by urwpg-jax {__version__} (urwpg export) for URWPGSim2D: the C# twin of a "
        "urwpg-jax policy.",
        f"  spec:     {spec}",
        f"  strategy: {exp.strategy}",
        f"  mission:  {mission.name} ({mission.fish_per_team} fish per team)",
    ]
    if exp.origin is not None:
        digest = sha256_of(exp.origin) if os.path.isfile(exp.origin) else "(file not found)"
        lines.append(f"  from:     {exp.origin} (sha256 {digest})")
    if exp.params:
        lines.append("  parameters (the constants below):")
        lines += [f"    {p}" for p in exp.params]
    else:
        lines.append("  parameters: none")
    lines += [
        "It decides as its JAX policy does, cycle for cycle, with and without noise; check it with",
        f"  urwpg compat Strategy.cs --policy {spec} --mission {mission.name} --seeds 0 1 --cycles 600",
        "Plain C# 3 / .NET 3.5; references only " + ", ".join(ASSEMBLIES) + ".",
        "Load it in the original as any strategy (compile it into a class library, or use urwpg play).",
    ]
    lines += list(exp.notes)
    return _comment(lines)


def find_export(spec: str, mission: Any) -> CSharpExport:
    """The providers' export of ``spec`` for ``mission``.

    Raises: ValueError naming the spec and the mission when no provider can export it.
    """
    from ..plugins import providers

    for p in providers():
        fn = getattr(p, "export_csharp", None)
        if fn is None:
            continue
        got = fn(spec, mission)
        if got is not None:
            return got
    exportable = sorted({n for p in providers() for n in (getattr(p, "exportable", lambda m: [])(mission))})
    raise ValueError(f"cannot export strategy spec {spec!r} for mission {mission.name}: no installed strategy "
                     f"provider knows it; exportable there: {', '.join(exportable) or 'none'} (a built-in name, "
                     "a tuned gains file STRATEGY@FILE.json or a learned policy FILE.npz)")


def export_strategy(spec: str, mission: Any = "match3v3") -> str:
    """The full text of ``Strategy.cs`` for strategy spec ``spec`` playing ``mission`` (a name or object).

    Raises: ValueError (unknown spec, a strategy without a C# export, a spec that does not play the mission,
    a mismatched file); FileNotFoundError (a missing file).
    """
    from ..reference.match import resolve_mission

    if not isinstance(spec, str) or not spec.strip():
        raise ValueError("export: the strategy spec is empty; give a built-in name (striker), a tuned gains file "
                         "(striker@runs/t1/mean.json) or a learned policy (runs/r1/best.npz)")
    from . import is_csharp_spec

    if is_csharp_spec(spec):
        raise ValueError(f"export: {spec} is already a C# strategy; export takes a JAX strategy spec")
    sim = resolve_mission(mission)
    exp = find_export(spec.strip(), sim)
    text = header(spec.strip(), sim, exp) + exp.source
    return text if text.endswith("\n") else text + "\n"


def write_strategy(spec: str, mission: Any, path: str | os.PathLike[str]) -> str:
    """Write :func:`export_strategy`'s text to ``path`` (UTF-8, LF line ends; the folder is created); returns
    the path."""
    text = export_strategy(spec, mission)
    out = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(text)
    return out
