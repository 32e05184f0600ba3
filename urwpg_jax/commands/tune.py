"""``urwpg tune``: CMA-ES tuning of a strategy's gains against fixed opponents, resumable from --out."""

from __future__ import annotations

import argparse
from typing import Any

from ._options import add_backend, add_mission, add_no_noise, add_search_outputs, open_backend

NAME = "tune"
HELP = (
    "Tune a strategy's gains with CMA-ES against fixed opponents (loss = minus mean goal difference per "
    "match; every candidate plays the same seeds on both sides), or, in a one-team mission, alone (loss = "
    "minus the mission's mean measure). Rerun with the same --out to resume."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_mission(p)
    p.add_argument(
        "--strategy",
        default="parametric",
        help="strategy to tune: a name with gain bounds (parametric = the mission's parametric baseline, "
        "striker in water polo) or a tuned gains file to start from (runs/NAME/mean.json)",
    )
    p.add_argument(
        "--opponent",
        action="append",
        default=argparse.SUPPRESS,
        metavar="SPEC",
        help="fixed opponent; repeat for several (default: demo, the mission's official demo); "
        "names or tuned gains files; none in one-team missions",
    )
    p.add_argument(
        "--generations", type=int, default=20, help="CMA-ES generations (rerun with more to extend)"
    )
    p.add_argument("--popsize", type=int, default=8, help="candidates per generation")
    p.add_argument(
        "--seeds",
        type=int,
        default=4,
        help="match seeds per candidate per generation, each played in both slots against every "
        "opponent (fresh seeds every generation, the same for the whole population)",
    )
    p.add_argument(
        "--final-seeds",
        type=int,
        default=32,
        help="held-out seeds for the final re-evaluation of default, tuned mean and best (0: skip)",
    )
    p.add_argument(
        "--seconds",
        type=int,
        default=60,
        help="match length in seconds (the half-court exchange happens at half time; a tie stays a draw)",
    )
    p.add_argument(
        "--sigma0", type=float, default=0.2, help="initial CMA-ES step as a fraction of each gain's range"
    )
    p.add_argument(
        "--shaping",
        type=float,
        default=0.0,
        help="weight W of the mean progress (Mission.progress in [-1, 1]: in water polo the ball's advance "
        "towards the goal attacked) in the loss -(goal_diff + W * progress); W in [0, 0.5) so a goal "
        "outweighs it. Helps short 0-0 matches",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the CMA-ES sampler and of the match keys")
    p.add_argument(
        "--out",
        required=True,
        default=argparse.SUPPRESS,
        metavar="DIR",
        help="results folder (config, cma state, evaluations.jsonl, mean.json, best.json, plots, "
        "report.txt); an existing search there is resumed",
    )
    p.add_argument(
        "--chunk",
        type=int,
        default=0,
        help="matches per batched rollout call (0: a whole generation in one call, or with --backend ray an "
        "equal share per worker; the final re-evaluation is padded to the same size so nothing recompiles)",
    )
    add_backend(p)
    add_no_noise(p, seeded_pairings=True)
    add_search_outputs(p, plots="fitness.png and gains.png")


def run(args: argparse.Namespace) -> int:
    with open_backend(args) as backend:  # Ray starts at the first batch of matches
        return _run(args, backend)


def _run(args: argparse.Namespace, backend: Any) -> int:
    import dataclasses
    import os

    import urwpg_jax
    from search.evaluate import MatchEvaluator
    from search.loading import gain_space, load_strategy
    from search.solo import SoloEvaluator
    from search.tune import SearchSettings, run_search

    if args.seconds < 1:
        raise ValueError(f"tune: --seconds {args.seconds} must be >= 1")
    mission = urwpg_jax.make(args.mission, total_seconds=args.seconds, noise=False if args.no_noise else None)
    solo = mission.num_teams == 1
    strat = load_strategy(args.strategy, mission=mission)
    given = getattr(args, "opponent", None)
    if solo and given:
        raise ValueError(f"tune: {mission.name} is a one-team mission; it has no opponents (drop --opponent)")
    opponents = [] if solo else [load_strategy(o, mission=mission) for o in (given or ["demo"])]
    space = gain_space(strat.base, mission=mission)
    start = space.from_params(strat.params)
    space.check_inside(start, what=f"tune: the start ({args.strategy})")
    space = dataclasses.replace(space, default=start)
    settings = SearchSettings(
        generations=args.generations,
        popsize=args.popsize,
        num_seeds=args.seeds,
        final_seeds=args.final_seeds,
        sigma0=args.sigma0,
        shaping=args.shaping,
        seed=args.seed,
    )
    settings.validate()
    bar = None
    if not args.no_progress:
        from tqdm.auto import tqdm

        per = 1 if solo else len(opponents) * 2
        bar = tqdm(
            total=(args.generations * (args.popsize + 1) * args.seeds + 3 * args.final_seeds) * per,
            desc="matches",
            unit="match",
            position=1,
            leave=False,
        )
    # One batch shape for every call (generations and the final re-evaluation): one compile (per worker).
    per_generation = (args.popsize + 1) * args.seeds * (1 if solo else len(opponents) * 2)
    chunk = args.chunk or backend.default_chunk(per_generation) or per_generation
    common = dict(seed=args.seed, chunk=chunk, progress=bar.update if bar is not None else None,
                  ball_advance=args.shaping > 0, backend=backend)
    evaluator = (SoloEvaluator(mission, strat, space, mission.match_cycles, **common) if solo else
                 MatchEvaluator(mission, strat, space, opponents, mission.match_cycles, **common))
    run_info = {
        "mission": args.mission,
        "seconds": args.seconds,
        "strategy_spec": args.strategy,
        "opponents": [c.spec for c in opponents],
        "num_cycles": mission.match_cycles,
        "noise": not args.no_noise,
        **({"measure": mission.measure_name} if solo else {}),
    }
    from .. import programs
    from .tournament import compile_line

    n_compiled = len(programs.COMPILE_LOG)
    try:
        result = run_search(
            space,
            evaluator,
            args.out,
            settings,
            strategy=strat.base,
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
    fin = result.final
    if fin and solo:
        print(
            f"tuned mean vs default on {fin['mean']['n_matches']} held-out runs: {mission.measure_name} "
            f"{fin['mean']['goal_diff']:.3f} vs {fin['default']['goal_diff']:.3f}"
        )
    elif fin:
        print(
            f"tuned mean vs default on {fin['mean']['n_matches']} held-out matches: goal diff "
            f"{fin['mean']['goal_diff']:+.3f} vs {fin['default']['goal_diff']:+.3f}, win rate "
            f"{fin['mean']['win_rate']:.1%} vs {fin['default']['win_rate']:.1%}"
        )
    print(
        f"tuned gains: {os.path.join(args.out, 'mean.json')} (answer = distribution mean); "
        f"best candidate: {os.path.join(args.out, 'best.json')}"
    )
    return 0
