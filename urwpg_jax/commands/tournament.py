"""``urwpg tournament STRAT...``: round robin (or league vs anchors), sides swapped, batched; in a one-team
mission a ranking on the mission's measure, every entrant on the same seeds (:mod:`search.solo`).

Entrants without a batch policy (a C# strategy: a ``.cs`` file or a folder of them; a ``.py`` file holding
only an IStrategy class) play their matches one at a time in the reference Match, on the same match keys;
their results join the same cross table and ratings.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ._options import add_backend, add_cycle_timeout, add_mission, add_no_noise, add_search_outputs, open_backend

NAME = "tournament"
HELP = (
    "Play a round robin (or a league against --anchor opponents) between strategies over many seeds with "
    "sides swapped; write the W/D/L and goal-difference cross table, Bradley-Terry ratings with confidence "
    "intervals, and a heatmap to --out. In a one-team mission: a ranking on the mission's own measure, every "
    "strategy on the same seeds."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "strategies",
        nargs="*",
        default=argparse.SUPPRESS,
        metavar="STRAT",
        help="strategies: names (demo, parametric, striker, demo_3v3...), tuned gains files "
        "(runs/NAME/mean.json), BASE@FILE, C# strategies (Strategy.cs or a folder of .cs files) or "
        "IStrategy .py files (played one match at a time in the reference Match), or LABEL=SPEC to name one "
        "in the tables",
    )
    add_mission(p)
    p.add_argument(
        "--seeds", type=int, default=32, help="seeds per pair, each played twice with sides swapped"
    )
    p.add_argument("--seconds", type=int, default=60, help="match length in seconds")
    p.add_argument(
        "--anchor",
        action="append",
        default=argparse.SUPPRESS,
        metavar="LABEL",
        help="league mode: every strategy plays these anchors only (repeatable; default: round robin)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the match keys")
    p.add_argument(
        "--bootstrap",
        type=int,
        default=200,
        help="bootstrap refits for the rating intervals (0: intervals from the Hessian)",
    )
    p.add_argument("--level", type=float, default=0.95, help="confidence level of the rating intervals")
    p.add_argument(
        "--out",
        required=True,
        default=argparse.SUPPRESS,
        metavar="DIR",
        help="results folder: tournament.json, matches.csv, crosstable.csv, report.txt, heatmap.png",
    )
    p.add_argument(
        "--chunk", type=int, default=0,
        help="matches per batched rollout call (0: all in one call, or with --backend ray an equal share per "
        "worker)",
    )
    p.add_argument(
        "--html-match",
        type=int,
        action="append",
        default=[],
        metavar="K",
        help="afterwards play match K (row K of matches.csv, from 0) again recorded and write "
        "OUT/replays/match_K.npz and match_K.html (the browser viewer); repeatable",
    )
    add_backend(p)
    add_no_noise(p, seeded_pairings=True)
    add_cycle_timeout(p)
    add_search_outputs(p, plots="heatmap.png")


def compile_line(records: list[dict[str, Any]]) -> str:
    """The log line of what the matches compiled in this process: seconds per program (``physics`` once per
    shard size, one ``policy:NAME`` per distinct policy) and the total (:mod:`urwpg_jax.programs`; compiles
    on Ray workers are theirs, not counted here), and where each program came from when the records say."""
    from ..programs import compile_origins, compile_summary

    if not records:
        return "compile: nothing new (every program already compiled in this process)"
    summary = compile_summary(records)
    total = summary.pop("total")
    parts = ", ".join(f"{k} {v:.1f} s" for k, v in summary.items())
    shards = sorted({r["shard"] for r in records if r["program"] == "physics"})
    line = (f"compile: {parts}; total {total:.1f} s over {len(records)} programs"
            + (f" (shard size {', '.join(map(str, shards))})" if shards else ""))
    if any("source" in r for r in records):  # traced, or loaded as stored (urwpg_jax.exported), XLA cache use
        line += f"; from: {compile_origins(records)}"
    return line


def run(args: argparse.Namespace) -> int:
    with open_backend(args) as backend:  # Ray starts at the first batch of matches
        return _run(args, backend)


def _run(args: argparse.Namespace, backend: Any) -> int:
    import urwpg_jax
    from search.gains import unique_labels
    from search.loading import load_strategy
    from search.tournament import run_tournament, schedule, simulator_play_fn

    specs = list(getattr(args, "strategies", None) or [])
    if not specs:
        raise ValueError(
            "tournament: the field of strategies is empty; name at least two (e.g. demo parametric)"
        )
    if args.seconds < 1 or args.seeds < 1:
        raise ValueError(f"tournament: --seconds {args.seconds} and --seeds {args.seeds} must be >= 1")
    if not 0.0 < args.level < 1.0:
        raise ValueError(f"tournament: --level {args.level} must be in (0, 1)")
    mission = urwpg_jax.make(args.mission, total_seconds=args.seconds, noise=False if args.no_noise else None)
    field_ = [load_strategy(s, mission=mission, allow_istrategy=True) for s in specs]
    labels = unique_labels([c.label for c in field_])
    if mission.num_teams == 1:
        if args.html_match:
            raise ValueError("tournament: --html-match applies to two-team missions (a one-team ranking has no "
                             "matches between entrants; record a run with urwpg play --html)")
        return _ranking(args, mission, field_, labels, specs, backend)
    # validate the field, the anchors and the matches to record before any compile
    pairs = schedule(labels, getattr(args, "anchor", None))
    n_matches = 2 * len(pairs) * args.seeds
    bad = [k for k in args.html_match if not 0 <= k < n_matches]
    if bad:
        raise ValueError(
            f"tournament: --html-match {bad[0]} does not exist; this tournament plays matches "
            f"0..{n_matches - 1} (rows of matches.csv)"
        )
    from .. import programs

    n_compiled = len(programs.COMPILE_LOG)
    play_fn = simulator_play_fn(
        mission,
        field_,
        args.seeds,
        mission.match_cycles,
        seed=args.seed,
        chunk=args.chunk or backend.default_chunk(n_matches),
        progress=not args.no_progress,
        cycle_timeout=getattr(args, "cycle_timeout", None),
        backend=backend,
    )
    result = run_tournament(
        labels,
        play_fn,
        args.seeds,
        specs=specs,
        anchors=getattr(args, "anchor", None),
        bootstrap=args.bootstrap,
        level=args.level,
        settings={
            "mission": args.mission,
            "seconds": args.seconds,
            "seed": args.seed,
            "num_cycles": mission.match_cycles,
            "noise": not args.no_noise,
        },
    )
    print(compile_line(programs.compile_log(n_compiled)), file=sys.stderr, flush=True)
    result.save(args.out, plots=not args.no_plots)
    print(result.report(), end="")
    if args.html_match:
        import os

        from search.tournament import record_matches

        from ..replay import write_replay
        from ..viewer import write_html

        replays = record_matches(mission, field_, result, args.html_match, seed=args.seed,
                                 num_cycles=mission.match_cycles)
        for k, rp in zip(args.html_match, replays, strict=True):
            base = os.path.join(args.out, "replays", f"match_{k}")
            write_replay(base + ".npz", rp)
            print(f"wrote {write_html(rp, base + '.html')} and {base}.npz")
    print(
        f"wrote {args.out}/tournament.json, matches.csv, crosstable.csv, report.txt"
        + ("" if args.no_plots else ", heatmap.png")
    )
    return 0


def _ranking(args: argparse.Namespace, mission: object, field_: list, labels: list[str], specs: list[str],
             backend: Any) -> int:
    """A one-team mission: rank the strategies on the mission's measure over the same seeds."""
    from search.solo import run_ranking, simulator_solo_play_fn

    if getattr(args, "anchor", None):
        raise ValueError(f"tournament: --anchor does not apply to {mission.name}, a one-team mission (every "
                         "strategy plays alone on the same seeds)")
    from .. import programs

    n_compiled = len(programs.COMPILE_LOG)
    play_fn = simulator_solo_play_fn(mission, field_, args.seeds, mission.match_cycles, seed=args.seed,
                                     chunk=args.chunk or backend.default_chunk(len(field_) * args.seeds),
                                     progress=not args.no_progress, backend=backend)
    result = run_ranking(labels, play_fn, args.seeds, specs=specs, measure_name=mission.measure_name,
                         bootstrap=args.bootstrap, level=args.level,
                         settings={"mission": args.mission, "seconds": args.seconds, "seed": args.seed,
                                   "num_cycles": mission.match_cycles, "noise": not args.no_noise})
    print(compile_line(programs.compile_log(n_compiled)), file=sys.stderr, flush=True)
    result.save(args.out, plots=not args.no_plots)
    print(result.report(), end="")
    print(f"wrote {args.out}/ranking.json, runs.csv, report.txt" + ("" if args.no_plots else ", ranking.png"))
    return 0
