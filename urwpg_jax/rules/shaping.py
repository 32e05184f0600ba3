"""Pieces of the missions' dense progress signals (``Mission.progress``): how close things are to where the
task wants them, on a scale of the pool's diagonal.

These are not rules of the original (nothing here changes a match): they give shaped search and evolution
strategies a slope where a mission's own measure is flat (no ball in a pocket, no stage passed yet). Every
mission builds its signal from the same three pieces so the scales agree: :func:`closeness` (a point to a
target), :func:`approach` (the fish to the nearest object still to be handled) and :func:`staged` (a course
of stages, each with a target).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from ..params import FieldGeometry
from ..state import F32

#: Share of a progress signal given to the objects' closeness to their targets; the rest goes to the fish's
#: approach to the objects (so a learner that has not touched anything yet still has a slope).
OBJECT_SHARE = 0.8


def diagonal(field: FieldGeometry) -> jax.Array:
    """() float32 [mm] the pool's diagonal, the distance scale of every progress signal."""
    return F32(float(np.hypot(field.length_x, field.length_z)))


def closeness(points: jax.Array, targets: jax.Array, scale: jax.Array) -> jax.Array:
    """(...,) float32 in [0, 1]: 1 - |points - targets| / scale, clipped at 0.

    points, targets: (..., 2) float32 [mm] (broadcast); scale: () float32 [mm] (:func:`diagonal`).
    """
    d = jnp.sqrt(jnp.sum(jnp.square(points - targets), axis=-1))
    return jnp.clip(F32(1) - d / scale, F32(0), F32(1))


def approach(fish: jax.Array, objects: jax.Array, open_: jax.Array, scale: jax.Array) -> jax.Array:
    """() float32 in [0, 1]: the mean over the fish of their closeness to the nearest object still open
    (1 when none is).

    fish: (F, 2) float32 [mm]; objects: (M, 2) float32 [mm]; open_: (M,) bool; scale: () float32 [mm].
    """
    c = closeness(fish[:, None, :], objects[None, :, :], scale)  # (F, M)
    best = jnp.max(jnp.where(open_[None, :], c, F32(0)), axis=1)
    return jnp.where(jnp.any(open_), jnp.mean(best), F32(1))


def blend(objects: jax.Array, fish: jax.Array) -> jax.Array:
    """(...,) float32: OBJECT_SHARE x the objects' closeness + the rest x the fish's approach."""
    return F32(OBJECT_SHARE) * objects + F32(1 - OBJECT_SHARE) * fish


def staged(done: jax.Array, within: jax.Array, num_stages: int) -> jax.Array:
    """() float32 in [0, 1]: (stages done + progress within the current one) / stages; 1 once all are done.

    done: () int stages completed; within: () float32 in [0, 1] the current stage's closeness.
    """
    d = done.astype(F32)
    return jnp.where(d >= num_stages, F32(1), (d + within) / F32(num_stages))
