"""C# strategies played closed loop here reproduce, cycle for cycle, their matches inside the original.

``tests/golden/csharp_real_matches.json.gz`` holds matches of the C# strategies in ``strategies/csharp/``
recorded by the shared oracle's mode ``real`` (the shipped Core/Common/Match/StrategyHelper DLLs under Mono,
one AppDomain per team through the shipped StrategyLoader, the Mission clone taken after ProcessControlRules,
noise patched off; see tests/golden/README.md). Here the same unmodified ``.cs`` files run through the bridge
(facade,
protocol, one Mono process per team) in the reference Match with the full physics and noise off, and every
cycle's poses, speeds, gears, issued decisions, ball, scores and clock must equal the recording bit for bit.
"""

from __future__ import annotations

import gzip
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.csharp import toolchain as T  # noqa: N812

REASON = T.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"C# strategies need Mono: {REASON}")

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads(gzip.decompress((ROOT / "tests" / "golden" / "csharp_real_matches.json.gz").read_bytes()))
F32 = np.float32


@pytest.fixture(scope="module")
def sim() -> Any:
    """3v3, 60 s, the original's physics, noise off (compiled once for the module)."""
    from urwpg_jax.missions import make

    return make("match3v3", noise=False, total_seconds=60)


# The original hands strategies the Mission cloned after ProcessControlRules, before Mission.Draw moves the
# fish polygons to the final pose, so its PolygonVertices lag the final pose after a push; head_pushers
# (Dribble from the head vertex) follows the recorded trajectory only with that view (urwpg_jax.observe; with
# the post-Draw view it first decides differently at cycle 261).
MATCHES = sorted(GOLDEN["matches"])


@pytest.mark.parametrize("name", MATCHES)
def test_real_match__csharp_strategies_follow_the_originals_trajectory(sim: Any, name: str) -> None:
    """The recorded match, replayed closed loop with the same .cs files, is identical in every cycle."""
    from urwpg_jax.reference import Match

    g = GOLDEN["matches"][name]
    for path, sha in zip(g["strategies"], g["sources_sha256"], strict=True):
        got = hashlib.sha256((ROOT / path).read_bytes()).hexdigest()
        assert got == sha, f"{path} changed since {name} was recorded inside the original; re-record it"
    n = g["cycles"]
    with Match(sim, [str(ROOT / p) for p in g["strategies"]], seed=0) as m:
        result, traj = m.run(n)
    assert result.cycles == n and result.errors == []
    st = traj.states
    fish = np.asarray(g["fish"], np.float64)  # (n+1, 6, 8)
    ours = np.stack(
        [st.fish.pos[..., 0], st.fish.pos[..., 1], st.fish.theta, st.fish.v, st.fish.vdir, st.fish.omega], -1
    )
    want = fish[..., :6].astype(F32)
    dec = np.asarray(g["dec"])  # (n+1, 6, 2): issued after cycle c
    issued = traj.issued.reshape(n, 6, 2)
    ball = np.stack([st.balls.pos[:, 0, 0], st.balls.pos[:, 0, 1], st.balls.v[:, 0], st.balls.vdir[:, 0]], -1)
    for c in range(n + 1):  # the first differing cycle, with everything that differs in it
        bad = []
        if not np.array_equal(ours[c], want[c]):
            bad.append(f"fish pose/speed {ours[c].tolist()} vs {want[c].tolist()}")
        gears = np.stack([st.fish.target_vcode[c], st.fish.target_tcode[c]], -1)
        if not np.array_equal(gears, fish[c, :, 6:8].astype(int)):
            bad.append(f"TargetTactic {gears.tolist()} vs {fish[c, :, 6:8].astype(int).tolist()}")
        if c >= 1 and not np.array_equal(issued[c - 1], dec[c]):
            bad.append(f"issued decisions {issued[c - 1].tolist()} vs {dec[c].tolist()}")
        if not np.array_equal(ball[c], np.asarray(g["ball"][c], np.float64).astype(F32)):
            bad.append(f"ball {ball[c].tolist()} vs {g['ball'][c]}")
        if (
            st.scores[c].tolist() != g["score"][c]
            or int(st.remaining_cycles[c]) != g["rem"][c]
            or int(st.exchanged[c]) != g["exch"][c]
        ):
            bad.append(
                f"score/clock {st.scores[c].tolist()}, {int(st.remaining_cycles[c])}, "
                f"{int(st.exchanged[c])} vs {g['score'][c]}, {g['rem'][c]}, {g['exch'][c]}"
            )
        assert not bad, f"{name}: cycle {c}: " + "; ".join(bad)
    goals = [e for e in g["events"] if e["event"]["type"] == "score"]
    assert [x.cycle for x in result.goals] == [e["cycle"] for e in goals]
    assert result.done == any(e["event"]["type"] == "game_over" for e in g["events"])
