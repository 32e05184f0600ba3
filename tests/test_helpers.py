"""PoseToPose, Dribble and GetAngleDegree (spec 7) against direct calls of the shipped StrategyHelper.dll."""

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load

from urwpg_jax import helpers as H
from urwpg_jax.observe import TeamView

CALLS = load("strategy_helpers")["calls"]


def _xz(v: list) -> list:
    return [v[0], v[2]]


def _fish(fishes: list[dict]) -> TeamView:
    """A stacked one-fish view per call (only the head of the hull matters to the helpers)."""
    hull = np.zeros((len(fishes), 7, 2), np.float32)
    hull[:, 0] = f32([_xz(f["head"]) for f in fishes])
    return TeamView(
        pos=jnp.asarray(f32([_xz(f["PositionMm"]) for f in fishes])),
        theta=jnp.asarray(f32([f["BodyDirectionRad"] for f in fishes])),
        v=jnp.asarray(f32([f["VelocityMmPs"] for f in fishes])),
        vdir=jnp.asarray(f32([f["VelocityDirectionRad"] for f in fishes])),
        omega=jnp.asarray(f32([f["AngularVelocityRadPs"] for f in fishes])),
        hull=jnp.asarray(hull),
    )


def _one(pos: tuple, theta: float, v: float = 0.0, omega: float = 0.0) -> TeamView:
    """A fish at ``pos`` heading ``theta`` (head 110 mm ahead, as the original's geometry puts it)."""
    hull = np.zeros((7, 2), np.float32)
    hull[0] = np.asarray(pos, np.float32) + 110 * np.array([np.cos(theta), np.sin(theta)], np.float32)
    return TeamView(pos=jnp.asarray(pos, jnp.float32), theta=jnp.float32(theta), v=jnp.float32(v),
                    vdir=jnp.float32(theta), omega=jnp.float32(omega), hull=jnp.asarray(hull))


P2P = jax.jit(jax.vmap(H.pose_to_pose, in_axes=(0, 0, 0, 0, 0, 0)))
DRB = jax.jit(jax.vmap(lambda f, d, a, t1, t2, s, v1, v2, c, fl: H.dribble(f, d, a, t1, t2, s, v1, v2, c, flag=fl)))
P2P_ONE = jax.jit(H.pose_to_pose)


def _calls(fn: str) -> list[dict]:
    return [c for c in CALLS if c["fn"] == fn]


def test_get_angle_degree__matches_shipped_dll_bit_exactly() -> None:
    """GetAngleDegree gives the recorded float32 degrees, axes and the zero vector included."""
    calls = _calls("GetAngleDegree")
    got = np.asarray(jax.jit(H.get_angle_degree)(jnp.asarray(f32([_xz(c["inputs"]["v"]) for c in calls]))))
    np.testing.assert_array_equal(got, f32([c["result"] for c in calls]))


def test_pose_to_pose__matches_shipped_dll_decisions_and_times() -> None:
    """All 50 recorded PoseToPose calls: the same [VCode, TCode] and the same updated ``times``."""
    calls = _calls("PoseToPose")
    inp = [c["inputs"] for c in calls]
    v, t, times = P2P(
        _fish([i["fish"] for i in inp]), jnp.asarray(f32([_xz(i["destPtMm"]) for i in inp])),
        jnp.asarray(f32([i["destDirRad"] for i in inp])), jnp.asarray(f32([i["angThreshold"] for i in inp])),
        jnp.asarray(f32([i["disThreshold"] for i in inp])), jnp.asarray([i["times"] for i in inp], jnp.int32),
    )
    assert {i["msPerCycle"] for i in inp} == {100}
    got = np.stack([v, t, times], 1)
    want = np.array([c["ref_after"]["decision"] + [c["ref_after"]["times"]] for c in calls])
    np.testing.assert_array_equal(got, want)


def test_dribble__matches_shipped_dll_decisions() -> None:
    """All 43 recorded Dribble calls (both flags, overshoot branches, near destinations): the same decision."""
    calls = _calls("Dribble")
    inp = [c["inputs"] for c in calls]
    arr = lambda k: jnp.asarray(f32([i[k] for i in inp]))  # noqa: E731
    v, t = DRB(
        _fish([i["fish"] for i in inp]), jnp.asarray(f32([_xz(i["destPtMm"]) for i in inp])), arr("destDirRad"),
        arr("angleTheta1"), arr("angleTheta2"), arr("disThreshold"),
        jnp.asarray([i["VCode1"] for i in inp]), jnp.asarray([i["VCode2"] for i in inp]),
        jnp.asarray([i["cycles"] for i in inp]), jnp.asarray([i["flag"] for i in inp]),
    )
    np.testing.assert_array_equal(np.stack([v, t], 1), np.array([c["ref_after"]["decision"] for c in calls]))


@pytest.mark.parametrize(("target_z", "tcode"), [(300.0, 13), (-300.0, 1)])
def test_pose_to_pose__facing_away_turns_sharply_on_the_near_side(target_z: float, tcode: int) -> None:
    """A fish heading +X with the target behind it gets VCode 1 and the sharp turn towards the target's side.

    ::

        target (z=+300: below, to the fish's right)      +Z is down; angles run clockwise
            T13 .
                 '.  <===fish  (heading +X at the origin)
            T1  .'
        target (z=-300: above, to the fish's left)
    """
    v, t, times = P2P_ONE(_one((0.0, 0.0), 0.0), jnp.array([-800.0, target_z], jnp.float32), jnp.float32(np.pi),
                          jnp.float32(30), jnp.float32(200), jnp.int32(4))
    assert (int(v), int(t), int(times)) == (1, tcode, 4)  # the sharp branch leaves `times` alone


def test_pose_to_pose__phase_two_counts_times_and_stops_at_the_pose() -> None:
    """Phase 2 increments ``times``; at the pose (within 150 mm, heading error < 10 deg) it stops: V0/T7."""
    fish = _one((-100.0, 0.0), 0.0)
    v, t, times = P2P_ONE(fish, jnp.array([0.0, 0.0], jnp.float32), jnp.float32(0), jnp.float32(30),
                          jnp.float32(200), jnp.int32(3))
    assert (int(v), int(t), int(times)) == (0, 7, 4)
    v, t, times = P2P_ONE(fish, jnp.array([400.0, 0.0], jnp.float32), jnp.float32(0), jnp.float32(30),
                          jnp.float32(200), jnp.int32(3))
    assert int(times) == 4 and int(v) >= 2  # too far to stop: the stabiliser's speed search starts at V2


def test_pose_to_pose__gains_are_traced_and_vmappable() -> None:
    """A population of gains runs under one vmap; the phase-1 VCode follows ``far_vcode`` (the original: 8)."""
    fish = _one((0.0, 0.0), 0.0)
    pop = dataclasses.replace(H.PoseToPoseGains(), far_vcode=jnp.array([8.0, 5.0, 12.0], jnp.float32))
    gains_axes = jax.tree_util.tree_map(lambda _: None, H.PoseToPoseGains())
    gains_axes = dataclasses.replace(gains_axes, far_vcode=0)

    def run(g: H.PoseToPoseGains) -> jax.Array:
        return H.pose_to_pose(fish, jnp.array([1000.0, 0.0], jnp.float32), jnp.float32(0), jnp.float32(30),
                              jnp.float32(200), jnp.int32(0), gains=g)[0]

    np.testing.assert_array_equal(jax.jit(jax.vmap(run, in_axes=(gains_axes,)))(pop), [8, 5, 12])


def test_pose_to_pose__vmap_over_fish_equals_a_loop() -> None:
    """The team-vmapped helper gives each fish what the one-fish call gives it."""
    calls = _calls("PoseToPose")[:8]
    inp = [c["inputs"] for c in calls]
    team = _fish([i["fish"] for i in inp])
    dest = jnp.asarray(f32([_xz(i["destPtMm"]) for i in inp]))
    ddir = jnp.asarray(f32([i["destDirRad"] for i in inp]))
    times = jnp.asarray([i["times"] for i in inp], jnp.int32)
    batched = np.stack(P2P(team, dest, ddir, jnp.full((8,), 30.0, jnp.float32), jnp.full((8,), 200.0,
                                                                                            jnp.float32), times), 1)
    looped = np.array([[int(x) for x in P2P_ONE(H.fish_of(team, k), dest[k], ddir[k], jnp.float32(30),
                                                    jnp.float32(200), times[k])] for k in range(8)])
    np.testing.assert_array_equal(batched, looped)


def test_dribble__overshoot_guard_gives_the_opposite_turn() -> None:
    """Turning right at 0.3 rad/s with the target 5 deg to the right: over 10 cycles it would overshoot, so T2."""
    ang = np.deg2rad(5.0)
    fish = _one((0.0, 0.0), 0.0, v=100.0, omega=0.3)
    dest = jnp.array([1000 * np.cos(ang), 1000 * np.sin(ang)], jnp.float32)
    v, t = jax.jit(H.dribble)(fish, dest, jnp.float32(0), 2.0, 30.0, 300.0, 12, 6, 10)
    assert int(t) == 2
    assert 1 <= int(v) <= 10  # between theta1 and theta2: the turn-time speed rule (capped at V10), not VCode1
    _, t_still = jax.jit(H.dribble)(_one((0.0, 0.0), 0.0, v=100.0), dest, jnp.float32(0), 2.0, 30.0, 300.0,
                                    12, 6, 10)
    assert 7 < int(t_still) <= 14  # not turning yet: a right turn
