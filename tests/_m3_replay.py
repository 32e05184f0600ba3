"""Replaying recorded mission runs of the original cycle by cycle (the format of
/work/shared/oracle/missions/README.md; files in tests/golden/missions/*.json.gz).

A recorded run starts from its row 0 (the state after ``SetMission`` and any placements: fish, balls, the
clock and the mission's private counters, read from ``pv``), then replays the recorded decisions open-loop
(``dec`` of row k acts in cycle k+1). Several runs of one mission replay as one batch in one compiled scan.
"""

from __future__ import annotations

import functools
import gzip
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.match_state import MatchState

MISSIONS = Path(__file__).parent / "golden" / "missions"
COL_FISH_FISH, COL_FISH_BALL, COL_FISH_POOL, COL_FISH_OBSTACLE, COL_BALL_OBSTACLE = 1, 2, 4, 8, 64


@functools.cache
def load(name: str) -> dict[str, Any]:
    """``tests/golden/missions/<name>.json.gz``, parsed."""
    with gzip.open(MISSIONS / f"{name}.json.gz", "rt", encoding="utf-8") as fh:
        return json.load(fh)


def f32(x: Any) -> np.ndarray:
    return np.asarray(x, np.float64).astype(np.float32)


def private(rec: dict[str, Any], row: dict[str, Any]) -> dict[str, Any]:
    """The mission's private fields of a row by name (``inputs.private_fields``: "Class.name:Type")."""
    names = [n.split(".", 1)[1].split(":", 1)[0] for n in rec["inputs"]["private_fields"]]
    return dict(zip(names, row["pv"], strict=True))


def start(mission: Any, rec: dict[str, Any], rules_from: Callable[[dict[str, Any]], Any]) -> MatchState:
    """Row 0's state: ``init`` with the recorded fish and balls placed, the clock and the private fields."""
    row = rec["trace"][0]
    s = mission.init(jax.random.key(0))
    fish = f32([f[:3] for f in row["fish"]])
    balls = f32([b[:2] for b in row["balls"]])
    s = mission.place(s, fish=fish, balls=balls)
    s = s.replace(remaining_cycles=jnp.asarray(row["rem"], jnp.int32),
                  total_seconds=jnp.asarray(row["tot"], jnp.int32), rules=rules_from(private(rec, row)))
    return s


def decisions(rec: dict[str, Any], cycles: int, teams: int, fish: int) -> np.ndarray:
    """(cycles, T, F, 2) int32: ``dec`` of rows 0..cycles-1 (V0/T7 after the recorded end)."""
    out = np.tile(np.int32([0, 7]), (cycles, teams, fish, 1))
    rows = rec["trace"][:cycles]
    for k, r in enumerate(rows):
        out[k] = np.int32([f[10:12] for f in r["fish"]]).reshape(teams, fish, 2)
    return out


@functools.cache
def _runner(mission: Any, cycles: int) -> Callable[..., Any]:
    step = jax.vmap(lambda s, d: mission.step(jax.random.key(0), s, d))

    @jax.jit
    def run(s0: MatchState, dec: jax.Array) -> MatchState:
        def body(s: MatchState, d: jax.Array) -> tuple[MatchState, MatchState]:
            s = step(s, d)
            return s, s
        _, traj = jax.lax.scan(body, s0, jnp.swapaxes(dec, 0, 1))
        return jax.tree_util.tree_map(lambda a, t: jnp.concatenate([a[:, None], jnp.swapaxes(t, 0, 1)], 1),
                                      s0, traj)

    return run


def replay(mission: Any, recs: Sequence[dict[str, Any]], rules_from: Callable[[dict[str, Any]], Any],
           cycles: int) -> MatchState:
    """(B, cycles+1) trajectory of the recorded runs ``recs`` replayed from their row 0 (one compile)."""
    s0 = [start(mission, r, rules_from) for r in recs]
    s0 = jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *s0)
    dec = np.stack([decisions(r, cycles, mission.num_teams, mission.fish_per_team) for r in recs])
    return jax.device_get(_runner(mission, cycles)(s0, jnp.asarray(dec)))


def compare(mission: Any, traj: MatchState, rec: dict[str, Any],
            checks: Callable[[MatchState, dict[str, Any], int], list[str]] | None = None,
            limit: int = 6) -> list[str]:
    """Mismatches of one replayed run (trajectory without the batch axis) against its recording, by cycle:
    every fish X/Z/th/V/VDir/W, codes, target codes, collision flags, tails; every ball X/Z/V/VDir and its
    BALL_OBSTACLE flag; the scores, the clock, ``IsRunning``, HtMissionVariables; plus ``checks``. Stops
    after ``limit`` bad cycles."""
    bad: list[str] = []
    for c, row in enumerate(rec["trace"]):
        st = jax.tree_util.tree_map(lambda a, c=c: a[c], traj)
        fish, balls = st.fish, st.balls
        rf = np.asarray([f[:16] for f in row["fish"]], np.float64)
        rb = np.asarray(row["balls"], np.float64)
        con = st.contacts
        col = (np.asarray(con.fish_fish) * COL_FISH_FISH + np.asarray(con.fish_ball) * COL_FISH_BALL
               + np.asarray(con.fish_pool) * COL_FISH_POOL
               + np.asarray(con.fish_obstacle) * COL_FISH_OBSTACLE)
        ours = {
            "X": fish.pos[:, 0], "Z": fish.pos[:, 1], "th": fish.theta, "V": fish.v, "VDir": fish.vdir,
            "W": fish.omega, "VC": fish.vcode, "TC": fish.tcode, "tV": fish.target_vcode,
            "tT": fish.target_tcode, "col": col, "ballX": balls.pos[:, 0], "ballZ": balls.pos[:, 1],
            "ballV": balls.v, "ballVDir": balls.vdir,
        }
        want = {
            "X": f32(rf[:, 0]), "Z": f32(rf[:, 1]), "th": f32(rf[:, 2]), "V": f32(rf[:, 3]),
            "VDir": f32(rf[:, 4]),
            "W": f32(rf[:, 5]), "VC": rf[:, 6].astype(np.int32), "TC": rf[:, 7].astype(np.int32),
            "tV": rf[:, 8].astype(np.int32), "tT": rf[:, 9].astype(np.int32),
            "col": rf[:, 12].astype(np.int64),
            "ballX": f32(rb[:, 0]), "ballZ": f32(rb[:, 1]), "ballV": f32(rb[:, 2]), "ballVDir": f32(rb[:, 3]),
        }
        if c == 0:
            ours.pop("col")
        msgs = [f"cycle {c} {k}: ours {np.asarray(ours[k]).tolist()} original {want[k].tolist()}"
                for k in ours if not np.array_equal(np.asarray(ours[k]), want[k])]
        tail, wt = np.asarray(fish.tail), f32(rf[:, 13:16])
        exact = np.abs(wt) > 1e-12
        if not (np.array_equal(tail[exact], wt[exact]) and np.all(np.abs(tail[~exact]) < 1e-12)):
            msgs.append(f"cycle {c} tail: ours {tail.tolist()} original {wt.tolist()}")
        bobst = (rb[:, 4].astype(np.int64) & COL_BALL_OBSTACLE) != 0
        if c > 0 and not np.array_equal(np.asarray(st.contacts.ball_obstacle), bobst):
            msgs.append(f"cycle {c} ball BALL_OBSTACLE: ours {np.asarray(con.ball_obstacle).tolist()} "
                        f"original {bobst.tolist()}")
        scores = [t[2] for t in row["teams"]]
        pairs = {"scores": (np.asarray(st.scores).tolist(), scores),
                 "rem": (int(st.remaining_cycles), row["rem"]),
                 "tot": (int(st.total_seconds), row["tot"]), "ht": (mission.mission_variables(st), row["ht"])}
        for k, (a, b) in pairs.items():
            if a != b and not (k == "ht" and c == 0):  # row 0: private fields placed, not yet published
                msgs.append(f"cycle {c} {k}: ours {a} original {b}")
        # over: IsRunning went false, or this is the last row of a run the server's loop stopped early
        stopped = c == len(rec["trace"]) - 1 and rec["inputs"]["cycles_run"] < rec["inputs"]["max_cycles"]
        if c > 0 and bool(st.done) != (row["run"] == 0 or stopped):
            msgs.append(f"cycle {c} done: ours {bool(st.done)} original run={row['run']}")
        if checks is not None:
            msgs += checks(st, row, c)
        if msgs:
            bad.append("; ".join(msgs[:4]))
            if len(bad) >= limit:
                break
    return bad


def aborted_cycles(rec: dict[str, Any]) -> list[int]:
    """The cycles in which the original's step threw (an ``exception`` event)."""
    return [e["cycle"] for e in rec["events"] if e["event"]["type"] == "exception"]


def check_layout(mission: Any, rec: dict[str, Any]) -> None:
    """The mission's rectangles (vertices, circumcircle radii) and its balls' starts and radii equal the
    recorded ``inputs`` of a run from the mission's own start."""
    inp = rec["inputs"]
    rects = inp["obstacles"]["ObstaclesRect"]
    ob = mission.obstacles
    np.testing.assert_array_equal(np.asarray(ob.rect), f32([r["PolygonVertices"] for r in rects]))
    assert np.asarray(ob.rect_radius).tolist() == [r["CircumcircleRadiusMm"] for r in rects]
    s = mission.init(jax.random.key(0))
    np.testing.assert_array_equal(np.asarray(s.balls.pos), f32([b["PositionMm"] for b in inp["balls"]]))
    assert list(mission.ball_radii) == [b["RadiusMm"] for b in inp["balls"]]
