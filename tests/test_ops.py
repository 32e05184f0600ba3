"""urwpg_jax.ops.where: the trace-time select must be jnp.where exactly (value, dtype, weak type, shape)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from urwpg_jax.ops import where

C = np.array([True, False, True])
F = np.array([1.5, -2.0, 3.25], np.float32)

CASES = [
    (C, F, np.float32(0)),  # array and a NumPy scalar
    (C, F, 0.0),  # a Python scalar adopts the array's dtype
    (C, 1.0, F),
    (C, np.int32(1), np.array([1, 2, 3], np.int32)),
    (C[0], F, F * 2),  # scalar condition
    (C[:, None], F[None], np.zeros((3, 3), np.float32)),  # broadcasting to (3, 3)
    (C, True, C),
    (C, np.float32(2), np.float64(1.0)),  # promotion to float64
    (C, 1.0, 2.0),  # both weak: falls back to jnp.where (result stays weak)
    (np.array([1, 0, 2]), F, F),  # non-boolean condition: falls back too
]


@pytest.mark.parametrize("args", CASES)
def test_where_is_jnp_where(args: tuple) -> None:
    want, got = jnp.where(*args), where(*args)
    assert jax.typeof(got) == jax.typeof(want)
    np.testing.assert_array_equal(np.asarray(got), np.asarray(want))
    # traced, with weakly typed tracers as well
    jw = jax.jit(lambda *a: jnp.where(*a))(*args)
    jg = jax.jit(lambda *a: where(*a))(*args)
    assert jax.typeof(jg) == jax.typeof(jw)
    np.testing.assert_array_equal(np.asarray(jg), np.asarray(jw))


def test_where_of_a_weak_tracer_and_an_array() -> None:
    def f(x: jax.Array) -> tuple[jax.Array, jax.Array]:
        w = jnp.asarray(2.0)  # weakly typed
        return jnp.where(C, x, w), where(C, x, w)

    a, b = jax.jit(f)(F)
    assert jax.typeof(a) == jax.typeof(b)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
