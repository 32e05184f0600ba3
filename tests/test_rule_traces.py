"""The water-polo rules against scenes recorded from the original (tests/golden/match3v3_rules_*.json).

Each recorded cycle c is checked one step ahead: the state of row c-1 (fish, ball, clock, score, the
referee's counters) is rebuilt, stepped once with the decisions the original issued at the end of c-1, and
compared with row c. All transitions of all five scenes run as one batch (one compile). The scenes:
a dead ball in a corner, foul 1 (three defenders in the forbidden zone), foul 2 (a fish in its goal mouth),
goals before and after the half-court exchange, and a tie that goes to clutch time and ends on a goal.
"""

from __future__ import annotations

import re

import urwpg_jax  # noqa: F401

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load

from urwpg_jax import engine, make
from urwpg_jax.match_state import MatchState
from urwpg_jax.rules.water_polo import RulesState
from urwpg_jax.state import BallState, Contacts, FishState

SCENES = ("deadball", "foul1", "foul2", "goals", "clutch")
SLOT = {"Team1": 0, "Team2": 1}
FOUL = {"NONE": 0, "FOUl1": 1, "FOUL1": 1, "FOUl2": 2, "FOUL2": 2, "FOUl3": 3, "FOUL3": 3}
MISSION = make("match3v3", noise=False, total_seconds=60)
F = 3


def _fish_by_slot(row: dict) -> list[dict]:
    out: list[dict] = [None] * (2 * F)  # type: ignore[list-item]
    for team in row["teams"]:
        s = SLOT[team["name"]]
        for j, fish in enumerate(team["fish"]):
            out[s * F + j] = fish
    return out


def _scores(row: dict) -> list[int]:
    sc = [0, 0]
    for team in row["teams"]:
        sc[SLOT[team["name"]]] = team["score"]
    return sc


def _state(row: dict) -> MatchState:
    """The MatchState of a recorded row (prev_pos, which the pass does not read, is set to pos)."""
    fish = _fish_by_slot(row)
    g = lambda k: np.array([f[k] for f in fish])  # noqa: E731
    pos = f32(np.stack([g("X"), g("Z")], -1))
    slot = np.arange(2 * F) // F
    fs = FishState(
        pos=jnp.asarray(pos), prev_pos=jnp.asarray(pos), theta=jnp.asarray(f32(g("th"))),
        prev_theta=jnp.asarray(f32(g("th"))), v=jnp.asarray(f32(g("V"))), vdir=jnp.asarray(f32(g("VDir"))),
        omega=jnp.asarray(f32(g("W"))), vcode=jnp.asarray(g("VC").astype(np.int32)),
        tcode=jnp.asarray(g("TC").astype(np.int32)), pre_vcode=jnp.asarray(g("tV").astype(np.int32)),
        pre_tcode=jnp.asarray(g("tT").astype(np.int32)), target_vcode=jnp.asarray(g("tV").astype(np.int32)),
        target_tcode=jnp.asarray(g("tT").astype(np.int32)), tail=jnp.asarray(f32(np.array([f["tail"] for f in fish]))),
        init_phase=jnp.asarray((slot * 5 + (np.arange(2 * F) % F) * 5).astype(np.float32)),
    )
    b = row["ball"]
    balls = BallState(pos=jnp.asarray(f32([[b["X"], b["Z"]]])), v=jnp.asarray(f32([b["V"]])),
                      vdir=jnp.asarray(f32([b["VDir"]])))
    r = row["rules"]
    foul = [f["foul"] for f in fish]
    rules = RulesState.zeros(2 * F).replace(
        foul_flag=jnp.asarray([FOUL[x["FoulFlag"]] for x in foul], jnp.int32),
        forbidden_count=jnp.asarray([x["CountInOwnForbiddenZone"] for x in foul], jnp.int32),
        goal_area_count=jnp.asarray([x["CountInOwnGoalArea"] for x in foul], jnp.int32),
        fouled_cycles=jnp.asarray([x["CountCyclesFouled"] for x in foul], jnp.int32),
        dead_ball_duration=jnp.asarray(r["DurationTimeDeadBall"], jnp.int32),
        dead_ball_touch=jnp.asarray([r["DeadBallTeamACount"], r["DeadBallTeamBCount"]], jnp.int32),
    )
    period = int(row["period"])
    return MatchState(
        fish=fs, balls=balls, remaining_cycles=jnp.asarray(row["remaining"], jnp.int32),
        total_seconds=jnp.asarray(300 if period == 3 else 60, jnp.int32),
        exchanged=jnp.asarray(row["exchanged"]), period=jnp.asarray(period, jnp.int32),
        scores=jnp.asarray(_scores(row), jnp.int32), done=jnp.asarray(not row["running"] and row["cycle"] > 0),
        pause_needed=jnp.zeros((), bool), contacts=Contacts.none(fs, 1), rules=rules,
    )


def _decisions(row: dict) -> np.ndarray:
    fish = _fish_by_slot(row)
    return np.array([f["dec"] for f in fish], np.int32).reshape(2, F, 2)


def _placed_after(scene: dict) -> set[int]:
    out = set()
    for p in scene["inputs"].get("placements", []):
        m = re.search(r"after cycle (\d+)", p["when"])
        if m:
            out.add(int(m.group(1)))
    return out


def _transitions() -> list[tuple[str, dict, dict]]:
    out = []
    for name in SCENES:
        scene = load(f"match3v3_rules_{name}")
        rows = {r["cycle"]: r for r in scene["trace"]}
        placed = _placed_after(scene)
        for c, row in rows.items():
            prev = rows.get(c - 1)
            if prev is not None and (c - 1) not in placed and prev["running"]:
                out.append((name, prev, row))
    return out


@pytest.fixture(scope="module")
def stepped():
    trans = _transitions()
    states = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *[_state(p) for _, p, _ in trans])
    dec = jnp.asarray(np.stack([_decisions(p) for _, p, _ in trans]))
    keys = jax.random.split(jax.random.key(0), len(trans))
    out = jax.jit(lambda k, s, d: engine.step_batch(MISSION, k, s, d))(keys, states, dec)
    return trans, jax.device_get(out)


def _check(stepped, scene: str) -> int:
    trans, out = stepped
    n = 0
    for i, (name, prev, row) in enumerate(trans):
        if name != scene:
            continue
        n += 1
        c = row["cycle"]
        fish = _fish_by_slot(row)
        got_pos = out.fish.pos[i]
        for k, fi in enumerate(fish):
            where = f"{scene} cycle {c} slot {k // F} fish {k % F}"
            assert got_pos[k, 0] == f32(fi["X"]) and got_pos[k, 1] == f32(fi["Z"]), where + " position"
            assert out.fish.theta[i][k] == f32(fi["th"]), where + " heading"
            assert out.fish.v[i][k] == f32(fi["V"]) and out.fish.vdir[i][k] == f32(fi["VDir"]), where + " speed"
            assert out.rules.foul_flag[i][k] == FOUL[fi["foul"]["FoulFlag"]], where + " FoulFlag"
            assert out.rules.forbidden_count[i][k] == fi["foul"]["CountInOwnForbiddenZone"], where
            assert out.rules.goal_area_count[i][k] == fi["foul"]["CountInOwnGoalArea"], where
            assert out.rules.fouled_cycles[i][k] == fi["foul"]["CountCyclesFouled"], where
        b = row["ball"]
        assert out.balls.pos[i][0, 0] == f32(b["X"]) and out.balls.pos[i][0, 1] == f32(b["Z"]), f"{scene} {c} ball"
        assert out.balls.v[i][0] == f32(b["V"]), f"{scene} cycle {c} ball speed"
        assert list(out.scores[i]) == _scores(row), f"{scene} cycle {c} score"
        assert int(out.remaining_cycles[i]) == row["remaining"], f"{scene} cycle {c} clock"
        assert bool(out.exchanged[i]) == row["exchanged"] and int(out.period[i]) == int(row["period"])
        assert bool(out.done[i]) == (not row["running"]), f"{scene} cycle {c} running"
        r = row["rules"]
        assert int(out.rules.dead_ball_duration[i]) == r["DurationTimeDeadBall"], f"{scene} cycle {c} dead ball"
        assert list(out.rules.dead_ball_touch[i]) == [r["DeadBallTeamACount"], r["DeadBallTeamBCount"]]
    return n


@pytest.mark.parametrize("scene", SCENES)
def test_rules__recorded_scene_one_step_ahead(stepped, scene):
    """Every recorded cycle of the scene follows from the previous one exactly as in the original."""
    assert _check(stepped, scene) > 10
