"""Host-side checks for user input: decisions and states. Errors name the field, the range and what to do."""

from __future__ import annotations

from typing import Any

import jax
import numpy as np


class InvalidInputError(ValueError):
    """A decision, config, replay or state that the simulator refuses."""


def check_decisions(decisions: Any, fish_per_team: int | None = None, where: str = "decisions") -> np.ndarray:
    """Validate decisions and return them as int32.

    Integers outside 0..15 are accepted (``SetDecisionsToFishes`` clamps them, as the original does);
    NaN, infinities and non-integral numbers are refused, because the original's ``Decision`` holds C# ints
    and has no treatment for them.

    Args:
      decisions: (..., F, 2) [VCode, TCode]. fish_per_team: expected F, or None to skip the check.
    Returns: (..., F, 2) int32.
    """
    arr = np.asarray(decisions)
    if arr.ndim < 2 or arr.shape[-1] != 2:
        raise InvalidInputError(
            f"{where}: expected shape (..., fish, 2) of [VCode, TCode], got shape {arr.shape}; "
            "return one Decision per fish"
        )
    if fish_per_team is not None and arr.shape[-2] != fish_per_team:
        raise InvalidInputError(
            f"{where}: expected {fish_per_team} decisions (FishCntPerTeam), got {arr.shape[-2]}"
        )
    if arr.dtype.kind == "b" or arr.dtype.kind not in "iuf":
        raise InvalidInputError(f"{where}: VCode/TCode must be integers 0..15, got dtype {arr.dtype}")
    if arr.dtype.kind == "f":
        bad = ~np.isfinite(arr)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise InvalidInputError(
                f"{where}{list(idx)}: {'VCode' if idx[-1] == 0 else 'TCode'} is {arr[idx]}; "
                "gears must be integers 0..15 (check the strategy's arithmetic)"
            )
        frac = arr != np.round(arr)
        if frac.any():
            idx = tuple(int(i) for i in np.argwhere(frac)[0])
            raise InvalidInputError(
                f"{where}{list(idx)}: {'VCode' if idx[-1] == 0 else 'TCode'} = {arr[idx]} is not an integer; "
                "gears are integers 0..15 (round or cast in the strategy)"
            )
    if np.abs(arr).max(initial=0) > 2**31 - 1:
        raise InvalidInputError(f"{where}: a gear does not fit in a C# int; gears are integers 0..15")
    return arr.astype(np.int32)


def check_finite(tree: Any, where: str = "state") -> None:
    """Raise :class:`InvalidInputError` naming the first leaf that holds NaN or infinity."""
    leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
    for path, leaf in leaves:
        arr = np.asarray(leaf)
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            name = jax.tree_util.keystr(path)
            idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
            raise InvalidInputError(
                f"{where}{name}{list(idx)} is {arr[idx]}: the simulation state must stay finite; "
                "check the inputs that produced it (positions, speeds, custom params)"
            )
