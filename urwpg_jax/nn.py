"""Small neural networks for learned policies, with a forward pass whose float32 arithmetic is fixed.

A learned strategy exported to C# (issue 15) must take the same decisions as the JAX policy, so every
operation here has one specified order and rounding:

* :func:`dense`: ``y[j] = (((b[j] + x[0]*w[0, j]) + x[1]*w[1, j]) + ... + x[n-1]*w[n-1, j])``, one float32
  product and one float32 sum per term, in input order. It is written as that chain of elementwise ops, not
  as ``jnp.dot`` (whose blocked, vectorised summation order is XLA's and Eigen's choice). The project's XLA
  flags (:mod:`urwpg_jax._xla_setup`) forbid FMA contraction and reassociation, so the chain is evaluated
  exactly as written. In C#: ``float acc = b[j]; for (i...) acc = (float)(acc + (float)(x[i] * w[i, j]));``
  (the casts force float rounding on runtimes that keep x87 extended precision).
* activations: ``relu`` (``max(x, 0)``, exact) or ``tanh`` (``Math.Tanh`` in double, rounded to float32; the
  double results of XLA and .NET agree to within an ulp of double, so a float32 result can only differ
  when the exact value lies within ~1e-16 of a float32 rounding boundary).
* :func:`to_code`: a network output ``o`` to a gear code ``clip(floor(o * 7 + 7.5), 0, 14)`` (float32 product,
  float32 sum, floor): o = 0 is the middle code 7, o = +-1 the ends.

Parameters are a dict ``{"w0": (n0, n1), "b0": (n1,), "w1": ..., ...}`` of float32 arrays;
:class:`ParamLayout` maps it to and from one flat vector (the order the evolution strategy perturbs and the
policy file stores): ``w0`` row-major, ``b0``, ``w1``, ``b1``, ...
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .state import F32

ACTIVATIONS = ("relu", "tanh")
CODE_MAX = 14  # gear codes 0..14 (the tables' last entry, 15, is the clamp's limit, not a gear of its own)


def dense(x: jax.Array, w: jax.Array, b: jax.Array) -> jax.Array:
    """A fully connected layer with a fixed summation order (see the module docstring).

    Args:
      x: (..., n_in) float32. w: (n_in, n_out) float32. b: (n_out,) float32.
    Returns:
      (..., n_out) float32.
    """
    x, w, b = jnp.asarray(x, F32), jnp.asarray(w, F32), jnp.asarray(b, F32)
    acc = jnp.broadcast_to(b, x.shape[:-1] + b.shape)
    for i in range(x.shape[-1]):
        acc = acc + x[..., i : i + 1] * w[i]
    return acc


def activate(x: jax.Array, activation: str) -> jax.Array:
    """``relu`` or ``tanh`` (double tanh rounded to float32) of a float32 array."""
    if activation == "relu":
        return jnp.maximum(x, F32(0))
    if activation == "tanh":
        return jnp.tanh(x.astype(jnp.float64)).astype(F32)
    raise ValueError(f"activation {activation!r} must be one of {ACTIVATIONS}")


def mlp(params: dict[str, jax.Array], x: jax.Array, activation: str = "relu") -> jax.Array:
    """A multilayer perceptron: :func:`dense` layers with ``activation`` between them, a linear output.

    Args:
      params: ``{"w0", "b0", ..., "w{L-1}", "b{L-1}"}`` (L layers). x: (..., n_in) float32.
    Returns:
      (..., n_out) float32.
    """
    n = len(params) // 2
    h = jnp.asarray(x, F32)
    for i in range(n):
        # The barrier makes XLA compute each layer's input once: a dense layer reads every column of it in
        # an elementwise chain, and XLA's fusion would otherwise recompute the previous layer inside each
        # reader (measured: up to 10x the cost). Values are unchanged.
        h = dense(jax.lax.optimization_barrier(h), params[f"w{i}"], params[f"b{i}"])
        if i < n - 1:
            h = activate(h, activation)
    return jax.lax.optimization_barrier(h)


def to_code(o: jax.Array) -> jax.Array:
    """(...) float32 network outputs -> (...) int32 gear codes ``clip(floor(o * 7 + 7.5), 0, 14)``."""
    c = jnp.floor(jnp.asarray(o, F32) * F32(7) + F32(7.5))
    return jnp.clip(c, F32(0), F32(CODE_MAX)).astype(jnp.int32)


@dataclasses.dataclass(frozen=True)
class ParamLayout:
    """Where each parameter array lives in the flat vector.

    Attributes:
      names: array names in flat order (``w0, b0, w1, b1, ...``). shapes: their shapes.
    """

    names: tuple[str, ...]
    shapes: tuple[tuple[int, ...], ...]

    @classmethod
    def for_mlp(cls, sizes: Sequence[int]) -> ParamLayout:
        """The layout of an MLP with layer widths ``sizes`` = (inputs, hidden..., outputs)."""
        sizes = [int(s) for s in sizes]
        if len(sizes) < 2 or min(sizes) < 1:
            raise ValueError(f"MLP layer sizes {sizes} must be at least (inputs, outputs), all >= 1")
        names: list[str] = []
        shapes: list[tuple[int, ...]] = []
        for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            names += [f"w{i}", f"b{i}"]
            shapes += [(a, b), (b,)]
        return cls(tuple(names), tuple(shapes))

    @property
    def sizes(self) -> tuple[int, ...]:
        """Per-array element counts."""
        return tuple(int(np.prod(s)) for s in self.shapes)

    @property
    def size(self) -> int:
        """D, the length of the flat vector."""
        return int(sum(self.sizes))

    def unflatten(self, flat: Any) -> dict[str, Any]:
        """(..., D) flat vector(s) (numpy or JAX) -> the parameter dict, each array with the leading axes."""
        lead = flat.shape[:-1]
        if flat.shape[-1] != self.size:
            raise ValueError(f"parameter vector of length {flat.shape[-1]}, expected {self.size}")
        out, start = {}, 0
        for name, shape, n in zip(self.names, self.shapes, self.sizes, strict=True):
            out[name] = flat[..., start : start + n].reshape(*lead, *shape)
            start += n
        return out

    def flatten(self, params: dict[str, Any]) -> np.ndarray:
        """The parameter dict (unbatched) -> (D,) float32 numpy vector."""
        missing = set(self.names) - set(params)
        if missing:
            raise ValueError(f"parameters lack arrays {sorted(missing)}; expected {list(self.names)}")
        parts = []
        for name, shape in zip(self.names, self.shapes, strict=True):
            a = np.asarray(params[name], np.float32)
            if a.shape != shape:
                raise ValueError(f"parameter array {name} has shape {a.shape}, expected {shape}")
            parts.append(a.reshape(-1))
        return np.concatenate(parts)


def init_mlp(layout: ParamLayout, seed: int, output_scale: float = 0.1) -> np.ndarray:
    """(D,) float32 initial parameters: weights N(0, 1/fan_in) (the last layer times ``output_scale``, so the
    first policies act near the middle codes), biases 0. numpy's PCG64 from ``seed``: the same on every
    machine."""
    rng = np.random.default_rng(seed)
    parts = []
    n_layers = len(layout.names) // 2
    for name, shape in zip(layout.names, layout.shapes, strict=True):
        if name.startswith("w"):
            scale = 1.0 / np.sqrt(shape[0]) * (output_scale if name == f"w{n_layers - 1}" else 1.0)
            parts.append((rng.standard_normal(shape) * scale).astype(np.float32).reshape(-1))
        else:
            parts.append(np.zeros(shape, np.float32).reshape(-1))
    return np.concatenate(parts)
