"""``urwpg compat``: check that an IStrategy class and its JAX twin play the same match.

The IStrategy runs in the reference adapter (:class:`urwpg_jax.reference.Match`, one match, object model, as
the original server) and the JAX twin in the batch simulator (:func:`urwpg_jax.rollout.rollout`, with the
original's V0/T7 first cycle), on the same seeds, so both see the same pose and observation noise. Every
cycle, the decisions in force (``TargetTactic``) are compared first, then every field of the match state; the
first cycle and field that differ are reported (exit code 1), else "identical for N cycles" (exit code 0).

The twin: ``--policy module:attr`` or ``--policy path/to/file.py:attr``, where ``attr`` is a
:class:`~urwpg_jax.policy.Policy` or a function returning one, or ``--policy SPEC``, a strategy spec whose
policy and parameters are the twin (``striker``, ``striker@runs/t1/mean.json``, ``runs/r1/best.npz``: what
``urwpg export SPEC`` exported). Without ``--policy``: for a built-in strategy
name, the registry's policy (``strategies.get``); for a strategy file, the file's module-level ``POLICY``;
for a tuned gains file or a learned policy file (``runs/t1/mean.json``, ``runs/r1/policy.npz``,
``BASE@FILE``), the policy with the file's parameters, as the installed strategy providers load it.
A C# strategy (a ``.cs`` file or a folder of them, run in Mono as in ``urwpg play``) needs ``--policy``.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from ._options import add_cycle_timeout, add_mission, add_no_noise, add_physics

NAME = "compat"
HELP = ("Run an IStrategy class in the reference adapter and its JAX twin in the batch simulator on the same "
        "seeds; report the first cycle and field where they differ.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("strategy", metavar="STRATEGY",
                   help="the IStrategy: a strategy file (path/to/strategy.py holding a class Strategy), a C# "
                        "strategy (a .cs file or a folder of .cs files) or a built-in strategy name")
    p.add_argument("--policy", default=None, metavar="MODULE:ATTR",
                   help="its JAX twin: module:attr or file.py:attr (a Policy or a function returning one), or a "
                        "strategy spec (striker, striker@runs/t1/mean.json, runs/r1/best.npz; e.g. the spec a "
                        "Strategy.cs was exported from); default: the built-in's policy, or POLICY in the file")
    p.add_argument("--opponent", default=None, metavar="STRATEGY",
                   help="the other team (file or built-in name, in both forms); default: STRATEGY itself")
    p.add_argument("--opponent-policy", default=None, metavar="MODULE:ATTR", help="the opponent's JAX twin")
    add_mission(p)
    p.add_argument("--seeds", type=int, nargs="+", default=[0], help="match seeds")
    p.add_argument("--cycles", type=int, default=200, help="cycles N to compare per seed")
    add_no_noise(p)
    add_physics(p)
    p.add_argument("--atol", type=float, default=1e-4,
                   help="absolute tolerance on float fields (integers, flags and decisions compare exactly)")
    add_cycle_timeout(p)


@dataclasses.dataclass(frozen=True)
class Difference:
    """Where the adapter and the twin first disagree.

    Attributes:
      seed, cycle: the match and the cycle (row ``cycle`` = the state after that cycle).
      field: the state field (e.g. ``fish.pos``) or ``decisions``. index: the element, in words.
      reference, twin: the two values. note: extra explanation.
    """

    seed: int
    cycle: int
    field: str
    index: str
    reference: Any
    twin: Any
    note: str = ""

    def __str__(self) -> str:
        s = (f"seed {self.seed}: first difference at cycle {self.cycle} in {self.field}{self.index}: "
             f"IStrategy adapter {self.reference} vs JAX twin {self.twin}")
        return s + (f" ({self.note})" if self.note else "")


@dataclasses.dataclass(frozen=True)
class CompatReport:
    """Outcome of :func:`check`: ``difference`` (None when identical), ``cycles`` compared per seed."""

    seeds: tuple[int, ...]
    cycles: tuple[int, ...]
    difference: Difference | None

    @property
    def identical(self) -> bool:
        return self.difference is None

    def __str__(self) -> str:
        if self.difference is not None:
            return str(self.difference)
        per = ", ".join(f"seed {s}: {c}" for s, c in zip(self.seeds, self.cycles, strict=True))
        n = set(self.cycles)
        head = f"identical for {self.cycles[0]} cycles" if len(n) == 1 else "identical"
        return f"{head} ({per} cycles; decisions and every state field)"


def _is_module_attr(spec: str) -> bool:
    """``module:attr`` or ``file.py:attr`` (else ``--policy`` is a strategy spec: a name or a file)."""
    mod_part, sep, attr = spec.rpartition(":")
    return bool(sep and mod_part and attr.isidentifier())


def _load_policy_spec(spec: str) -> Any:
    mod_part, sep, attr = spec.rpartition(":")
    if not sep or not mod_part or not attr:
        raise ValueError(f"--policy {spec!r}: expected module:attr, path/to/file.py:attr or a strategy spec")
    if mod_part.endswith(".py") or os.sep in mod_part:
        from ..reference.loader import load_module

        module = load_module(mod_part, f"a policy {attr}")
    else:
        try:
            module = importlib.import_module(mod_part)
        except ImportError as exc:
            raise ValueError(f"--policy {spec!r}: cannot import module {mod_part!r} ({exc})") from exc
    if not hasattr(module, attr):
        raise ValueError(f"--policy {spec!r}: module {mod_part!r} has no attribute {attr!r}")
    return _as_policy(getattr(module, attr), spec)


def _as_policy(obj: Any, where: str) -> Any:
    from ..policy import Policy

    if isinstance(obj, Policy):
        return obj
    if callable(obj):
        made = obj()
        if isinstance(made, Policy):
            return made
        raise ValueError(f"{where}: calling it gave a {type(made).__name__}, not a urwpg_jax.policy.Policy")
    raise ValueError(f"{where} is a {type(obj).__name__}; expected a urwpg_jax.policy.Policy or a function "
                     "returning one")


def resolve_twin(strategy: Any, policy: Any, field: Any, mission: Any = None) -> Any:
    """The JAX policy twin of ``strategy`` (see the module docstring for the rules); ``mission``: the mission
    object built-in policies close over (or only its pool ``field``)."""
    if policy is not None:
        if isinstance(policy, str) and not _is_module_attr(policy):  # a strategy spec: its policy, its params
            from ..csharp import is_csharp_spec

            if is_csharp_spec(policy):
                raise ValueError(f"--policy {policy}: a C# strategy holds no JAX policy; give module:attr or a "
                                 "strategy spec (striker, striker@runs/t1/mean.json, runs/r1/best.npz)")
            return _spec_policy(policy, field, mission)
        return _load_policy_spec(policy) if isinstance(policy, str) else _as_policy(policy, "policy")
    if isinstance(strategy, (str, os.PathLike)):
        s = os.fspath(strategy)
        from ..csharp import is_csharp_spec

        if is_csharp_spec(s):
            raise ValueError(f"{s} is a C# strategy, which holds no JAX twin; give its twin with --policy "
                             "module:attr (e.g. --policy strategies.demo_3v3:POLICY)")
        if s.endswith((".json", ".npz")) or "@" in s:  # a tuned or learned file: the policy with its params
            from ..reference.loader import load_strategy

            obj = load_strategy(s)
            if callable(getattr(obj, "bind", None)):
                pol, params = obj.bind(mission)
                return dataclasses.replace(pol, default_params=params)
        if s.endswith(".py") or os.sep in s:
            from ..reference.loader import load_module

            module = load_module(s)
            if hasattr(module, "POLICY"):
                return _as_policy(module.POLICY, f"{s}:POLICY")
            raise ValueError(f"{s} defines no POLICY (its JAX twin); give --policy module:attr")
        try:
            import strategies
        except ImportError as exc:  # pragma: no cover - the package ships with the project
            raise ValueError(f"{s!r}: the strategies package is not importable; give --policy") from exc
        try:
            return strategies.get(s, field=field, mission=mission)
        except KeyError as exc:
            raise ValueError(str(exc.args[0]) if exc.args else str(exc)) from exc
    raise ValueError("give the twin's policy (policy=...) for a strategy object")


def _spec_policy(spec: str, field: Any, mission: Any) -> Any:
    """The JAX policy (with its parameters as defaults) of a strategy spec, as the strategy providers load it
    for ``mission`` (a built-in name, an alias, a tuned gains or learned policy file)."""
    from ..reference.loader import StrategyLoadError, load_strategy

    try:
        import strategies

        if spec in strategies.names():
            return strategies.get(spec, field=field, mission=mission)
    except ImportError:  # pragma: no cover - the package ships with the project
        pass
    except KeyError as exc:
        raise ValueError(str(exc.args[0]) if exc.args else str(exc)) from exc
    try:
        obj = load_strategy(spec)
    except StrategyLoadError as exc:
        raise ValueError(f"--policy {spec!r}: expected module:attr, path/to/file.py:attr or a strategy spec "
                         f"({exc})") from exc
    if not callable(getattr(obj, "bind", None)):
        raise ValueError(f"--policy {spec}: that strategy has no JAX policy; give module:attr")
    pol, params = obj.bind(mission)
    return dataclasses.replace(pol, default_params=params)


def _describe(path: str, idx: tuple[int, ...], shape: tuple[int, ...], f: int) -> str:
    if not idx:
        return ""
    fish_leaf = path.startswith(("fish.", "rules.", "contacts."))
    if fish_leaf and shape and shape[0] % f == 0 and shape[0] // f in (1, 2):  # fish-indexed: slot * F + j
        rest = "".join(f", {k}" for k in idx[1:])
        return f"[slot {idx[0] // f}, fish {idx[0] % f}{rest}]"
    return "[" + ", ".join(str(k) for k in idx) + "]"


def _first_difference(seed: int, ref: Any, twin: Any, rows: int, f: int, atol: float) -> Difference | None:
    """Compare two (T+1)-row state trajectories row by row; decisions (target codes) first in each row."""
    import jax
    import numpy as np

    ref_leaves = jax.tree_util.tree_flatten_with_path(ref)[0]
    twin_leaves = jax.tree_util.tree_leaves(twin)
    named = []
    for (path, a), b in zip(ref_leaves, twin_leaves, strict=True):
        name = jax.tree_util.keystr(path).replace("'", "").replace("[", ".").replace("]", "")
        name = name.lstrip(".")
        named.append((name, np.asarray(a), np.asarray(b)))
    decisions = ("fish.target_vcode", "fish.target_tcode")
    order = sorted(range(len(named)), key=lambda k: named[k][0] not in decisions)
    for c in range(rows):
        for k in order:
            name, a, b = named[k]
            x, y = a[c], b[c]
            if a.dtype.kind == "f":
                bad = ~(np.isclose(x, y, rtol=0.0, atol=atol) | (np.isnan(x) & np.isnan(y)))
            else:
                bad = x != y
            if np.any(bad):
                idx = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if np.ndim(bad) else ()
                xv, yv = (x[idx], y[idx]) if idx else (x, y)
                if name in decisions:
                    where = _describe("fish.", idx, a.shape[1:], f)
                    code = "VCode" if name.endswith("vcode") else "TCode"
                    return Difference(seed, c, "decisions", f"{where} {code}", int(xv), int(yv),
                                      f"the decision in force in cycle {c}, issued after cycle {c - 1}")
                return Difference(seed, c, name, _describe(name, idx, a.shape[1:], f), xv.item(), yv.item(),
                                  "decisions agree up to here")
    return None


def check(strategy: Any, policy: Any = None, *, mission: Any = "match3v3", opponent: Any = None,
          opponent_policy: Any = None, seeds: Sequence[int] = (0,), cycles: int = 200, noise: bool = True,
          physics: str = "urwpg", atol: float = 1e-4, cycle_timeout: float | None = None) -> CompatReport:
    """Play ``strategy`` (IStrategy, in the adapter) and its twin ``policy`` (JAX, in a rollout), same seeds.

    Args:
      strategy: a strategy file, a built-in name, or a strategy class (then give ``policy``).
      policy: the twin (a Policy, a function returning one, or a ``module:attr`` spec); None: see the module
      doc. mission: a mission name or object. opponent / opponent_policy: the other team (default: the same
      pair; a one-team mission has none). seeds: match seeds. cycles: N cycles compared per seed. noise, physics:
      as ``Match``.
      atol: tolerance on float fields [their units]; integers, flags and decisions compare exactly.
      cycle_timeout: seconds a C# strategy's GetDecision may take (None: 10 s).
    Returns: a :class:`CompatReport` (``.identical``, ``.difference``).
    """
    import jax
    import jax.numpy as jnp

    from ..reference.match import Match, StrategyError, resolve_mission
    from ..rollout import rollout

    if isinstance(cycles, bool) or not isinstance(cycles, int) or cycles < 1:
        raise ValueError(f"cycles={cycles!r} must be a positive int")
    if not seeds:
        raise ValueError("seeds: give at least one seed")
    sim = resolve_mission(mission, noise, physics)
    twin = resolve_twin(strategy, policy, sim.params.field, sim)
    if sim.num_teams == 1:
        if opponent is not None or opponent_policy is not None:
            raise ValueError(f"{sim.name} is a one-team mission: there is no opponent")
        strats, twins = [strategy], (twin,)
    else:
        opp, opp_twin = (strategy, twin) if opponent is None and opponent_policy is None else (
            opponent if opponent is not None else strategy,
            resolve_twin(opponent if opponent is not None else strategy, opponent_policy, sim.params.field, sim))
        strats, twins = [strategy, opp], (twin, opp_twin)
    keys = jnp.stack([jax.random.key(int(s)) for s in seeds])
    res = rollout(sim, twins, keys=keys, num_cycles=cycles, record=True, initial_decisions="rest")
    traj = jax.device_get(res.trajectory)
    played = []
    for b, seed in enumerate(seeds):
        # a file or name loads a new object per match (a C# strategy: a new process, closed after the match)
        match = Match(sim, strats, seed=int(seed), cycle_timeout=cycle_timeout)
        error: StrategyError | None = None
        try:
            match.run(cycles)
        except StrategyError as exc:
            error = exc
        finally:
            match.close()
        _, ref = match.record()
        twin_b = jax.tree_util.tree_map(lambda x, b=b: x[b], traj)
        rows = match.cycle + 1
        twin_rows = jax.tree_util.tree_map(lambda x, n=rows: x[:n], twin_b)
        diff = _first_difference(int(seed), ref.states, twin_rows, rows, sim.fish_per_team, atol)
        if diff is not None:
            return CompatReport(tuple(seeds), tuple(played) + (diff.cycle,), diff)
        if error is not None:
            f = error.fault
            return CompatReport(tuple(seeds), tuple(played) + (match.cycle,), Difference(
                int(seed), f.cycle, "GetDecision", f" of slot {f.slot}", "StrategyError", "-", f.message))
        played.append(match.cycle)
    return CompatReport(tuple(int(s) for s in seeds), tuple(played), None)


def run(args: argparse.Namespace) -> int:
    report = check(args.strategy, args.policy, mission=args.mission, opponent=args.opponent,
                   opponent_policy=args.opponent_policy, seeds=args.seeds, cycles=args.cycles,
                   noise=not args.no_noise, physics=args.physics, atol=args.atol,
                   cycle_timeout=getattr(args, "cycle_timeout", None))
    print(report)
    sys.stdout.flush()
    return 0 if report.identical else 1
