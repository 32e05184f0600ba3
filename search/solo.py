"""One-team missions (水中搬运, 花样游泳, 协作过孔, ...): evaluation and rankings on the mission's own measure.

A one-team mission has no opponent: every entrant plays the same seeds alone and is judged on
``Mission.measure`` (balls in holes, trips, pots, the score; higher is better). Tuning minimises minus the
mean measure (:class:`SoloEvaluator`, the same interface as :class:`search.evaluate.MatchEvaluator`); a
"tournament" is a ranking (:func:`run_ranking`): the table of mean measures with their standard errors, and
Bradley-Terry-Davidson ratings from the per-seed comparisons of every pair (entrant i "beats" j on a seed
when its measure there is higher), so the ratings and their intervals read as in two-team tournaments.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .evaluate import EvalStats, ProgressFn, _take, match_keys, run_chunks
from .gains import GainSpace, _atomic_write_text, unique_labels
from .loading import Contestant
from .ratings import Ratings, counts_from_results, rate

RANKING_STREAM = 3_000_000  # key stream of ranking runs (tuning uses 0.. and 1_000_000, tournaments 2_000_000)

# solo_play_fn(entrant (B,), seed_index (B,)) -> (B,) measure of each run.
SoloPlayFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


def play_solo(mission: Any, contestants: Sequence[Contestant], idx: np.ndarray, keys: Any, num_cycles: int,
              chunk: int | None = None, progress: ProgressFn | None = None, shaping: bool = False,
              backend: Any = None) -> np.ndarray:
    """Run m plays ``contestants[idx[m]]`` alone on key ``keys[m]``.

    Returns: (B,) float64 measure of each run; with ``shaping`` (B, 2): the measure and the mean
    ``Mission.progress``. ``chunk``: runs per rollout call (the last one padded so one compile serves all).
    ``backend``: where the chunks run (:mod:`search.backend`; None: here; with no ``chunk`` it cuts them).
    """
    if mission.num_teams != 1:
        raise ValueError(f"{mission.name} has {mission.num_teams} teams; play_solo is for one-team missions")
    idx = np.asarray(idx, np.int64)
    n = idx.shape[0]
    if n == 0:
        return np.zeros((0, 2) if shaping else (0,), np.float64)
    if not chunk and backend is not None:
        chunk = backend.default_chunk(n)
    chunk = n if not chunk or chunk >= n else int(chunk)
    pad = (-n) % chunk
    keys = np.asarray(keys)
    if pad:
        idx = np.concatenate([idx, np.repeat(idx[-1:], pad)])
        keys = np.concatenate([keys, np.repeat(keys[-1:], pad, axis=0)])
    chunks = [((idx[s:s + chunk],), keys[s:s + chunk], min(chunk, n - s)) for s in range(0, n + pad, chunk)]
    out = [np.asarray(r)
           for r in run_chunks(mission, contestants, chunks, num_cycles, shaping, progress, backend)]
    return np.concatenate([r if shaping else r[:, 0] for r in out])[:n]


class SoloEvaluator:
    """Scores gain vectors of one strategy in a one-team mission: every candidate plays the same
    ``num_seeds`` seeds alone (common random numbers); the "goal difference" of the :class:`EvalStats` is
    the mean measure (its opponent scores 0), so the tuning loss is minus the mean measure.

    Args: as :class:`search.evaluate.MatchEvaluator`, without opponents; ``ball_advance`` adds the mission's
    progress signal (for a shaped loss).
    """

    def __init__(self, mission: Any, strategy: Contestant, space: GainSpace, num_cycles: int, seed: int = 0,
                 chunk: int | None = None, progress: ProgressFn | None = None,
                 ball_advance: bool = False, backend: Any = None) -> None:
        if num_cycles < 1:
            raise ValueError(f"tune: match length must be at least 1 cycle (got {num_cycles}); raise --seconds")
        self.mission, self.strategy, self.space = mission, strategy, space
        self.num_cycles, self.seed, self.chunk, self.progress = int(num_cycles), int(seed), chunk, progress
        self.ball_advance, self.backend = bool(ball_advance), backend

    def matches_per_candidate(self, num_seeds: int) -> int:
        return int(num_seeds)

    def __call__(self, x: np.ndarray, stream: int, num_seeds: int) -> EvalStats:
        x = np.atleast_2d(np.asarray(x, np.float64))
        p, s = x.shape[0], int(num_seeds)
        params = self.space.to_params(x)
        cands = [dataclasses.replace(self.strategy, label=f"cand{i}", params=_take(params, np.array(i)))
                 for i in range(p)]
        ci, si = (a.ravel() for a in np.meshgrid(np.arange(p), np.arange(s), indexing="ij"))
        keys = np.asarray(match_keys(self.seed, stream, s))[si]
        res = play_solo(self.mission, cands, ci, keys, self.num_cycles, self.chunk, self.progress,
                        shaping=self.ball_advance, backend=self.backend)
        own = (res[:, 0] if self.ball_advance else res).reshape(p, s)
        adv = res[:, 1].reshape(p, s) if self.ball_advance else None
        return EvalStats.from_goals(own, np.zeros_like(own), adv, measure_name=self.mission.measure_name)


@dataclasses.dataclass(frozen=True)
class RankingResult:
    """A ranking of K entrants of a one-team mission on S shared seeds.

    Attributes:
      labels, specs: (K,). measure: (K, S) float the measure of every entrant on every seed.
      measure_name: what it counts. wdl: (K, K, 3) per-seed wins/draws/losses of row vs column.
      ratings: Bradley-Terry-Davidson ratings from those comparisons. settings: how it was run.
    """

    labels: tuple[str, ...]
    specs: tuple[str, ...]
    measure: np.ndarray
    measure_name: str
    wdl: np.ndarray
    ratings: Ratings
    settings: dict[str, Any]

    @property
    def mean(self) -> np.ndarray:
        return self.measure.mean(axis=1)

    @property
    def se(self) -> np.ndarray:
        s = self.measure.shape[1]
        return self.measure.std(axis=1, ddof=1) / np.sqrt(s) if s > 1 else np.full(self.mean.shape, np.nan)

    def order(self) -> list[int]:
        """Entrant indices from the best mean measure to the worst (ties by rating)."""
        return sorted(range(len(self.labels)), key=lambda i: (-self.mean[i], -self.ratings.elo[i]))

    def as_dict(self) -> dict[str, Any]:
        return {
            "format": "urwpg-ranking/1",
            "labels": list(self.labels),
            "specs": list(self.specs),
            "measure_name": self.measure_name,
            "settings": self.settings,
            "runs": int(self.measure.size),
            "table": [{"strategy": self.labels[i], "rank": r + 1, "mean": float(self.mean[i]),
                       "se": None if not np.isfinite(self.se[i]) else float(self.se[i]),
                       "min": float(self.measure[i].min()), "max": float(self.measure[i].max())}
                      for r, i in enumerate(self.order())],
            "measure": self.measure.tolist(),
            "ratings": self.ratings.as_dict(),
        }

    def report(self) -> str:
        r = self.ratings
        lines = [f"urwpg tournament (ranking of a one-team mission on {self.measure_name}): "
                 f"{len(self.labels)} strategies x {self.measure.shape[1]} seeds (the same for all), "
                 f"settings {self.settings}", "",
                 f"  rank  {'strategy':34s} {'mean ' + self.measure_name:>24s}  95% CI of the mean    "
                 f"rating (Elo, {int(r.level * 100)}% CI)"]
        for rank, i in enumerate(self.order(), 1):
            half = 1.96 * self.se[i] if np.isfinite(self.se[i]) else float("nan")
            lines.append(f"  {rank:4d}  {self.labels[i]:34s} {self.mean[i]:24.3f}  +- {half:7.3f}          "
                         f"{r.elo[i]:+8.1f} [{r.elo_lo[i]:+8.1f}, {r.elo_hi[i]:+8.1f}]")
        return "\n".join(lines) + "\n"

    def save(self, out_dir: str, plots: bool = True) -> None:
        """Write ranking.json, runs.csv, report.txt and (plots) ranking.png."""
        os.makedirs(out_dir, exist_ok=True)
        _atomic_write_text(os.path.join(out_dir, "ranking.json"), json.dumps(self.as_dict(), indent=2) + "\n")
        with open(os.path.join(out_dir, "runs.csv"), "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(["strategy", "seed_index", self.measure_name])
            for i, lab in enumerate(self.labels):
                for s, v in enumerate(self.measure[i]):
                    wr.writerow([lab, s, f"{v:.6g}"])
        _atomic_write_text(os.path.join(out_dir, "report.txt"), self.report())
        if plots:
            from .report import ranking_plot

            order = self.order()
            ranking_plot([self.labels[i] for i in order], self.mean[order], 1.96 * self.se[order],
                         self.measure_name, os.path.join(out_dir, "ranking.png"))


def run_ranking(labels: Sequence[str], play_fn: SoloPlayFn, seeds: int, *, specs: Sequence[str] | None = None,
                measure_name: str = "score", bootstrap: int = 200, level: float = 0.95, rating_seed: int = 0,
                settings: dict[str, Any] | None = None) -> RankingResult:
    """Play every entrant on seeds 0..seeds-1 (one ``play_fn`` call) and rank them.

    Raises: ValueError for an empty field or seeds < 1.
    """
    labels = unique_labels(list(labels))
    if not labels:
        raise ValueError("tournament: the field of strategies is empty; name at least one strategy")
    if seeds < 1:
        raise ValueError(f"tournament: seeds = {seeds} must be >= 1")
    k = len(labels)
    ei, si = (a.ravel() for a in np.meshgrid(np.arange(k), np.arange(seeds), indexing="ij"))
    measure = np.asarray(play_fn(ei, si), np.float64)
    if measure.shape != (k * seeds,):
        raise ValueError(f"tournament: play_fn returned shape {measure.shape}, expected ({k * seeds},)")
    measure = measure.reshape(k, seeds)
    pi, pj = np.triu_indices(k, 1)
    a = np.repeat(pi, seeds)
    b = np.repeat(pj, seeds)
    s_idx = np.tile(np.arange(seeds), pi.size)
    result = np.sign(measure[a, s_idx] - measure[b, s_idx]).astype(np.int64)
    wdl = counts_from_results(k, a, b, result)
    if k > 1:
        ratings = rate(labels, wdl, level=level, bootstrap=bootstrap, seed=rating_seed)
    else:
        z = np.zeros(1)
        ratings = Ratings(labels=tuple(labels), elo=z, elo_se=z, elo_lo=z, elo_hi=z, tie_nu=1.0, level=level,
                          method="none (one entrant)", games=0, loglik=0.0)
    return RankingResult(labels=tuple(labels), specs=tuple(specs or labels), measure=measure,
                         measure_name=measure_name, wdl=wdl, ratings=ratings,
                         settings={"seeds": seeds, **(settings or {})})


def simulator_solo_play_fn(mission: Any, contestants: Sequence[Contestant], seeds: int, num_cycles: int,
                           seed: int = 0, chunk: int | None = None, progress: bool = True,
                           backend: Any = None) -> SoloPlayFn:
    """A :data:`SoloPlayFn` playing real runs in batched rollouts, the same keys for every entrant (on
    ``backend``, :mod:`search.backend`; None: in this process)."""
    keys = np.asarray(match_keys(seed, RANKING_STREAM, seeds))

    def play_fn(idx: np.ndarray, seed_index: np.ndarray) -> np.ndarray:
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=idx.size, desc="runs", unit="run")
        try:
            return play_solo(mission, contestants, idx, keys[seed_index], num_cycles, chunk,
                             bar.update if bar is not None else None, backend=backend)
        finally:
            if bar is not None:
                bar.close()

    return play_fn
