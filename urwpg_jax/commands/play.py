"""``urwpg play``: one match between two strategies in the reference adapter, as the original server plays it.

LEFT and RIGHT are strategy files (``path/to/strategy.py`` holding a class ``Strategy``, e.g. the ported
templates in ``strategies/templates/``), C# strategies (a team's ``Strategy.cs`` or its project folder of
``.cs`` files, run unmodified in Mono: see docs/csharp.md) or built-in strategy names with an IStrategy form.
LEFT is strategy
slot 0 and starts on the left half. Prints the score, the winner, the goals, the fouls and any strategy
errors.
"""

from __future__ import annotations

import argparse
import sys

from ._options import add_cycle_timeout, add_mission, add_no_noise, add_physics

NAME = "play"
HELP = "Play one match between two strategies (files or built-in names) and print the result."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("left", metavar="LEFT",
                   help="strategy of slot 0 (starts on the left half): a .py file, a C# strategy (.cs file "
                        "or folder of .cs files) or a built-in name")
    p.add_argument("right", metavar="RIGHT", help="strategy of slot 1: as LEFT")
    add_mission(p)
    p.add_argument("--seconds", type=int, default=None,
                   help="match length in seconds (the original offers 600, 300, 180, 60; default: 600)")
    p.add_argument("--seed", type=int, default=0, help="PRNG seed (pose and observation noise)")
    add_no_noise(p)
    add_physics(p)
    p.add_argument("--render", default=None, metavar="OUT.gif",
                   help="also write an animated GIF of the match")
    p.add_argument("--render-every", type=int, default=5, metavar="K", help="GIF: keep every K-th cycle")
    p.add_argument("--replay", default=None, metavar="OUT.npz", help="also write a replay file")
    add_cycle_timeout(p)


def run(args: argparse.Namespace) -> int:
    from ..reference.match import Match, StrategyError

    match = Match(args.mission, [args.left, args.right], seed=args.seed, noise=not args.no_noise,
                  physics=args.physics, total_seconds=args.seconds,
                  cycle_timeout=getattr(args, "cycle_timeout", None))
    print(f"{match.sim.name}: {match.team_names[0]} (LEFT, slot 0) vs {match.team_names[1]} (RIGHT, slot 1), "
          f"{match.sim.total_seconds} s, seed {args.seed}", file=sys.stderr)
    failure: StrategyError | None = None
    try:
        result, traj = match.run()
    except StrategyError as exc:  # the record of the cycles played is kept
        failure = exc
        result, traj = exc.record if exc.record is not None else match.record()
    finally:
        match.close()  # C# strategies' processes
    print(result.summary())
    meta = {"strategies": [args.left, args.right], "seed": args.seed,
            "extra": {"team_names": list(result.team_names), "adapter": "urwpg_jax.reference.Match"}}
    if args.replay:
        from ..replay import save_replay

        path = save_replay(args.replay, match.sim, traj.states, meta)
        print(f"replay written to {path}")
    if args.render:
        from ..render import render_gif

        path = render_gif(traj.states, match.sim, args.render, every=args.render_every,
                          names=list(result.team_names))
        print(f"animation written to {path}")
    if failure is not None:
        print(f"urwpg play: error: {failure}", file=sys.stderr)
        return 1
    return 0
