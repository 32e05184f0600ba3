"""JAX's persistent compilation cache for the ``urwpg`` commands.

A faithful rollout compiles for about 20 s per new (mission, strategies, batch, cycles) shape; the cache keeps
the compiled program on disk, so running the same command again (another tuning run, the same tournament, a
resumed search) starts in a second or two. JAX keys each entry on the program, the jax/jaxlib versions and the
``XLA_FLAGS`` in force, so the faithful-mode flags (spec section 12) can never mix with ``URWPG_FAST_MATH``.

Where: ``$URWPG_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/urwpg-jax/xla`` (``~/.cache/urwpg-jax/xla``). Set
``URWPG_CACHE_DIR=off`` to disable it. ``urwpg bench`` never uses it (it measures cold compiles).
"""

from __future__ import annotations

import os
from pathlib import Path

OFF_VALUES = ("", "0", "off", "none", "false")


def cache_dir() -> Path | None:
    """The cache folder the commands use, or None when ``URWPG_CACHE_DIR`` switches the cache off."""
    env = os.environ.get("URWPG_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in OFF_VALUES else Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "urwpg-jax" / "xla"


def enable(path: str | os.PathLike[str] | None = None, min_compile_seconds: float = 1.0) -> Path | None:
    """Turn on the persistent compilation cache (idempotent); returns the folder, or None when switched off.

    Args:
      path: the folder (default :func:`cache_dir`). min_compile_seconds: programs that compile faster than
        this are not stored (JAX's own default; the rollouts take far longer).
    Raises:
      ValueError: the folder cannot be created (the message names it and the variable that moves it).
    """
    import jax

    folder = Path(path).expanduser() if path is not None else cache_dir()
    if folder is None:
        return None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValueError(
            f"cannot create the compilation cache folder {str(folder)!r} ({exc}); set URWPG_CACHE_DIR to a "
            "writable folder, or URWPG_CACHE_DIR=off to run without the cache"
        ) from exc
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_seconds))
    return folder
