"""The evolution strategy of ``urwpg train``: antithetic Gaussian perturbations, centred ranks, optax.

One generation, for a flat parameter vector theta (D,) (float32):

1. eps (P/2, D) ~ N(0, I) from ``jax.random.fold_in(jax.random.PRNGKey(seed), generation)`` (so a generation's
   perturbations depend only on the seed and its number: a resumed run draws the same ones);
   candidates = [theta + sigma eps; theta - sigma eps] (P, D), the antithetic pairs i and i + P/2.
2. Every candidate is scored on the same matches (common random numbers; :mod:`search.train`).
3. Centred ranks (fitness shaping): u_i = rank_i / (P - 1) - 1/2 in [-1/2, 1/2], ties sharing their mean rank
   (many matches end 0-0, and equal fitness must move nothing).
4. ES gradient of the expected fitness: g = sum_i (u_i - u_{i+P/2}) eps_i / (P sigma) (Salimans et al. 2017,
   eq. 2 with antithetic pairs); summed by numpy in a fixed order, so it is the same every time.
5. optax minimises, so it is fed -g: ``updates, state = opt.update(-g, state, theta)`` (Adam with decoupled
   weight decay by default, the learning rate from an optax schedule).

sigma may decay geometrically per generation down to ``sigma_min``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

OPTIMIZERS = ("adamw", "adam", "sgd")
SCHEDULES = ("constant", "cosine", "warmup-cosine")


@dataclasses.dataclass(frozen=True)
class ESSettings:
    """Evolution-strategy settings (stored in the run's config.json).

    Attributes:
      popsize: P candidates per generation (even: antithetic pairs; >= 2).
      sigma: perturbation scale (in parameter units). sigma_decay: per-generation factor in (0, 1].
      sigma_min: floor of the decayed sigma.
      lr: the optimiser's (peak) learning rate. lr_schedule: ``constant``, ``cosine`` (cosine decay to
        ``lr_final`` x lr over ``schedule_steps`` generations) or ``warmup-cosine`` (linear warm-up over
        ``warmup`` generations, then the cosine). lr_final: the cosine's end, a fraction of lr.
      schedule_steps: the schedule's horizon in generations (>= 1).
      optimizer: ``adamw`` (Adam with decoupled weight decay), ``adam`` or ``sgd`` (with momentum 0.9).
      weight_decay: adamw's decay (ignored by the others). seed: seeds the perturbations.
    """

    popsize: int = 64
    sigma: float = 0.02
    sigma_decay: float = 1.0
    sigma_min: float = 0.0
    lr: float = 0.01
    lr_schedule: str = "constant"
    lr_final: float = 0.1
    schedule_steps: int = 100
    warmup: int = 0
    optimizer: str = "adamw"
    weight_decay: float = 0.005
    seed: int = 0

    def validate(self) -> None:
        checks = [
            (
                "popsize",
                self.popsize >= 2 and self.popsize % 2 == 0,
                "an even number >= 2 (antithetic pairs)",
            ),
            ("sigma", self.sigma > 0, "> 0"),
            ("sigma_decay", 0 < self.sigma_decay <= 1, "in (0, 1]"),
            ("sigma_min", 0 <= self.sigma_min <= self.sigma, "in [0, sigma]"),
            ("lr", self.lr > 0, "> 0"),
            ("lr_schedule", self.lr_schedule in SCHEDULES, f"one of {', '.join(SCHEDULES)}"),
            ("lr_final", 0 <= self.lr_final <= 1, "in [0, 1] (a fraction of lr)"),
            ("schedule_steps", self.schedule_steps >= 1, ">= 1"),
            ("warmup", 0 <= self.warmup < self.schedule_steps, "in [0, schedule_steps)"),
            ("optimizer", self.optimizer in OPTIMIZERS, f"one of {', '.join(OPTIMIZERS)}"),
            ("weight_decay", self.weight_decay >= 0, ">= 0"),
        ]
        for name, ok, rule in checks:
            if not ok:
                raise ValueError(f"train: {name} = {getattr(self, name)!r} must be {rule}")


def learning_rate(s: ESSettings) -> Any:
    """The optax schedule of ``s`` (a function of the step count)."""
    import optax

    if s.lr_schedule == "constant":
        return optax.constant_schedule(s.lr)
    if s.lr_schedule == "cosine":
        return optax.cosine_decay_schedule(s.lr, s.schedule_steps, alpha=s.lr_final)
    return optax.warmup_cosine_decay_schedule(
        0.0, s.lr, max(s.warmup, 1), s.schedule_steps, end_value=s.lr * s.lr_final
    )


def make_optimizer(s: ESSettings) -> Any:
    """The optax gradient transformation of ``s``."""
    import optax

    lr = learning_rate(s)
    if s.optimizer == "adamw":
        return optax.adamw(lr, weight_decay=s.weight_decay)
    if s.optimizer == "adam":
        return optax.adam(lr)
    return optax.sgd(lr, momentum=0.9)


def sigma_at(s: ESSettings, generation: int) -> float:
    """The perturbation scale of ``generation``: sigma x sigma_decay^generation, at least sigma_min."""
    return float(max(s.sigma * s.sigma_decay**generation, s.sigma_min))


def perturbations(seed: int, generation: int, half: int, dim: int) -> np.ndarray:
    """(half, dim) float32 standard normal draws of ``generation`` (a pure function of its arguments)."""
    import jax

    key = jax.random.fold_in(jax.random.PRNGKey(seed), generation)
    return np.asarray(jax.random.normal(key, (half, dim), jax.numpy.float32))


def candidates(theta: np.ndarray, eps: np.ndarray, sigma: float) -> np.ndarray:
    """(P, D) float32 the antithetic candidates [theta + sigma eps; theta - sigma eps]."""
    theta = np.asarray(theta, np.float32)
    d = (np.float32(sigma) * np.asarray(eps, np.float32)).astype(np.float32)
    return np.concatenate([theta[None] + d, theta[None] - d]).astype(np.float32)


def centered_ranks(fitness: np.ndarray) -> np.ndarray:
    """(P,) float64 centred ranks in [-1/2, 1/2] (highest fitness +1/2; ties share their mean rank; NaN counts
    as the worst)."""
    f = np.asarray(fitness, np.float64)
    f = np.where(np.isnan(f), -np.inf, f)
    p = f.size
    if p < 2:
        return np.zeros(p)
    order = np.argsort(f, kind="stable")
    ranks = np.empty(p, np.float64)
    ranks[order] = np.arange(p, dtype=np.float64)
    sorted_f = f[order]
    start = 0
    while start < p:  # ties: the mean of their ranks
        end = start + 1
        while end < p and sorted_f[end] == sorted_f[start]:
            end += 1
        if end - start > 1:
            ranks[order[start:end]] = (start + end - 1) / 2.0
        start = end
    return ranks / (p - 1) - 0.5


def es_gradient(eps: np.ndarray, utility: np.ndarray, sigma: float) -> np.ndarray:
    """(D,) float32 ascent direction of the expected utility from antithetic pairs.

    Args: eps (P/2, D) the draws; utility (P,) shaped fitness of [theta + sigma eps; theta - sigma eps].
    """
    eps = np.asarray(eps, np.float64)
    half = eps.shape[0]
    u = np.asarray(utility, np.float64)
    if u.shape != (2 * half,):
        raise ValueError(f"es_gradient: utility of shape {u.shape}, expected ({2 * half},)")
    w = u[:half] - u[half:]
    g = np.sum(w[:, None] * eps, axis=0) / (2 * half * sigma)
    return g.astype(np.float32)


class Optimizer:
    """The optax optimiser of a run with its state, jitted update, and (de)serialisation as arrays."""

    def __init__(self, settings: ESSettings, theta: np.ndarray) -> None:
        import jax

        self.tx = make_optimizer(settings)
        self.schedule = learning_rate(settings)
        self.state = self.tx.init(jax.numpy.asarray(theta, jax.numpy.float32))
        self._treedef = jax.tree_util.tree_structure(self.state)
        tx = self.tx

        def update(grad: Any, state: Any, theta: Any) -> tuple[Any, Any]:
            import optax

            updates, state = tx.update(grad, state, theta)
            return optax.apply_updates(theta, updates), state

        self._update = jax.jit(update)

    def step(self, theta: np.ndarray, ascent: np.ndarray) -> np.ndarray:
        """theta after one step along the ascent direction (optax is fed its negative, a loss gradient)."""
        import jax.numpy as jnp

        new, self.state = self._update(
            -jnp.asarray(ascent, jnp.float32), self.state, jnp.asarray(theta, jnp.float32)
        )
        return np.asarray(new, np.float32)

    def lr_at(self, step: int) -> float:
        return float(self.schedule(step))

    def leaves(self) -> list[np.ndarray]:
        """The state's arrays, in tree order (for a checkpoint)."""
        import jax

        return [np.asarray(x) for x in jax.tree_util.tree_leaves(self.state)]

    def restore(self, leaves: list[np.ndarray]) -> None:
        """Set the state from :meth:`leaves` of the same settings and parameter count.

        Raises: ValueError when the arrays do not fit this optimiser's state.
        """
        import jax
        import jax.numpy as jnp

        ref = jax.tree_util.tree_leaves(self.state)
        if len(ref) != len(leaves) or any(
            np.shape(a) != np.shape(b) for a, b in zip(ref, leaves, strict=True)
        ):
            raise ValueError("train: the checkpoint's optimiser state does not fit this run's optimiser")
        self.state = jax.tree_util.tree_unflatten(
            self._treedef,
            [jnp.asarray(b, dtype=jnp.asarray(a).dtype) for a, b in zip(ref, leaves, strict=True)],
        )
