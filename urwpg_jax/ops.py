"""Small array operations written with ``lax`` directly, for trace time.

``jnp.where`` is a jitted NumPy-style function: every call goes through jit dispatch, argument checking and
dtype promotion while tracing. The collision pass and the rules call it about 900 times per rollout trace;
:func:`where` builds the same ``select`` from ``lax`` ops (0.6 s less of a 19 s striker rollout compile).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax


def where(cond: Any, x: Any, y: Any) -> jax.Array:
    """``jnp.where(cond, x, y)`` (same value, dtype, weak type and shape) for a boolean ``cond``.

    Falls back to ``jnp.where`` where its rules are subtler than a select: a non-boolean condition, or both
    branches weakly typed (Python scalars), whose result stays weakly typed.
    """
    tc, tx, ty = jax.typeof(cond), jax.typeof(x), jax.typeof(y)
    if tc.dtype != np.bool_ or (tx.weak_type and ty.weak_type):
        return jnp.where(cond, x, y)
    dtype = jnp.result_type(x, y)
    shape = np.broadcast_shapes(tc.shape, tx.shape, ty.shape)

    def full(a: Any, aval: Any, dt: Any) -> jax.Array:
        a = a if isinstance(a, jax.Array) else np.asarray(a, dt)
        if aval.dtype != dt:
            a = lax.convert_element_type(a, dt)
        if aval.shape == shape:
            return a if isinstance(a, jax.Array) else jnp.asarray(a)
        return lax.broadcast_in_dim(a, shape, tuple(range(len(shape) - len(aval.shape), len(shape))))

    return lax.select(full(cond, tc, np.dtype(np.bool_)), full(x, tx, dtype), full(y, ty, dtype))
