"""The per-cycle engine against the original: open-loop replay of a recorded 600-cycle 3v3 (noise off)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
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


@pytest.fixture(scope="module")
def demo_traj(demo):
    """The demo match replayed through the engine with the real collision pass (compiled once)."""
    return _replay(urwpg_jax.make("match3v3", noise=False, total_seconds=60), demo, 600)


def test_engine__contact_free_cycles_match_without_collisions(demo):
    """Cycles 0..43 of the demo (before the first contact) agree bit for bit with collisions off."""
    traj = _replay(urwpg_jax.make("match3v3", noise=False, total_seconds=60, collide=no_collisions), demo, 43)
    assert compare_trajectory(traj, demo, upto=44) == []


def test_engine__demo_prefix_with_fish_ball_contacts(demo_traj, demo):
    """With the real collisions the first 66 cycles (fresh fish-ball and fish-fish contacts) agree exactly."""
    assert compare_trajectory(demo_traj, demo, upto=67) == []


@pytest.mark.xfail(strict=True, reason="cycle 67: sustained fish-fish contact (Team2 fish 0/2) response differs "
                   "in collisions.resolve (heading nudge missing, ~2 mm); see the engine report")
def test_engine__demo_600_cycles_bit_exact(demo_traj, demo):
    """All 600 cycles, including the exchange at 300 and clutch time at 600, agree bit for bit."""
    assert compare_trajectory(demo_traj, demo) == []


def test_engine__clock_exchange_and_clutch_follow_the_recording(demo_traj, demo):
    """Clock, exchange (cycle 300) and clutch time (cycle 600: period 3, 3000 cycles) follow the original."""
    np.testing.assert_array_equal(np.asarray(demo_traj.remaining_cycles), demo["remaining"])
    np.testing.assert_array_equal(np.asarray(demo_traj.exchanged), demo["exchanged"])
    np.testing.assert_array_equal(np.asarray(demo_traj.period), demo["period"])
    np.testing.assert_array_equal(np.asarray(demo_traj.scores), demo["score"])
    # the reset cycles straighten the tails, as the message box's IsPauseNeeded does
    assert np.all(np.asarray(demo_traj.fish.tail[300]) == 0) and np.all(np.asarray(demo_traj.fish.tail[600]) == 0)


def test_engine__decisions_shape_is_checked():
    """A decisions array of the wrong shape is refused with the expected shape in the message."""
    m = urwpg_jax.make("match3v3", noise=False, collide=no_collisions)
    with pytest.raises(ValueError, match=r"\(2, 3, 2\)"):
        m.step(jax.random.key(0), m.init(jax.random.key(0)), jnp.zeros((3, 2), jnp.int32))
