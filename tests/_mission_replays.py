"""Replaying the oracle's mission traces (tests/golden/missions, format: tests/golden/README.md) open-loop.

A trace row k is the state after cycle k (row 0: after ``SetMission``), with fish in ``TeamsRef`` order and the
decision issued after the cycle (applied in cycle k + 1). :func:`load` turns a trace into arrays by strategy
slot (teams followed by name, ``Team1`` = slot 0); :func:`replay` runs the mission from row 0 with the recorded
decisions in one ``lax.scan``; :func:`compare` lists the fields of the first cycle that differ.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

GOLDEN = Path(__file__).parent / "golden" / "missions"
FISH_FIELDS = ("X", "Z", "th", "V", "VDir", "W", "VC", "TC", "tV", "tT", "decV", "decT", "col")


def read(name: str) -> dict[str, Any]:
    """The trace file ``tests/golden/missions/<name>.json.gz`` as a dict."""
    with gzip.open(GOLDEN / f"{name}.json.gz", "rt", encoding="utf-8") as fh:
        return json.load(fh)


def load(trace: dict[str, Any]) -> dict[str, Any]:
    """Per-row arrays by strategy slot.

    Returns: X, Z, th, V, VDir, W (C, N) float32; VC, TC, tV, tT, col (C, N) int; tail (C, N, 3) float32;
    dec (C, T, F, 2) int (by slot); balls (C, M, 4) float32 [X, Z, V, VDir]; ball_col (C, M) int;
    score (C, T); rem, tot, run, exch (C,); ht: list of dicts; pv: list of the mission's private fields;
    events: list of (cycle, event). Slot s is the team at ``TeamsRef[s]`` in row 0 (followed by name).
    """
    rows = trace["trace"]
    slot_of = {team[0]: i for i, team in enumerate(rows[0]["teams"])}
    c = len(rows)
    t = len(rows[0]["teams"])
    n = len(rows[0]["fish"])
    f = n // t
    m = len(rows[0]["balls"])
    out: dict[str, Any] = {k: np.zeros((c, n), np.float32) for k in FISH_FIELDS[:6]}
    out.update({k: np.zeros((c, n), np.int64) for k in ("VC", "TC", "tV", "tT", "col")})
    out["tail"] = np.zeros((c, n, 3), np.float32)
    out["dec"] = np.zeros((c, t, f, 2), np.int64)
    out["score"] = np.zeros((c, t), np.int64)
    out["balls"] = np.zeros((c, m, 4), np.float32)
    out["ball_col"] = np.zeros((c, m), np.int64)
    for i, r in enumerate(rows):
        for ti, (name, _half, score) in enumerate(r["teams"]):
            s = slot_of[name]
            out["score"][i, s] = score
            for j in range(f):
                row = r["fish"][ti * f + j]
                k = s * f + j
                for q, key in enumerate(FISH_FIELDS[:6]):
                    out[key][i, k] = np.float32(float(row[q]))
                for q, key in zip(range(6, 10), ("VC", "TC", "tV", "tT"), strict=True):
                    out[key][i, k] = row[q]
                out["dec"][i, s, j] = (row[10], row[11])
                out["col"][i, k] = row[12]
                out["tail"][i, k] = np.array([float(a) for a in row[13:16]], np.float32)
        for b, row in enumerate(r["balls"]):
            out["balls"][i, b] = np.array([float(a) for a in row[:4]], np.float32)
            out["ball_col"][i, b] = row[4]
    for key in ("rem", "tot", "run", "exch"):
        out[key] = np.array([int(r[key]) for r in rows])
    out["ht"] = [r["ht"] for r in rows]
    out["pv"] = [r["pv"] for r in rows]
    out["events"] = [(e["cycle"], e["event"]) for e in trace["events"]]
    return out


def initial(g: dict[str, Any]) -> dict[str, Any]:
    """Row 0 as ``Match(..., initial=...)`` / ``Mission.place`` takes it (fish in slot order = TeamsRef order at
    kick-off)."""
    fish = np.stack([g["X"][0], g["Z"][0], g["th"][0]], -1)
    return {"fish": fish.tolist(), "balls": g["balls"][0, :, :2].tolist()}


def start_state(mission: Any, g: dict[str, Any]) -> Any:
    """``mission.init`` placed at row 0, with row 0's clock (a trace of another match length starts as that
    length's ``SetMission`` would: only RemainingCycles and TotalSeconds depend on it)."""
    s0 = mission.init(jax.random.key(0))
    ini = initial(g)
    s0 = mission.place(s0, ini["fish"], ini["balls"])
    return s0.replace(remaining_cycles=jnp.asarray(int(g["rem"][0]), jnp.int32),
                      total_seconds=jnp.asarray(int(g["tot"][0]), jnp.int32))


class Runner:
    """One compiled closed-loop / open-loop chunk of ``CHUNK`` cycles of one match, shared by every replay and
    rollout of a test module (one compile per mission).

    Each cycle applies either the recorded decisions (``recorded``) or the policies' decisions from the last
    observation (slot s plays ``policies[s]`` with its default gains, noise-free observations); the first cycle
    of a closed-loop run plays the ``ResetDecision`` V0/T7, as the original.
    """

    CHUNK = 100

    def __init__(self, mission: Any, policies: tuple[Any, ...]) -> None:
        from urwpg_jax.observe import observe

        self.mission, self.policies = mission, policies
        t, f = mission.num_teams, mission.fish_per_team

        def decide(s: Any, ps: tuple[Any, ...]) -> tuple[jax.Array, tuple[Any, ...]]:
            info = mission.public_info(s)
            out, new = [], []
            for slot in range(t):
                pol = policies[slot]
                obs = observe(mission.params, s, slot, jax.random.key(0), info)
                d, p = pol.decide(pol.default_params, obs, jax.random.key(1), ps[slot])
                out.append(jnp.asarray(d, jnp.int32))
                new.append(p)
            return jnp.stack(out), tuple(new)

        def run(s0: Any, d0: jax.Array, ps0: tuple[Any, ...], dec: jax.Array, recorded: jax.Array) -> Any:
            def body(carry: Any, d_rec: jax.Array) -> tuple[Any, Any]:
                s, d, ps = carry
                s = mission.step(jax.random.key(0), s, jnp.where(recorded, d_rec, d))
                d_new, ps_new = decide(s, ps)
                return (s, d_new, ps_new), s
            (s, d, ps), traj = jax.lax.scan(body, (s0, d0, ps0), dec)
            return (s, d, ps), traj

        self._run = jax.jit(run)
        self._t, self._f = t, f

    def _go(self, s0: Any, dec: np.ndarray, recorded: bool) -> Any:
        n = dec.shape[0]
        d = jnp.tile(jnp.array([0, 7], jnp.int32), (self._t, self._f, 1))
        ps = tuple(p.init_state(self._f) for p in self.policies)
        carry = (s0, d, ps)
        parts = []
        for i in range(0, n, self.CHUNK):
            chunk = np.zeros((self.CHUNK, self._t, self._f, 2), np.int32)
            chunk[:, :, :, 1] = 7
            piece = dec[i:i + self.CHUNK]
            chunk[:len(piece)] = piece
            carry, traj = self._run(*carry, jnp.asarray(chunk), jnp.asarray(recorded))
            parts.append(jax.device_get(traj))
        traj = jax.tree_util.tree_map(lambda *a: np.concatenate(a)[:n], *parts)
        return jax.tree_util.tree_map(lambda a, b: np.concatenate([np.asarray(a)[None], b]),
                                      jax.device_get(s0), traj)

    def replay(self, g: dict[str, Any], cycles: int | None = None, start: Any = None) -> Any:
        """The trajectory (host arrays, leading axis cycles + 1) over the recorded decisions from row 0."""
        n = len(g["rem"]) - 1 if cycles is None else cycles
        s0 = start_state(self.mission, g) if start is None else start
        return self._go(s0, np.asarray(g["dec"][:n], np.int32), True)

    def play(self, s0: Any, cycles: int) -> Any:
        """The trajectory of ``cycles`` closed-loop cycles from ``s0`` (host arrays)."""
        return self._go(s0, np.zeros((cycles, self._t, self._f, 2), np.int32), False)


def row(traj: Any, c: int) -> Any:
    """Row c of a host trajectory."""
    return jax.tree_util.tree_map(lambda a: a[c], traj)


def compare(mission: Any, traj: Any, g: dict[str, Any], upto: int | None = None, ht: bool = True,
            colbits: bool = False) -> list[str]:
    """The mismatches of the first cycle where ``traj`` and the trace differ (empty: identical).

    Compared bit for bit: every fish X/Z/th/V/VDir/W, codes, target codes, tails (residues of sin(2 pi k) below
    1e-12 rad to that size, as tests/test_golden_matches.py); every ball X/Z/V/VDir; scores; RemainingCycles;
    TotalSeconds; exchanged; running; HtMissionVariables (``ht``); the FISH_BALL bit of every fish, and of
    the balls where it is their last collision (``colbits``).
    """
    fish, balls = traj.fish, traj.balls
    ours = {
        "X": fish.pos[..., 0], "Z": fish.pos[..., 1], "th": fish.theta, "V": fish.v, "VDir": fish.vdir,
        "W": fish.omega, "VC": fish.vcode, "TC": fish.tcode, "tV": fish.target_vcode, "tT": fish.target_tcode,
        "balls": np.concatenate([balls.pos, balls.v[..., None], balls.vdir[..., None]], -1),
        "score": traj.scores, "rem": traj.remaining_cycles, "tot": traj.total_seconds,
        "exch": traj.exchanged.astype(np.int64),
    }
    n = min(len(g["rem"]), ours["rem"].shape[0]) if upto is None else upto
    for c in range(n):
        bad = [f"cycle {c} {k}: ours {np.asarray(a[c]).tolist()} original {np.asarray(g[k][c]).tolist()}"
               for k, a in ours.items() if not np.array_equal(np.asarray(a[c]), np.asarray(g[k][c]))]
        tail, want = np.asarray(fish.tail[c]), g["tail"][c]
        exact = np.abs(want) > 1e-12
        if not (np.array_equal(tail[exact], want[exact]) and np.all(np.abs(tail[~exact]) < 1e-12)):
            bad.append(f"cycle {c} tail: ours {tail.tolist()} original {want.tolist()}")
        # IsRunning: 0 before START (row 0), then 1 until the match ends
        if c > 0 and bool(traj.done[c]) != (g["run"][c] == 0):
            bad.append(f"cycle {c} done: ours {bool(traj.done[c])} original running {g['run'][c]}")
        if colbits and c > 0:
            fb = (g["col"][c] & 2) != 0
            if not np.array_equal(np.asarray(traj.contacts.fish_ball[c]), fb):
                bad.append(f"cycle {c} FISH_BALL: ours {np.asarray(traj.contacts.fish_ball[c]).tolist()} "
                           f"original {fb.tolist()}")
            # a ball keeps only its last collision type (later ball-wall / ball-obstacle tests overwrite it):
            # where the original's last one is FISH_BALL, ours must have a fish contact
            bb = g["ball_col"][c] == 2
            if np.any(bb & ~np.asarray(traj.contacts.ball_fish[c])):
                bad.append(f"cycle {c} ball FISH_BALL: ours {np.asarray(traj.contacts.ball_fish[c]).tolist()} "
                           f"original bits {g['ball_col'][c].tolist()}")
        if ht:
            got = mission.mission_variables(row(traj, c))
            if got != g["ht"][c]:
                diff = {k: (got.get(k), g["ht"][c].get(k)) for k in set(got) | set(g["ht"][c])
                        if got.get(k) != g["ht"][c].get(k)}
                bad.append(f"cycle {c} HtMissionVariables (ours, original): {diff}")
        if bad:
            return bad
    return []
