"""Teams' own C# strategies, unmodified: a C# facade of the original's strategy API, and a bridge to it.

A ``.cs`` file or a folder of ``.cs`` files (a team's strategy project) is accepted wherever a strategy is:
``reference.Match``, ``urwpg play``, ``urwpg compat``, ``urwpg tournament``. It is compiled with Mono's
``mcs`` against a facade of URWPGSim2D's strategy-facing assemblies (written for urwpg-jax; ``cs/``), and
runs in its own Mono process per team (:class:`CSharpStrategy`), which receives the same Mission view a
Python strategy gets, field for field, each cycle (:mod:`.protocol`). See ``docs/csharp.md``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

DEFAULT_CYCLE_TIMEOUT = 10.0  # [s] per GetDecision call (generous: the original's cycle is 100 ms)

__all__ = [
    "DEFAULT_CYCLE_TIMEOUT",
    "CSharpStrategy",
    "CSharpStrategyException",
    "MonoNotFoundError",
    "compile_strategy",
    "is_csharp_spec",
    "unavailable_reason",
]


def is_csharp_spec(spec: Any) -> bool:
    """True for a ``.cs`` path, or a folder that holds ``.cs`` files (a strategy project)."""
    if not isinstance(spec, (str, os.PathLike)):
        return False
    s = os.fspath(spec)
    if s.lower().endswith(".cs"):
        return True
    p = Path(s)
    if not p.is_dir():
        return False
    return any(f.suffix.lower() == ".cs" for f in p.rglob("*.cs"))


def __getattr__(name: str) -> Any:  # keep `import urwpg_jax.csharp` light (no Mono probe, no subprocess)
    if name in ("CSharpStrategy", "CSharpStrategyException"):
        from . import bridge

        return getattr(bridge, name)
    if name in ("MonoNotFoundError", "compile_strategy", "unavailable_reason"):
        from . import toolchain

        return getattr(toolchain, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
