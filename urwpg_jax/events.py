"""Event markers of a recorded match, derived from a replay's per-row arrays (for the viewer's timeline).

Each event is a JSON dict ``{"cycle": c, "kind": k, ...}`` (``cycle`` = the replay row where it shows). Kinds,
and the rule each is derived by (rows c-1 -> c; a rule whose arrays were not recorded yields nothing):

- ``goal`` (``slot``, ``score``): ``scores[c, s] > scores[c-1, s]``.
- ``foul`` (``slot``, ``fish``, ``type`` 1..3): ``foul_flag`` of a fish turns non-zero; without ``foul_flag``,
  ``fouls[c, s]`` rises (``slot`` only).
- ``dead_ball``: the ``dead_balls`` counter rises.
- ``exchange``: ``exchanged`` toggles. ``period`` (``period``, ``total_seconds``): ``period`` or
  ``total_seconds`` changes (clutch-shot or shoot-out time starts). ``full_time``: ``done`` turns on.
- ``ball_stop`` (``ball``, ``fish``: the fish with a fish-ball contact), the original's fresh-contact quirk
  (spec 5.3): on a fresh fish-ball contact the second detection after the half-cycle rollback finds nothing,
  the response gets a zero normal and returns zero velocities, and the ball stops dead with ``VDir = pi/2``.
  Rule: some fish has ``FISH_BALL`` in row c, ball m moved in row c-1 (``ball_v > 1`` mm/s) and has
  ``ball_v == 0`` and ``ball_vdir == float32(pi/2)`` in row c. (Friction keeps the direction, and a rule reset
  sets ``VDir = 0``, so neither is mistaken for it.)
- ``wall_jump`` (``fish``, ``slot``, ``wall``, ``mm``), the border clamp's position jump (spec 5.5): the clamp
  moves the fish by whatever puts the extreme vertex of its *held* hull (built before the cycle's other
  corrections) back on the wall line, so a fish pressed against a wall or goal block can be thrown further
  than it swims. Rule: in row c the fish is not being re-placed (no goal, exchange, period change or dead
  ball in that row, ``foul_flag`` zero in rows c-1 and c) and has no ``FISH_BALL`` (or ``FISH_FISH``, when
  recorded) contact; its displacement ``d = pos[c] - pos[c-1]`` is longer than its locomotion step ``s``
  (the original's whole-millimetre step from ``fish_v`` and ``fish_vdir`` of row c-1) by more than ``tol``
  (2 mm, plus the pose-noise bound ``30 |omega| * 0.77`` mm when pose noise is on); its hull in row c lies
  within 15 mm of a wall's clamp line (wall +- 5 mm) or of a goal block; and ``d - s`` points away from that
  wall by more than ``tol``. ``mm`` = ``|d - s|``. Checked against the original's own records: every jump
  this rule finds in the golden traces is on a fish the original flagged ``FISH_POOL`` in that cycle
  (tests/test_events.py).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np

KINDS: tuple[str, ...] = ("goal", "foul", "dead_ball", "exchange", "period", "full_time", "ball_stop",
                          "wall_jump")
QUIRKS: tuple[str, ...] = ("ball_stop", "wall_jump")
HALF_PI_F32 = np.float32(np.float32(np.pi) / np.float32(2))
BALL_MOVING_MMPS = 1.0
JUMP_TOL_MM = 2.0
WALL_MARGIN_MM = 15.0
WALL_CLAMP_MM = 5.0  # the fish-border clamp keeps the hull 5 mm off each wall (spec 5.5)
_SHAPE_CHUNK = 64


def derive(replay: Any) -> list[dict[str, Any]]:
    """All events of a :class:`~urwpg_jax.replay.Replay`, sorted by cycle (then by ``KINDS`` order)."""
    ev: list[dict[str, Any]] = []
    ev += _rule_events(replay)
    ev += ball_stops(replay)
    ev += wall_jumps(replay)
    order = {k: i for i, k in enumerate(KINDS)}
    return sorted(ev, key=lambda e: (e["cycle"], order.get(e["kind"], 99), e.get("fish", -1)))


def _arr(replay: Any, name: str) -> np.ndarray | None:
    return replay.arrays.get(name)


def _rule_events(rp: Any) -> list[dict[str, Any]]:
    out: list[dict[str, Any]] = []
    f = rp.fish_per_team
    sc = rp.scores
    for c, s in np.argwhere(sc[1:] > sc[:-1]):
        out.append({"cycle": int(c) + 1, "kind": "goal", "slot": int(s), "score": sc[c + 1].tolist()})
    flag = _arr(rp, "foul_flag")
    fouls = _arr(rp, "fouls")
    if flag is not None:
        for c, i in np.argwhere((flag[1:] != 0) & (flag[:-1] == 0)):
            out.append({"cycle": int(c) + 1, "kind": "foul", "slot": int(i) // f, "fish": int(i),
                        "type": int(flag[c + 1, i])})
    elif fouls is not None:
        for c, s in np.argwhere(fouls[1:] > fouls[:-1]):
            out.append({"cycle": int(c) + 1, "kind": "foul", "slot": int(s)})
    dead = _arr(rp, "dead_balls")
    if dead is not None:
        for c in np.flatnonzero(dead[1:] > dead[:-1]):
            out.append({"cycle": int(c) + 1, "kind": "dead_ball"})
    ex = rp.exchanged
    for c in np.flatnonzero(ex[1:] != ex[:-1]):
        out.append({"cycle": int(c) + 1, "kind": "exchange", "exchanged": bool(ex[c + 1])})
    per, tot = rp.period, rp.total_seconds
    for c in np.flatnonzero((per[1:] != per[:-1]) | (tot[1:] != tot[:-1])):
        out.append({"cycle": int(c) + 1, "kind": "period", "period": int(per[c + 1]),
                    "total_seconds": int(tot[c + 1])})
    done = rp.done
    for c in np.flatnonzero(done[1:] & ~done[:-1]):
        out.append({"cycle": int(c) + 1, "kind": "full_time"})
    return out


def _contact(rp: Any, name: str) -> np.ndarray | None:
    """(T+1, N) bool of one contact kind, or None when it was not recorded."""
    from .replay import CONTACT_BITS

    bits = _arr(rp, "fish_contact")
    if bits is None or name not in rp.header.get("contacts_known", []):
        return None
    return (bits & np.uint8(CONTACT_BITS[name])) != 0


def ball_stops(rp: Any) -> list[dict[str, Any]]:
    """``ball_stop`` events (the fresh-contact quirk; rule in the module docstring)."""
    v, vdir, touch = _arr(rp, "ball_v"), _arr(rp, "ball_vdir"), _contact(rp, "FISH_BALL")
    if v is None or vdir is None or touch is None:
        return []
    hit = (touch[1:].any(axis=1)[:, None] & (v[:-1] > BALL_MOVING_MMPS) & (v[1:] == 0)
           & (vdir[1:] == HALF_PI_F32))
    return [{"cycle": int(c) + 1, "kind": "ball_stop", "ball": int(m),
             "fish": np.flatnonzero(touch[c + 1]).tolist()} for c, m in np.argwhere(hit)]


def reset_rows(rp: Any) -> np.ndarray:
    """(T+1,) bool rows where the rules re-placed objects (goal, exchange, period change, dead ball)."""
    rows = rp.scores.shape[0]
    r = np.zeros(rows, bool)
    r[1:] = (np.any(rp.scores[1:] != rp.scores[:-1], axis=-1) | (rp.exchanged[1:] != rp.exchanged[:-1])
             | (rp.period[1:] != rp.period[:-1]) | (rp.total_seconds[1:] != rp.total_seconds[:-1]))
    dead = _arr(rp, "dead_balls")
    if dead is not None:
        r[1:] |= dead[1:] != dead[:-1]
    return r


def locomotion_step(v: np.ndarray, vdir: np.ndarray, dt: float) -> np.ndarray:
    """(..., 2) [mm] the whole-millimetre step ``UpdateFishPose`` takes from speed v [mm/s] and direction
    vdir [rad] (``(int)(V*t*cos + 0.5)``, truncated toward zero; :func:`urwpg_jax.fish.integer_step`)."""
    vt = (v.astype(np.float32) * np.float32(dt)).astype(np.float64)
    a = vdir.astype(np.float32).astype(np.float64)
    return np.stack([np.trunc(vt * np.cos(a) + 0.5), np.trunc(vt * np.sin(a) + 0.5)], -1)


@functools.cache
def _jitted_hull() -> Any:
    import jax

    from .shapes import fish_shape

    return jax.jit(lambda g, p, t, tl: fish_shape(g, p, t, tl).hull, static_argnums=0)


def _hulls(rp: Any, rows: np.ndarray, fish: np.ndarray) -> np.ndarray:
    """(K, 7, 2) float32 [mm] hulls of the given (row, fish) pairs, computed in fixed-size chunks."""
    import jax.numpy as jnp

    geom = rp.params().fish
    k = len(rows)
    size = max(-(-k // _SHAPE_CHUNK) * _SHAPE_CHUNK, _SHAPE_CHUNK)
    idx_r = np.concatenate([rows, np.full(size - k, rows[0])])
    idx_f = np.concatenate([fish, np.full(size - k, fish[0])])
    out = []
    for a in range(0, size, _SHAPE_CHUNK):
        r, f = idx_r[a:a + _SHAPE_CHUNK], idx_f[a:a + _SHAPE_CHUNK]
        hull = _jitted_hull()(geom, jnp.asarray(rp.fish_pos[r, f]), jnp.asarray(rp.fish_theta[r, f]),
                              jnp.asarray(rp.fish_tail[r, f]))
        out.append(np.asarray(hull))
    return np.concatenate(out)[:k]


def _walls(rp: Any) -> list[tuple[str, np.ndarray, Any]]:
    """(name, inward unit normal (2,), near(hull (K, 7, 2)) -> (K,) bool) per wall and goal block."""
    fld = rp.scene["field"]
    lx, lz = fld["length_x"] / 2, fld["length_z"] / 2
    m = WALL_MARGIN_MM
    walls: list[tuple[str, np.ndarray, Any]] = [
        ("top", np.array([0.0, 1.0]), lambda h: h[..., 1].min(-1) <= -lz + WALL_CLAMP_MM + m),
        ("bottom", np.array([0.0, -1.0]), lambda h: h[..., 1].max(-1) >= lz - WALL_CLAMP_MM - m),
        ("left", np.array([1.0, 0.0]), lambda h: h[..., 0].min(-1) <= -lx + WALL_CLAMP_MM + m),
        ("right", np.array([-1.0, 0.0]), lambda h: h[..., 0].max(-1) >= lx - WALL_CLAMP_MM - m),
    ]
    names = ("left-top", "left-bottom", "right-top", "right-bottom")  # the goal blocks' order (spec 4)
    for b, blk in enumerate(fld["goal_blocks"]):
        a = np.asarray(blk, np.float64)
        lo, hi = a.min(0) - m, a.max(0) + m
        cx, cz = a.mean(0)

        def near(h: np.ndarray, lo: np.ndarray = lo, hi: np.ndarray = hi) -> np.ndarray:
            inside = (h[..., 0] >= lo[0]) & (h[..., 0] <= hi[0]) & (h[..., 1] >= lo[1]) & (h[..., 1] <= hi[1])
            return inside.any(-1)

        # away from the block: towards the field centre in x (inner face) or towards the mouth in z
        name = f"{names[b] if len(fld['goal_blocks']) == 4 else b} goal block"
        walls.append((name, np.array([-np.sign(cx), 0.0]), near))
        walls.append((name, np.array([0.0, -np.sign(cz)]), near))
    return walls


def wall_jumps(rp: Any) -> list[dict[str, Any]]:
    """``wall_jump`` events (the border clamp's jumps; rule in the module docstring)."""
    v, vdir = _arr(rp, "fish_v"), _arr(rp, "fish_vdir")
    if v is None or vdir is None or rp.cycles < 1:
        return []
    f = rp.fish_per_team
    pos = rp.fish_pos.astype(np.float64)
    step = locomotion_step(v[:-1], vdir[:-1], rp.ms_per_cycle / 1000)  # (T, N, 2)
    d = pos[1:] - pos[:-1]
    tol = np.full(v[:-1].shape, JUMP_TOL_MM)
    omega = _arr(rp, "fish_omega")
    if rp.header.get("pose_noise") and omega is not None:
        tol = tol + 30.0 * np.abs(omega[:-1].astype(np.float64)) * 0.77
    elif rp.header.get("pose_noise"):
        tol = tol + 30.0 * 0.349 * 0.77  # the fastest turn gear, when omega was not recorded
    excess = np.linalg.norm(d, axis=-1) - np.linalg.norm(step, axis=-1)
    cand = (excess > tol) & ~reset_rows(rp)[1:, None]
    flag = _arr(rp, "foul_flag")
    if flag is not None:
        cand &= (flag[1:] == 0) & (flag[:-1] == 0)
    for name in ("FISH_BALL", "FISH_FISH"):
        c = _contact(rp, name)
        if c is not None:
            cand &= ~c[1:]
    rows_c, fish_c = np.nonzero(cand)
    if rows_c.size == 0:
        return []
    hull = _hulls(rp, rows_c + 1, fish_c)
    corr = d[rows_c, fish_c] - step[rows_c, fish_c]  # (K, 2) what moved the fish besides swimming
    t = tol[rows_c, fish_c]
    best = np.full(rows_c.size, "", dtype=object)
    for name, normal, near in _walls(rp):
        hit = near(hull) & (corr @ normal > t) & (best == "")
        best[hit] = name
    out = []
    for k in np.flatnonzero(best != ""):
        i = int(fish_c[k])
        out.append({"cycle": int(rows_c[k]) + 1, "kind": "wall_jump", "fish": i, "slot": i // f,
                    "wall": str(best[k]), "mm": round(float(np.linalg.norm(corr[k])), 1)})
    return out


def counts(events: list[dict[str, Any]]) -> dict[str, int]:
    """Events per kind (kinds in ``KINDS`` order, only those present)."""
    out: dict[str, int] = {}
    for k in KINDS:
        n = sum(1 for e in events if e["kind"] == k)
        if n:
            out[k] = n
    return out
