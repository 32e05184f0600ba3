"""The batched collision pass (collisions_fast) against the reference collisions.resolve, bit for bit.

The reference compiles for ~1.5 min (its vmapped jit even crashes XLA's compiler), so it is jitted once per
match shape for ONE match and run match by match; the fast pass runs batched (~30-50 s compile on the loaded
2-core machine). Both are compiled once for the module, so the crowded 3v3 comparisons run by default; the
other variants (more compiles) need URWPG_SLOW=1.
"""

from __future__ import annotations

import os

import urwpg_jax  # noqa: F401  (XLA flags before jax)
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from urwpg_jax import collisions as R
from urwpg_jax import collisions_fast as CF
from urwpg_jax.params import FIELD_4500, Params
from urwpg_jax.state import BallState, FishState

SLOW = pytest.mark.skipif(not os.environ.get("URWPG_SLOW"), reason="reference compile ~2 min; URWPG_SLOW=1")
P = Params.default(pose_noise=False, obs_noise=False)


def crowd(seed: int, b: int, f: int, half_x: float = 1500, half_z: float = 1000, m: int = 1):  # noqa: ANN201
    """B scenes of 2F fish piled on the ball (m balls: the others near it, so balls meet too): open water, at a
    wall, at a goal-block corner, tight piles."""
    rng = np.random.default_rng(seed)
    n = 2 * f
    kind = np.arange(b) % 4
    cx = rng.uniform(-half_x + 300, half_x - 300, b)
    cz = rng.uniform(-half_z + 300, half_z - 300, b)
    w = kind == 1
    cx[w] = np.where(rng.random(w.sum()) < .5, -1, 1) * rng.uniform(half_x - 260, half_x - 60, w.sum())
    k = kind == 2
    cx[k] = np.where(rng.random(k.sum()) < .5, -1, 1) * rng.uniform(half_x - 320, half_x - 100, k.sum())
    cz[k] = np.where(rng.random(k.sum()) < .5, -1, 1) * rng.uniform(150, 450, k.sum())
    spread = np.where(kind == 3, 150.0, 320.0)[:, None, None]
    c = np.stack([cx, cz], -1)[:, None, :]
    pos = c + rng.normal(0, 1, (b, n, 2)) * spread
    to_ball = np.arctan2(cz[:, None] - pos[..., 1], cx[:, None] - pos[..., 0])
    theta = (to_ball + rng.normal(0, 0.6, (b, n)) + np.pi) % (2 * np.pi) - np.pi
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    zi = jnp.zeros((b, n), jnp.int32)
    fish = FishState(pos=f32(pos), prev_pos=f32(pos), theta=f32(theta), prev_theta=f32(theta),
                     v=f32(rng.uniform(0, 350, (b, n))), vdir=f32(theta + rng.normal(0, 0.1, (b, n))),
                     omega=f32(np.zeros((b, n))), vcode=zi, tcode=zi, pre_vcode=zi, pre_tcode=zi, target_vcode=zi,
                     target_tcode=zi, tail=f32(rng.uniform(-0.6, 0.6, (b, n, 3))), init_phase=f32(np.zeros((b, n))))
    balls = BallState(pos=f32(c + rng.normal(0, 30 if m == 1 else 90, (b, m, 2))), v=f32(rng.uniform(0, 400, (b, m))),
                      vdir=f32(rng.uniform(-np.pi, np.pi, (b, m))))
    order = np.tile(np.arange(n, dtype=np.int32), (b, 1))
    order[rng.random(b) < 0.5] = np.concatenate([np.arange(f, n), np.arange(f)])  # exchanged halves
    return fish, balls, jnp.asarray(order)


_REF: dict = {}


def reference(params: Params, fish: FishState, balls: BallState, order: jax.Array):  # noqa: ANN201
    """collisions.resolve match by match (one jitted single-match function per params, reused)."""
    key = (params.physics, params.field)
    if key not in _REF:
        _REF[key] = jax.jit(lambda f, b, o: R.resolve(params, f, b, o))
    outs = [_REF[key](*jax.tree.map(lambda a, i=i: a[i], (fish, balls, order))) for i in range(order.shape[0])]
    return jax.tree.map(lambda *a: np.stack(a), *outs)


def assert_same(got, want) -> None:  # noqa: ANN001
    for (path, a), b in zip(jax.tree_util.tree_leaves_with_path(got), jax.tree.leaves(want)):
        a, b = np.asarray(a), np.asarray(b)
        bad = np.argwhere(a != b)
        assert bad.size == 0, f"{jax.tree_util.keystr(path)} differs at {bad[:4].tolist()} (of {len(bad)})"


@pytest.fixture(scope="module")
def fast_3v3():  # noqa: ANN201
    return jax.jit(lambda f, b, o: CF.resolve_batch_fast(P, f, b, o, capacity=4))


def test_resolve_batch_fast__crowded_3v3_equals_reference(fast_3v3) -> None:  # noqa: ANN001
    """16 crowded 3v3 scenes (piles, walls, goal corners, exchanged order): every output leaf bit-identical."""
    fish, balls, order = crowd(0, 16, 3)
    assert_same(fast_3v3(fish, balls, order), reference(P, fish, balls, order))


@SLOW
def test_resolve_batch_fast__gating_variants_agree(fast_3v3) -> None:  # noqa: ANN001
    """compact with several chunks, select, cond, and compaction on the root circles only (no body/tail
    sub-gates) give identical results (gating never changes physics)."""
    fish, balls, order = crowd(1, 16, 3)
    want = fast_3v3(fish, balls, order)
    for gating, cap, sub in (("select", None, True), ("cond", None, True), ("compact", 4, False)):
        got = jax.jit(lambda f, b, o, g=gating, c=cap, sg=sub: CF.resolve_batch_fast(
            P, f, b, o, gating=g, capacity=c, sub_gates=sg))(fish, balls, order)
        assert_same(got, want)


def test_resolve_batch_fast__bad_order_shape_is_refused() -> None:
    """A per-match order without the batch axis is refused with a message naming the field."""
    fish, balls, order = crowd(0, 2, 1)
    with pytest.raises(ValueError, match="order"):
        CF.resolve_batch_fast(P, fish, balls, order[0])


def test_resolve_batch_fast__several_cycles_3v3(fast_3v3) -> None:  # noqa: ANN001
    """16 scenes fed back through 3 passes (multi-stage dependencies, held geometry) stay bit-identical."""
    fish, balls, order = crowd(2, 16, 3)
    for _ in range(3):
        got = fast_3v3(fish, balls, order)
        assert_same(got, reference(P, fish, balls, order))
        fish, balls = got[0], got[1]


@SLOW
@pytest.mark.parametrize("f", [1, 5])
def test_resolve_batch_fast__1v1_and_5v5(f: int) -> None:
    """1v1 on the 3000 field and 5v5 on FIELD_4500 equal the reference."""
    params = P if f == 1 else P.replace(field=FIELD_4500)
    fish, balls, order = crowd(3, 8, f, *((1500, 1000) if f == 1 else (2250, 1500)))
    got = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, capacity=4))(fish, balls, order)
    assert_same(got, reference(params, fish, balls, order))


@SLOW
@pytest.mark.parametrize("physics", ["urwpg", "clean"])
def test_resolve_batch_fast__three_balls(physics: str) -> None:
    """Three balls among the fish (ball-ball first, each fish against each ball in order, ball-border each)
    equal the reference, with the wrong-ball direction write in "urwpg" and without it in "clean"."""
    params = P.replace(physics=physics)
    fish, balls, order = crowd(5, 8, 3, m=3)
    got = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, capacity=4))(fish, balls, order)
    assert np.asarray(got[2].ball_fish).any(), "no fish touched a ball: the scene tests nothing"
    assert_same(got, reference(params, fish, balls, order))


@SLOW
def test_resolve_batch_fast__clean_variant() -> None:
    """physics="clean" equals the reference's clean pass."""
    params = P.replace(physics="clean")
    fish, balls, order = crowd(4, 8, 3)
    got = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, capacity=4))(fish, balls, order)
    assert_same(got, reference(params, fish, balls, order))


def test_voronoi_regions__near_zero_ties_take_the_acos_path() -> None:
    """The vertex-region test compares float32 cosines instead of their double acos; where two distinct cosines
    are too close for double acos to tell apart, the result must still be the acos comparison."""
    f32 = lambda *v: jnp.asarray(np.asarray(v, np.float32))  # noqa: E731
    # column 0: a clear case; column 1: a = 1e-20 < s = 2e-20, whose double acos are both pi/2 (equal: inside).
    a, b, s = f32(0.5, 1e-20), f32(0.9, 1.0), f32(0.2, 2e-20)
    assert np.arccos(np.float64(1e-20)) == np.arccos(np.float64(2e-20))  # the tie this test is about
    got = jax.jit(lambda a, b, s: CF._voronoi_regions([(a, b, s)])[0])(a, b, s)
    want = (np.arccos(np.asarray(a, np.float64)) <= np.arccos(np.asarray(s, np.float64))) & \
        (np.arccos(np.asarray(b, np.float64)) <= np.arccos(np.asarray(s, np.float64)))
    assert want.tolist() == [True, True]
    assert np.asarray(got).tolist() == want.tolist()
    # without the tie the fast path decides, and agrees with acos
    a2 = f32(0.5, -0.3)
    got2 = jax.jit(lambda a, b, s: CF._voronoi_regions([(a, b, s)])[0])(a2, b, s)
    assert np.asarray(got2).tolist() == [True, False]
