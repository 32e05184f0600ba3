"""Loading the traces recorded from the original (tests/golden, see its README)."""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any

import numpy as np

GOLDEN = Path(__file__).parent / "golden"


@functools.cache
def load(name: str) -> Any:
    """The parsed JSON file ``tests/golden/<name>.json``."""
    return json.loads((GOLDEN / f"{name}.json").read_text(encoding="utf-8"))


def f32(x: Any) -> np.ndarray:
    """Golden floats are float32 printed round-trip exact."""
    return np.asarray(x, dtype=np.float64).astype(np.float32)
