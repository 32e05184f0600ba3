"""Batched match evaluation for search and tournaments.

Every match of a generation (or of a whole tournament) runs in one batched rollout: different parameter
pytrees of the same policy are batched per match, and different policies meeting in one slot are combined
into a single :func:`multi_policy` that runs the policy each match asks for. Common random numbers: the keys
depend only on (seed, stream, opponent, seed index), never on the candidate or on the side it plays.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .gains import GainSpace
from .loading import Contestant

ProgressFn = Callable[[int], None]


# --------------------------------------------------------------------------------------------------- policies
@functools.lru_cache(maxsize=64)
def multi_policy(policies: tuple[Any, ...]) -> Any:
    """One :class:`Policy` that plays ``policies[idx]`` in each match, so mixed fields batch in one rollout.

    Params are ``(idx, (params_0, ..., params_{K-1}))`` with ``idx`` () int32; the policy state is the tuple
    of the members' states. Under ``vmap`` every member runs and the decisions are selected, so the cost
    is K times one member's (the physics step dominates for the small K of a tournament). Cached on the
    policies' identities so repeated calls reuse the rollout's compiled function.
    """
    import jax
    import jax.numpy as jnp

    from urwpg_jax.policy import Policy

    if len(policies) == 1:
        return policies[0]

    def decide(params: Any, obs: Any, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        idx, sub = params
        decisions, states = None, []
        for k, pol in enumerate(policies):
            d, s = pol.decide(sub[k], obs, key, state[k])
            decisions = d if decisions is None else jnp.where(idx == k, d, decisions)
            states.append(s)
        return decisions, tuple(states)

    def init_state(fish_per_team: int) -> Any:
        return tuple(p.init_state(fish_per_team) for p in policies)

    return Policy(
        name="|".join(p.name for p in policies),
        decide=decide,
        init_state=init_state,
        default_params=(jnp.int32(0), tuple(p.default_params for p in policies)),
        members=tuple(policies),
    )


def _stack(trees: Sequence[Any]) -> Any:
    import jax

    return jax.tree_util.tree_map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *trees)


def _take(tree: Any, idx: np.ndarray) -> Any:
    import jax

    return jax.tree_util.tree_map(lambda x: np.take(np.asarray(x), idx, axis=0), tree)


def slot_inputs(contestants: Sequence[Contestant], idx: np.ndarray) -> tuple[Any, Any]:
    """(policy, batched params) for one slot whose match m plays ``contestants[idx[m]]``.

    Args:
      contestants: the field. idx: (B,) int contestant index per match.
    Returns:
      the slot's policy (a member policy or a :func:`multi_policy`) and its params with a leading B axis.
    """
    idx = np.asarray(idx, np.int64)
    used = sorted(set(idx.tolist()))
    pols: list[Any] = []
    for i in used:  # distinct policies in order of first contestant index (deterministic)
        if not any(p is contestants[i].policy for p in pols):
            pols.append(contestants[i].policy)
    members: list[Any] = []
    which = np.zeros(len(contestants), np.int32)  # contestant -> its policy's index in pols
    local = np.zeros(len(contestants), np.int64)  # contestant -> its row in that policy's stack
    for k, pol in enumerate(pols):
        group = [i for i in range(len(contestants)) if contestants[i].policy is pol]
        members.append(_stack([contestants[i].params for i in group]))
        for row, i in enumerate(group):
            which[i], local[i] = k, row
    if len(pols) == 1:
        return pols[0], _take(members[0], local[idx])
    # Matches of another policy gather row 0 of this stack: filler the multi-policy computes and discards.
    sub = tuple(_take(members[k], np.where(which[idx] == k, local[idx], 0)) for k in range(len(pols)))
    return multi_policy(tuple(pols)), (which[idx].astype(np.int32), sub)


# --------------------------------------------------------------------------------------------------- rollouts
def match_keys(seed: int, stream: int, n: int) -> Any:
    """(n,) PRNG keys for match seeds 0..n-1 of ``stream`` (a generation, or a tournament) under ``seed``."""
    import jax

    return jax.random.split(jax.random.fold_in(jax.random.PRNGKey(seed), stream), n)


def rollout_scores(
    mission: Any,
    policies: tuple[Any, ...],
    params: tuple[Any, ...],
    keys: Any,
    num_cycles: int,
    ball_advance: bool = False,
) -> np.ndarray:
    """Run ``len(keys)`` matches with per-match params (one policy per slot) in one batched rollout.

    Returns:
      (B, S) results by slot: goals (int) in two-team missions, the mission's measure (float) in one-team
      missions; with ``ball_advance`` a (B, 2 S) float array: the results, then each slot's mean progress
      over the match (``Mission.progress``, in [-1, 1]; in water polo the ball's advance towards the goal the
      slot attacks, the sides swapping at the half-court exchange).
    """
    from urwpg_jax import rollout as ro

    res = ro.rollout(mission, tuple(policies), tuple(params), keys, num_cycles,
                     policy_params_batched=(True,) * len(policies), progress=ball_advance)
    if mission.num_teams == 1:
        out = np.asarray(res.measure, np.float64)
    else:
        out = np.asarray(res.scores).astype(np.int64)
    if not ball_advance:
        return out
    return np.concatenate([out.astype(np.float64), np.asarray(res.progress, np.float64)], axis=1)


def play_chunk(mission: Any, contestants: Sequence[Contestant], slots: Sequence[np.ndarray], keys: Any,
               num_cycles: int, ball_advance: bool = False) -> np.ndarray:
    """One batched rollout call, the unit of work a backend runs (:mod:`search.backend`): match m plays
    ``contestants[slots[s][m]]`` in strategy slot s.

    Args: slots: one (B,) int array per slot (two in two-team missions, one in one-team missions). keys: (B,).
    Returns: :func:`rollout_scores`' (B, S) results, (B, 2 S) with ``ball_advance``.
    """
    inputs = [slot_inputs(contestants, s) for s in slots]
    pols, params = tuple(p for p, _ in inputs), tuple(x for _, x in inputs)
    if ball_advance:
        return rollout_scores(mission, pols, params, keys, num_cycles, ball_advance=True)
    return rollout_scores(mission, pols, params, keys, num_cycles)


# A chunk: (slots, keys, size) = one (B,) contestant index array per slot, (B,) keys, and how many of the B
# matches count (the rest pad the last chunk to the common batch size).
Chunk = tuple[tuple[np.ndarray, ...], Any, int]


def run_chunks(mission: Any, contestants: Sequence[Contestant], chunks: Sequence[Chunk], num_cycles: int,
               ball_advance: bool = False, progress: ProgressFn | None = None, backend: Any = None
               ) -> list[np.ndarray]:
    """Play every chunk (:func:`play_chunk`) and return their results in order.

    ``backend`` None plays them here one after the other; a backend (:mod:`search.backend`, e.g. a Ray
    cluster) may play them anywhere and in any order but returns the same arrays in the same order.
    ``progress`` is called with each chunk's ``size`` when its result is in.
    """
    if backend is not None:
        return backend.run_chunks(mission, contestants, chunks, num_cycles, ball_advance, progress)
    out = []
    for slots, keys, size in chunks:
        out.append(play_chunk(mission, contestants, slots, keys, num_cycles, ball_advance))
        if progress is not None:
            progress(size)
    return out


def play(
    mission: Any,
    contestants: Sequence[Contestant],
    a: np.ndarray,
    b: np.ndarray,
    keys: Any,
    num_cycles: int,
    chunk: int | None = None,
    progress: ProgressFn | None = None,
    ball_advance: bool = False,
    backend: Any = None,
) -> np.ndarray:
    """Play match m between ``contestants[a[m]]`` (slot 0) and ``contestants[b[m]]`` (slot 1).

    Args:
      a, b: (B,) int contestant indices. keys: (B,) PRNG keys. num_cycles: cycles per match (100 ms each).
      chunk: matches per rollout call (None: all at once). The last chunk is padded to the same size so one
        compiled function serves every call. progress: called with the number of matches after each chunk.
      backend: where the chunks run (:mod:`search.backend`; None: here, one after the other); with a
        backend and no ``chunk``, the backend cuts the matches (``backend.default_chunk``).
    Returns:
      (B, 2) int goals by slot; with ``ball_advance`` (B, 4) float: goals, then the slots' mean ball advance
      (see :func:`rollout_scores`).
    """
    a, b = np.asarray(a, np.int64), np.asarray(b, np.int64)
    n = a.shape[0]
    if n == 0:
        return np.zeros((0, 4 if ball_advance else 2), np.float64 if ball_advance else np.int64)
    if not chunk and backend is not None:
        chunk = backend.default_chunk(n)
    chunk = n if not chunk or chunk >= n else int(chunk)
    pad = (-n) % chunk
    if pad:  # repeat the last match; its result is dropped
        a, b = np.concatenate([a, np.repeat(a[-1:], pad)]), np.concatenate([b, np.repeat(b[-1:], pad)])
        keys = np.concatenate([np.asarray(keys), np.repeat(np.asarray(keys)[-1:], pad, axis=0)])
    keys = np.asarray(keys)
    chunks = [((a[s:s + chunk], b[s:s + chunk]), keys[s:s + chunk], min(chunk, n - s))
              for s in range(0, n + pad, chunk)]
    return np.concatenate(run_chunks(mission, contestants, chunks, num_cycles, ball_advance, progress,
                                     backend))[:n]


# --------------------------------------------------------------------------------------------------- stats
@dataclasses.dataclass(frozen=True)
class EvalStats:
    """Per-candidate match statistics (P candidates, n matches each, from the candidate's side).

    Attributes (all (P,) float64 unless noted):
      goal_diff: mean goals for minus goals against per match. goal_diff_se: its standard error.
      win_rate, draw_rate, loss_rate: fractions of matches. goals_for, goals_against: means per match.
      n_matches: () int matches per candidate.
      ball_advance: mean ball advance towards the goal the candidate attacks, in [-1, 1] (zeros when not
        measured; see :func:`rollout_scores`); in other missions the mission's progress signal.
      measure_name: None in two-team matches (goal difference); in one-team missions the measure the
        "goal difference" holds (the opponent scores 0; :mod:`search.solo`).
    """

    goal_diff: np.ndarray
    goal_diff_se: np.ndarray
    win_rate: np.ndarray
    draw_rate: np.ndarray
    loss_rate: np.ndarray
    goals_for: np.ndarray
    goals_against: np.ndarray
    n_matches: int
    ball_advance: np.ndarray | None = None
    measure_name: str | None = None

    @classmethod
    def from_goals(cls, own: np.ndarray, opp: np.ndarray, advance: np.ndarray | None = None,
                   measure_name: str | None = None) -> EvalStats:
        """Statistics from (P, n) goals scored and conceded by each candidate in each of its n matches (and,
        optionally, (P, n) ball advance)."""
        own, opp = np.asarray(own, np.float64), np.asarray(opp, np.float64)
        d = own - opp
        n = d.shape[1]
        se = d.std(axis=1, ddof=1) / np.sqrt(n) if n > 1 else np.full(d.shape[0], np.nan)
        return cls(
            goal_diff=d.mean(axis=1),
            goal_diff_se=se,
            win_rate=(d > 0).mean(axis=1),
            draw_rate=(d == 0).mean(axis=1),
            loss_rate=(d < 0).mean(axis=1),
            goals_for=own.mean(axis=1),
            goals_against=opp.mean(axis=1),
            n_matches=int(n),
            ball_advance=np.zeros(d.shape[0])
            if advance is None
            else np.asarray(advance, np.float64).mean(axis=1),
            measure_name=measure_name,
        )

    def row(self, i: int) -> dict[str, float]:
        """Candidate i's statistics as a JSON-ready dict."""
        return {
            "goal_diff": float(self.goal_diff[i]),
            "goal_diff_se": float(self.goal_diff_se[i]),
            "win_rate": float(self.win_rate[i]),
            "draw_rate": float(self.draw_rate[i]),
            "loss_rate": float(self.loss_rate[i]),
            "goals_for": float(self.goals_for[i]),
            "goals_against": float(self.goals_against[i]),
            "n_matches": self.n_matches,
            "ball_advance": float(self.ball_advance[i]) if self.ball_advance is not None else 0.0,
            **({"measure_name": self.measure_name} if self.measure_name else {}),
        }


# An evaluator scores P gain vectors: (X (P, D) gains, stream, num_seeds) -> EvalStats. The same stream gives
# the same seeds to every candidate (common random numbers); a new stream gives fresh seeds.
Evaluator = Callable[[np.ndarray, int, int], EvalStats]


class MatchEvaluator:
    """Scores gain vectors of one strategy by real matches against fixed opponents.

    Every candidate plays every opponent on the same ``num_seeds`` keys, once in each slot (sides swapped),
    all in one batched rollout per call: P x O x S x 2 matches.

    Args:
      mission: a mission from ``urwpg_jax.make``. strategy: the strategy being tuned (its policy is used).
      space: the gain space (turns vectors into params). opponents: the fixed opponents (at least one).
      num_cycles: cycles per match. seed: base seed of the match keys. chunk: matches per rollout call.
      progress: called with the number of matches played after each chunk.
      ball_advance: also measure the ball advance (records the trajectory; for a shaped loss).
      backend: where the matches run (:mod:`search.backend`; None: in this process).
    """

    def __init__(
        self,
        mission: Any,
        strategy: Contestant,
        space: GainSpace,
        opponents: Sequence[Contestant],
        num_cycles: int,
        seed: int = 0,
        chunk: int | None = None,
        progress: ProgressFn | None = None,
        ball_advance: bool = False,
        backend: Any = None,
    ) -> None:
        if not opponents:
            raise ValueError("tune: give at least one opponent (--opponent)")
        if num_cycles < 1:
            raise ValueError(
                f"tune: match length must be at least 1 cycle (got {num_cycles}); raise --seconds"
            )
        self.mission, self.strategy, self.space = mission, strategy, space
        self.opponents, self.num_cycles, self.seed = list(opponents), int(num_cycles), int(seed)
        self.chunk, self.progress, self.ball_advance = chunk, progress, bool(ball_advance)
        self.backend = backend

    def matches_per_candidate(self, num_seeds: int) -> int:
        return len(self.opponents) * num_seeds * 2

    def __call__(self, x: np.ndarray, stream: int, num_seeds: int) -> EvalStats:
        x = np.atleast_2d(np.asarray(x, np.float64))
        p, o, s = x.shape[0], len(self.opponents), int(num_seeds)
        params = self.space.to_params(x)
        cands = [
            dataclasses.replace(self.strategy, label=f"cand{i}", params=_take(params, np.array(i)))
            for i in range(p)
        ]
        field = cands + self.opponents
        ci, oi, si, side = np.meshgrid(np.arange(p), np.arange(o), np.arange(s), np.arange(2), indexing="ij")
        ci, oi, si, side = ci.ravel(), oi.ravel(), si.ravel(), side.ravel()
        a = np.where(side == 0, ci, p + oi)
        b = np.where(side == 0, p + oi, ci)
        keys = np.asarray(match_keys(self.seed, stream, o * s)).reshape(o, s, -1)[oi, si]
        res = play(
            self.mission,
            field,
            a,
            b,
            keys,
            self.num_cycles,
            self.chunk,
            self.progress,
            ball_advance=self.ball_advance,
            backend=self.backend,
        )
        own = np.where(side == 0, res[:, 0], res[:, 1]).reshape(p, -1)
        opp = np.where(side == 0, res[:, 1], res[:, 0]).reshape(p, -1)
        adv = np.where(side == 0, res[:, 2], res[:, 3]).reshape(p, -1) if self.ball_advance else None
        return EvalStats.from_goals(own, opp, adv)
