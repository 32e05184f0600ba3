"""One generation's matches for ``urwpg train``, in one place: an evaluator call over (candidates, keys).

A :class:`GenerationPlan` says what a generation plays: the opponents (fixed strategies and snapshots of
the learner from its league), the training keys per opponent and seed (the same for every candidate:
common random numbers) and the held-out keys on which the current centre of the search is measured
against the fixed opponents. ``evaluator(thetas, centre, plan) -> GenerationOutcome`` plays all of it; every
match depends only on its candidate row, its opponent and its key, so a backend may split the candidate
rows (or the keys) across workers and concatenate the outcomes (:class:`LocalEvaluator` runs it here).

Both sides: every (candidate, opponent, seed) is played twice, the candidate in slot 0 (starting on the left
half) and in slot 1, on the same key. In a one-team mission there is no opponent and one side: every
candidate plays alone on each key, and ``own`` holds the mission's measure.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np

from .evaluate import _stack, _take, rollout_scores


@dataclasses.dataclass(frozen=True)
class Opponent:
    """An opponent of one generation.

    Attributes:
      label: display name. policy: its batch policy (the learner's own for league snapshots). params: its
      unbatched parameter pytree. weight: its share of the fitness. fixed_index: its index among the
      run's fixed opponents (held-out curves are per fixed opponent), -1 for a league snapshot.
    """

    label: str
    policy: Any
    params: Any
    weight: float = 1.0
    fixed_index: int = -1


@dataclasses.dataclass(frozen=True)
class GenerationPlan:
    """What one generation plays.

    Attributes:
      opponents: (O,) the training opponents of the candidates (empty in a one-team mission).
      train_keys: (max(O, 1), S, 2) uint32 raw PRNG keys; every candidate plays opponent o on keys[o].
      eval_opponents: (K,) the opponents the centre is measured against on held-out keys (in a one-team
        mission one entry, the solo measure, whose policy is None); empty: no held-out matches.
      eval_keys: (K, E, 2) uint32 raw keys.
    """

    opponents: tuple[Opponent, ...]
    train_keys: np.ndarray
    eval_opponents: tuple[Opponent, ...] = ()
    eval_keys: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 0, 2), np.uint32))


@dataclasses.dataclass(frozen=True)
class GenerationOutcome:
    """Per-match results of a generation from the learner's side (Z = 2 sides, 1 in a one-team mission).

    Attributes:
      own, opp: (P, O', S, Z) float64 the learner's and the opponent's goals (one team: the measure and 0).
      progress: (P, O', S, Z) float64 the learner's mean ``Mission.progress`` in the match.
      eval_own, eval_opp, eval_progress: (len(eval_opponents), E, Z) the same for the centre on held-out keys.
      matches: matches played. cycles: cycles per match.
    """

    own: np.ndarray
    opp: np.ndarray
    progress: np.ndarray
    eval_own: np.ndarray
    eval_opp: np.ndarray
    eval_progress: np.ndarray
    matches: int
    cycles: int


class Evaluator(Protocol):
    """Plays a generation: (P, D) float32 candidates, (D,) the centre, the plan -> the outcome."""

    def __call__(self, thetas: np.ndarray, centre: np.ndarray, plan: GenerationPlan) -> GenerationOutcome: ...


class LocalEvaluator:
    """Plays a generation on this machine: one batched rollout per (opponent policy, side), the candidates'
    parameters batched per match, the held-out matches of the centre in the same rollouts.

    Args:
      mission: the mission. spec: the learner (:class:`strategies.learned.LearnedSpec`). num_cycles: cycles
      per match. chunk: matches per rollout call at most (None: each call whole; a split call is padded to a
      multiple of ``chunk`` so one compiled program serves every part). progress: called with the number of
      matches after each call. backend: where the rollout calls run (:mod:`search.backend`; None: in this
      process; a Ray backend plays a call's chunks on its workers in parallel, with the same results).
    """

    def __init__(
        self,
        mission: Any,
        spec: Any,
        num_cycles: int,
        chunk: int | None = None,
        progress: Callable[[int], None] | None = None,
        backend: Any = None,
    ) -> None:
        if num_cycles < 1:
            raise ValueError(
                f"train: match length must be at least 1 cycle (got {num_cycles}); raise --seconds"
            )
        self.mission, self.spec, self.num_cycles = mission, spec, int(num_cycles)
        self.chunk, self.progress, self.backend = (int(chunk) if chunk else None), progress, backend

    def __call__(self, thetas: np.ndarray, centre: np.ndarray, plan: GenerationPlan) -> GenerationOutcome:
        thetas = np.asarray(thetas, np.float32)
        p = thetas.shape[0]
        rows_all = np.concatenate([thetas, np.asarray(centre, np.float32)[None]])  # row p = the centre
        s = plan.train_keys.shape[1]
        ne = len(plan.eval_opponents)
        e = plan.eval_keys.shape[1] if ne else 0
        solo = self.mission.num_teams == 1
        z = 1 if solo else 2
        own = np.zeros((p, max(len(plan.opponents), 1), s, z))
        opp, prog = np.zeros_like(own), np.zeros_like(own)
        eown, eopp, eprog = np.zeros((ne, e, z)), np.zeros((ne, e, z)), np.zeros((ne, e, z))
        matches = 0
        if solo:
            ci, si = (a.ravel() for a in np.meshgrid(np.arange(p), np.arange(s), indexing="ij"))
            ei = np.arange(e)
            rows = np.concatenate([ci, np.full(e, p)])
            keys = np.concatenate(
                [plan.train_keys[0][si], plan.eval_keys[0][ei] if e else plan.train_keys[0][:0]]
            )
            if rows.size:
                res = self._play((self.spec.policy,), (self.spec.params(rows_all[rows]),), keys)
                matches += rows.size
                own[ci, 0, si, 0], prog[ci, 0, si, 0] = res[: ci.size, 0], res[: ci.size, 1]
                if e:
                    eown[0, ei, 0], eprog[0, ei, 0] = res[ci.size :, 0], res[ci.size :, 1]
            return GenerationOutcome(
                own=own,
                opp=opp,
                progress=prog,
                eval_own=eown,
                eval_opp=eopp,
                eval_progress=eprog,
                matches=matches,
                cycles=self.num_cycles,
            )
        members = [("t", k, o) for k, o in enumerate(plan.opponents)]
        members += [("e", k, o) for k, o in enumerate(plan.eval_opponents)] if e else []
        for group in _groups([m[2] for m in members]):
            # The group's matches: candidates x its training opponents x seeds, then the centre x its held-out
            # opponents x held-out seeds; ``member`` indexes the group's stacked opponent params.
            rows, member, keys, dest = [], [], [], []
            for gi, mi in enumerate(group):
                kind, k, _ = members[mi]
                if kind == "t" and p and s:
                    ci, si = (a.ravel() for a in np.meshgrid(np.arange(p), np.arange(s), indexing="ij"))
                    rows.append(ci)
                    keys.append(plan.train_keys[k][si])
                    dest.append(("t", ci, k, si))
                elif kind == "e":
                    ei = np.arange(e)
                    rows.append(np.full(e, p))
                    keys.append(plan.eval_keys[k][ei])
                    dest.append(("e", None, k, ei))
                else:
                    continue
                member.append(np.full(rows[-1].size, gi))
            if not rows:
                continue
            r, mem, kk = np.concatenate(rows), np.concatenate(member), np.concatenate(keys)
            learner = self.spec.params(rows_all[r])
            other = _take(_stack([members[mi][2].params for mi in group]), mem)
            pol_opp = members[group[0]][2].policy
            for side in (0, 1):
                if side == 0:
                    res = self._play((self.spec.policy, pol_opp), (learner, other), kk)
                    g_own, g_opp, g_prog = res[:, 0], res[:, 1], res[:, 2]
                else:
                    res = self._play((pol_opp, self.spec.policy), (other, learner), kk)
                    g_own, g_opp, g_prog = res[:, 1], res[:, 0], res[:, 3]
                matches += r.size
                start = 0
                for kind, ci, k, si in dest:
                    n = si.size
                    sl = slice(start, start + n)
                    if kind == "t":
                        own[ci, k, si, side], opp[ci, k, si, side], prog[ci, k, si, side] = (
                            g_own[sl],
                            g_opp[sl],
                            g_prog[sl],
                        )
                    else:
                        eown[k, si, side], eopp[k, si, side], eprog[k, si, side] = (
                            g_own[sl],
                            g_opp[sl],
                            g_prog[sl],
                        )
                    start += n
        return GenerationOutcome(
            own=own,
            opp=opp,
            progress=prog,
            eval_own=eown,
            eval_opp=eopp,
            eval_progress=eprog,
            matches=matches,
            cycles=self.num_cycles,
        )

    def _play(self, policies: tuple[Any, ...], params: tuple[Any, ...], keys: np.ndarray) -> np.ndarray:
        """(B, 2 S) float64: each slot's result, then each slot's mean progress (S = the mission's teams)."""
        n = keys.shape[0]
        chunk = n if not self.chunk or self.chunk >= n else self.chunk
        pad = (-n) % chunk
        if pad:  # repeat the last match; its result is dropped
            idx = np.concatenate([np.arange(n), np.full(pad, n - 1)])
            params = tuple(_take(x, idx) for x in params)
            keys = keys[idx]
        calls = []
        for start in range(0, n + pad, chunk):
            sl = np.arange(start, start + chunk)
            part = tuple(_take(x, sl) for x in params) if chunk < n + pad else params
            calls.append((policies, part, keys[sl], min(chunk, n - start)))
        if self.backend is not None:
            out = self.backend.run_rollouts(self.mission, calls, self.num_cycles, ball_advance=True,
                                            progress=self.progress)
        else:
            out = []
            for pols, part, kk, size in calls:
                out.append(rollout_scores(self.mission, pols, part, kk, self.num_cycles, ball_advance=True))
                if self.progress is not None:
                    self.progress(size)
        return np.concatenate(out)[:n].astype(np.float64)


def _groups(opponents: Sequence[Opponent]) -> list[list[int]]:
    """Opponent indices grouped by policy (identity), in order of first appearance: one rollout per group."""
    groups: list[list[int]] = []
    for i, o in enumerate(opponents):
        for g in groups:
            if opponents[g[0]].policy is o.policy and _same_tree(opponents[g[0]].params, o.params):
                g.append(i)
                break
        else:
            groups.append([i])
    return groups


def _same_tree(a: Any, b: Any) -> bool:
    import jax

    la, ta = jax.tree_util.tree_flatten(a)
    lb, tb = jax.tree_util.tree_flatten(b)
    return ta == tb and all(np.shape(x) == np.shape(y) for x, y in zip(la, lb, strict=True))
