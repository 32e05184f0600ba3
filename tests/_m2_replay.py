"""Replaying the oracle's mission traces (tests/golden/missions, format: the oracle's missions/README.md).

``trace[k]`` is the state after cycle k (row 0: after ``SetMission``), fish in ``TeamsRef`` order with their
team's ``Name``; ``dec`` of row k is the decision issued after cycle k, applied in cycle k+1. Replays run
open-loop (controller feedback would amplify last-ulp differences) from row 0's placement, one
``jax.lax.scan`` over ``mission.step`` per recording.
"""

from __future__ import annotations

import functools
import gzip
import json
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

GOLDEN = Path(__file__).parent / "golden" / "missions"
FISH_FISH, FISH_BALL, FISH_POOL, FISH_OBSTACLE = 1, 2, 4, 8


@functools.cache
def load(name: str) -> dict[str, Any]:
    """The parsed trace ``tests/golden/missions/<name>.json.gz``."""
    with gzip.open(GOLDEN / f"{name}.json.gz", "rt", encoding="utf-8") as fh:
        return json.load(fh)


def slot_of(team_name: str) -> int:
    """Strategy slot of a team: the harness names ``Teams[i]`` "Team{i+1}"."""
    return int(team_name[-1]) - 1


def arrays(rec: dict[str, Any]) -> dict[str, np.ndarray]:
    """Per-row arrays by strategy slot (fish index slot * F + j).

    Returns: X, Z, th, V, VDir, W (C, N) float32; VC, TC, tV, tT, col (C, N) int; tail (C, N, 3) float32;
    dec (C, T, F, 2) int; ball (C, M, 4) float32 [X, Z, V, VDir]; score (C, T); rem, tot, run, exch (C,).
    """
    tr = rec["trace"]
    t = len(tr[0]["teams"])
    n = len(tr[0]["fish"])
    f = n // t
    m = len(tr[0]["balls"])
    c = len(tr)
    out: dict[str, Any] = {k: np.zeros((c, n), np.float32) for k in ("X", "Z", "th", "V", "VDir", "W")}
    out.update({k: np.zeros((c, n), np.int64) for k in ("VC", "TC", "tV", "tT", "col")})
    out["tail"] = np.zeros((c, n, 3), np.float32)
    out["dec"] = np.zeros((c, t, f, 2), np.int64)
    out["ball"] = np.zeros((c, m, 4), np.float32)
    out["score"] = np.zeros((c, t), np.int64)
    f32 = np.float32
    for i, row in enumerate(tr):
        for ti, (name, _half, score) in enumerate(row["teams"]):
            s = slot_of(name)
            out["score"][i, s] = score
            for j in range(f):
                fr = row["fish"][ti * f + j]
                k = s * f + j
                for col, key in enumerate(("X", "Z", "th", "V", "VDir", "W")):
                    out[key][i, k] = f32(float(fr[col]))
                for col, key in zip(range(6, 10), ("VC", "TC", "tV", "tT"), strict=True):
                    out[key][i, k] = fr[col]
                out["dec"][i, s, j] = fr[10:12]
                out["col"][i, k] = fr[12]
                out["tail"][i, k] = [f32(float(a)) for a in fr[13:16]]
        for b, br in enumerate(row["balls"]):
            out["ball"][i, b] = [f32(float(v)) for v in br[:4]]
    for k, key in (("rem", "rem"), ("tot", "tot"), ("run", "run"), ("exch", "exch")):
        out[k] = np.array([row[key] for row in tr])
    return out


def initial(rec: dict[str, Any]) -> dict[str, Any]:
    """Row 0's placement as ``Match(initial=...)`` takes it (fish in slot order, [x, z, heading])."""
    row = rec["trace"][0]
    t = len(row["teams"])
    f = len(row["fish"]) // t
    fish: list[list[float]] = [[0.0, 0.0, 0.0]] * (t * f)
    for ti, (name, _h, _s) in enumerate(row["teams"]):
        s = slot_of(name)
        for j in range(f):
            fr = row["fish"][ti * f + j]
            fish[s * f + j] = [float(fr[0]), float(fr[1]), float(fr[2])]
    return {"fish": fish, "balls": [[float(b[0]), float(b[1])] for b in row["balls"]]}


def start_state(mission: Any, rec: dict[str, Any]) -> Any:
    """The mission's initial state moved to row 0's placement, with row 0's clock (``TotalSeconds`` and
    ``RemainingCycles`` are state, so recordings of several match lengths share one compiled replay)."""
    ini = initial(rec)
    row = rec["trace"][0]
    s0 = mission.init(jax.random.key(0))
    s0 = mission.place(s0, ini["fish"], ini["balls"] or None)
    return s0.replace(total_seconds=jnp.asarray(row["tot"], jnp.int32),
                      remaining_cycles=jnp.asarray(row["rem"], jnp.int32))


@functools.cache
def stepper(mission: Any) -> Any:
    """``jax.jit(mission.step)``, one per mission object: the module's replays and closed-loop plays share it,
    so the collision pass (most of the compile time) compiles once per test module. Not vmapped and not
    inside a scan: the pass's ``lax.cond`` branches stay real branches (cheaper to compile and run than the
    selects ``vmap`` makes of them)."""
    return jax.jit(mission.step)


def _stack(rows: list[Any]) -> Any:
    """Rows of states stacked on the host (a device-side stack of thousands of operands compiles slowly)."""
    rows = jax.device_get(rows)
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *rows)


def replay(mission: Any, rec: dict[str, Any], dec: np.ndarray) -> Any:
    """The trajectory (C + 1 rows, numpy leaves) of one recording replayed open-loop with decisions
    ``dec`` (C, T, F, 2) (row k's applied in cycle k + 1), from row 0's placement and clock."""
    step = stepper(mission)
    key = jax.random.key(0)
    s = start_state(mission, rec)
    rows = [s]
    for d in jnp.asarray(dec, jnp.int32):
        s = step(key, s, d)
        rows.append(s)
    return _stack(rows)


def replay_batch(mission: Any, recs: list[dict[str, Any]], decs: list[np.ndarray]) -> list[Any]:
    """:func:`replay` of each recording (one compiled step for all)."""
    return [replay(mission, r, d) for r, d in zip(recs, decs, strict=True)]


def decisions(g: dict[str, np.ndarray], cycles: int) -> jax.Array:
    """(cycles, T, F, 2) int32: ``dec`` of row k applied in cycle k+1."""
    return jnp.asarray(g["dec"][:cycles], jnp.int32)


def col_bits(contacts: Any) -> np.ndarray:
    """(C, N) int the fish's ``Collision`` list as the harness's bits."""
    return (np.asarray(contacts.fish_fish).astype(int) * FISH_FISH + np.asarray(contacts.fish_ball) * FISH_BALL
            + np.asarray(contacts.fish_pool) * FISH_POOL + np.asarray(contacts.fish_obstacle) * FISH_OBSTACLE)


def row_state(traj: Any, c: int) -> Any:
    return jax.tree_util.tree_map(lambda a: a[c], traj)


def compare(mission: Any, traj: Any, rec: dict[str, Any], g: dict[str, np.ndarray], upto: int | None = None,
            private: Any = None) -> list[str]:
    """The mismatches of the first row that differs (empty: every row agrees bit for bit).

    Compared: every fish X/Z/th/V/VDir/W, gears in force and target, collision bits, tails (residues of
    sin(2 pi k) below 1e-12 rad compared to that size, as tests/test_golden_matches.py), every ball X/Z/V/VDir,
    scores, RemainingCycles, TotalSeconds, IsExchangedHalfCourt and the
    HtMissionVariables strings; ``private(state) -> list`` compares the mission's own fields (``pv``).
    """
    traj = jax.device_get(traj)
    fish, balls = traj.fish, traj.balls
    ours = {
        "X": fish.pos[..., 0], "Z": fish.pos[..., 1], "th": fish.theta, "V": fish.v, "VDir": fish.vdir,
        "W": fish.omega, "VC": fish.vcode, "TC": fish.tcode, "tV": fish.target_vcode, "tT": fish.target_tcode,
        "col": col_bits(traj.contacts), "score": traj.scores, "rem": traj.remaining_cycles,
        "tot": traj.total_seconds, "exch": traj.exchanged.astype(int),
    }
    if balls.pos.shape[-2]:
        ours["ball"] = np.concatenate([balls.pos, balls.v[..., None], balls.vdir[..., None]], axis=-1)
    n = len(g["rem"]) if upto is None else upto
    for c in range(n):
        bad = [f"row {c} {k}: ours {np.asarray(a[c]).tolist()} original {g[k][c].tolist()}"
               for k, a in ours.items() if not np.array_equal(np.asarray(a[c]), g[k][c])]
        tail, want = np.asarray(fish.tail[c]), g["tail"][c]
        exact = np.abs(want) > 1e-12
        if not (np.array_equal(tail[exact], want[exact]) and np.all(np.abs(tail[~exact]) < 1e-12)):
            bad.append(f"row {c} tail: ours {tail.tolist()} original {want.tolist()}")
        st = row_state(traj, c)
        ht = mission.mission_variables(st)
        if ht != rec["trace"][c]["ht"]:
            bad.append(f"row {c} HtMissionVariables: ours {ht} original {rec['trace'][c]['ht']}")
        if private is not None:
            pv = private(st)
            want_pv = rec["trace"][c]["pv"][: len(pv)]
            if pv != want_pv:
                bad.append(f"row {c} private fields: ours {pv} original {want_pv}")
        if bad:
            return bad
    return []


@functools.cache
def _decider(mission: Any, policies: tuple[Any, ...]) -> Any:
    from urwpg_jax.observe import observe

    t = mission.num_teams

    @jax.jit
    def decide(state: Any, key: jax.Array, pparams: tuple, pstate: tuple) -> tuple[jax.Array, tuple]:
        keys = jax.random.split(key, 2 * t)
        info = mission.public_info(state)
        out, new = [], []
        for s in range(t):
            obs = observe(mission.params, state, s, keys[2 * s], info)
            d, ps = policies[s].decide(pparams[s], obs, keys[2 * s + 1], pstate[s])
            out.append(jnp.asarray(d, jnp.int32))
            new.append(ps)
        return jnp.stack(out), tuple(new)

    return decide


def play(mission: Any, policies: tuple[Any, ...], pparams: tuple[Any, ...], key: jax.Array, cycles: int,
         state: Any = None) -> Any:
    """The trajectory (cycles + 1 rows, numpy leaves) of one match played closed-loop by ``policies`` (one per
    slot) with the timing of :func:`urwpg_jax.rollout.rollout`: V0/T7 in cycle 1, then each cycle's decisions
    from the observations after the previous one. Uses :func:`stepper`'s compiled step; the policies' decide
    compiles once per (mission, policies), whatever the params.

    Args: state: the initial state (default ``mission.init`` of the key's first split).
    """
    t, f = mission.num_teams, mission.fish_per_team
    step, decide = stepper(mission), _decider(mission, tuple(policies))
    k_init, k_run = jax.random.split(key)
    s = mission.init(k_init) if state is None else state
    ps = tuple(p.init_state(f) for p in policies)
    d = jnp.tile(jnp.array([0, 7], jnp.int32), (t, f, 1))
    rows = [s]
    for k in jax.random.split(k_run, cycles):
        k1, k2 = jax.random.split(k)
        s = step(k1, s, d)
        d, ps = decide(s, k2, tuple(pparams), ps)
        rows.append(s)
    return _stack(rows)
