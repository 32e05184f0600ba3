"""Tournaments: round robin (or a league against fixed anchors) between any set of strategies.

Each scheduled pair plays ``seeds`` seeds twice, sides swapped (each strategy once in slot 0), with the same
keys for every pair (common random numbers); all matches go through one batched evaluation. The result is a
cross table of wins/draws/losses and goal difference and Bradley-Terry-Davidson ratings with confidence
intervals (:mod:`search.ratings`), saved as JSON/CSV and a heatmap.

Entrants without a batch policy (C# strategies, IStrategy-only ``.py`` files; ``Contestant.istrategy``) play
their matches one at a time in the reference :class:`urwpg_jax.reference.Match`, on the same match keys as the
batched matches (so the same noise), and their results join the same cross table and ratings.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .gains import _atomic_write_text, unique_labels
from .ratings import Ratings, counts_from_results, rate

TOURNAMENT_STREAM = 2_000_000  # key stream of tournament matches (tuning uses 0.. and 1_000_000)

# play_fn(a (B,), b (B,), seed_index (B,)) -> (B, 2) goals by slot; a[m] plays slot 0, b[m] slot 1.
PlayFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def schedule(labels: Sequence[str], anchors: Sequence[str] | None = None) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, to play.

    Args:
      labels: the field. anchors: None for a round robin; else labels of fixed anchor opponents: every other
        strategy plays every anchor, anchors play each other, and non-anchors do not meet.
    Raises:
      ValueError: fewer than two strategies, or an anchor not in the field.
    """
    k = len(labels)
    if k == 0:
        raise ValueError("tournament: the field of strategies is empty; name at least two strategies")
    if k == 1:
        raise ValueError(f"tournament: only one strategy ({labels[0]}); name at least two")
    if not anchors:
        return [(i, j) for i in range(k) for j in range(i + 1, k)]
    idx = []
    for a in anchors:
        if a not in labels:
            raise ValueError(
                f"tournament: anchor '{a}' is not in the field {list(labels)}; give anchors by label"
            )
        idx.append(labels.index(a))
    anchor = set(idx)
    if len(anchor) == k:
        return [(i, j) for i in range(k) for j in range(i + 1, k)]
    return [(i, j) for i in range(k) for j in range(i + 1, k) if i in anchor or j in anchor]


@dataclasses.dataclass(frozen=True)
class TournamentResult:
    """Everything a tournament produced.

    Attributes:
      labels: (K,) strategy labels. specs: (K,) the specs they were loaded from.
      a, b: (n,) int slot-0 and slot-1 strategy per match. seed_index: (n,) int.
        scores: (n, 2) int goals by slot.
      wdl: (K, K, 3) int wins/draws/losses of row vs column. goal_diff: (K, K) float mean goal difference per
        game of row vs column (NaN where they did not meet). games: (K, K) int.
      ratings: Bradley-Terry-Davidson ratings. settings: how it was run.
    """

    labels: tuple[str, ...]
    specs: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    seed_index: np.ndarray
    scores: np.ndarray
    wdl: np.ndarray
    goal_diff: np.ndarray
    games: np.ndarray
    ratings: Ratings
    settings: dict[str, Any]

    @property
    def score_share(self) -> np.ndarray:
        """(K, K) (wins + draws / 2) / games of row vs column (NaN where they did not meet)."""
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(self.games > 0, (self.wdl[..., 0] + 0.5 * self.wdl[..., 1]) / self.games, np.nan)

    def as_dict(self) -> dict[str, Any]:
        k = len(self.labels)
        pairs = []
        for i in range(k):
            for j in range(k):
                if i != j and self.games[i, j]:
                    w, d, lo = (int(v) for v in self.wdl[i, j])
                    pairs.append(
                        {
                            "strategy": self.labels[i],
                            "opponent": self.labels[j],
                            "games": int(self.games[i, j]),
                            "wins": w,
                            "draws": d,
                            "losses": lo,
                            "goal_diff_per_game": float(self.goal_diff[i, j]),
                            "score_share": float(self.score_share[i, j]),
                        }
                    )
        nan_to_none = lambda m: [[None if not np.isfinite(v) else float(v) for v in r] for r in m]  # noqa: E731
        return {
            "format": "urwpg-tournament/1",
            "labels": list(self.labels),
            "specs": list(self.specs),
            "settings": self.settings,
            "matches": int(self.a.size),
            "crosstable": {
                "wins": self.wdl[..., 0].tolist(),
                "draws": self.wdl[..., 1].tolist(),
                "losses": self.wdl[..., 2].tolist(),
                "games": self.games.tolist(),
                "goal_diff_per_game": nan_to_none(self.goal_diff),
                "score_share": nan_to_none(self.score_share),
            },
            "pairs": pairs,
            "ratings": self.ratings.as_dict(),
        }

    def report(self) -> str:
        """Ratings table and the cross table as text."""
        r = self.ratings
        lines = [
            f"urwpg tournament: {len(self.labels)} strategies, {self.a.size} matches, "
            f"settings {self.settings}",
            "",
            f"Ratings (Bradley-Terry-Davidson, Elo scale, mean 0; {int(r.level * 100)}% CI by {r.method}; "
            f"tie nu {r.tie_nu:.3f}):",
        ]
        for i in np.argsort(-r.elo, kind="stable"):
            lines.append(
                f"  {self.labels[i]:40s} {r.elo[i]:+8.1f}  [{r.elo_lo[i]:+8.1f}, {r.elo_hi[i]:+8.1f}]"
            )
        lines += ["", "Cross table (row vs column): W-D-L, mean goal difference per game"]
        for i in range(len(self.labels)):
            for j in range(len(self.labels)):
                if i != j and self.games[i, j]:
                    w, d, lo = self.wdl[i, j]
                    lines.append(
                        f"  {self.labels[i]:30s} vs {self.labels[j]:30s} {w:4d}-{d:4d}-{lo:4d}  "
                        f"{self.goal_diff[i, j]:+.3f}  share {self.score_share[i, j]:.1%}"
                    )
        return "\n".join(lines) + "\n"

    def save(self, out_dir: str, plots: bool = True) -> None:
        """Write tournament.json, matches.csv, crosstable.csv, report.txt and (plots) heatmap.png."""
        os.makedirs(out_dir, exist_ok=True)
        _atomic_write_text(
            os.path.join(out_dir, "tournament.json"), json.dumps(self.as_dict(), indent=2) + "\n"
        )
        with open(os.path.join(out_dir, "matches.csv"), "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(["slot0", "slot1", "seed_index", "goals_slot0", "goals_slot1"])
            for m in range(self.a.size):
                wr.writerow(
                    [
                        self.labels[self.a[m]],
                        self.labels[self.b[m]],
                        int(self.seed_index[m]),
                        int(self.scores[m, 0]),
                        int(self.scores[m, 1]),
                    ]
                )
        with open(os.path.join(out_dir, "crosstable.csv"), "w", newline="", encoding="utf-8") as fh:
            wr = csv.writer(fh)
            wr.writerow(
                [
                    "strategy",
                    "opponent",
                    "games",
                    "wins",
                    "draws",
                    "losses",
                    "goal_diff_per_game",
                    "score_share",
                ]
            )
            for p in self.as_dict()["pairs"]:
                wr.writerow(
                    [
                        p["strategy"],
                        p["opponent"],
                        p["games"],
                        p["wins"],
                        p["draws"],
                        p["losses"],
                        f"{p['goal_diff_per_game']:.6f}",
                        f"{p['score_share']:.6f}",
                    ]
                )
        _atomic_write_text(os.path.join(out_dir, "report.txt"), self.report())
        if plots:
            from .report import tournament_heatmap

            tournament_heatmap(
                list(self.labels), self.score_share, self.goal_diff, os.path.join(out_dir, "heatmap.png")
            )


def run_tournament(
    labels: Sequence[str],
    play_fn: PlayFn,
    seeds: int,
    *,
    specs: Sequence[str] | None = None,
    anchors: Sequence[str] | None = None,
    bootstrap: int = 200,
    level: float = 0.95,
    rating_seed: int = 0,
    settings: dict[str, Any] | None = None,
) -> TournamentResult:
    """Schedule, play (one ``play_fn`` call for every match) and rate a tournament.

    Args:
      labels: (K,) strategy labels (made unique). play_fn: see :data:`PlayFn`. seeds: seeds per pair and side.
      specs: the specs the strategies came from (stored). anchors: see :func:`schedule`.
      bootstrap: bootstrap refits for the rating intervals (0: Hessian intervals). level: interval level.
    Raises:
      ValueError: an empty or one-strategy field, an unknown anchor, or seeds < 1.
    """
    labels = unique_labels(list(labels))
    pairs = schedule(labels, anchors)
    if seeds < 1:
        raise ValueError(f"tournament: seeds = {seeds} must be >= 1")
    pi = np.array([p[0] for p in pairs], np.int64)
    pj = np.array([p[1] for p in pairs], np.int64)
    # Match layout (pair, side, seed); side 1 swaps the slots, with the same key as side 0.
    pr, side, si = (
        x.ravel() for x in np.meshgrid(np.arange(len(pairs)), np.arange(2), np.arange(seeds), indexing="ij")
    )
    a = np.where(side == 0, pi[pr], pj[pr])
    b = np.where(side == 0, pj[pr], pi[pr])
    scores = np.asarray(play_fn(a, b, si), np.int64)
    if scores.shape != (a.size, 2):
        raise ValueError(f"tournament: play_fn returned shape {scores.shape}, expected ({a.size}, 2)")
    k = len(labels)
    result = np.sign(scores[:, 0] - scores[:, 1])
    wdl = counts_from_results(k, a, b, result)
    games = wdl.sum(axis=-1)
    gd_sum = np.zeros((k, k))
    np.add.at(gd_sum, (a, b), scores[:, 0] - scores[:, 1])
    np.add.at(gd_sum, (b, a), scores[:, 1] - scores[:, 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        gd = np.where(games > 0, gd_sum / games, np.nan)
    ratings = rate(labels, wdl, level=level, bootstrap=bootstrap, seed=rating_seed)
    return TournamentResult(
        labels=tuple(labels),
        specs=tuple(specs or labels),
        a=a,
        b=b,
        seed_index=si,
        scores=scores,
        wdl=wdl,
        goal_diff=gd,
        games=games,
        ratings=ratings,
        settings={"seeds": seeds, "anchors": list(anchors or []), **(settings or {})},
    )


def simulator_play_fn(
    mission: Any,
    contestants: Sequence[Any],
    seeds: int,
    num_cycles: int,
    seed: int = 0,
    chunk: int | None = None,
    progress: bool = True,
    cycle_timeout: float | None = None,
    backend: Any = None,
) -> PlayFn:
    """A :data:`PlayFn` that plays real matches of ``contestants`` with batched rollouts (see
    :func:`search.evaluate.play`), keys shared by all pairs and both sides, and a tqdm bar over matches;
    ``backend`` says where the rollouts run (:mod:`search.backend`; None: in this process). Matches with an
    entrant without a batch policy go through :func:`reference_play` here instead (same keys)."""
    from .evaluate import match_keys, play

    keys = np.asarray(match_keys(seed, TOURNAMENT_STREAM, seeds))
    one_at_a_time = np.array([getattr(c, "policy", None) is None for c in contestants], bool)

    def play_fn(a: np.ndarray, b: np.ndarray, seed_index: np.ndarray) -> np.ndarray:
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=a.size, desc="matches", unit="match")
        update = bar.update if bar is not None else None
        ref = one_at_a_time[a] | one_at_a_time[b]
        scores = np.zeros((a.size, 2), np.int64)
        try:
            if (~ref).any():
                scores[~ref] = play(mission, contestants, a[~ref], b[~ref], keys[seed_index[~ref]],
                                    num_cycles, chunk, update, backend=backend)
            if ref.any():
                scores[ref] = reference_play(mission, contestants, a[ref], b[ref], keys[seed_index[ref]],
                                             num_cycles, update, cycle_timeout)
            return scores
        finally:
            if bar is not None:
                bar.close()

    return play_fn


def record_matches(
    mission: Any,
    contestants: Sequence[Any],
    result: TournamentResult,
    matches: Sequence[int],
    seed: int = 0,
    num_cycles: int | None = None,
) -> list[Any]:
    """Play chosen matches of a tournament again, recorded, as :class:`urwpg_jax.replay.Replay` objects.

    Match k is row k of ``matches.csv`` (``result.a[k]`` in slot 0 against ``result.b[k]``, seed
    ``result.seed_index[k]``), played with the same key as in the tournament, so the replay's score is the
    tournament's (checked: a mismatch raises).

    Args:
      mission, contestants: as given to :func:`simulator_play_fn`. seed: the tournament's ``--seed``.
      num_cycles: cycles per match (default: the rollout's, ``mission.match_cycles``).
    Raises:
      ValueError: a match index outside 0..n-1, or a replay whose score differs from the tournament's.
    """
    import jax

    from urwpg_jax import rollout as ro
    from urwpg_jax.replay import from_trajectory, match_of

    from .evaluate import match_keys, slot_inputs

    n = int(result.a.size)
    idx = np.asarray(list(matches), np.int64)
    bad = [int(k) for k in idx if not 0 <= k < n]
    if bad:
        raise ValueError(
            f"tournament: match {bad[0]} does not exist; matches are 0..{n - 1} (rows of matches.csv)"
        )
    all_keys = np.asarray(match_keys(seed, TOURNAMENT_STREAM, int(result.settings["seeds"])))
    keys = all_keys[result.seed_index[idx]]
    p0, x0 = slot_inputs(contestants, result.a[idx])
    p1, x1 = slot_inputs(contestants, result.b[idx])
    res = ro.rollout(mission, (p0, p1), (x0, x1), keys, num_cycles, record=True,
                     policy_params_batched=(True, True))
    traj = jax.device_get(res.trajectory)
    out = []
    for j, k in enumerate(idx.tolist()):
        a, b = result.labels[result.a[k]], result.labels[result.b[k]]
        meta = {"strategies": [a, b], "seed": int(result.seed_index[k]),
                "extra": {"tournament_match": k, "seed_index": int(result.seed_index[k]), "key_seed": seed,
                          "team_names": [a, b]}}
        rp = from_trajectory(match_of(traj, j), mission, meta)
        if rp.final_scores() != tuple(int(x) for x in result.scores[k]):
            raise ValueError(f"tournament: the recorded replay of match {k} ended {rp.final_scores()}, the "
                             f"tournament's {tuple(result.scores[k])}; the matches are not reproducible")
        out.append(rp)
    return out


def _istrategy(contestant: Any) -> Any:
    """What the reference Match loads for a contestant: its istrategy spec, or its batch policy as an
    IStrategy (:class:`urwpg_jax.reference.policy_strategy.PolicyStrategy`, a new one per match)."""
    if getattr(contestant, "policy", None) is None:
        return contestant.istrategy
    from urwpg_jax.reference.policy_strategy import PolicyStrategy

    return PolicyStrategy(contestant.policy, contestant.params, name=contestant.label)


def reference_play(
    mission: Any,
    contestants: Sequence[Any],
    a: np.ndarray,
    b: np.ndarray,
    keys: Any,
    num_cycles: int,
    progress: Callable[[int], None] | None = None,
    cycle_timeout: float | None = None,
) -> np.ndarray:
    """Play match m between ``contestants[a[m]]`` (slot 0) and ``contestants[b[m]]`` (slot 1) in the reference
    Match, one match at a time, from root key ``keys[m]``, for ``num_cycles`` cycles (as a batched rollout).

    A strategy fault (``StrategyError``: a C# strategy that hung, crashed or returned a wrong number of
    decisions) is reported as a warning and the match plays on, the faulty team's fish keeping their last
    decisions (as the original server does when a strategy call fails).

    Returns:
      (B, 2) int goals by slot.
    """
    import warnings

    from urwpg_jax.reference.match import Match, StrategyError

    out = np.zeros((len(a), 2), np.int64)
    for m in range(len(a)):
        ca, cb = contestants[int(a[m])], contestants[int(b[m])]
        faults: list[str] = []
        with Match(mission, [_istrategy(ca), _istrategy(cb)], key=np.asarray(keys)[m],
                   cycle_timeout=cycle_timeout) as match:
            while not match.done and match.cycle < num_cycles:
                try:
                    match.step()
                except StrategyError as exc:
                    if not faults:
                        faults.append(str(exc))
            out[m] = match.result().scores
        if faults:
            warnings.warn(f"tournament: {ca.label} vs {cb.label} (match {m}): {faults[0]}; the match went on "
                          "with that team's last decisions", RuntimeWarning, stacklevel=2)
        if progress is not None:
            progress(1)
    return out
