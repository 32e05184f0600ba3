"""Whole recorded matches replayed open-loop through the batch simulator (noise off), cycle by cycle.

Each match recorded from the original (tests/golden/README.md) is replayed with the decisions the original
issued (``dec`` of cycle c acts in cycle c+1). All matches of one mission run as one batch, one compile.
Every fish and ball field, the score, the clock, the exchange and the period must agree bit for bit in
every cycle. The one tolerance: tail angles that are residues of ``sin(2*pi*k)`` in the original's double
arithmetic (|angle| < 1e-12 rad, a 1e-10 mm effect on the polygons) are compared to that size.
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import golden_arrays, load_match

from urwpg_jax.params import FIELD_4500
from urwpg_jax.rollout import rollout

FILES = {
    "match3v3": ["match3v3_demo_600", "match3v3_chase_600", "match3v3_goal_600", "match3v3_crowd_600"],
    "match1v1": ["match1v1_chase_600", "match1v1_attack_600"],
    "match5v5": ["match5v5_chase_600"],
}
FISH = {"match3v3": 3, "match1v1": 1, "match5v5": 5}
CYCLES = 600


def _mission(name: str):
    m = urwpg_jax.make(name, noise=False, total_seconds=60)
    assert (m.params.field == FIELD_4500) == (name == "match5v5")  # 5v5 plays on the 4500x3000 pool
    return m


def _compare(traj, g: dict[str, np.ndarray]) -> list[str]:
    fish, balls = traj.fish, traj.balls
    ours = {
        "X": fish.pos[..., 0], "Z": fish.pos[..., 1], "th": fish.theta, "V": fish.v, "VDir": fish.vdir,
        "W": fish.omega, "VC": fish.vcode, "TC": fish.tcode, "tV": fish.target_vcode, "tT": fish.target_tcode,
        "ball": np.concatenate([balls.pos[:, 0], balls.v[:, :1], balls.vdir[:, :1]], axis=-1),
        "score": traj.scores, "remaining": traj.remaining_cycles, "exchanged": traj.exchanged,
        "period": traj.period,
    }
    for c in range(len(g["remaining"])):
        bad = [f"cycle {c} {k}: ours {np.asarray(a[c]).tolist()} original {g[k][c].tolist()}"
               for k, a in ours.items() if not np.array_equal(np.asarray(a[c]), g[k][c])]
        tail, want = np.asarray(fish.tail[c]), g["tail"][c]
        exact = np.abs(want) > 1e-12
        if not (np.array_equal(tail[exact], want[exact]) and np.all(np.abs(tail[~exact]) < 1e-12)):
            bad.append(f"cycle {c} tail: ours {tail.tolist()} original {want.tolist()}")
        if bad:
            return bad
    return []


@pytest.fixture(scope="module", params=list(FILES))
def replayed(request):
    name = request.param
    gs = [golden_arrays(load_match(f + ".json")["trace"], FISH[name]) for f in FILES[name]]
    dec = jnp.asarray(np.stack([g["dec"][:CYCLES] for g in gs]))
    keys = jax.random.split(jax.random.key(0), len(gs))
    res = rollout(_mission(name), keys=keys, num_cycles=CYCLES, record=True, decisions=dec)
    traj = jax.device_get(res.trajectory)
    return name, gs, traj


def test_golden_match__replay_bit_exact(replayed):
    """Every cycle of every recorded match of the mission agrees with the original."""
    name, gs, traj = replayed
    failures = {}
    for i, g in enumerate(gs):
        bad = _compare(jax.tree_util.tree_map(lambda a, i=i: a[i], traj), g)
        if bad:
            failures[FILES[name][i]] = bad[:4]
    assert not failures, failures
