"""Subcommands of the ``urwpg`` console command: one module each, discovered by :mod:`urwpg_jax.cli`.

A command module defines ``NAME: str``, ``HELP: str``, ``add_arguments(parser)`` and ``run(args) -> int``.
Keep module-level imports light (no JAX work at import) so ``urwpg --help`` stays fast.
"""
