"""How fast the viewer loads and plays a long match (``urwpg bench --viewer``): a synthetic 10-minute 5v5.

The match is synthetic (fish swimming smooth loops, a ball drifting, a goal and a foul now and then) so the
measurement needs no simulator compile; its arrays have exactly the shapes and dtypes of a real 6000-cycle
recording with every optional array, which is all that the page's load and draw time depends on.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..params import FIELD_4500, Params
from ..replay import Replay, _geometry, _validated
from ..scene import fallback_scene


def synthetic_replay(cycles: int = 6000, fish_per_team: int = 5, seed: int = 0) -> Replay:
    """A version-2 replay of ``cycles`` cycles on the 4500 x 3000 pool, two teams, one ball, all arrays."""
    from .. import __version__

    rng = np.random.default_rng(seed)
    rows, n = cycles + 1, 2 * fish_per_team
    t = np.arange(rows, dtype=np.float64)[:, None] * 0.1
    phase, rad = rng.uniform(0, 2 * np.pi, n), rng.uniform(300, 1200, n)
    cx, cz = rng.uniform(-900, 900, n), rng.uniform(-500, 500, n)
    w = rng.uniform(0.05, 0.3, n)
    ang = phase + w * t
    pos = np.stack([cx + rad * np.cos(ang), cz + rad * np.sin(ang)], -1).astype(np.float32)
    theta = (ang + np.pi / 2 + np.pi) % (2 * np.pi) - np.pi
    wave = 2 * np.pi * 1.5 * t[..., None] + np.arange(3) * 0.8 + phase[:, None]
    tail = (0.3 * np.sin(wave)).astype(np.float32)
    ball = np.stack([1500 * np.sin(0.02 * t), 900 * np.sin(0.031 * t)], -1).astype(np.float32)
    scores = np.zeros((rows, 2), np.int32)
    scores[:, 0] = (np.arange(rows) // 1500)
    scores[:, 1] = (np.arange(rows) // 2100)
    v = (rad * w).astype(np.float32)
    arrays = {
        "fish_pos": pos, "fish_theta": theta.astype(np.float32), "fish_tail": tail, "ball_pos": ball,
        "scores": scores, "remaining": np.arange(rows, dtype=np.int32)[::-1].copy(),
        "total_seconds": np.full(rows, cycles // 10, np.int32),
        "exchanged": np.arange(rows) >= rows // 2, "period": np.zeros(rows, np.int32),
        "done": np.arange(rows) == rows - 1,
        "fish_v": np.broadcast_to(v, (rows, n)).copy(), "fish_vdir": theta.astype(np.float32),
        "fish_omega": np.broadcast_to(w.astype(np.float32), (rows, n)).copy(),
        "fish_gear": rng.integers(0, 16, (rows, n, 2)).astype(np.int8),
        "fish_target": rng.integers(0, 16, (rows, n, 2)).astype(np.int8),
        "fish_decision": rng.integers(0, 16, (rows, n, 2)).astype(np.int8),
        "fish_contact": (rng.random((rows, n)) < 0.05).astype(np.uint8),
        "foul_flag": np.zeros((rows, n), np.int8),
        "ball_v": np.abs(np.gradient(ball[:, 0, 0]) * 10).astype(np.float32)[:, None],
        "ball_vdir": np.zeros((rows, 1), np.float32),
    }
    params = Params.default(field=FIELD_4500)
    events = [{"cycle": int(c), "kind": "goal", "slot": s, "score": scores[c].tolist()}
              for s in (0, 1) for c in np.flatnonzero(scores[1:, s] > scores[:-1, s]) + 1]
    events += [{"cycle": int(c), "kind": "ball_stop", "ball": 0, "fish": [int(c) % n]}
               for c in range(37, rows, 97)]
    events.sort(key=lambda e: e["cycle"])
    header = {
        "format": "urwpg-replay", "version": 2, "mission": "match5v5", "overrides": {},
        "strategies": ["synthetic A", "synthetic B"], "seed": seed, "physics": "urwpg", "pose_noise": False,
        "obs_noise": False, "ms_per_cycle": 100, "cycles": cycles, "fish_per_team": fish_per_team,
        "num_slots": 2, "num_balls": 1, "geometry": _geometry(params), "urwpg_jax": __version__,
        "extra": {"synthetic": True}, "contacts_known": ["FISH_BALL"], "events": events,
        "scene": fallback_scene(params, 2, 1, None, ["合成队 A", "合成队 B"]),
    }
    return _validated(header, arrays, where="synthetic")


def measure(cycles: int = 6000, play_seconds: float = 2.0, html: str | None = None,
            browser: Any = None) -> dict[str, Any]:
    """Write the synthetic match's page, open it in headless Chromium, and time it.

    Returns: ``load_ms`` (navigation start to the first frame drawn, the page's own ``performance.now()``),
    ``script_ms`` (the viewer script alone: decode and first draw), ``html_bytes``, ``write_seconds``, and
    during ``play_seconds`` of playback at 16x: ``frames``, ``fps``, ``mean_draw_ms``, ``max_draw_ms``.
    ``browser``: a running Playwright browser to use (default: start one, :func:`browser.chromium`).
    """
    from . import write_html
    from .browser import chromium, open_viewer

    replay = synthetic_replay(cycles)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(html) if html else Path(tmp) / "bench.html"
        t0 = time.perf_counter()
        write_html(replay, path)
        write_s = time.perf_counter() - t0
        with contextlib.ExitStack() as stack:
            if browser is None:
                browser = stack.enter_context(chromium())
            pg = open_viewer(browser, path)
            page = pg.page
            load = page.evaluate("({at: window.urwpg.readyAt, script: window.urwpg.loadMs})")
            page.evaluate("window.urwpg.resetFrameStats(); window.urwpg.seek(0)")
            page.select_option("#speed", "16")
            page.evaluate("window.urwpg.play()")
            page.wait_for_timeout(int(play_seconds * 1000))
            stats = page.evaluate("window.urwpg.frameStats()")
            page.evaluate("window.urwpg.pause()")
            errors = pg.errors
            version = browser.version
            page.close()
        size = path.stat().st_size
    return {"kind": "viewer", "cycles": cycles, "fish": 10, "html_bytes": size, "write_seconds": write_s,
            "load_ms": load["at"], "script_ms": load["script"], "frames": stats["frames"],
            "fps": stats["frames"] / play_seconds, "mean_draw_ms": stats["meanMs"],
            "max_draw_ms": stats["maxMs"],
            "browser": f"Chromium {version}", "console_errors": errors}
