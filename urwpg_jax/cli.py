"""The ``urwpg`` console command. Subcommands live in :mod:`urwpg_jax.commands`, one module each."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from . import __version__, commands, compile_cache


def _command_modules() -> list:
    mods = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        mod = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(mod, "NAME") and hasattr(mod, "run"):
            mods.append(mod)
    return mods


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="urwpg",
        description="Faithful, batched JAX simulator of URWPGSim2D robotic-fish water polo, for strategy search.",
        epilog="Compiled programs are cached on disk (urwpg_jax.compile_cache): $URWPG_CACHE_DIR, default "
               "~/.cache/urwpg-jax/xla; URWPG_CACHE_DIR=off switches the cache off. Batched rollouts use one host "
               "CPU device per core (XLA_FLAGS=--xla_force_host_platform_device_count=N sets another count).",
    )
    parser.add_argument("--version", action="version", version=f"urwpg-jax {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _command_modules():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP,
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run, _uses_cache=getattr(mod, "USES_COMPILE_CACHE", True),
                       _own_devices=getattr(mod, "MANAGES_DEVICES", False))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "_run", None):
        parser.print_help()
        return 0
    try:
        if not getattr(args, "_own_devices", False):
            # One host CPU device per core, so rollouts split their batch across all cores (XLA's CPU ops
            # run on one core each). Before JAX starts; an XLA_FLAGS device count of the user's wins.
            from ._xla_setup import _backend_initialised, set_host_device_count

            if not _backend_initialised():
                set_host_device_count(os.cpu_count() or 1)
        if getattr(args, "_uses_cache", True):
            compile_cache.enable()
        return int(args._run(args) or 0)
    except (ValueError, FileNotFoundError) as exc:  # user errors: say what to do, no traceback
        print(f"urwpg {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
