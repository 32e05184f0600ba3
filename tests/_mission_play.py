"""End-to-end checks shared by every mission test module: ``urwpg play --mission NAME ...`` through the CLI's
``main()`` in-process (:func:`play_cli`, the one copy), and ``reference.Match(mission, strategies,
initial=...)`` starting from a placement.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def play_cli(capsys: Any, mission: str, strategies: list[str], seconds: int = 1) -> str:
    """Run ``urwpg play --mission MISSION STRATEGY... --seconds SECONDS --no-noise``; its stdout (rc 0)."""
    from urwpg_jax import cli

    capsys.readouterr()
    rc = cli.main(["play", "--mission", mission, *strategies, "--seconds", str(seconds), "--no-noise"])
    out = capsys.readouterr().out
    assert rc == 0, out
    return out


def placed_match(mission: Any, strategies: list[str], fish: list[list[float]], balls: list[list[float]],
                 cycles: int = 3) -> tuple[Any, Any]:
    """A ``Match`` from the placement (fish [x, z, heading] by slot order, balls [x, z]) after checking that
    its kick-off state holds it; (result, trajectory) of ``cycles`` cycles."""
    from urwpg_jax.reference import Match

    m = Match(mission, strategies, noise=False, initial={"fish": fish, **({"balls": balls} if balls else {})})
    s = m.state
    np.testing.assert_array_equal(np.asarray(s.fish.pos), np.asarray(fish, np.float32)[:, :2])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), np.asarray(fish, np.float32)[:, 2])
    if balls:
        np.testing.assert_array_equal(np.asarray(s.balls.pos), np.asarray(balls, np.float32))
    try:
        return m.run(cycles)
    finally:
        m.close()
