"""Exported strategies played inside the original follow, cycle for cycle, their JAX policies played here.

``tests/golden/export_real_matches.json.gz`` holds matches of ``urwpg export`` files recorded by the shared
oracle's mode ``real``: the exported ``Strategy.cs`` compiled with ``mcs`` against the original's shipped
assemblies (``URWPGSim2D.Common``, ``StrategyLoader``, the shipped ``StrategyHelper.dll``), loaded one
AppDomain per team through the shipped ``StrategyLoader`` and played in the shipped mission class with noise
patched off (tests/golden/README.md says how). Here the JAX policy the file was exported from plays the same
match in the reference Match, noise off, and every cycle's poses, speeds, target gears, issued decisions,
balls, scores, clock, half-court exchange and ``HtMissionVariables`` must equal the recording bit for bit.

This closes the loop of ``urwpg export``: ``tests/test_export.py`` shows that the file decides as the policy
does through the bridge; this shows that the original, running the file, plays the match the policy plays
here. The export is regenerated from its spec and must be byte-identical to the recorded file (its sha256),
so a changed exporter or policy asks for a new recording.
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
from _mission_replay import row

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = json.loads(gzip.decompress((ROOT / "tests" / "golden" / "export_real_matches.json.gz").read_bytes()))
F32 = np.float32

# The default tier replays the 生存挑战 match (600 cycles: four catches, the half-court exchange); the others
# cost a whole-match compile and 1 200-2 400 cycles each.
DEFAULT = ("exp_survival_selfplay",)


@pytest.mark.parametrize("name", [pytest.param(n, marks=() if n in DEFAULT else pytest.mark.slow)
                                  for n in sorted(GOLDEN["matches"])])
def test_exported_strategy_inside_the_original_follows_its_jax_policy(name: str, monkeypatch: Any) -> None:
    from urwpg_jax.csharp.export import export_strategy
    from urwpg_jax.missions import make
    from urwpg_jax.reference import Match

    monkeypatch.chdir(ROOT)  # the specs name their gains files relative to the project, as when exported
    g = GOLDEN["matches"][name]
    sim = make(g["mission"], noise=False, total_seconds=g["seconds"])
    for spec, sha in zip(g["specs"], g["sources_sha256"], strict=True):
        text = export_strategy(spec, g["mission"])
        got = hashlib.sha256(text.encode("utf-8")).hexdigest()
        assert got == sha, (f"`urwpg export {spec} --mission {g['mission']}` changed since {name} was recorded "
                            "inside the original; re-record it (tests/golden/README.md)")
    n = g["cycles"]
    # missions that place at random (协作过孔's headings) start from the recording's row 0
    with Match(sim, g["specs"], seed=0, initial=g.get("initial")) as m:
        result, traj = m.run(n)
    assert result.errors == []
    # 水中搬运, 带球接力 and 水球斯诺克 leave IsRunning set at time-up: both sides play the server's one cycle at
    # RemainingCycles -1 (whose decisions are never applied), so every match runs to the recording's end
    played = result.cycles
    assert played == n, played
    st = traj.states
    ours = np.stack([st.fish.pos[..., 0], st.fish.pos[..., 1], st.fish.theta, st.fish.v, st.fish.vdir,
                     st.fish.omega, st.fish.target_vcode, st.fish.target_tcode], -1)
    want = np.asarray(g["fish"], np.float64).astype(F32)  # (n+1, F, 8)
    n_slots, n_fish = traj.issued.shape[1], traj.issued.shape[2]
    issued = traj.issued.reshape(played, n_slots * n_fish, 2)
    balls = np.concatenate([st.balls.pos, st.balls.v[..., None], st.balls.vdir[..., None]], -1)
    for c in range(played + 1):  # the first differing cycle, with everything that differs in it
        bad = []
        if not np.array_equal(ours[c], want[c]):
            bad.append(f"fish {ours[c].tolist()} vs {want[c].tolist()}")
        if c >= 1 and not np.array_equal(issued[c - 1], np.asarray(g["dec"][c])):
            bad.append(f"issued decisions {issued[c - 1].tolist()} vs {g['dec'][c]}")
        ball_want = np.asarray(g["balls"][c], np.float64).astype(F32).reshape(-1, 4)
        if not np.array_equal(balls[c], ball_want):
            bad.append(f"balls {balls[c].tolist()} vs {ball_want.tolist()}")
        clock = (st.scores[c].tolist(), int(st.remaining_cycles[c]), int(st.exchanged[c]))
        if clock != (g["score"][c], g["rem"][c], g["exch"][c]):
            bad.append(f"score/clock/exchange {clock} vs {(g['score'][c], g['rem'][c], g['exch'][c])}")
        if c in (0, played) or g["ht"][c] != g["ht"][c - 1]:  # the variables where the recording changes them
            ht = sim.mission_variables(row(st, c))
            if ht != g["ht"][c]:
                bad.append(f"HtMissionVariables {ht} vs {g['ht'][c]}")
        assert not bad, f"{name}: cycle {c}: " + "; ".join(bad)
    # the cycles in which the original's own step threw (带球避障's foul judge): the rest of the cycle,
    # strategy calls included, was skipped there and here
    threw = [e["cycle"] for e in g["events"] if e["event"]["type"] == "exception" and e["cycle"] <= played]
    assert result.aborted_cycles == threw
    scored = [e["cycle"] for e in g["events"] if e["event"]["type"] == "score" and e["cycle"] <= played]
    assert [x.cycle for x in result.goals] == scored
    # over: the rules ended it (IsRunning false) or the clock ran out (the server stops at RemainingCycles < 0)
    over = any(e["event"]["type"] == "game_over" for e in g["events"]) or g["rem"][-1] < 0 or played < n
    assert result.done == over
