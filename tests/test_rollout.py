"""Batched rollouts: shapes, done masks, goal tables, batched policy parameters."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax
from urwpg_jax.state import Contacts
from urwpg_jax.policy import Policy, constant_policy
from urwpg_jax.rollout import _goal_table, rollout


def _teleport_while_slot0_left(params, fish, balls, order, obstacles=None, ball_radii=None):
    """A fake collision pass: the ball jumps into the right goal while slot 0's fish 0 is on the left half."""
    go = fish.pos[0, 0] < 0
    pos = jnp.where(go, jnp.array([[1420.0, 0.0]], jnp.float32), balls.pos)
    return fish, balls.replace(pos=pos), Contacts.none(fish, 1)


def test_goal_table__cycles_and_slots_with_padding():
    """Per-cycle scores -> goal cycles (1-based) and scoring slots, -1 padded."""
    scores = jnp.array([[0, 0], [1, 0], [1, 0], [1, 1], [2, 1]], jnp.int32)
    cyc, slot = _goal_table(scores, 4)
    assert np.asarray(cyc).tolist() == [2, 4, 5, -1] and np.asarray(slot).tolist() == [0, 1, 0, -1]


def test_rollout__done_mask_freezes_finished_match():
    """A 2 s match: 10 goals for slot 0 before the exchange, none after; the whistle ends it; later cycles absorb."""
    m = urwpg_jax.make("match1v1", noise=False, total_seconds=2, collide=_teleport_while_slot0_left)
    pol = constant_policy(0, 7)
    r = rollout(m, (pol, pol), keys=jax.random.split(jax.random.key(1), 2), num_cycles=30, record=True)
    assert np.asarray(r.scores).tolist() == [[10, 0], [10, 0]]
    assert np.asarray(r.winner).tolist() == [0, 0] and np.asarray(r.done).all()
    assert np.asarray(r.goal_cycles[0, :11]).tolist() == list(range(1, 11)) + [-1]
    assert np.asarray(r.goal_slots[0, :11]).tolist() == [0] * 10 + [-1]
    assert r.trajectory.fish.pos.shape == (2, 31, 2, 2)
    rem = np.asarray(r.trajectory.remaining_cycles[0])
    assert rem[20] == 0 and np.all(rem[20:] == 0)  # frozen after the final whistle


def test_rollout__open_loop_decisions_and_shapes():
    """Open-loop decisions act one cycle later than their index; result shapes are (B, ...)."""
    m = urwpg_jax.make("match1v1", noise=False, total_seconds=60,
                       collide=lambda p, f, b, *a: (f, b, Contacts.none(f, 1)))
    dec = jnp.tile(jnp.array([14, 7], jnp.int32), (3, 5, 2, 1, 1))
    r = rollout(m, keys=jax.random.split(jax.random.key(0), 3), num_cycles=5, record=True, decisions=dec)
    assert r.scores.shape == (3, 2) and r.goal_cycles.shape == (3, 32) and r.fouls.shape == (3, 2)
    assert int(r.trajectory.fish.target_vcode[0, 1, 0]) == 14  # decisions[:, 0] acts in cycle 1
    with pytest.raises(ValueError, match="decisions must have shape"):
        rollout(m, keys=jax.random.split(jax.random.key(0), 3), num_cycles=4, decisions=dec)


def test_rollout__batched_policy_params_per_match():
    """With policy_params_batched, match b uses row b of the parameters (a CMA-ES population)."""
    def decide(params, obs, key, state):
        return jnp.tile(jnp.stack([params, jnp.int32(7)])[None], (obs.own.pos.shape[0], 1)), state

    pol = Policy(name="gear", decide=decide, default_params=jnp.int32(0))
    m = urwpg_jax.make("match1v1", noise=False,
                       collide=lambda p, f, b, *a: (f, b, Contacts.none(f, 1)))
    gears = jnp.array([3, 9], jnp.int32)
    r = rollout(m, (pol, pol), (gears, jnp.int32(0)), keys=jax.random.split(jax.random.key(0), 2), num_cycles=3,
                record=True, policy_params_batched=(True, False))
    # cycle 1 runs the original's rest decisions (V0/T7); the policies' first decisions act in cycle 2
    assert np.asarray(r.trajectory.fish.target_vcode[:, 1, 0]).tolist() == [0, 0]
    assert np.asarray(r.trajectory.fish.target_vcode[:, 2, 0]).tolist() == [3, 9]
    assert np.asarray(r.trajectory.fish.target_vcode[:, 2, 1]).tolist() == [0, 0]


_SPLIT_SCRIPT = r"""
import sys
from urwpg_jax._xla_setup import set_host_device_count
set_host_device_count(2)
import jax, jax.numpy as jnp, numpy as np
import urwpg_jax, strategies
from urwpg_jax.state import Contacts
from urwpg_jax.policy import Policy
from urwpg_jax.rollout import rollout, split_devices
assert len(jax.local_devices()) == 2
assert split_devices(4) == 2 and split_devices(3) == 1 and split_devices(4, 1) == 1
try:
    split_devices(4, 3)
    raise SystemExit("devices=3 accepted")
except ValueError as e:
    assert "devices=3" in str(e)
# real physics and the demo strategy: every output bit-identical whether one device or two play the batch
m = urwpg_jax.make("match1v1", total_seconds=4)
p = strategies.get("demo_1v1")
keys = jax.random.split(jax.random.key(3), 4)
one = rollout(m, (p, p), keys=keys, num_cycles=20, record=True, devices=1)
two = rollout(m, (p, p), keys=keys, num_cycles=20, record=True)
assert "batch" in str(two.final.fish.pos.sharding)
for a, b in zip(jax.tree.leaves(one), jax.tree.leaves(two)):
    assert np.array_equal(np.asarray(a), np.asarray(b))
# per-match policy parameters follow their match onto its device
def decide(params, obs, key, state):
    return jnp.tile(jnp.stack([params, jnp.int32(7)])[None], (obs.own.pos.shape[0], 1)), state
pol = Policy(name="gear", decide=decide, default_params=jnp.int32(0))
m0 = urwpg_jax.make("match1v1", noise=False,
                    collide=lambda p, f, b, *a: (f, b, Contacts.none(f, 1)))
r = rollout(m0, (pol, pol), (jnp.array([3, 5, 9, 11], jnp.int32), jnp.int32(0)),
            keys=jax.random.split(jax.random.key(0), 4), num_cycles=3, record=True,
            policy_params_batched=(True, False))
assert np.asarray(r.trajectory.fish.target_vcode[:, 2, 0]).tolist() == [3, 5, 9, 11]
print("ok")
"""


def test_rollout__split_across_host_devices_changes_nothing(tmp_path):
    """With two host CPU devices (what ``urwpg`` asks XLA for on a 2-core machine) the batch is split across
    them: every result equals the one-device rollout, and batched parameters stay with their matches."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    env["XLA_FLAGS"] = " ".join(f for f in env.get("XLA_FLAGS", "").split() if "device_count" not in f)
    out = subprocess.run([sys.executable, "-c", _SPLIT_SCRIPT], env=env, capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]
    # the multi-device rollout compiles under GSPMD (compile time) without XLA's deprecation warnings reaching
    # the user, and the rest of the C++ logging is as it was
    assert "GSPMD" not in out.stderr, out.stderr[-3000:]


def test_gspmd_scope_restores_the_partitioner() -> None:
    from jax._src import config as jax_config

    from urwpg_jax.rollout import _gspmd

    assert jax_config.use_shardy_partitioner.value is True
    with _gspmd():
        assert jax_config.use_shardy_partitioner.value is False
    assert jax_config.use_shardy_partitioner.value is True
