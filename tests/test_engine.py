"""The per-cycle engine against the original: open-loop replay of a recorded 3v3 (noise off)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import pytest
from conftest import compare_trajectory, golden_arrays, load_match

import urwpg_jax
from urwpg_jax.engine import no_collisions
from urwpg_jax.rollout import rollout


def _replay(mission, g, cycles):
    dec = jnp.asarray(g["dec"][:cycles])[None]
    r = rollout(mission, keys=jax.random.split(jax.random.key(0), 1), num_cycles=cycles, record=True,
                decisions=dec)
    return jax.tree_util.tree_map(lambda a: a[0], r.trajectory)


@pytest.fixture(scope="module")
def demo():
    return golden_arrays(load_match("match3v3_demo_600.json")["trace"], 3)


def test_engine__contact_free_cycles_match_without_collisions(demo):
    """Cycles 0..43 of the demo (before the first contact) agree bit for bit with collisions off."""
    traj = _replay(urwpg_jax.make("match3v3", noise=False, total_seconds=60, collide=no_collisions), demo, 43)
    assert compare_trajectory(traj, demo, upto=44) == []


# The full 600-cycle replays with the real collision pass (demo, chase, goal, crowd, 1v1, 5v5, with the
# exchange, clutch time and goals) are in tests/test_golden_matches.py, batched into one compile per mission.


def test_engine__decisions_shape_is_checked():
    """A decisions array of the wrong shape is refused with the expected shape in the message."""
    m = urwpg_jax.make("match3v3", noise=False, collide=no_collisions)
    with pytest.raises(ValueError, match=r"\(2, 3, 2\)"):
        m.step(jax.random.key(0), m.init(jax.random.key(0)), jnp.zeros((3, 2), jnp.int32))
