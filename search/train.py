"""``urwpg train``: a learned policy trained by the evolution strategy of :mod:`search.es`, resumable.

Fitness of a candidate (maximised): the weighted mean over this generation's opponents of its mean, over S
seeds x both sides, of ``goal_diff + shaping x progress`` (goals for minus against in the match, and the
mission's progress signal in [-1, 1]: in water polo the ball's mean advance towards the goal attacked). In a
one-team mission: ``measure + shaping x progress``, alone on S seeds. Fixed opponents weigh 1 each; the league
(snapshots of the learner itself) weighs ``league_weight`` in all.

Opponents:

* fixed: the ``--opponent`` strategies (any spec: demo, striker, a tuned gains file, a learned policy);
* curriculum (``curriculum=True``): the fixed opponents in the order given are stages; stage k plays the first
  k + 1 of them, and the run moves on when the centre's held-out score share ((wins + draws / 2) / games)
  against the newest reaches ``promote``; after the last, when ``league > 0``, self-play is added;
* league (``league = L > 0``): every ``snapshot_every`` generations the centre joins a pool of past snapshots
  (the newest ``league_pool`` are kept; the start is the first); each generation plays L of them, drawn
  uniformly from the pool with a generator seeded by (seed, generation).

Held-out curves: each generation (every ``eval_every``) the centre of the search plays every fixed opponent
on E held-out seeds x both sides (the same seeds every generation, a key stream no training generation or
tournament uses), in the same batched rollouts as the candidates. ``best.npz`` is the centre with the best
held-out fitness so far (chosen on those seeds: confirm it with ``urwpg tournament`` on other seeds).

Results folder::

  config.json         settings and run description (a rerun must match them; only generations may change)
  checkpoint.npz      parameters, optimiser state, league pool, stage, best so far (written last, atomically)
  generations.jsonl   one row per generation: fitness, sigma, lr, norms, held-out results, timings, throughput
  policy.npz          the current parameters (a learned policy file: a strategy spec everywhere)
  best.npz            the best held-out centre
  curves.png          fitness, held-out win rate and goal difference per opponent (or the measure)
  report.txt          the run in text

Resuming: a rerun with the same --out continues after the last completed generation; rows of a generation
that was cut off are dropped and that generation is played again (every draw depends only on the seed and
the generation number), so nothing is lost or doubled.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .es import ESSettings, Optimizer, candidates, centered_ranks, es_gradient, perturbations, sigma_at
from .evaluate import match_keys
from .gains import _atomic_write_text, unique_labels
from .train_eval import Evaluator, GenerationOutcome, GenerationPlan, Opponent
from .tune import _append_jsonl, _json_default, _read_jsonl, _write_jsonl

TRAIN_STREAM = 4_000_000  # generation g trains on stream TRAIN_STREAM + g (tune: 0.., tournaments: 2_000_000)
EVAL_STREAM = 5_000_000  # the held-out seeds, the same every generation
CONFIG_FORMAT = "urwpg-train/1"
_RESUMABLE = ("generations",)


@dataclasses.dataclass(frozen=True)
class TrainSettings:
    """What defines a training run (stored in config.json).

    Attributes:
      generations: generations to run (>= 1; a rerun may raise it). es: the evolution strategy.
      seeds: training seeds per opponent per generation (each played on both sides).
      eval_seeds: held-out seeds per fixed opponent (both sides; 0: no held-out curves).
      eval_every: measure the centre every this many generations (and at the last).
      shaping: weight of the progress signal in the fitness (>= 0).
      curriculum: fixed opponents as successive stages (see the module docstring); promote: the held-out
        score share against the newest stage's opponent that moves on, in (0, 1].
      league: snapshots of itself played per generation (0: no self-play). league_weight: their share of the
        fitness. snapshot_every: generations between snapshots. league_pool: snapshots kept.
      seed: seeds the perturbations, the match keys and the league draws.
    """

    generations: int
    es: ESSettings = ESSettings()
    seeds: int = 2
    eval_seeds: int = 16
    eval_every: int = 1
    shaping: float = 0.3
    curriculum: bool = False
    promote: float = 0.6
    league: int = 0
    league_weight: float = 1.0
    snapshot_every: int = 5
    league_pool: int = 32
    seed: int = 0

    def validate(self, num_fixed: int, solo: bool) -> None:
        self.es.validate()
        checks = [
            ("generations", self.generations >= 1, ">= 1"),
            ("seeds", self.seeds >= 1, ">= 1"),
            ("eval_seeds", self.eval_seeds >= 0, ">= 0"),
            ("eval_every", self.eval_every >= 1, ">= 1"),
            ("shaping", self.shaping >= 0 and math.isfinite(self.shaping), ">= 0"),
            ("promote", 0 < self.promote <= 1, "in (0, 1]"),
            ("league", self.league >= 0, ">= 0"),
            ("league_weight", self.league_weight > 0, "> 0"),
            ("snapshot_every", self.snapshot_every >= 1, ">= 1"),
            ("league_pool", self.league_pool >= 1, ">= 1"),
        ]
        for name, ok, rule in checks:
            if not ok:
                raise ValueError(f"train: {name} = {getattr(self, name)!r} must be {rule}")
        if solo and (num_fixed or self.league or self.curriculum):
            raise ValueError(
                "train: a one-team mission has no opponents: drop --opponent, --league and --curriculum"
            )
        if not solo and num_fixed == 0 and self.league == 0:
            raise ValueError("train: give at least one --opponent, or --league N for pure self-play")
        if self.curriculum and num_fixed < 1:
            raise ValueError("train: --curriculum needs the fixed opponents (--opponent, easiest first)")
        if self.curriculum and self.eval_seeds < 1:
            raise ValueError("train: --curriculum promotes on the held-out matches; give --eval-seeds >= 1")

    def as_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["es"] = dataclasses.asdict(self.es)
        return d


@dataclasses.dataclass(frozen=True)
class TrainResult:
    """Outcome of :func:`run_training`.

    Attributes: theta (D,) the final parameters; best_theta, best_fitness, best_generation: the best held-out
    centre; generations_done; history: the generations.jsonl rows; out_dir.
    """

    theta: np.ndarray
    best_theta: np.ndarray
    best_fitness: float
    best_generation: int
    generations_done: int
    history: list[dict[str, Any]]
    out_dir: str


# ------------------------------------------------------------------------------------------------ fitness
def fitness(outcome: GenerationOutcome, weights: np.ndarray, shaping: float) -> np.ndarray:
    """(P,) float64 the weighted mean over opponents of the mean over seeds and sides of
    own - opp + shaping x progress (NaN -> -inf, the worst)."""
    d = outcome.own - outcome.opp + shaping * outcome.progress  # (P, O', S, Z)
    per = d.mean(axis=(2, 3))
    w = np.asarray(weights, np.float64)
    f = per @ (w / w.sum())
    return np.where(np.isnan(f), -np.inf, f)


def held_out(outcome: GenerationOutcome, labels: Sequence[str], shaping: float, solo: bool) -> dict[str, Any]:
    """Per evaluated opponent (label): win/draw/loss rates, goal difference, score share and progress of the
    centre on the held-out seeds (one team: the measure); ``None`` when nothing was measured."""
    if outcome.eval_own.size == 0:
        return {}
    out: dict[str, Any] = {}
    for k, lab in enumerate(labels):
        own, opp, pr = (
            outcome.eval_own[k].ravel(),
            outcome.eval_opp[k].ravel(),
            outcome.eval_progress[k].ravel(),
        )
        d = own - opp
        n = d.size
        row = {
            "n": int(n),
            "goal_diff": float(d.mean()),
            "goal_diff_se": float(d.std(ddof=1) / np.sqrt(n)) if n > 1 else float("nan"),
            "progress": float(pr.mean()),
            "fitness": float((d + shaping * pr).mean()),
        }
        if not solo:
            row.update(
                win_rate=float((d > 0).mean()),
                draw_rate=float((d == 0).mean()),
                loss_rate=float((d < 0).mean()),
                score_share=float(((d > 0) + 0.5 * (d == 0)).mean()),
            )
        out[lab] = row
    return out


# ------------------------------------------------------------------------------------------------ the run
def run_training(
    spec: Any,
    opponents: Sequence[Any],
    settings: TrainSettings,
    out_dir: str,
    evaluator: Evaluator,
    *,
    init_theta: np.ndarray | None = None,
    run_info: dict[str, Any] | None = None,
    progress: bool = True,
    plots: bool = True,
    on_generation: Callable[[int], None] | None = None,
) -> TrainResult:
    """Run (or resume) a training run and write its results folder.

    Args:
      spec: the learner (:class:`strategies.learned.LearnedSpec`). opponents: the fixed opponents
        (:class:`search.loading.Contestant`), easiest first for a curriculum; none in one-team missions.
      settings: see :class:`TrainSettings`. out_dir: the results folder (a run there with the same
        settings is resumed). evaluator: plays a generation (:class:`search.train_eval.LocalEvaluator`, or a
        backend's). init_theta: (D,) start (default: ``spec.init(seed)``). run_info: what else identifies the
        run (mission, match length, opponents' specs), stored in config.json and checked on resume.
      progress: a tqdm bar over generations. plots: write curves.png. on_generation: called after each
        completed generation (tests use it to interrupt a run).
    Raises:
      ValueError: bad settings, or a folder holding a different run.
    """
    solo = spec.mission.num_teams == 1
    settings.validate(len(opponents), solo)
    os.makedirs(out_dir, exist_ok=True)
    paths = {
        k: os.path.join(out_dir, v)
        for k, v in (
            ("config", "config.json"),
            ("ckpt", "checkpoint.npz"),
            ("gens", "generations.jsonl"),
            ("policy", "policy.npz"),
            ("best", "best.npz"),
        )
    }
    theta0 = spec.init(settings.seed) if init_theta is None else np.asarray(init_theta, np.float32)
    if theta0.shape != (spec.num_params,):
        raise ValueError(
            f"train: the start has {theta0.shape} parameters, the policy needs ({spec.num_params},)"
        )
    config = {
        "format": CONFIG_FORMAT,
        "settings": settings.as_dict(),
        "run": run_info or {},
        "policy": {
            "family": spec.arch.family,
            **spec.arch.as_dict(),
            "num_params": spec.num_params,
            "features": spec.signature["names"],
        },
        "start_digest": _digest(theta0),
    }
    opt = Optimizer(settings.es, theta0)
    if os.path.exists(paths["ckpt"]) and os.path.exists(paths["config"]):
        _check_config(paths["config"], config)
        st = _load_checkpoint(paths["ckpt"], opt)
        g0 = st["generation"]
        _write_jsonl(paths["gens"], [r for r in _read_jsonl(paths["gens"]) if r["generation"] < g0])
    else:
        st = {
            "generation": 0,
            "theta": theta0.copy(),
            "stage": 0,
            "best_fitness": -math.inf,
            "best_theta": theta0.copy(),
            "best_generation": -1,
            "pool": [],
            "pool_generations": [],
        }
        if settings.league:
            st["pool"], st["pool_generations"] = [theta0.copy()], [0]
        if os.path.exists(paths["gens"]):
            os.remove(paths["gens"])
    _atomic_write_text(paths["config"], json.dumps(config, indent=2, default=_json_default) + "\n")

    labels = unique_labels([c.label for c in opponents])
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(
            total=settings.generations,
            initial=min(st["generation"], settings.generations),
            desc="generations",
            unit="gen",
        )
    try:
        for g in range(st["generation"], settings.generations):
            row = _generation(g, spec, opponents, labels, settings, evaluator, opt, st, solo)
            _append_jsonl(paths["gens"], [row])
            st["generation"] = g + 1
            _save_checkpoint(paths["ckpt"], st, opt)
            _write_policies(paths, spec, st, {**(run_info or {}), "settings": settings.as_dict()})
            if bar is not None:
                bar.update(1)
                bar.set_postfix(
                    fit=f"{row['fitness_mean']:+.3f}",
                    held=f"{row.get('eval_fitness', float('nan')):+.3f}",
                    stage=row["stage"],
                    mps=f"{row['perturbation_matches_per_second']:.0f}",
                )
            if plots:
                from .report import train_plots

                train_plots(
                    _read_jsonl(paths["gens"]),
                    labels if not solo else ["solo"],
                    os.path.join(out_dir, "curves.png"),
                    solo=solo,
                    measure_name=getattr(spec.mission, "measure_name", "score"),
                )
            if on_generation is not None:
                on_generation(g)
    finally:
        if bar is not None:
            bar.close()
    # Again at the end: a run cut off between its checkpoint and these files (or resumed when complete).
    _write_policies(paths, spec, st, {**(run_info or {}), "settings": settings.as_dict()})
    history = _read_jsonl(paths["gens"])
    result = TrainResult(
        theta=np.asarray(st["theta"]),
        best_theta=np.asarray(st["best_theta"]),
        best_fitness=float(st["best_fitness"]),
        best_generation=int(st["best_generation"]),
        generations_done=int(st["generation"]),
        history=history,
        out_dir=out_dir,
    )
    _atomic_write_text(os.path.join(out_dir, "report.txt"), train_report(result, config, labels, solo))
    return result


def _write_policies(paths: dict[str, str], spec: Any, st: dict[str, Any], info: dict[str, Any]) -> None:
    """policy.npz (the current parameters) and, once a centre was measured, best.npz (the best of them)."""
    from strategies.learned import save_policy

    info = {**info, "generation": st["generation"]}
    save_policy(paths["policy"], spec, st["theta"], {**info, "kind": "current parameters"})
    if st["best_generation"] >= 0:
        save_policy(
            paths["best"],
            spec,
            st["best_theta"],
            {
                **info,
                "kind": "best held-out centre",
                "generation_of_best": st["best_generation"],
                "held_out_fitness": st["best_fitness"],
            },
        )


def active_opponents(stage: int, num_fixed: int, settings: TrainSettings) -> tuple[list[int], bool]:
    """(indices of the fixed opponents played, whether the league plays) at curriculum ``stage``."""
    if not settings.curriculum:
        return list(range(num_fixed)), settings.league > 0
    return list(range(min(stage + 1, num_fixed))), settings.league > 0 and stage >= num_fixed


def final_stage(num_fixed: int, settings: TrainSettings) -> int:
    """The last curriculum stage: with a league, the one after the last fixed opponent."""
    return num_fixed if settings.league > 0 else max(num_fixed - 1, 0)


def league_draw(seed: int, generation: int, pool_size: int, n: int) -> np.ndarray:
    """(n,) indices into the league pool for ``generation`` (uniform, with replacement)."""
    rng = np.random.default_rng([int(seed), int(generation), 7])
    return rng.integers(0, pool_size, size=n)


def _generation(
    g: int,
    spec: Any,
    opponents: Sequence[Any],
    labels: list[str],
    settings: TrainSettings,
    evaluator: Evaluator,
    opt: Optimizer,
    st: dict[str, Any],
    solo: bool,
) -> dict[str, Any]:
    es = settings.es
    fixed, use_league = active_opponents(st["stage"], len(opponents), settings)
    opps = [
        Opponent(
            label=labels[i], policy=opponents[i].policy, params=opponents[i].params, weight=1.0, fixed_index=i
        )
        for i in fixed
    ]
    league_gens: list[int] = []
    if use_league:
        pool = st["pool"]
        idx = league_draw(settings.seed, g, len(pool), settings.league)
        for i in idx:
            league_gens.append(int(st["pool_generations"][i]))
            opps.append(
                Opponent(
                    label=f"self@{st['pool_generations'][i]}",
                    policy=spec.policy,
                    params=spec.params(pool[i]),
                    weight=settings.league_weight / settings.league,
                )
            )
    evaluate_now = settings.eval_seeds > 0 and (g % settings.eval_every == 0 or g == settings.generations - 1)
    n_o = max(len(opps), 1)
    train_keys = np.asarray(match_keys(settings.seed, TRAIN_STREAM + g, n_o * settings.seeds)).reshape(
        n_o, settings.seeds, -1
    )
    eval_opps: tuple[Opponent, ...] = ()
    eval_keys = np.zeros((0, 0, 2), np.uint32)
    if evaluate_now:  # the centre against every fixed opponent, active or not, on the same held-out seeds
        n_fixed = max(len(opponents), 1)
        eval_keys = np.asarray(match_keys(settings.seed, EVAL_STREAM, n_fixed * settings.eval_seeds)).reshape(
            n_fixed, settings.eval_seeds, -1
        )
        eval_opps = (
            (Opponent(label="solo", policy=None, params=None),)
            if solo
            else tuple(
                Opponent(label=labels[i], policy=c.policy, params=c.params, fixed_index=i)
                for i, c in enumerate(opponents)
            )
        )
    plan = GenerationPlan(
        opponents=tuple(opps), train_keys=train_keys, eval_opponents=eval_opps, eval_keys=eval_keys
    )
    sigma = sigma_at(es, g)
    eps = perturbations(settings.seed, g, es.popsize // 2, spec.num_params)
    thetas = candidates(st["theta"], eps, sigma)
    t0 = time.perf_counter()
    outcome = evaluator(thetas, st["theta"], plan)
    seconds = time.perf_counter() - t0
    fit = fitness(outcome, np.array([o.weight for o in opps] or [1.0]), settings.shaping)
    grad = es_gradient(eps, centered_ranks(fit), sigma)
    lr = opt.lr_at(g)
    theta_old = st["theta"]
    st["theta"] = opt.step(theta_old, grad)
    ev = held_out(outcome, ["solo"] if solo else labels, settings.shaping, solo)
    row: dict[str, Any] = {
        "generation": g,
        "stage": st["stage"],
        "opponents": [o.label for o in opps] or ["solo"],
        "league_generations": league_gens,
        "sigma": sigma,
        "lr": lr,
        "fitness_mean": float(np.mean(fit[np.isfinite(fit)])) if np.isfinite(fit).any() else -math.inf,
        "fitness_max": float(fit.max()),
        "fitness_min": float(fit.min()),
        "fitness_std": float(np.std(fit)),
        "grad_norm": float(np.linalg.norm(grad)),
        "theta_norm": float(np.linalg.norm(st["theta"])),
        "update_norm": float(np.linalg.norm(st["theta"] - theta_old)),
    }
    if ev:
        row["eval"] = ev
        row["eval_fitness"] = float(np.mean([v["fitness"] for v in ev.values()]))
        if row["eval_fitness"] > st["best_fitness"]:
            st["best_fitness"], st["best_theta"], st["best_generation"] = (
                row["eval_fitness"],
                theta_old.copy(),
                g,
            )
            row["new_best"] = True
        if settings.curriculum and st["stage"] < final_stage(len(opponents), settings):
            newest = labels[min(st["stage"], len(opponents) - 1)]
            if ev[newest]["score_share"] >= settings.promote:
                st["stage"] += 1
                row["promoted_to"] = st["stage"]
    if settings.league and (g + 1) % settings.snapshot_every == 0:
        st["pool"].append(st["theta"].copy())
        st["pool_generations"].append(g + 1)
        del st["pool"][: -settings.league_pool], st["pool_generations"][: -settings.league_pool]
    trained = int(outcome.own.size)  # candidate matches (the held-out ones of the centre not counted)
    fish = spec.mission.num_teams * spec.mission.fish_per_team
    row.update(
        best_eval_fitness=st["best_fitness"],
        best_generation=st["best_generation"],
        matches=outcome.matches,
        perturbation_matches=trained,
        seconds=seconds,
        perturbation_matches_per_second=trained / max(seconds, 1e-9),
        fish_steps_per_second=outcome.matches * outcome.cycles * fish / max(seconds, 1e-9),
    )
    return row


# ------------------------------------------------------------------------------------------- checkpoints
def _digest(theta: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.asarray(theta, np.float32).tobytes()).hexdigest()[:16]


def _save_checkpoint(path: str, st: dict[str, Any], opt: Optimizer) -> None:
    meta = {k: st[k] for k in ("generation", "stage", "best_fitness", "best_generation", "pool_generations")}
    arrays = {
        "theta": np.asarray(st["theta"], np.float32),
        "best_theta": np.asarray(st["best_theta"], np.float32),
        "pool": (
            np.stack(st["pool"]).astype(np.float32)
            if st["pool"]
            else np.zeros((0, np.asarray(st["theta"]).size), np.float32)
        ),
        "meta": np.frombuffer(json.dumps(meta, default=_json_default).encode(), np.uint8),
    }
    arrays.update({f"opt_{i}": a for i, a in enumerate(opt.leaves())})
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    tmp = f"{path}.tmp"
    with open(tmp, "wb") as fh:
        fh.write(buf.getvalue())
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _load_checkpoint(path: str, opt: Optimizer) -> dict[str, Any]:
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["meta"].tobytes().decode())
    n_opt = sum(1 for k in arrays if k.startswith("opt_"))
    opt.restore([arrays[f"opt_{i}"] for i in range(n_opt)])
    return {
        **meta,
        "theta": arrays["theta"],
        "best_theta": arrays["best_theta"],
        "best_fitness": float(meta["best_fitness"]),
        "pool": list(arrays["pool"]),
    }


def _check_config(path: str, new: dict[str, Any]) -> None:
    with open(path, encoding="utf-8") as fh:
        old = json.load(fh)
    new = json.loads(json.dumps(new, default=_json_default))
    for section in ("settings", "run", "policy"):
        a, b = old.get(section, {}), new.get(section, {})
        for k in sorted(set(a) | set(b)):
            if section == "settings" and k in _RESUMABLE:
                continue
            if a.get(k) != b.get(k):
                raise ValueError(
                    f"train: results folder {os.path.dirname(path)} holds a run with {section}.{k} = "
                    f"{a.get(k)!r}, but this run asks for {b.get(k)!r}; rerun with the same settings "
                    "to resume, or give a new --out"
                )
    if old.get("start_digest") != new.get("start_digest"):
        raise ValueError(
            f"train: results folder {os.path.dirname(path)} holds a run from another start (--init or "
            "--seed); give a new --out"
        )


# ------------------------------------------------------------------------------------------------ report
def train_report(result: TrainResult, config: dict[str, Any], labels: list[str], solo: bool) -> str:
    """A text report: settings, fitness and held-out results per generation, throughput, the files."""
    st, run, pol = config["settings"], config.get("run", {}), config["policy"]
    lines = [
        f"urwpg train: {pol['family']} {pol['hidden']} {pol['activation']}, {pol['num_params']} parameters, "
        f"{len(pol['features'])} features",
        f"  run: {run}",
        f"  settings: {st}",
        f"  generations done: {result.generations_done}",
        "",
    ]
    cols = ["solo"] if solo else labels
    head = "  gen stage  fit-mean  fit-max   sigma      lr  " + "  ".join(f"{c[:14]:>14s}" for c in cols)
    lines += [head + "   (held-out: " + ("measure" if solo else "win% / goal diff") + ")"]
    for h in result.history:
        ev = h.get("eval", {})
        cells = []
        for c in cols:
            v = ev.get(c)
            if v is None:
                cells.append(f"{'-':>14s}")
            elif solo:
                cells.append(f"{v['goal_diff']:14.3f}")
            else:
                cells.append(f"{100 * v['win_rate']:5.1f}% {v['goal_diff']:+6.2f} ")
        lines.append(
            f"  {h['generation']:3d} {h['stage']:5d}  {h['fitness_mean']:+8.3f} {h['fitness_max']:+8.3f} "
            f"{h['sigma']:7.4f} {h['lr']:7.4f}  " + "  ".join(cells)
        )
    later = [h for h in result.history[1:]] or result.history
    if later:
        mps = float(np.median([h["perturbation_matches_per_second"] for h in later]))
        fps = float(np.median([h["fish_steps_per_second"] for h in later]))
        sec = float(np.median([h["seconds"] for h in later]))
        lines += [
            "",
            f"Throughput (median over generations{' after the first' if len(result.history) > 1 else ''}, "
            f"which includes compiling): {mps:,.1f} perturbation-matches/s, {fps:,.0f} fish-steps/s, "
            f"{sec:.1f} s per generation",
        ]
    if result.best_generation >= 0:
        lines.append(
            f"Best held-out centre: generation {result.best_generation}, fitness {result.best_fitness:+.3f} "
            "(best.npz; chosen on the held-out seeds, confirm with urwpg tournament)"
        )
    lines.append("Current parameters: policy.npz (a strategy spec: urwpg tournament policy.npz demo ...)")
    return "\n".join(lines) + "\n"
