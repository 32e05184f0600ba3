"""Turn a strategy spec on the command line into a policy and its parameters.

Specs:
  ``demo``                      a registered strategy with its default parameters (``strategies.names()``);
  ``runs/x/mean.json``          tuned gains written by ``urwpg tune`` (the file names its base strategy);
  ``striker@runs/x/best.json``  the same with the base strategy given explicitly;
  aliases: ``demo`` is the mission's official sample strategy (``demo_3v3`` for match3v3), ``parametric`` its
  tunable baseline (``striker`` in water polo);
  ``runs/r1/policy.npz``         a learned policy written by ``urwpg train`` (``strategies.learned``);
  ``mlp@runs/r1/best.npz``      the same with its family given explicitly (checked against the file);
  ``mlp``, ``mlp-pose``         an untrained network of that family (seed-0 initial weights, the default
                                architecture; a baseline and the start of training);
  ``tuned=runs/x/mean.json``    any of the above with a display label (for tournament tables);
  ``mine.cs``, ``team_project/`` a C# strategy (a ``.cs`` file or a folder of them), and a ``.py`` file
                                holding only an IStrategy class ``Strategy``: tournament entrants that play
                                one match at a time in the reference Match (``allow_istrategy=True``;
                                batched search needs a JAX policy).
"""

from __future__ import annotations

import dataclasses
import os
import re
from typing import Any

from .gains import GainSpace, read_tuned

_LABEL_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_.\-]*)=(.+)$")


@dataclasses.dataclass(frozen=True)
class Contestant:
    """A strategy ready to play: its batch policy and one (unbatched) parameter pytree.

    Attributes:
      label: display name (unique within a tournament).
      base: registered strategy name whose policy this is.
      policy: the :class:`urwpg_jax.policy.Policy`.
      params: parameter pytree (arrays, no batch axis).
      spec: the spec it was loaded from.
      istrategy: for an entrant without a batch policy (``policy`` None): the strategy (a C# strategy or an
        IStrategy-only ``.py`` file) that :class:`urwpg_jax.reference.Match` loads for each of its matches.
    """

    label: str
    base: str
    policy: Any
    params: Any
    spec: str
    istrategy: str | None = None


def _strategies_module() -> Any:
    try:
        import strategies
    except ImportError as exc:  # pragma: no cover - the package ships with the project
        raise ValueError(
            "the 'strategies' package is not importable; install the project (pip install -e .)"
        ) from exc
    return strategies


def strategy_names() -> list[str]:
    """Names of the registered strategies."""
    return list(_strategies_module().names())


# Generic names the issue and the CLI use, mapped onto the registered strategies.
PARAMETRIC = "striker"
ALIASES: tuple[str, ...] = ("demo", "parametric")  # resolved by resolve_name


def resolve_name(name: str, fish_per_team: int | None = None, mission: Any = None) -> str:
    """Registered name for ``name``: ``demo`` -> the mission's official sample strategy, ``parametric`` -> its
    parametric baseline (without a mission: ``demo_<F>v<F>`` and ``striker``, the water-polo ones).

    Raises:
      ValueError: unknown name (the message lists the known ones and the tuned-file syntax).
    """
    mod = _strategies_module()
    known = list(mod.names())
    if name in known:
        return name
    if mission is not None and name in ALIASES:
        got = mod.demo_for(mission.name) if name == "demo" else mod.parametric_for(mission.name)
        if got is None:
            raise ValueError(f"mission {mission.name} has no built-in {name!r} strategy; its strategies: "
                             f"{', '.join(mod.names(mission.name)) or 'none'}")
        return got
    if name == "demo" and fish_per_team is not None and f"demo_{fish_per_team}v{fish_per_team}" in known:
        return f"demo_{fish_per_team}v{fish_per_team}"
    if name == "parametric" and PARAMETRIC in known:
        return PARAMETRIC
    raise ValueError(
        f"unknown strategy '{name}'; known strategies: {', '.join(known) or '(none)'} (and the "
        f"aliases {', '.join(ALIASES)}); or give a tuned gains file (runs/NAME/mean.json or "
        "striker@runs/NAME/mean.json)"
    )


def get_policy(name: str, field: Any = None, fish_per_team: int | None = None, mission: Any = None) -> Any:
    """The registered :class:`Policy` called ``name`` (aliases resolved), closed over the mission (or only
    its pool ``field``)."""
    name = resolve_name(name, fish_per_team, mission)
    return _strategies_module().get(name, field=field, mission=mission)


def gain_bounds(name: str, policy: Any) -> tuple[Any, Any]:
    """(lower, upper) gain pytrees of strategy ``name``, from the strategies package.

    Looks, in order, for ``strategies.bounds(name)``, ``policy.bounds()`` and a ``bounds()`` function in the
    strategy's module ``strategies.<name>``.

    Raises:
      ValueError: the strategy declares no bounds (it cannot be tuned).
    """
    mod = _strategies_module()
    if hasattr(mod, "bounds"):
        try:
            return mod.bounds(name)
        except (KeyError, NotImplementedError):
            pass
    if callable(getattr(policy, "bounds", None)):
        return policy.bounds()
    try:
        import importlib

        sub = importlib.import_module(f"{mod.__name__}.{name}")
        if callable(getattr(sub, "bounds", None)):
            return sub.bounds()
    except ImportError:
        pass
    raise ValueError(
        f"strategy '{name}' declares no gain bounds, so it cannot be tuned; "
        "tune a strategy with bounds (e.g. parametric)"
    )


def gain_space(name: str, field: Any = None, mission: Any = None) -> GainSpace:
    """The :class:`GainSpace` of registered strategy ``name`` (defaults and bounds from the strategy)."""
    if name in learned_families():
        raise ValueError(f"'{name}' is a learned policy: train it with urwpg train (tune searches the gains "
                         "of a parametric strategy)")
    policy = get_policy(name, field, mission=mission)
    lower, upper = gain_bounds(resolve_name(name, mission=mission), policy)
    return GainSpace.from_pytrees(policy.default_params, lower, upper)


def load_strategy(spec: str, field: Any = None, fish_per_team: int | None = None, mission: Any = None, *,
                  allow_istrategy: bool = False) -> Contestant:
    """Resolve a strategy spec (see the module docstring) into a :class:`Contestant`.

    Args:
      spec: the spec. mission: the mission it plays (strategies close over its constants; resolves the
        ``demo`` and ``parametric`` aliases). Without a mission: field, the pool geometry
        (``mission.params.field``), and fish_per_team, the F that resolves ``demo`` to ``demo_<F>v<F>``.
      allow_istrategy: accept entrants without a batch policy (C# strategies, IStrategy-only ``.py`` files):
        a Contestant with ``policy=None`` and ``istrategy`` set (tournaments play them in the reference
        Match).

    Raises:
      ValueError: unknown strategy, a malformed or mismatched tuned file, an entrant without a batch policy
        when ``allow_istrategy`` is False. FileNotFoundError: missing file.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError("strategy spec: empty; give a strategy name (e.g. demo) or a tuned gains .json file")
    spec = spec.strip()
    label = None
    m = _LABEL_RE.match(spec)
    if m and not os.path.exists(spec):
        label, rest = m.group(1), m.group(2)
    else:
        rest = spec
    if mission is not None:
        field, fish_per_team = mission.params.field, mission.fish_per_team
    from urwpg_jax.csharp import is_csharp_spec

    if is_csharp_spec(rest):
        if not allow_istrategy:
            raise ValueError(f"strategy spec '{spec}': a C# strategy plays one match at a time (urwpg play, "
                             "compat, tournament); batched search (tune) needs a JAX policy")
        stem = os.path.basename(os.path.normpath(rest))
        return Contestant(label=label or (stem[:-3] if stem.lower().endswith(".cs") else stem), base=rest,
                          policy=None, params=None, spec=spec, istrategy=rest)
    if rest.endswith(".py"):
        try:
            policy = policy_from_file(rest, field)
        except NoBatchPolicyError as exc:
            if allow_istrategy and isinstance(getattr(exc.module, "Strategy", None), type):
                return Contestant(label=label or os.path.basename(rest)[:-3], base=rest, policy=None,
                                  params=None, spec=spec, istrategy=rest)
            raise
        return Contestant(label=label or os.path.basename(rest)[:-3], base=rest, policy=policy,
                          params=policy.default_params, spec=spec)
    base, path = None, None
    if "@" in rest:
        base, path = rest.split("@", 1)
    elif rest.endswith((".json", ".npz")) or os.path.sep in rest or os.path.isfile(rest):
        path = rest
    else:
        base = rest
    if (path is not None and path.endswith(".npz")) or (path is None and base in learned_families()):
        return _load_learned(spec, label, base, path, mission)
    if path is None:
        base = resolve_name(base, fish_per_team, mission)
        policy = get_policy(base, field, mission=mission)
        return Contestant(
            label=label or base, base=base, policy=policy, params=policy.default_params, spec=spec
        )
    if not os.path.isfile(path):
        raise FileNotFoundError(f"strategy spec '{spec}': tuned gains file {path} does not exist")
    doc = read_tuned(path)
    base = base or doc.get("strategy")
    if not base:
        raise ValueError(f"tuned gains file {path}: names no base strategy; use STRATEGY@{path}")
    base = resolve_name(base, fish_per_team, mission)
    policy = get_policy(base, field, mission=mission)
    params = load_params(base, doc["gains"], what=f"tuned gains file {path}", field=field, mission=mission)
    return Contestant(label=label or f"{base}@{path}", base=base, policy=policy, params=params, spec=spec)


def learned_families() -> tuple[str, ...]:
    """The learned policy families (``strategies.learned.FAMILIES``)."""
    from strategies.learned import FAMILIES

    return FAMILIES


def _load_learned(spec: str, label: str | None, family: str | None, path: str | None,
                  mission: Any) -> Contestant:
    """A learned policy: from a policy file, or an untrained network of ``family`` when ``path`` is None."""
    from strategies.learned import Architecture, learned, load_policy

    if mission is None:
        raise ValueError(f"strategy spec '{spec}': a learned policy needs its mission (its features come "
                         "from it)")
    if path is None:
        ls = learned(Architecture(family=family), mission)
        return Contestant(label=label or family, base=family, policy=ls.policy,
                          params=ls.policy.default_params, spec=spec)
    if family is not None and family not in learned_families():
        raise ValueError(f"strategy spec '{spec}': {family!r} is not a learned policy family "
                         f"({', '.join(learned_families())}); a .npz file is a learned policy")
    ls, flat, _ = load_policy(path, mission, family=family)
    return Contestant(label=label or f"{ls.arch.family}@{path}", base=ls.arch.family, policy=ls.policy,
                      params=ls.params(flat), spec=spec)


class NoBatchPolicyError(ValueError):
    """A strategy file defines no batch policy; ``module`` is the module it loaded."""

    def __init__(self, message: str, module: Any) -> None:
        super().__init__(message)
        self.module = module


def policy_from_file(path: str, field: Any = None) -> Any:
    """The batch policy a strategy file defines: a module-level ``policy`` (a :class:`urwpg_jax.policy.Policy`)
    or ``make_policy(field)``. Files holding only an IStrategy class ``Strategy`` run in the reference adapter.

    Raises:
      FileNotFoundError: no such file. ValueError: the file defines no batch policy (says what to add).
    """
    from urwpg_jax.policy import Policy
    from urwpg_jax.reference.loader import load_module

    mod = load_module(path, what="a batch policy")
    if callable(getattr(mod, "make_policy", None)):
        pol = mod.make_policy(field)
    else:
        pol = getattr(mod, "policy", None)
    if not isinstance(pol, Policy):
        raise NoBatchPolicyError(
            f"strategy file {path}: defines no batch policy. Batched matches (tune) need a JAX "
            "policy: add a module-level `policy = urwpg_jax.policy.Policy(...)` or `make_policy(field)`. "
            "A file holding only an IStrategy class Strategy runs one match at a time: urwpg play / compat, "
            "and urwpg tournament (through the reference Match).", mod
        )
    return pol


def load_params(base: str, gains: dict[str, float], what: str = "tuned gains", field: Any = None,
                mission: Any = None) -> Any:
    """Named gains -> a parameter pytree for strategy ``base`` (every gain must be named; bounds not enforced
    here, so hand-edited files can go outside the tuning box)."""
    policy = get_policy(base, field, mission=mission)
    try:
        space = gain_space(base, field, mission=mission)
    except ValueError:
        # A strategy without bounds can still load named params: build an unbounded view of its defaults.
        space = GainSpace.from_pytrees(policy.default_params, policy.default_params, policy.default_params)
    return space.to_params(space.from_dict(gains, what=what))
