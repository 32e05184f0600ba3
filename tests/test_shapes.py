"""Fish polygons and the tail animation (spec 2.7-2.8) against the spec and the recorded match."""

import urwpg_jax  # noqa: F401

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load

from urwpg_jax import shapes as S
from urwpg_jax.params import FishGeometry, Params

GEOM = Params.default().fish
ORIGIN = S.fish_shape(GEOM, jnp.zeros((1, 2), jnp.float32), jnp.zeros((1,), jnp.float32),
                      jnp.zeros((1, 3), jnp.float32))


def test_geometry__config_radii_with_integer_division():
    """config.xml fish (160/45, tail 88/66/55): root 184, body 80, tail 104 (C# int division)."""
    g = FishGeometry()
    assert (g.root_radius, g.body_radius, g.tail_radius) == (184, 80, 104)


def test_shape__body_pentagon_at_origin():
    """
    Fish at the origin heading +X (spec 2.7):

        (80,-22.5) ____
                  |    \\ (110,0) head tip
        (-80,..)  |____/
                (80,22.5)
    """
    body = np.asarray(ORIGIN.parts[0, S.BODY])
    np.testing.assert_allclose(body, [[80, -22.5], [110, 0], [80, 22.5], [-80, 22.5], [-80, -22.5]], atol=1e-4)


def test_shape__pectorals_mirror():
    """Left pectoral (-46.7,-60), (-46.7,-47.5), (-13.3,-22.5), (40,-22.5); the right one mirrors it in z."""
    lp = np.asarray(ORIGIN.parts[0, S.LEFT_PECTORAL, :4])
    np.testing.assert_allclose(lp, [[-46.667, -60], [-46.667, -47.5], [-13.333, -22.5], [40, -22.5]], atol=2e-3)
    rp = np.asarray(ORIGIN.parts[0, S.RIGHT_PECTORAL, :4])
    np.testing.assert_allclose(rp, lp * [1, -1], atol=1e-4)


def test_shape__tail_joints_and_caudal_fin():
    """Joint ends at x = -168, -234, -289; caudal tips near (-344,-50) and (-333,35), notch (-333,-10)."""
    p = np.asarray(ORIGIN.parts[0])
    assert p[S.TAIL1, 2, 0] == pytest.approx(-168) and p[S.TAIL2, 2, 0] == pytest.approx(-234)
    assert p[S.TAIL3, 2, 0] == pytest.approx(-289)
    np.testing.assert_allclose(p[S.LEFT_CAUDAL, 0], [-344, -50], atol=1e-3)
    np.testing.assert_allclose(p[S.RIGHT_CAUDAL, 0], [-333, 35], atol=1e-3)
    np.testing.assert_allclose(p[S.LEFT_CAUDAL, 1], [-333, -10], atol=1e-3)


def test_shape__circles_and_hull():
    """Root circle centre (-74,0), body (30,0), tail (-190,0); the hull starts at the head tip (110,0)."""
    np.testing.assert_allclose(np.asarray(ORIGIN.root_center[0]), [-74, 0], atol=1e-4)
    np.testing.assert_allclose(np.asarray(ORIGIN.body_center[0]), [30, 0], atol=1e-4)
    np.testing.assert_allclose(np.asarray(ORIGIN.tail_center[0]), [-190, 0], atol=1e-4)
    np.testing.assert_allclose(np.asarray(ORIGIN.head[0]), [110, 0], atol=1e-4)
    assert ORIGIN.hull.shape == (1, 7, 2)


def test_shape__head_point_matches_recorded_match():
    """PolygonVertices[0] of every fish in all 600 cycles of the recorded 3v3 equals ours bit for bit."""
    trace = load("match3v3_demo_600")["trace"][1:]
    fish = [f for row in trace for t in row["teams"] for f in t["fish"]]
    pos = jnp.asarray(f32([[f["X"], f["Z"]] for f in fish]))
    th = jnp.asarray(f32([f["th"] for f in fish]))
    tail = jnp.asarray(f32([f["tail"] for f in fish]))
    head = np.asarray(jax.jit(lambda p, t, a: S.fish_shape(GEOM, p, t, a).head)(pos, th, tail))
    np.testing.assert_array_equal(head, f32([f["head"] for f in fish]))


def test_tail_angles__match_deflection_samples():
    """All 841 recorded DeflectionAngleOfJoint1 calls.

    Three samples are sin(2*pi*k) residues of the original's double arithmetic (|angle| < 2e-15 rad); there we
    check the angle is zero to that size, everywhere else bit for bit.
    """
    samples = load("tables")["deflection"]
    fn = jax.jit(lambda v, t, c, ph, cl: S.tail_angles(v, t, c, 100, ph, cl))
    for s in samples:
        got = np.asarray(fn(jnp.array([s["v"]]), jnp.array([s["t"]]), jnp.array(s["cycle"]),
                            jnp.asarray(f32([s["init_phase"]])), s["clear"]))[0]
        want = f32(s["out"])
        exact = np.abs(want) > 1e-12
        np.testing.assert_array_equal(got[exact], want[exact], err_msg=str(s))
        assert np.all(np.abs(got[~exact]) < 2e-15)


def test_tail_angles__clear_straightens():
    """With clear (IsPauseNeeded) every joint angle is exactly 0."""
    out = S.tail_angles(jnp.array([12, 3]), jnp.array([8, 0]), jnp.array(37), 100, jnp.array([0.0, 5.0]), True)
    assert np.all(np.asarray(out) == 0)
