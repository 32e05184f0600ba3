"""``urwpg play``: one match in the reference adapter, as the original server plays it.

The strategies are strategy files (``path/to/strategy.py`` holding a class ``Strategy``, e.g. the ported
templates in ``strategies/templates/``), built-in strategy names or tuned gains files: two for a two-team
mission (the first is strategy slot 0 and starts on the left half), one for a one-team mission. Prints the
score, the winner, the scoring events, the fouls, the mission's own measure and any strategy errors.
"""

from __future__ import annotations

import argparse
import sys

from ._options import add_mission, add_no_noise, add_physics

NAME = "play"
HELP = "Play one match (two strategies, or one in a one-team mission) and print the result."


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("strategies", metavar="STRATEGY", nargs="+",
                   help="one strategy per team: a .py file, a built-in name or a tuned gains file; in a two-team "
                        "mission the first is slot 0 (it starts on the left half)")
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
    p.add_argument("--html", default=None, metavar="OUT.html",
                   help="also write the browser viewer of the match (one self-contained HTML file)")


def run(args: argparse.Namespace) -> int:
    from ..reference.match import Match, StrategyError

    match = Match(args.mission, list(args.strategies), seed=args.seed, noise=not args.no_noise,
                  physics=args.physics, total_seconds=args.seconds)
    if match.num_teams == 2:
        who = f"{match.team_names[0]} (LEFT, slot 0) vs {match.team_names[1]} (RIGHT, slot 1)"
    else:
        who = match.team_names[0]
    print(f"{match.sim.name}: {who}, {match.sim.total_seconds} s, seed {args.seed}", file=sys.stderr)
    failure: StrategyError | None = None
    try:
        result, traj = match.run()
    except StrategyError as exc:  # the record of the cycles played is kept
        failure = exc
        result, traj = exc.record if exc.record is not None else match.record()
    print(result.summary())
    meta = {"strategies": list(args.strategies), "seed": args.seed,
            "extra": {"team_names": list(result.team_names), "adapter": "urwpg_jax.reference.Match"}}
    html = getattr(args, "html", None)  # callers building the Namespace themselves may leave it out
    if args.replay or html:
        from ..replay import from_trajectory, write_replay

        replay = from_trajectory(traj.states, match.sim, meta, decisions=traj.issued)
        if args.replay:
            print(f"replay written to {write_replay(args.replay, replay)}")
        if html:
            from ..viewer import write_html

            print(f"viewer written to {write_html(replay, html)}")
    if args.render:
        from ..render import render_gif

        path = render_gif(traj.states, match.sim, args.render, every=args.render_every,
                          names=list(result.team_names))
        print(f"animation written to {path}")
    if failure is not None:
        print(f"urwpg play: error: {failure}", file=sys.stderr)
        return 1
    return 0
