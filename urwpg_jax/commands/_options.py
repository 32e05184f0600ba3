"""Command-line options shared by several ``urwpg`` subcommands (one definition each)."""

from __future__ import annotations

import argparse
from typing import Any


def add_mission(p: argparse.ArgumentParser) -> None:
    """``--mission NAME`` (default match3v3)."""
    p.add_argument("--mission", default="match3v3",
                   help="mission: its registry name (match3v3, rainbow_ball_race, ...), the original's class name "
                        "(Match3V3) or menu name (水球3VS3); see urwpg_jax.missions.names()")


def add_physics(p: argparse.ArgumentParser) -> None:
    """``--physics {urwpg,clean}`` (default urwpg)."""
    p.add_argument("--physics", choices=("urwpg", "clean"), default="urwpg",
                   help="physics variant: the original's (quirks included) or the cleaned one")


def add_no_noise(p: argparse.ArgumentParser, seeded_pairings: bool = False) -> None:
    """``--no-noise``; seeded_pairings: say that every seed of a pairing then plays the same match."""
    extra = " (then every seed of a pairing plays the same match)" if seeded_pairings else ""
    p.add_argument("--no-noise", action="store_true", help=f"switch pose and observation noise off{extra}")


def add_cycle_timeout(p: argparse.ArgumentParser) -> None:
    """``--cycle-timeout SECONDS`` for C# strategies."""
    from ..csharp import DEFAULT_CYCLE_TIMEOUT  # light: no Mono probe

    p.add_argument("--cycle-timeout", type=float, default=DEFAULT_CYCLE_TIMEOUT, metavar="SECONDS",
                   help="C# strategies: seconds one GetDecision may take before the strategy's process is "
                        "killed (a fault: play and compat stop the match, keeping its record)")


def add_search_outputs(p: argparse.ArgumentParser, plots: str) -> None:
    """``--no-progress`` and ``--no-plots`` of the search commands (plots: the files it skips)."""
    p.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    p.add_argument("--no-plots", action="store_true", help=f"skip {plots}")


def add_backend(p: argparse.ArgumentParser) -> None:
    """``--backend {local,ray}``, ``--address`` and ``--workers`` of the commands that play batches of matches
    (:mod:`search.backend`)."""
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="where the batched rollouts run: this machine, or the workers of a Ray cluster (same "
                        "results; needs pip install 'urwpg-jax[cluster]'; see docs/cluster.md)")
    p.add_argument("--address", default=None, metavar="auto|HOST:PORT",
                   help="--backend ray: the cluster's head (auto: the one started here with `ray start`); "
                        "default: $RAY_ADDRESS, else a new local Ray instance on this machine's cores")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="--backend ray: worker processes, one CPU each (default: every CPU of the cluster)")


def open_backend(args: argparse.Namespace) -> Any:
    """The backend the ``--backend`` options name: a context manager, started lazily (a Ray backend connects
    at its first batch of matches and says on stderr how many workers it has)."""
    import sys

    from search.backend import make_backend

    def announce(line: str) -> None:
        print(f"urwpg {args.command}: {line}", file=sys.stderr)

    opts = {} if args.backend == "local" else {"announce": announce}
    return make_backend(args.backend, address=args.address, workers=args.workers, **opts)
