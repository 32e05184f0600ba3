"""Loading strategies from a file, as the original loads a strategy DLL (spec 8).

The original copies the DLL and instantiates exactly the class ``URWPGSim2D.Strategy.Strategy``. Here a
strategy file is a Python file holding a class ``Strategy`` (implementing
:class:`~urwpg_jax.reference.model.IStrategy`),
constructed without arguments. Each load executes the file afresh, so two teams loading the same file get
separate module globals, as two AppDomains in the original. A C# strategy (a ``.cs`` file or a folder of
them) is compiled and run in its own Mono process per load (:mod:`urwpg_jax.csharp`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import itertools
import os
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from .model import IStrategy

_counter = itertools.count()


class StrategyLoadError(ValueError):
    """A strategy file or name that cannot be turned into an IStrategy object."""


def is_strategy_object(obj: Any) -> bool:
    """True if ``obj`` has callable ``GetTeamName`` and ``GetDecision`` (an IStrategy instance)."""
    return callable(getattr(obj, "GetDecision", None)) and callable(getattr(obj, "GetTeamName", None)) \
        and not isinstance(obj, type)


def load_module(path: str | os.PathLike[str], what: str = "a class Strategy") -> ModuleType:
    """Execute a ``.py`` file as a fresh module (its directory on ``sys.path`` meanwhile) and return it.

    Raises:
      FileNotFoundError: no such file. StrategyLoadError: not a .py file, or it fails to import.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"strategy file {str(p)!r} does not exist; give the path of a .py file "
                                f"holding {what}")
    if p.suffix != ".py":
        raise StrategyLoadError(f"strategy file {str(p)!r} is not a .py file; port the C# strategy to a "
                                f"Python file holding {what}")
    mod_name = f"urwpg_strategy_{p.stem}_{next(_counter)}"
    spec = importlib.util.spec_from_file_location(mod_name, p)
    if spec is None or spec.loader is None:  # pragma: no cover - spec_from_file_location accepts any .py
        raise StrategyLoadError(f"cannot load {str(p)!r} as a Python module")
    module = importlib.util.module_from_spec(spec)
    folder = str(p.resolve().parent)
    sys.path.insert(0, folder)
    sys.modules[mod_name] = module  # dataclasses and pickling look the module up by name
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        sys.modules.pop(mod_name, None)
        raise StrategyLoadError(f"strategy file {str(p)!r} failed to import: {type(exc).__name__}: {exc}") \
            from exc
    finally:
        with contextlib.suppress(ValueError):  # the file may have removed it itself
            sys.path.remove(folder)
    return module


def load_file(path: str | os.PathLike[str], class_name: str = "Strategy") -> IStrategy:
    """Execute a strategy file and return a new instance of its class ``Strategy``.

    Args:
      path: a ``.py`` file. Its directory is on ``sys.path`` while it is executed, so it may import modules
        beside it.
    Raises:
      FileNotFoundError: no such file. StrategyLoadError: not a .py file, it fails to import, it has no class
        ``Strategy``, or the class does not implement ``GetTeamName()`` and ``GetDecision(mission, teamId)``.
    """
    p = Path(path)
    module = load_module(p, f"a class {class_name}")
    cls = getattr(module, class_name, None)
    if cls is None or not isinstance(cls, type):
        names = sorted(n for n, v in vars(module).items() if isinstance(v, type) and not n.startswith("_"))
        raise StrategyLoadError(
            f"strategy file {str(p)!r} has no class {class_name} (found: {names or 'none'}); the original "
            f"loads exactly the class URWPGSim2D.Strategy.Strategy, so name the class {class_name}"
        )
    return instantiate(cls, where=f"{p.name}:{class_name}")


def instantiate(cls: type, where: str = "") -> IStrategy:
    """Construct a strategy class without arguments and check it implements IStrategy."""
    where = where or cls.__name__
    try:
        obj = cls()
    except Exception as exc:
        raise StrategyLoadError(f"{where}(): the constructor raised {type(exc).__name__}: {exc}; a strategy "
                                "class must be constructible without arguments") from exc
    if not is_strategy_object(obj):
        raise StrategyLoadError(f"{where} does not implement IStrategy: it needs the methods GetTeamName() "
                                "and GetDecision(mission, teamId)")
    return obj


def builtin_names() -> list[str]:
    """Names of the strategies the installed providers know (:mod:`urwpg_jax.plugins`; empty if none)."""
    from ..plugins import provided_names  # noqa: PLC0415

    return provided_names()


def _provided(spec: str) -> IStrategy | None:
    """The first provider's IStrategy for ``spec`` (:mod:`urwpg_jax.plugins`), or None."""
    from ..plugins import providers  # noqa: PLC0415

    for p in providers():
        obj = p.istrategy(spec)
        if obj is not None:
            return obj
    return None


def load_strategy(spec: Any, *, cycle_timeout: float | None = None) -> IStrategy:
    """An IStrategy object from what a user gives: an IStrategy object (returned as is), a strategy class
    (instantiated), the path of a strategy file, a C# strategy (a ``.cs`` file or a folder of ``.cs`` files,
    run in its own Mono process: :class:`urwpg_jax.csharp.CSharpStrategy`), or the name of a built-in
    strategy.

    Args:
      cycle_timeout: for a C# strategy, seconds one GetDecision may take (None: its default, 10 s).
    Raises:
      FileNotFoundError, StrategyLoadError: with what was given and what to do. MonoNotFoundError: a C#
        strategy without Mono installed.
    """
    if is_strategy_object(spec):
        return spec
    if isinstance(spec, type):
        return instantiate(spec)
    if isinstance(spec, (str, os.PathLike)):
        s = os.fspath(spec)
        from ..csharp import is_csharp_spec  # noqa: PLC0415  (light: no Mono probe)

        if is_csharp_spec(s):
            from ..csharp.bridge import CSharpStrategy  # noqa: PLC0415

            return CSharpStrategy(s, cycle_timeout=cycle_timeout)
        if s.endswith(".py") or (not s.endswith((".json", ".npz")) and "@" not in s
                                 and (os.sep in s or Path(s).is_file())):
            return load_file(s)
        obj = _provided(s)
        if obj is not None:
            return obj
        names = builtin_names()
        raise StrategyLoadError(
            f"{s!r} is neither a strategy file (path/to/strategy.py holding a class Strategy, or a C# "
            f"strategy: a .cs file or a folder of them) nor a strategy the installed packages know (built-in "
            f"names: {', '.join(names) if names else 'none available'}; tuned gains: runs/NAME/mean.json or "
            "striker@runs/NAME/best.json; learned: runs/NAME/policy.npz)"
        )
    raise StrategyLoadError(f"cannot use a {type(spec).__name__} as a strategy; give an IStrategy object, a "
                            "strategy class, a .py or .cs path or a built-in name")


def team_name(strategy: IStrategy, default: str) -> tuple[str, str | None]:
    """``GetTeamName()``, or ``default`` and the error message if it raises or returns a non-string."""
    try:
        name = strategy.GetTeamName()
    except Exception as exc:
        return default, f"GetTeamName() raised {type(exc).__name__}: {exc}"
    if not isinstance(name, str):
        return default, f"GetTeamName() returned a {type(name).__name__}, not a string"
    return name, None
