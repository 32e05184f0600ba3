"""Strategy search: CMA-ES tuning (:mod:`search.tune`), tournaments (:mod:`search.tournament`) and ratings
(:mod:`search.ratings`). Driven by ``urwpg tune`` and ``urwpg tournament``.

Import :mod:`urwpg_jax` before JAX in a new process; this package imports JAX only inside functions.
"""

from .evaluate import EvalStats, MatchEvaluator, match_keys, multi_policy, play
from .gains import GainSpace, read_tuned, save_tuned
from .loading import Contestant, gain_space, load_params, load_strategy, strategy_names
from .ratings import Ratings, counts_from_results, fit_davidson, rate
from .tournament import TournamentResult, run_tournament, schedule, simulator_play_fn
from .tune import LOSS_NAME, SearchResult, SearchSettings, loss_from_stats, run_search

__all__ = [
    "LOSS_NAME",
    "Contestant",
    "EvalStats",
    "GainSpace",
    "MatchEvaluator",
    "Ratings",
    "SearchResult",
    "SearchSettings",
    "TournamentResult",
    "counts_from_results",
    "fit_davidson",
    "gain_space",
    "load_params",
    "load_strategy",
    "loss_from_stats",
    "match_keys",
    "multi_policy",
    "play",
    "rate",
    "read_tuned",
    "run_search",
    "run_tournament",
    "save_tuned",
    "schedule",
    "simulator_play_fn",
    "strategy_names",
]
