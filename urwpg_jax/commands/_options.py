"""Command-line options shared by several ``urwpg`` subcommands (one definition each)."""

from __future__ import annotations

import argparse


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
