"""Shared fixtures: golden match traces from the original and their open-loop decisions."""

from __future__ import annotations

import json
import os
import pathlib
from typing import Any

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)

# Tests that call the CLI must not write compiled programs into the user's cache (urwpg_jax.compile_cache).
os.environ.setdefault("URWPG_CACHE_DIR", "off")

# C# strategies compile into a cache of their own for the test session (urwpg_jax.csharp.toolchain), never the
# user's ~/.cache; subprocesses (the urwpg commands) inherit it.
if "URWPG_CSHARP_CACHE" not in os.environ:
    import atexit
    import shutil
    import tempfile

    _CS_CACHE = tempfile.mkdtemp(prefix="urwpg-csharp-test-cache-")
    os.environ["URWPG_CSHARP_CACHE"] = _CS_CACHE
    atexit.register(shutil.rmtree, _CS_CACHE, True)

GOLDEN = pathlib.Path(__file__).parent / "golden"
SLOT_OF_NAME = {"Team1": 0, "Team2": 1}  # Teams[0] = strategy slot 0 in the harness


def load_match(name: str) -> dict[str, Any]:
    """A golden match file as a dict (skips the test when it has not been recorded yet)."""
    path = GOLDEN / name
    if not path.exists():
        pytest.skip(f"golden file {name} not recorded yet")
    return json.loads(path.read_text())


def golden_arrays(trace: list[dict[str, Any]], f: int) -> dict[str, np.ndarray]:
    """Per-cycle arrays by strategy slot from a match trace (teams followed by name).

    Returns keys: X, Z, th, V, VDir, W (C, 2F) float32; VC, TC, tV, tT (C, 2F) int; tail (C, 2F, 3) float32;
    dec (C, 2, F, 2) int; ball (C, 4) float32 [X, Z, V, VDir]; score (C, 2); remaining, exchanged, period (C,).
    """
    c = len(trace)
    out: dict[str, Any] = {k: np.zeros((c, 2 * f), np.float32) for k in ("X", "Z", "th", "V", "VDir", "W")}
    out.update({k: np.zeros((c, 2 * f), np.int64) for k in ("VC", "TC", "tV", "tT")})
    out["tail"] = np.zeros((c, 2 * f, 3), np.float32)
    out["dec"] = np.zeros((c, 2, f, 2), np.int64)
    out["ball"] = np.zeros((c, 4), np.float32)
    out["score"] = np.zeros((c, 2), np.int64)
    for i, rec in enumerate(trace):
        for team in rec["teams"]:
            s = SLOT_OF_NAME[team["name"]]
            out["score"][i, s] = team["score"]
            for j, fish in enumerate(team["fish"]):
                n = s * f + j
                for k in ("X", "Z", "th", "V", "VDir", "W"):
                    out[k][i, n] = np.float32(float(fish[k]))
                for k, g in (("VC", "VC"), ("TC", "TC"), ("tV", "tV"), ("tT", "tT")):
                    out[k][i, n] = fish[g]
                out["tail"][i, n] = np.array([float(a) for a in fish["tail"]], np.float32)
                out["dec"][i, s, j] = fish["dec"]
        b = rec["ball"]
        out["ball"][i] = np.array([float(b[k]) for k in ("X", "Z", "V", "VDir")], np.float32)
    out["remaining"] = np.array([r["remaining"] for r in trace])
    out["exchanged"] = np.array([r["exchanged"] for r in trace])
    out["period"] = np.array([int(r["period"]) for r in trace])
    return out


def compare_trajectory(traj: Any, g: dict[str, np.ndarray], upto: int | None = None) -> list[str]:
    """Compare a (T+1)-long trajectory (one match) to golden arrays; return the mismatches of the first bad cycle."""
    fish, balls = traj.fish, traj.balls
    ours = {
        "X": np.asarray(fish.pos[..., 0]), "Z": np.asarray(fish.pos[..., 1]), "th": np.asarray(fish.theta),
        "V": np.asarray(fish.v), "VDir": np.asarray(fish.vdir), "W": np.asarray(fish.omega),
        "VC": np.asarray(fish.vcode), "TC": np.asarray(fish.tcode), "tV": np.asarray(fish.target_vcode),
        "tT": np.asarray(fish.target_tcode), "tail": np.asarray(fish.tail),
        "ball": np.concatenate([np.asarray(balls.pos[:, 0]), np.asarray(balls.v[:, :1]),
                                np.asarray(balls.vdir[:, :1])], axis=-1),
        "score": np.asarray(traj.scores), "remaining": np.asarray(traj.remaining_cycles),
        "exchanged": np.asarray(traj.exchanged), "period": np.asarray(traj.period),
    }
    n = min(len(g["remaining"]), ours["remaining"].shape[0]) if upto is None else upto
    for c in range(n):
        bad = []
        for k, a in ours.items():
            if not np.array_equal(a[c], g[k][c]):
                bad.append(f"cycle {c} {k}: ours {a[c].tolist()} golden {g[k][c].tolist()}")
        if bad:
            return bad
    return []
