"""Collision primitives (spec 5.2) against direct calls of the original's CollisionDetection (golden)."""

from __future__ import annotations

import json
import pathlib

import urwpg_jax  # noqa: F401  (XLA flags before jax)
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from urwpg_jax import geometry as g

GOLDEN = json.loads((pathlib.Path(__file__).parent / "golden" / "collision_detection.json").read_text())


def _xz(v: list[float]) -> np.ndarray:
    return np.float32([v[0], v[2]])


def _poly(p: dict) -> tuple[np.ndarray, int]:
    pts = np.float32([_xz(v) for v in p["Points"]])
    return pts, pts.shape[0]


def _pad5(pts: np.ndarray) -> np.ndarray:
    return np.concatenate([pts, np.repeat(pts[-1:], 5 - pts.shape[0], 0)], 0)


def _sat(pa: np.ndarray, pb: np.ndarray, static: bool) -> g.Hit:
    na, nb = pa.shape[0], pb.shape[0]
    return g.sat(jnp.asarray(_pad5(pa)), jnp.asarray(_pad5(pb)), jnp.asarray(g.edge_mask(na)),
                 jnp.asarray(g.edge_mask(nb)), g.center(jnp.asarray(pa), na), g.center(jnp.asarray(pb), nb), static)


@pytest.mark.parametrize("case", [c for c in GOLDEN["calls"] if c["fn"] == "CollisionBetweenTwoPolygons"])
def test_sat__matches_original_bit_for_bit(case: dict) -> None:
    """SAT hit, normal (B -> A), MTV and action point equal the original's CollisionBetweenTwoPolygons."""
    pa, _ = _poly(case["inputs"]["polygonA"])
    pb, _ = _poly(case["inputs"]["polygonB"])
    r = _sat(pa, pb, case["inputs"]["staticStatus"])
    exp = case["result"]
    assert bool(r.hit) == exp["Intersect"]
    if exp["Intersect"]:
        np.testing.assert_array_equal(np.asarray(r.normal), _xz(exp["NormalAxis"]))
        np.testing.assert_array_equal(np.asarray(r.mtv), _xz(exp["MinimumTranslationVector"]))
        np.testing.assert_array_equal(np.asarray(r.action), _xz(exp["ActionPoint"]))


@pytest.mark.parametrize("case", [c for c in GOLDEN["calls"] if c["fn"] == "CollisionBetweenPolygonAndCircle"])
def test_poly_circle__matches_original_bit_for_bit(case: dict) -> None:
    """Polygon-circle (Voronoi vertex regions, then SAT) equals the original's CollisionBetweenPolygonAndCircle."""
    pts, n = _poly(case["inputs"]["polygon"])
    ball = case["inputs"]["ball"]
    r = g.poly_circle(jnp.asarray(pts), n, jnp.asarray(_xz(ball["PositionMm"])), ball["RadiusMm"],
                      case["inputs"]["staticStatus"])
    exp = case["result"]
    assert bool(r.hit) == exp["Intersect"]
    if exp["Intersect"]:
        np.testing.assert_array_equal(np.asarray(r.normal), _xz(exp["NormalAxis"]))
        np.testing.assert_array_equal(np.asarray(r.mtv), _xz(exp["MinimumTranslationVector"]))
        np.testing.assert_array_equal(np.asarray(r.action), _xz(exp["ActionPoint"]))


def test_sat__touching_squares_count_as_a_hit() -> None:
    """Two unit squares sharing an edge: equality counts as a hit, with zero depth.

    ```
      A: x in [0,100]   B: x in [100,200]
      +-----+-----+
      |  A  |  B  |      overlap on x is exactly 0 -> Intersect = true, MTV = 0
      +-----+-----+
    ```
    """
    a = np.float32([[0, 0], [100, 0], [100, 100], [0, 100]])
    r = _sat(a, a + np.float32([100, 0]), False)
    assert bool(r.hit)
    np.testing.assert_array_equal(np.asarray(r.mtv), np.zeros(2, np.float32))


def test_sat__degenerate_polygons_give_no_nan() -> None:
    """A zero-length edge and coincident centres produce finite results (no NaN)."""
    a = np.float32([[0, 0], [0, 0], [50, 0], [50, 50]])  # repeated vertex: a zero-length edge
    r = _sat(a, a, False)
    for leaf in jax.tree_util.tree_leaves(r):
        assert np.all(np.isfinite(np.asarray(leaf, np.float64)))
    c = g.poly_circle(jnp.asarray(a), 4, jnp.asarray(np.float32([0, 0])), 58, False)  # centre on a vertex
    for leaf in jax.tree_util.tree_leaves(c):
        assert np.all(np.isfinite(np.asarray(leaf, np.float64)))


def test_poly_circle__ball_beside_square_is_pushed_along_x() -> None:
    """Ball (R=58) at x=100 beside a 100 mm square centred at 0: depth 8, normal points ball -> square.

    ```
      +-------+
      |   o   |  (o)     square [-50,50]^2, ball centre (100, 0), R 58 -> overlap 8 mm on x
      +-------+
    ```
    """
    sq = jnp.asarray(np.float32([[50, -50], [50, 50], [-50, 50], [-50, -50]]))
    r = g.poly_circle(sq, 4, jnp.asarray(np.float32([100, 0])), 58, False)
    assert bool(r.hit)
    np.testing.assert_array_equal(np.asarray(r.normal), np.float32([-1, 0]))
    np.testing.assert_array_equal(np.asarray(r.mtv), np.float32([-8, 0]))


def test_circle_circle__coincident_centres_give_a_zero_normal_not_nan() -> None:
    """Two circles on one centre: a hit at distance 0 whose normal is the guarded zero vector (no NaN)."""
    c = jnp.asarray(np.float32([12.5, -40]))
    hit, n, dist = g.circle_circle(c, 58, c, 58)
    assert bool(hit)
    np.testing.assert_array_equal(np.asarray(n), [0, 0])
    np.testing.assert_array_equal(np.asarray(dist), 0)
