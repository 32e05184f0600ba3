"""The searchable gains of a strategy: a flat, bounded vector view of a policy-parameter pytree.

CMA-ES works on a flat vector; strategies keep their gains as a pytree of arrays. :class:`GainSpace` maps
between them, names every scalar (``"kick/gain[1]"``-style paths) so a tuned file is readable and robust to
leaf order, and carries the box bounds. Gains whose lower and upper bounds are equal are held fixed.
"""

from __future__ import annotations

import dataclasses
import json
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

TUNED_FORMAT = "urwpg-tuned-gains/1"


def _leaves_with_names(tree: Any) -> tuple[list[str], list[np.ndarray], Any]:
    """Flatten ``tree`` into (leaf names, numpy leaves, treedef); names are JAX key paths."""
    import jax

    flat, treedef = jax.tree_util.tree_flatten_with_path(tree)
    names, leaves = [], []
    for path, leaf in flat:
        name = jax.tree_util.keystr(path, simple=True, separator="/") if path else "gains"
        names.append(name)
        leaves.append(np.asarray(leaf))
    return names, leaves, treedef


def _scalar_names(leaf_name: str, shape: tuple[int, ...]) -> list[str]:
    if shape == ():
        return [leaf_name]
    return [f"{leaf_name}[{','.join(str(i) for i in idx)}]" for idx in np.ndindex(*shape)]


@dataclasses.dataclass(frozen=True)
class GainSpace:
    """A box of gains around a strategy's defaults.

    Attributes:
      names: (D,) one name per scalar gain, in flattening order.
      default: (D,) float64 the strategy's default gains (the search start).
      lower, upper: (D,) float64 box bounds, ``lower <= default <= upper``.
      integer: (D,) bool gains stored as integers (rounded when a vector is turned back into params).
      treedef, shapes, dtypes: how to rebuild the parameter pytree.
    """

    names: tuple[str, ...]
    default: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    integer: np.ndarray
    treedef: Any
    shapes: tuple[tuple[int, ...], ...]
    dtypes: tuple[np.dtype, ...]

    @classmethod
    def from_pytrees(cls, default: Any, lower: Any, upper: Any) -> GainSpace:
        """Build the space from three pytrees of the same structure (defaults and box bounds).

        Raises:
          ValueError: when the structures differ, a bound is not finite, ``lower > upper``, or a default lies
            outside its bounds (the message names the gain).
        """
        names, d_leaves, treedef = _leaves_with_names(default)
        _, lo_leaves, lo_def = _leaves_with_names(lower)
        _, up_leaves, up_def = _leaves_with_names(upper)
        if lo_def != treedef or up_def != treedef:
            raise ValueError("gain bounds: lower and upper must have the same structure as the default gains")
        scalar_names: list[str] = []
        for name, leaf, lo, up in zip(names, d_leaves, lo_leaves, up_leaves, strict=True):
            if lo.shape != leaf.shape or up.shape != leaf.shape:
                raise ValueError(
                    f"gain bounds for '{name}': shape {lo.shape}/{up.shape}, expected {leaf.shape}"
                )
            scalar_names += _scalar_names(name, leaf.shape)
        space = cls(
            names=tuple(scalar_names),
            default=np.concatenate([x.ravel() for x in d_leaves]).astype(np.float64)
            if d_leaves
            else np.zeros(0),
            lower=np.concatenate([x.ravel() for x in lo_leaves]).astype(np.float64)
            if d_leaves
            else np.zeros(0),
            upper=np.concatenate([x.ravel() for x in up_leaves]).astype(np.float64)
            if d_leaves
            else np.zeros(0),
            integer=np.concatenate([np.full(x.size, np.issubdtype(x.dtype, np.integer)) for x in d_leaves])
            if d_leaves
            else np.zeros(0, bool),
            treedef=treedef,
            shapes=tuple(x.shape for x in d_leaves),
            dtypes=tuple(x.dtype for x in d_leaves),
        )
        if space.dim == 0:
            raise ValueError("gain space: the strategy has no gains to tune (its default params are empty)")
        bad = ~(np.isfinite(space.lower) & np.isfinite(space.upper))
        if bad.any():
            raise ValueError(
                f"gain bounds: '{space.names[int(np.argmax(bad))]}' has a non-finite bound; "
                "give finite lower and upper bounds for every gain"
            )
        inverted = space.lower > space.upper
        if inverted.any():
            i = int(np.argmax(inverted))
            raise ValueError(
                f"gain bounds: '{space.names[i]}' has lower {space.lower[i]:g} > upper "
                f"{space.upper[i]:g}; swap them"
            )
        space.check_inside(space.default, what="the start (default gains)")
        return space

    @property
    def dim(self) -> int:
        return len(self.names)

    @property
    def free(self) -> np.ndarray:
        """(D,) bool the gains the search moves (``lower < upper``)."""
        return self.upper > self.lower

    def check_inside(self, x: np.ndarray, what: str = "gains") -> None:
        """Raise a ValueError naming the first gain of ``x`` (D,) that lies outside ``[lower, upper]``."""
        x = np.asarray(x, np.float64)
        if x.shape != (self.dim,):
            raise ValueError(f"{what}: expected {self.dim} gains, got shape {x.shape}")
        out = ~((x >= self.lower) & (x <= self.upper))  # also catches NaN
        if out.any():
            i = int(np.argmax(out))
            raise ValueError(
                f"{what}: gain '{self.names[i]}' = {x[i]:g} is outside its bounds "
                f"[{self.lower[i]:g}, {self.upper[i]:g}]; widen the bounds or move the start"
            )

    # --- normalised coordinates: the search runs in [0, 1] per free gain so sigma0 is a fraction of the range
    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """(..., D) gains -> (..., D_free) in [0, 1] per free gain."""
        x = np.asarray(x, np.float64)
        f = self.free
        return (x[..., f] - self.lower[f]) / (self.upper[f] - self.lower[f])

    def from_unit(self, z: np.ndarray) -> np.ndarray:
        """(..., D_free) unit coordinates -> (..., D) gains (fixed gains at default), clipped."""
        z = np.clip(np.asarray(z, np.float64), 0.0, 1.0)
        f = self.free
        x = np.broadcast_to(self.default, z.shape[:-1] + (self.dim,)).copy()
        x[..., f] = self.lower[f] + z * (self.upper[f] - self.lower[f])
        return x

    # --- pytrees
    def to_params(self, x: np.ndarray) -> Any:
        """(D,) or (P, D) gains -> the parameter pytree (numpy leaves; with a leading P axis when batched)."""
        import jax

        x = np.asarray(x, np.float64)
        batch = x.shape[:-1]
        leaves, start = [], 0
        for shape, dtype in zip(self.shapes, self.dtypes, strict=True):
            n = int(np.prod(shape, dtype=np.int64))
            v = x[..., start : start + n].reshape(batch + shape)
            if np.issubdtype(dtype, np.integer):
                v = np.rint(v)
            leaves.append(v.astype(dtype))
            start += n
        return jax.tree_util.tree_unflatten(self.treedef, leaves)

    def from_params(self, params: Any) -> np.ndarray:
        """The parameter pytree (same structure as the defaults) -> (D,) float64 gains."""
        _, leaves, treedef = _leaves_with_names(params)
        if treedef != self.treedef:
            raise ValueError(
                "gains: the parameter pytree does not have the structure of this strategy's gains"
            )
        return np.concatenate([x.ravel() for x in leaves]).astype(np.float64)

    # --- named dictionaries (the tuned-file format)
    def to_dict(self, x: np.ndarray) -> dict[str, float]:
        x = np.asarray(x, np.float64)
        return {
            n: (int(round(v)) if i else float(v)) for n, v, i in zip(self.names, x, self.integer, strict=True)
        }

    def from_dict(self, gains: dict[str, float], what: str = "tuned gains") -> np.ndarray:
        """Named gains -> (D,) vector; every gain must be given, and no unknown names.

        Raises:
          ValueError: naming the missing or unknown gains.
        """
        missing = [n for n in self.names if n not in gains]
        unknown = [n for n in gains if n not in set(self.names)]
        if missing or unknown:
            raise ValueError(
                f"{what}: gains do not match the strategy (missing: {missing[:5]}, unknown: "
                f"{unknown[:5]}); was the file tuned for another strategy or version?"
            )
        return np.array([float(gains[n]) for n in self.names], np.float64)


def save_tuned(
    path: str | os.PathLike,
    strategy: str,
    space: GainSpace,
    x: np.ndarray,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write tuned gains ``x`` (D,) as a JSON file that :func:`search.loading.load_strategy` reads back."""
    doc = {"format": TUNED_FORMAT, "strategy": strategy, "gains": space.to_dict(x)}
    doc.update(extra or {})
    _atomic_write_text(path, json.dumps(doc, indent=2, sort_keys=False) + "\n")


def read_tuned(path: str | os.PathLike) -> dict[str, Any]:
    """Read a tuned-gains JSON file written by :func:`save_tuned`.

    Raises:
      FileNotFoundError: the file is missing. ValueError: it is not a tuned-gains file.
    """
    with open(path, encoding="utf-8") as fh:
        try:
            doc = json.load(fh)
        except json.JSONDecodeError as exc:
            raise ValueError(f"tuned gains file {path}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != TUNED_FORMAT or "gains" not in doc:
        raise ValueError(
            f"tuned gains file {path}: expected a JSON object with format '{TUNED_FORMAT}' "
            "and 'gains' (as written by urwpg tune: best.json or mean.json)"
        )
    return doc


def _atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write via a temporary file and rename, so an interrupted write never leaves a truncated file."""
    tmp = f"{path}.tmp"
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def unique_labels(labels: Sequence[str]) -> list[str]:
    """Make labels unique by suffixing ``#2``, ``#3``... to repeats (tables need distinct names)."""
    seen: dict[str, int] = {}
    out = []
    for lab in labels:
        seen[lab] = seen.get(lab, 0) + 1
        out.append(lab if seen[lab] == 1 else f"{lab}#{seen[lab]}")
    return out
