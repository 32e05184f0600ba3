"""``urwpg train``: a neural policy trained by an evolution strategy (optax) on batched matches, resumable."""

from __future__ import annotations

import argparse
from typing import Any

from ._options import add_backend, add_mission, add_no_noise, add_search_outputs, open_backend

NAME = "train"
HELP = (
    "Train a neural policy (mlp: gear codes; mlp-pose: target poses run by PoseToPose/Dribble) with an "
    "evolution strategy: antithetic Gaussian perturbations, centred ranks, the gradient fed to an optax "
    "optimiser; every candidate plays the same seeds on both sides against the opponents (fixed, a "
    "curriculum, a league of its own snapshots), or alone in a one-team mission. Rerun with the same --out "
    "to resume."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission(p)
    p.add_argument(
        "--policy",
        default="mlp",
        choices=("mlp", "mlp-pose"),
        help="policy family: mlp (outputs gear codes) or mlp-pose (a target point, direction and mode "
        "per fish, executed by PoseToPose / Dribble / a steer)",
    )
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64], metavar="H", help="hidden layer widths")
    p.add_argument("--activation", default="relu", choices=("relu", "tanh"), help="hidden activation")
    p.add_argument(
        "--init",
        default=None,
        metavar="FILE",
        help="start from a learned policy file of the same architecture (default: fresh weights)",
    )
    p.add_argument(
        "--opponent",
        action="append",
        default=argparse.SUPPRESS,
        metavar="SPEC",
        help="fixed opponent (repeat; easiest first with --curriculum): names, tuned gains files, learned "
        "policy files; none in one-team missions",
    )
    p.add_argument(
        "--curriculum",
        action="store_true",
        help="opponents as stages: play the first, add the next once the held-out score share against "
        "the newest reaches --promote, then (with --league) self-play",
    )
    p.add_argument(
        "--promote", type=float, default=0.6, help="curriculum: score share that moves on, in (0, 1]"
    )
    p.add_argument(
        "--league",
        type=int,
        default=0,
        metavar="L",
        help="self-play: snapshots of itself played per generation (0: none)",
    )
    p.add_argument(
        "--league-weight", type=float, default=1.0, help="the league's share of the fitness (in all)"
    )
    p.add_argument("--snapshot-every", type=int, default=5, help="generations between league snapshots")
    p.add_argument("--league-pool", type=int, default=32, help="league snapshots kept (the newest)")
    p.add_argument("--generations", type=int, default=50, help="generations (rerun with more to extend)")
    p.add_argument(
        "--popsize", type=int, default=64, help="perturbations per generation (even: antithetic pairs)"
    )
    p.add_argument("--sigma", type=float, default=0.02, help="perturbation scale")
    p.add_argument("--sigma-decay", type=float, default=1.0, help="sigma factor per generation, in (0, 1]")
    p.add_argument("--sigma-min", type=float, default=0.0, help="floor of the decayed sigma")
    p.add_argument("--optimizer", default="adamw", choices=("adamw", "adam", "sgd"), help="optax optimiser")
    p.add_argument("--lr", type=float, default=0.01, help="(peak) learning rate")
    p.add_argument(
        "--lr-schedule",
        default="constant",
        choices=("constant", "cosine", "warmup-cosine"),
        help="optax learning-rate schedule",
    )
    p.add_argument(
        "--lr-final", type=float, default=0.1, help="cosine schedules: final lr as a fraction of --lr"
    )
    p.add_argument(
        "--schedule-steps",
        type=int,
        default=0,
        help="cosine schedules: horizon in generations (0: --generations of the first run)",
    )
    p.add_argument("--warmup", type=int, default=0, help="warmup-cosine: warm-up generations")
    p.add_argument("--weight-decay", type=float, default=0.005, help="adamw: decoupled weight decay")
    p.add_argument(
        "--seeds",
        type=int,
        default=2,
        help="match seeds per opponent per generation, each played on both sides (the same for every "
        "perturbation: common random numbers; fresh every generation)",
    )
    p.add_argument(
        "--eval-seeds",
        type=int,
        default=16,
        help="held-out seeds per fixed opponent (both sides) on which the centre is measured (0: none)",
    )
    p.add_argument("--eval-every", type=int, default=1, help="measure the centre every this many generations")
    p.add_argument("--seconds", type=int, default=60, help="match length in seconds")
    p.add_argument(
        "--shaping",
        type=float,
        default=0.3,
        help="weight W of the mean progress (Mission.progress in [-1, 1]; water polo: the ball's advance "
        "towards the goal attacked) in the fitness goal_diff + W * progress",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the initial weights, perturbations and match keys"
    )
    p.add_argument(
        "--chunk", type=int, default=0, help="matches per batched rollout call (0: each call whole)"
    )
    p.add_argument(
        "--out",
        required=True,
        default=argparse.SUPPRESS,
        metavar="DIR",
        help="results folder (config, checkpoint, generations.jsonl, policy.npz, best.npz, curves.png, "
        "report.txt); a run there is resumed",
    )
    add_backend(p)
    add_no_noise(p, seeded_pairings=True)
    add_search_outputs(p, plots="curves.png")


def run(args: argparse.Namespace) -> int:
    with open_backend(args) as backend:  # Ray starts at the first batch of matches
        return _run(args, backend)


def _run(args: argparse.Namespace, backend: Any) -> int:
    import os

    import urwpg_jax
    from search.es import ESSettings
    from search.loading import load_strategy
    from search.train import TrainSettings, run_training
    from search.train_eval import LocalEvaluator
    from strategies.learned import Architecture, learned, load_policy

    if args.seconds < 1:
        raise ValueError(f"train: --seconds {args.seconds} must be >= 1")
    mission = urwpg_jax.make(args.mission, total_seconds=args.seconds, noise=False if args.no_noise else None)
    solo = mission.num_teams == 1
    given = list(getattr(args, "opponent", None) or [])
    if solo and given:
        raise ValueError(
            f"train: {mission.name} is a one-team mission; it has no opponents (drop --opponent)"
        )
    if not solo and not given and not args.league:
        given = ["demo"]
    opponents = [load_strategy(o, mission=mission) for o in given]
    spec = learned(
        Architecture(family=args.policy, hidden=tuple(args.hidden), activation=args.activation), mission
    )
    init = None
    if args.init:
        ls, init, _ = load_policy(args.init, mission, family=args.policy)
        if ls is not spec:
            raise ValueError(
                f"train: --init {args.init} holds a {ls.arch} policy; this run trains {spec.arch} "
                "(give the same --hidden and --activation)"
            )
    es = ESSettings(
        popsize=args.popsize,
        sigma=args.sigma,
        sigma_decay=args.sigma_decay,
        sigma_min=args.sigma_min,
        lr=args.lr,
        lr_schedule=args.lr_schedule,
        lr_final=args.lr_final,
        schedule_steps=args.schedule_steps or args.generations,
        warmup=args.warmup,
        optimizer=args.optimizer,
        weight_decay=args.weight_decay,
        seed=args.seed,
    )
    settings = TrainSettings(
        generations=args.generations,
        es=es,
        seeds=args.seeds,
        eval_seeds=args.eval_seeds,
        eval_every=args.eval_every,
        shaping=args.shaping,
        curriculum=args.curriculum,
        promote=args.promote,
        league=args.league,
        league_weight=args.league_weight,
        snapshot_every=args.snapshot_every,
        league_pool=args.league_pool,
        seed=args.seed,
    )
    cfg_path = os.path.join(args.out, "config.json")
    if args.schedule_steps == 0 and os.path.exists(cfg_path):  # a resumed run keeps its schedule's horizon
        import json

        with open(cfg_path, encoding="utf-8") as fh:
            old = json.load(fh).get("settings", {}).get("es", {})
        if "schedule_steps" in old:
            import dataclasses

            settings = dataclasses.replace(
                settings, es=dataclasses.replace(es, schedule_steps=old["schedule_steps"])
            )
    settings.validate(len(opponents), solo)
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        bar = tqdm(desc="matches", unit="match", position=1, leave=False)
    evaluator = LocalEvaluator(
        mission,
        spec,
        mission.match_cycles,
        chunk=args.chunk or backend.default_chunk(args.popsize * max(len(opponents), 1) * args.seeds) or None,
        progress=bar.update if bar is not None else None,
        backend=None if args.backend == "local" else backend,
    )
    run_info = {
        "mission": args.mission,
        "seconds": args.seconds,
        "num_cycles": mission.match_cycles,
        "opponents": [c.spec for c in opponents],
        "noise": not args.no_noise,
        "init": args.init,
        **({"measure": mission.measure_name} if solo else {}),
    }
    from .. import programs
    from .tournament import compile_line

    n_compiled = len(programs.COMPILE_LOG)
    try:
        result = run_training(
            spec,
            opponents,
            settings,
            args.out,
            evaluator,
            init_theta=init,
            run_info=run_info,
            progress=not args.no_progress,
            plots=not args.no_plots,
        )
    finally:
        if bar is not None:
            bar.close()
    with open(os.path.join(args.out, "report.txt"), encoding="utf-8") as fh:
        print(fh.read(), end="")
    print(compile_line(programs.compile_log(n_compiled)))
    print(
        f"learned policy: {os.path.join(args.out, 'policy.npz')} (current), "
        f"{os.path.join(args.out, 'best.npz')} (best held-out centre, generation {result.best_generation})"
    )
    return 0
