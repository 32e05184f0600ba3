"""Shared plumbing of the demo templates: constant-shaped decisions built from a per-fish table."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from urwpg_jax.state import I32


def fill(f: int, vcode: int, tcode: int) -> jax.Array:
    """(f, 2) int32 decisions, every fish ``[vcode, tcode]``."""
    return jnp.tile(jnp.array([[vcode, tcode]], I32), (f, 1))
