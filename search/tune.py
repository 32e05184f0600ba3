"""CMA-ES tuning of a strategy's gains (the ``cma`` package, ask/tell), resumable from its results folder.

Loss (minimised): ``loss = -goal_diff``, the candidate's mean goal difference per match (its goals minus the
opponent's) over S seeds x both slots x every opponent; win rate is reported alongside. NaN loss counts as
worst (``+inf``). The search runs in unit coordinates (each free gain scaled to [0, 1] by its bounds, so
``sigma0`` is a fraction of each range) with cma's ``BoundTransform`` keeping candidates inside the box.

Noise: each generation draws fresh seeds (the same for the whole population: common random numbers), so a
lucky candidate is not rewarded twice, and the distribution mean is re-evaluated on the generation's seeds
every generation. The reported answer is the final distribution mean (``mean.json``), re-evaluated with the
defaults and the best single candidate on ``final_seeds`` held-out seeds (``final.json``).

Results folder::

  config.json        settings (a rerun must match them; only ``generations`` may grow)
  state.pkl          pickled ``cma.CMAEvolutionStrategy`` + next generation + best so far (written last)
  evaluations.jsonl  one row per evaluated candidate: generation, candidate, gains, loss and match stats
  generations.jsonl  one row per generation: loss of the population (min/median/max) and of the mean, sigma
  mean.json best.json  tuned gains (load with ``search.load_strategy``); final.json  held-out re-evaluation
  fitness.png gains.png report.txt
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
from collections.abc import Callable
from typing import Any

import numpy as np

from .evaluate import EvalStats, Evaluator
from .gains import GainSpace, _atomic_write_text, save_tuned

LOSS_NAME = "loss_minus_goal_diff"
FINAL_STREAM = 1_000_000  # key stream of the held-out re-evaluation (generations use streams 0, 1, ...)
_RESUMABLE = ("generations",)  # settings a rerun may change


class _Randn:
    """Picklable N(0, 1) source for cma (``randn(*shape)``) with its own generator, so the search is
    reproducible from its seed and a pickled strategy resumes the exact random stream (no global RNG)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    """What defines a search (stored in config.json).

    Attributes:
      generations: generations to run (>= 1). popsize: candidates per generation (>= 2).
      num_seeds: seeds per candidate per generation (each played in both slots against every opponent).
      final_seeds: held-out seeds for the final re-evaluation (0 skips it). sigma0: initial step size as a
        fraction of each gain's range, in (0, 1]. seed: seeds cma's sampler and the match keys.
      shaping: weight of the ball advance in the loss, in [0, 0.5) (see :func:`loss_from_stats`).
    """

    generations: int
    popsize: int = 8
    num_seeds: int = 8
    final_seeds: int = 32
    sigma0: float = 0.2
    seed: int = 0
    shaping: float = 0.0

    def validate(self) -> None:
        checks = [
            ("generations", self.generations >= 1, ">= 1"),
            ("popsize", self.popsize >= 2, ">= 2"),
            ("seeds", self.num_seeds >= 1, ">= 1"),
            ("final_seeds", self.final_seeds >= 0, ">= 0"),
            ("sigma0", 0.0 < self.sigma0 <= 1.0, "in (0, 1] (a fraction of each gain's range)"),
            ("shaping", 0.0 <= self.shaping < 0.5, "in [0, 0.5) so a goal outweighs any ball advance"),
        ]
        for name, ok, rule in checks:
            if not ok:
                raise ValueError(
                    f"tune: {name} = {getattr(self, name if name != 'seeds' else 'num_seeds')} must be {rule}"
                )


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """Outcome of :func:`run_search`.

    Attributes:
      mean: (D,) tuned gains (final distribution mean; the answer). best: (D,) best evaluated candidate.
      best_loss: its loss. generations_done: generations completed. history: per-generation summary rows.
      final: held-out re-evaluation {"default"|"mean"|"best": stats dict} (empty when skipped).
      out_dir: the results folder.
    """

    mean: np.ndarray
    best: np.ndarray
    best_loss: float
    generations_done: int
    history: list[dict[str, Any]]
    final: dict[str, dict[str, float]]
    out_dir: str


def loss_name(shaping: float = 0.0) -> str:
    """The loss name, with its sign: ``loss_minus_goal_diff`` (+ ``_and_W_ball_advance`` when shaped)."""
    return LOSS_NAME if shaping == 0 else f"{LOSS_NAME}_and_{shaping:g}_ball_advance"


def loss_from_stats(stats: EvalStats, shaping: float = 0.0) -> np.ndarray:
    """(P,) loss = -(goal_diff + shaping * ball_advance), NaN mapped to +inf (worst) so a broken candidate
    never wins. ``ball_advance`` is in [-1, 1], so with shaping < 0.5 one goal in a match outweighs any
    difference of ball advance: the shaping mostly breaks ties of goal difference (0-0 short matches)."""
    adv = stats.ball_advance if stats.ball_advance is not None else 0.0
    loss = -(np.asarray(stats.goal_diff, np.float64) + shaping * np.asarray(adv, np.float64))
    return np.where(np.isnan(loss), np.inf, loss)


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def _read_jsonl(path: str) -> list[dict[str, Any]]:
    if not os.path.exists(path):
        return []
    rows = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            line = line.strip()
            if line:
                try:
                    rows.append(json.loads(line))
                except json.JSONDecodeError:  # a line cut by an interruption: everything after it is dropped
                    break
    return rows


def _write_jsonl(path: str, rows: list[dict[str, Any]]) -> None:
    _atomic_write_text(path, "".join(json.dumps(r, default=_json_default) + "\n" for r in rows))


def _append_jsonl(path: str, rows: list[dict[str, Any]]) -> None:
    with open(path, "a", encoding="utf-8") as fh:
        for r in rows:
            fh.write(json.dumps(r, default=_json_default) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def _space_doc(space: GainSpace) -> dict[str, Any]:
    return {
        "names": list(space.names),
        "default": space.default.tolist(),
        "lower": space.lower.tolist(),
        "upper": space.upper.tolist(),
    }


def _check_config(path: str, new: dict[str, Any]) -> None:
    with open(path, encoding="utf-8") as fh:
        old = json.load(fh)
    for section in ("settings", "run", "space"):
        a, b = old.get(section, {}), json.loads(json.dumps(new.get(section, {}), default=_json_default))
        for k in sorted(set(a) | set(b)):
            if section == "settings" and k in _RESUMABLE:
                continue
            if a.get(k) != b.get(k):
                raise ValueError(
                    f"tune: results folder {os.path.dirname(path)} holds a search with {section}.{k} = "
                    f"{a.get(k)!r}, but this run asks for {b.get(k)!r}; rerun with the same settings "
                    "to resume, or give a new --out"
                )


def run_search(
    space: GainSpace,
    evaluate: Evaluator,
    out_dir: str,
    settings: SearchSettings,
    *,
    strategy: str = "strategy",
    run_info: dict[str, Any] | None = None,
    progress: bool = True,
    on_generation: Callable[[int], None] | None = None,
    plots: bool = True,
) -> SearchResult:
    """Run (or resume) a CMA-ES search and write its results folder.

    Args:
      space: the gains to tune and their bounds; the search starts at ``space.default``.
      evaluate: ``(X (P, D), stream, num_seeds) -> EvalStats``; called once per generation with the whole
        population plus the distribution mean (P + 1 rows) and ``stream = generation``.
      out_dir: results folder; if it holds a search with the same settings, it continues after the last
        completed generation. settings: see :class:`SearchSettings`.
      strategy: base strategy name written into the tuned files. run_info: other settings that identify the
        search (mission, opponents, match length), stored in config.json and checked on resume.
      progress: show a tqdm bar over generations. on_generation: called after each completed generation
        (tests use it to simulate an interruption). plots: write fitness.png and gains.png.

    Raises:
      ValueError: invalid settings, a start outside the bounds, or a folder holding a different search.
    """
    import cma

    settings.validate()
    space.check_inside(space.default, what="tune: the start (default gains)")
    if not space.free.any():
        raise ValueError(
            "tune: every gain has lower == upper, so there is nothing to search; widen the bounds"
        )
    os.makedirs(out_dir, exist_ok=True)
    cfg_path, state_path = os.path.join(out_dir, "config.json"), os.path.join(out_dir, "state.pkl")
    eval_path, gen_path = (
        os.path.join(out_dir, "evaluations.jsonl"),
        os.path.join(out_dir, "generations.jsonl"),
    )
    config = {
        "format": "urwpg-tune/1",
        "strategy": strategy,
        "loss": loss_name(settings.shaping),
        "settings": dataclasses.asdict(settings),
        "run": run_info or {},
        "space": _space_doc(space),
    }

    if os.path.exists(state_path) and os.path.exists(cfg_path):
        _check_config(cfg_path, config)
        with open(state_path, "rb") as fh:
            state = pickle.load(fh)
        # Rows written after the last saved state (an interruption mid-write) are redone.
        g0 = state["generation"]
        _write_jsonl(eval_path, [r for r in _read_jsonl(eval_path) if r["generation"] < g0])
        _write_jsonl(gen_path, [r for r in _read_jsonl(gen_path) if r["generation"] < g0])
    else:
        opts = {
            "bounds": [0.0, 1.0],
            "popsize": settings.popsize,
            "randn": _Randn(settings.seed),
            "seed": float("nan"),
            "verbose": -9,
            "maxiter": 10**9,
            "tolfun": 0.0,
            "tolfunhist": 0.0,
            "tolflatfitness": 10**9,
            "tolx": 0.0,
            "tolstagnation": 10**9,
        }
        es = cma.CMAEvolutionStrategy(space.to_unit(space.default).tolist(), settings.sigma0, opts)
        state = {"generation": 0, "es": es, "best_x": space.default.copy(), "best_loss": math.inf}
        for p in (eval_path, gen_path, os.path.join(out_dir, "final.json")):
            if os.path.exists(p):
                os.remove(p)
    _atomic_write_text(cfg_path, json.dumps(config, indent=2, default=_json_default) + "\n")

    es = state["es"]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(
            total=settings.generations,
            initial=min(state["generation"], settings.generations),
            desc="generations",
            unit="gen",
        )
    try:
        for g in range(state["generation"], settings.generations):
            z = np.asarray(es.ask(), np.float64)  # (P, D_free) in [0, 1]
            z_mean = np.asarray(es.result.xfavorite, np.float64)  # distribution mean, repaired into the box
            x = space.from_unit(np.vstack([z, z_mean[None]]))  # (P + 1, D); the last row is the mean
            stats = evaluate(x, g, settings.num_seeds)
            loss = loss_from_stats(stats, settings.shaping)
            es.tell(list(z), loss[:-1].tolist())
            rows = [
                {
                    "generation": g,
                    "candidate": (i if i < len(z) else "mean"),
                    loss_name(settings.shaping): float(loss[i]),
                    **stats.row(i),
                    "gains": x[i].tolist(),
                }
                for i in range(len(x))
            ]
            i_best = int(np.argmin(loss[:-1]))
            if loss[i_best] < state["best_loss"]:
                state["best_loss"], state["best_x"] = float(loss[i_best]), x[i_best].copy()
            finite = loss[:-1][np.isfinite(loss[:-1])]
            summary = {
                "generation": g,
                "loss_min": float(loss[:-1].min()),
                "loss_median": float(np.median(loss[:-1])),
                "loss_max": float(loss[:-1].max()),
                "n_nan": int(np.sum(~np.isfinite(loss[:-1]))),
                "mean_loss": float(loss[-1]),
                "mean_win_rate": float(stats.win_rate[-1]),
                "best_win_rate": float(stats.win_rate[i_best]),
                "loss_mean_of_pop": float(finite.mean()) if finite.size else math.inf,
                "sigma": float(es.sigma),
                "best_loss_so_far": state["best_loss"],
            }
            _append_jsonl(eval_path, rows)
            _append_jsonl(gen_path, [summary])
            state["generation"] = g + 1
            _save_state(state_path, state)
            mean_x = space.from_unit(np.asarray(es.result.xfavorite))
            save_tuned(
                os.path.join(out_dir, "mean.json"),
                strategy,
                space,
                mean_x,
                {"kind": "distribution mean (the tuned answer)", "generation": g + 1, **(run_info or {})},
            )
            save_tuned(
                os.path.join(out_dir, "best.json"),
                strategy,
                space,
                state["best_x"],
                {"kind": "best single candidate (noisy)", "loss": state["best_loss"], **(run_info or {})},
            )
            if bar is not None:
                bar.update(1)
                bar.set_postfix(
                    loss_mean=f"{loss[-1]:.3f}", win_mean=f"{stats.win_rate[-1]:.2f}", sigma=f"{es.sigma:.3f}"
                )
            if on_generation is not None:
                on_generation(g)
    finally:
        if bar is not None:
            bar.close()

    mean_x = space.from_unit(np.asarray(es.result.xfavorite))
    final = _final_evaluation(
        out_dir, space, evaluate, settings, state["generation"], mean_x, state["best_x"]
    )
    history = _read_jsonl(gen_path)
    result = SearchResult(
        mean=mean_x,
        best=np.asarray(state["best_x"]),
        best_loss=float(state["best_loss"]),
        generations_done=int(state["generation"]),
        history=history,
        final=final,
        out_dir=out_dir,
    )
    from .report import tune_plots, tune_report

    _atomic_write_text(os.path.join(out_dir, "report.txt"), tune_report(result, space, config))
    if plots:
        tune_plots(result, space, out_dir)
    return result


def _save_state(path: str, state: dict[str, Any]) -> None:
    tmp = f"{path}.tmp"
    with open(tmp, "wb") as fh:
        pickle.dump(state, fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _final_evaluation(
    out_dir: str,
    space: GainSpace,
    evaluate: Evaluator,
    settings: SearchSettings,
    generations_done: int,
    mean_x: np.ndarray,
    best_x: np.ndarray,
) -> dict[str, Any]:
    """Re-evaluate defaults, mean and best on held-out seeds (cached in final.json for this generation)."""
    if settings.final_seeds == 0:
        return {}
    path = os.path.join(out_dir, "final.json")
    if os.path.exists(path):
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
        if doc.get("generations_done") == generations_done and doc.get("final_seeds") == settings.final_seeds:
            return doc["stats"]
    stats = evaluate(np.vstack([space.default, mean_x, best_x]), FINAL_STREAM, settings.final_seeds)
    out = {
        name: {
            loss_name(settings.shaping): float(loss_from_stats(stats, settings.shaping)[i]),
            **stats.row(i),
        }
        for i, name in enumerate(("default", "mean", "best"))
    }
    _atomic_write_text(
        path,
        json.dumps(
            {
                "generations_done": generations_done,
                "final_seeds": settings.final_seeds,
                "stream": FINAL_STREAM,
                "stats": out,
            },
            indent=2,
        )
        + "\n",
    )
    return out
