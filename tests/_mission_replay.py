"""The one helper for the oracle's recorded mission traces (tests/golden/missions/*.json.gz; format:
tests/golden/README.md and the oracle's missions/README.md), and the mission modules' end-to-end helpers.

A trace row k is the state after cycle k (row 0: after ``SetMission`` and any placement), fish in ``TeamsRef``
order; a row's ``dec`` is the decision issued after that cycle, applied in cycle k + 1. :func:`load` reads a
trace, :func:`arrays` turns it into arrays by strategy slot (slot s = the team at ``TeamsRef[s]`` in row 0),
:func:`replay` runs the mission open-loop from row 0 with the recorded decisions, :func:`compare` names the
first cycle and the fields where a replay and its trace differ, :func:`play` plays a match closed-loop.

Why one compiled cycle for everything: compiling the collision pass is nearly all of a mission module's time
(several minutes on a 2-core CI machine, against about 5 ms a cycle to run it). Replays and plays step with
the jitted cycle of :class:`urwpg_jax.reference.Match` (cached per mission object), so a module's replays,
plays and ``Match`` runs of its mission fixture share one compile, whatever the trace lengths; it is not
vmapped (a vmapped ``lax.cond`` computes both branches, and compiling the batched pass cost 3 to 5 times
more) and not inside a scan (a scan would compile the pass a second time).
"""

from __future__ import annotations

import functools
import gzip
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

import urwpg_jax  # noqa: F401  (XLA flags before jax)

GOLDEN = Path(__file__).parent / "golden" / "missions"
FISH_FISH, FISH_BALL, FISH_POOL, FISH_OBSTACLE, BALL_OBSTACLE = 1, 2, 4, 8, 64
ALL_FISH_BITS = FISH_FISH | FISH_BALL | FISH_POOL | FISH_OBSTACLE
FISH_FLOATS = ("X", "Z", "th", "V", "VDir", "W")
FISH_INTS = ("VC", "TC", "tV", "tT")


# ------------------------------------------------------------------------------------------ reading traces
@functools.cache
def load(name: str) -> dict[str, Any]:
    """The parsed trace ``tests/golden/missions/<name>.json.gz`` (cached: do not modify it)."""
    with gzip.open(GOLDEN / f"{name}.json.gz", "rt", encoding="utf-8") as fh:
        return json.load(fh)


def f32(x: Any) -> np.ndarray:
    """float32 of the recorded decimal strings or numbers (through float64, as the harness prints them)."""
    return np.asarray(x, np.float64).astype(np.float32)


def private(rec: dict[str, Any], row: dict[str, Any]) -> dict[str, Any]:
    """The mission's private fields of a row by name (``inputs.private_fields``: "Class.name:Type")."""
    names = [n.split(".", 1)[1].split(":", 1)[0] for n in rec["inputs"]["private_fields"]]
    return dict(zip(names, row["pv"], strict=True))


def aborted_cycles(rec: dict[str, Any]) -> list[int]:
    """The cycles in which the original's step threw (an ``exception`` event)."""
    return [e["cycle"] for e in rec["events"] if e["event"]["type"] == "exception"]


def arrays(rec: dict[str, Any]) -> dict[str, Any]:
    """Per-row arrays of a trace by strategy slot (fish index slot * F + j).

    Returns: X, Z, th, V, VDir, W (C, N) float32; VC, TC, tV, tT, col (C, N) int; tail (C, N, 3) float32;
    dec (C, T, F, 2) int; balls (C, M, 4) float32 [X, Z, V, VDir]; ball_col (C, M) int; score (C, T);
    rem, tot, run, exch (C,) int; ht, pv: the rows' HtMissionVariables and private fields; events: list of
    (cycle, event); rows: the raw rows; stopped: the server's loop ended the run before ``max_cycles``.
    """
    rows = rec["trace"]
    slot_of = {team[0]: i for i, team in enumerate(rows[0]["teams"])}
    c, t, n, m = len(rows), len(rows[0]["teams"]), len(rows[0]["fish"]), len(rows[0]["balls"])
    f = n // t
    out: dict[str, Any] = {k: np.zeros((c, n), np.float32) for k in FISH_FLOATS}
    out.update({k: np.zeros((c, n), np.int64) for k in (*FISH_INTS, "col")})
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
                fr = r["fish"][ti * f + j]
                k = s * f + j
                for q, key in enumerate(FISH_FLOATS):
                    out[key][i, k] = np.float32(float(fr[q]))
                for q, key in enumerate(FISH_INTS, 6):
                    out[key][i, k] = fr[q]
                out["dec"][i, s, j] = fr[10:12]
                out["col"][i, k] = fr[12]
                out["tail"][i, k] = [np.float32(float(a)) for a in fr[13:16]]
        for b, br in enumerate(r["balls"]):
            out["balls"][i, b] = [np.float32(float(a)) for a in br[:4]]
            out["ball_col"][i, b] = br[4]
    for key in ("rem", "tot", "run", "exch"):
        out[key] = np.array([int(r[key]) for r in rows])
    out["ht"] = [r["ht"] for r in rows]
    out["pv"] = [r["pv"] for r in rows]
    out["events"] = [(e["cycle"], e["event"]) for e in rec["events"]]
    out["rows"] = rows
    inp = rec.get("inputs", {})
    out["stopped"] = inp.get("cycles_run", 0) < inp.get("max_cycles", 0)
    return out


def initial(g: dict[str, Any]) -> dict[str, Any]:
    """Row 0 as ``Match(..., initial=...)`` / ``Mission.place`` take it: fish [x, z, heading] in slot order,
    balls [x, z]."""
    fish = np.stack([g["X"][0], g["Z"][0], g["th"][0]], -1)
    return {"fish": fish.tolist(), "balls": g["balls"][0, :, :2].tolist()}


def start_state(mission: Any, g: dict[str, Any], rules_from: Callable[[dict[str, Any]], Any] | None = None,
                rec: dict[str, Any] | None = None) -> Any:
    """``mission.init`` moved to row 0's placement with row 0's clock (``TotalSeconds`` and
    ``RemainingCycles`` are state, so recordings of several match lengths share one compile); with
    ``rules_from`` (and the recording ``rec``) also the mission's private fields of row 0
    (``rules_from(private(rec, row 0))``)."""
    ini = initial(g)
    s = mission.init(jax.random.key(0))
    s = mission.place(s, ini["fish"], ini["balls"] or None)
    s = s.replace(remaining_cycles=jnp.asarray(int(g["rem"][0]), jnp.int32),
                  total_seconds=jnp.asarray(int(g["tot"][0]), jnp.int32))
    if rules_from is not None:
        if rec is None:
            raise ValueError("start_state: rules_from needs the recording rec (its inputs name the fields)")
        s = s.replace(rules=rules_from(private(rec, rec["trace"][0])))
    return s


# ---------------------------------------------------------------------------------------------- running
_RUN_KEY = jax.random.key(0)


def _cycle(mission: Any) -> Callable[..., Any]:
    """The mission's jitted cycle (state, run key, cycle number, decisions) -> (state, packed views), as
    ``reference.Match`` compiles it (one compile per mission object, shared with the module's Match runs)."""
    from urwpg_jax.reference.match import _compiled

    return _compiled(mission).cycle


def _stack(rows: list[Any]) -> Any:
    """Rows of states stacked on the host, leading axis the row (a device-side stack of thousands of operands
    compiles slowly)."""
    rows = jax.device_get(rows)
    return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *rows)


def row(traj: Any, c: int) -> Any:
    """Row c of a host trajectory."""
    return jax.tree_util.tree_map(lambda a: a[c], traj)


def replay(mission: Any, g: dict[str, Any], dec: np.ndarray | None = None, start: Any = None,
           cycles: int | None = None) -> Any:
    """The trajectory (cycles + 1 rows, numpy leaves; row 0 = ``start``) of a recording replayed open-loop.

    Args:
      g: the recording's :func:`arrays`. dec: (C, T, F, 2) the decisions applied in cycles 1.. (default the
        recorded ones, ``g["dec"]``: row k's in cycle k + 1). start: the state of row 0 (default
        :func:`start_state`). cycles: how many (default every recorded one, ``len(g["rem"]) - 1``).
    Open-loop because controller feedback would amplify a last-ulp difference into a different match.
    """
    n = len(g["rem"]) - 1 if cycles is None else cycles
    dec = np.asarray(g["dec"] if dec is None else dec, np.int32)[:n]
    if dec.shape[0] != n:
        raise ValueError(f"replay: {n} cycles asked, {dec.shape[0]} decisions given")
    s = start_state(mission, g) if start is None else start
    cycle = _cycle(mission)
    rows = [s]
    for c in range(n):
        s, _ = cycle(s, _RUN_KEY, np.int32(c + 1), dec[c])
        rows.append(s)
    return _stack(rows)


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


def play(mission: Any, policies: tuple[Any, ...], pparams: tuple[Any, ...] | None = None,
         key: jax.Array | None = None, cycles: int = 100, state: Any = None) -> Any:
    """The trajectory (cycles + 1 rows, numpy leaves) of a match played closed-loop by ``policies`` (one per
    slot) with the timing of :func:`urwpg_jax.rollout.rollout`: V0/T7 in cycle 1, then each cycle's decisions
    from the observations after the previous one. Steps with the module's shared compiled cycle; the policies'
    decide compiles once per (mission, policies), whatever the params.

    Args: pparams: the policies' params (default theirs); key: the decisions' key (default key 0); state: the
    initial state (default ``mission.init`` of the key's first split).
    """
    t, f = mission.num_teams, mission.fish_per_team
    pparams = tuple(p.default_params for p in policies) if pparams is None else tuple(pparams)
    key = jax.random.key(0) if key is None else key
    cycle, decide = _cycle(mission), _decider(mission, tuple(policies))
    k_init, k_run = jax.random.split(key)
    s = mission.init(k_init) if state is None else state
    ps = tuple(p.init_state(f) for p in policies)
    d = np.tile(np.int32([0, 7]), (t, f, 1))
    rows = [s]
    for c, k in enumerate(jax.random.split(k_run, cycles)):
        s, _ = cycle(s, _RUN_KEY, np.int32(c + 1), d)
        d, ps = decide(s, k, pparams, ps)
        d = np.asarray(d, np.int32)
        rows.append(s)
    return _stack(rows)



class Runner:
    """A mission and the policies of its closed-loop plays bound together: ``replay(g)`` is :func:`replay`
    of a recording, ``play(s0, cycles)`` :func:`play` from ``s0`` with the policies' default params."""

    def __init__(self, mission: Any, policies: tuple[Any, ...]) -> None:
        self.mission, self.policies = mission, tuple(policies)

    def replay(self, g: dict[str, Any], cycles: int | None = None, start: Any = None) -> Any:
        return replay(self.mission, g, start=start, cycles=cycles)

    def play(self, s0: Any, cycles: int) -> Any:
        return play(self.mission, self.policies, cycles=cycles, state=s0)

# -------------------------------------------------------------------------------------------- comparing
def col_bits(contacts: Any) -> np.ndarray:
    """(..., N) int: the fish's ``Collision`` lists as the harness's bits."""
    return (np.asarray(contacts.fish_fish).astype(np.int64) * FISH_FISH
            + np.asarray(contacts.fish_ball) * FISH_BALL + np.asarray(contacts.fish_pool) * FISH_POOL
            + np.asarray(contacts.fish_obstacle) * FISH_OBSTACLE)


def compare(mission: Any, traj: Any, g: dict[str, Any], *, fish_bits: int = ALL_FISH_BITS,
            ball_fish: bool = False, ball_obstacle: bool = False, ht_row0: bool = True,
            done: str | None = "running",
            private: Callable[[Any], list[Any]] | None = None,
            checks: Callable[[Any, dict[str, Any], int], list[str]] | None = None) -> list[str]:
    """The mismatches of the first row where a replay ``traj`` (rows as in the trace) and the recording's
    :func:`arrays` ``g`` differ, each naming the row (cycle) and the field; empty: every row agrees.

    Compared bit for bit in every row: every fish X/Z/th/V/VDir/W, gears in force and target, tails (residues
    of sin(2 pi k) below 1e-12 rad compared to that size, as tests/test_golden_matches.py), the ``fish_bits``
    of its collision bits (default all four); every ball X/Z/V/VDir; scores, RemainingCycles, TotalSeconds,
    IsExchangedHalfCourt; from row 1 on ``done`` against IsRunning (``done="running"``; ``"stopped"``: also
    done in the last row of a run the server's loop stopped early; None: not compared); the
    HtMissionVariables (from row 1 where not ``ht_row0``: private fields placed at row 0 are published only
    in cycle 1).
    Optional: ``ball_fish``: where a ball's last recorded collision is FISH_BALL, ours has a fish contact (a
    ball keeps only its last one); ``ball_obstacle``: the balls' BALL_OBSTACLE bits exactly (from row 1);
    ``private(state) -> list`` equals the row's ``pv`` (its first fields); ``checks(state, raw row, c)``.
    """
    traj = jax.device_get(traj)
    fish, balls = traj.fish, traj.balls
    ours = {
        "X": fish.pos[..., 0], "Z": fish.pos[..., 1], "th": fish.theta, "V": fish.v, "VDir": fish.vdir,
        "W": fish.omega, "VC": fish.vcode, "TC": fish.tcode, "tV": fish.target_vcode, "tT": fish.target_tcode,
        "col": col_bits(traj.contacts) & fish_bits,
        "balls": np.concatenate([balls.pos, balls.v[..., None], balls.vdir[..., None]], -1),
        "score": traj.scores, "rem": traj.remaining_cycles, "tot": traj.total_seconds,
        "exch": np.asarray(traj.exchanged).astype(np.int64),
    }
    want = dict(g, col=g["col"] & fish_bits)
    last = len(g["rem"]) - 1
    if ours["rem"].shape[0] != last + 1:
        return [f"replay has {ours['rem'].shape[0]} rows, the recording {last + 1}"]
    for c in range(last + 1):
        bad = [f"cycle {c} {k}: ours {np.asarray(a[c]).tolist()} original {np.asarray(want[k][c]).tolist()}"
               for k, a in ours.items() if not np.array_equal(np.asarray(a[c]), np.asarray(want[k][c]))]
        tail, wt = np.asarray(fish.tail[c]), g["tail"][c]
        exact = np.abs(wt) > 1e-12
        if not (np.array_equal(tail[exact], wt[exact]) and np.all(np.abs(tail[~exact]) < 1e-12)):
            bad.append(f"cycle {c} tail: ours {tail.tolist()} original {wt.tolist()}")
        stop = done == "stopped" and c == last and g["stopped"]
        if c > 0 and done is not None and bool(traj.done[c]) != (g["run"][c] == 0 or stop):
            bad.append(f"cycle {c} done: ours {bool(traj.done[c])} original running {g['run'][c]}"
                       f"{' (the run stopped here)' if stop else ''}")
        if c > 0 and ball_fish:
            bb = g["ball_col"][c] == FISH_BALL
            got = np.asarray(traj.contacts.ball_fish[c])
            if np.any(bb & ~got):
                bad.append(f"cycle {c} ball FISH_BALL: ours {got.tolist()} "
                           f"original bits {g['ball_col'][c].tolist()}")
        if c > 0 and ball_obstacle:
            bo = (g["ball_col"][c] & BALL_OBSTACLE) != 0
            got = np.asarray(traj.contacts.ball_obstacle[c])
            if not np.array_equal(got, bo):
                bad.append(f"cycle {c} ball BALL_OBSTACLE: ours {got.tolist()} original {bo.tolist()}")
        st = row(traj, c)
        if c > 0 or ht_row0:
            ht = mission.mission_variables(st)
            if ht != g["ht"][c]:
                diff = {k: (ht.get(k), g["ht"][c].get(k)) for k in set(ht) | set(g["ht"][c])
                        if ht.get(k) != g["ht"][c].get(k)}
                bad.append(f"cycle {c} HtMissionVariables (ours, original): {diff}")
        if private is not None:
            pv = private(st)
            want_pv = g["pv"][c][: len(pv)]
            if pv != want_pv:
                bad.append(f"cycle {c} private fields: ours {pv} original {want_pv}")
        if checks is not None:
            bad += checks(st, g["rows"][c], c)
        if bad:
            return bad
    return []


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


# ------------------------------------------------------------------------------------------- end to end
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


# ----------------------------------------------------------------------------------- a module's recordings
def replay_all(mission: Any, names: Any, rules_from: Callable[[dict[str, Any]], Any] | None = None
               ) -> tuple[list[dict[str, Any]], list[dict[str, Any]], list[Any]]:
    """(recordings, their :func:`arrays`, their trajectories) of the traces ``names`` replayed open-loop with
    their recorded decisions from their row 0 (with its private fields where ``rules_from``)."""
    recs = [load(n) for n in names]
    gs = [arrays(r) for r in recs]
    trajs = [replay(mission, g, start=start_state(mission, g, rules_from, r))
             for r, g in zip(recs, gs, strict=True)]
    return recs, gs, trajs


def stack(trajs: list[Any]) -> Any:
    """Trajectories stacked (B, R, ...) with R the longest one's rows; a shorter one's rows after its end
    repeat its last row (index a recording's rows only)."""
    r = max(jax.tree_util.tree_leaves(t)[0].shape[0] for t in trajs)

    def pad(a: np.ndarray) -> np.ndarray:
        return np.concatenate([a, np.repeat(a[-1:], r - a.shape[0], 0)]) if a.shape[0] < r else a

    return jax.tree_util.tree_map(lambda *xs: np.stack([pad(x) for x in xs]), *trajs)
