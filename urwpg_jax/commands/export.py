"""``urwpg export``: write a strategy spec as one self-contained C# ``Strategy.cs`` for the original platform.

The file decides as the spec's JAX policy does (check it with ``urwpg compat Strategy.cs --policy SPEC``);
see :mod:`urwpg_jax.csharp.export` and ``docs/export.md``.
"""

from __future__ import annotations

import argparse
import sys

NAME = "export"
HELP = ("Write a strategy (a built-in name, a tuned gains file, a learned policy) as one self-contained C# "
        "Strategy.cs that the original URWPGSim2D loads and that decides as its JAX policy.")
USES_COMPILE_CACHE = False


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", metavar="SPEC",
                   help="the strategy: a built-in name (striker, demo), a tuned gains file (runs/t1/mean.json, "
                        "striker@runs/t1/best.json) or a learned policy (runs/r1/best.npz, mlp-pose@FILE)")
    p.add_argument("--mission", default="match3v3", help="the mission it plays (its team size and pool)")
    p.add_argument("-o", "--out", default=None, metavar="Strategy.cs",
                   help="the file to write (default: print to standard output)")


def run(args: argparse.Namespace) -> int:
    from ..csharp.export import export_strategy, write_strategy

    if args.out is None:
        sys.stdout.write(export_strategy(args.spec, args.mission))
        return 0
    path = write_strategy(args.spec, args.mission, args.out)
    print(f"wrote {path}: {args.spec} for {args.mission}; check it with: urwpg compat {path} --policy {args.spec} "
          f"--mission {args.mission}", file=sys.stderr)
    return 0
