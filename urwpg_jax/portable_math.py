"""float32 sine, cosine and arctangent that a C# port computes bit for bit.

XLA's float32 ``sin``/``cos``/``arctan2`` on CPU are the host C library's ``sinf``/``cosf``/``atan2f``, which
are not correctly rounded (glibc 2.36: about 1 % of arguments differ from the float32 rounding of the exact
value) and have no .NET counterpart. These functions evaluate in float64 instead, where XLA calls the C
library's ``sin``/``cos``/``atan2`` (the functions Mono's ``Math.Sin``/``Math.Cos``/``Math.Atan2`` call), and
round to float32, so a strategy exported to C# (``urwpg export``) computes the same values with

    (float)Math.Sin((double)x)    (float)Math.Cos((double)x)    (float)Math.Atan2((double)y, (double)x)

What is guaranteed: the same float32 results on Mono with glibc (both sides call the same double routine).
Elsewhere (.NET on Windows) a last-bit difference of the double routine changes the float32 result only when
the exact value lies within a double ulp of a float32 rounding boundary (about 1 in 10^8 calls).

Needs ``jax_enable_x64`` (set by :mod:`urwpg_jax._xla_setup`, so ``import urwpg_jax`` first).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .state import F32

F64 = jnp.float64


def sin(x: jax.Array) -> jax.Array:
    """(...) float32: sin of float32 ``x`` [rad], evaluated in float64 and rounded."""
    return jnp.sin(jnp.asarray(x, F32).astype(F64)).astype(F32)


def cos(x: jax.Array) -> jax.Array:
    """(...) float32: cos of float32 ``x`` [rad], evaluated in float64 and rounded."""
    return jnp.cos(jnp.asarray(x, F32).astype(F64)).astype(F32)


def tan(x: jax.Array) -> jax.Array:
    """(...) float32: tan of float32 ``x`` [rad] as the float32 quotient :func:`sin` / :func:`cos`, which is
    what a C# port writes (``Sin(x) / Cos(x)``); not the correctly rounded tangent."""
    return sin(x) / cos(x)


def arctan2(y: jax.Array, x: jax.Array) -> jax.Array:
    """(...) float32 [rad] in [-pi, pi]: atan2 of float32 ``y``, ``x``, evaluated in float64 and rounded."""
    return jnp.arctan2(jnp.asarray(y, F32).astype(F64), jnp.asarray(x, F32).astype(F64)).astype(F32)
