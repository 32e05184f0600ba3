"""The batched collision pass (collisions_fast) against the reference collisions.resolve, bit for bit.

The reference compiles for ~1.5 min (its vmapped jit even crashes XLA's compiler), so it is jitted once per
match shape for ONE match and run match by match; the fast pass runs batched (~30-50 s compile on the loaded
2-core machine). Both are compiled once for the module, so the crowded 3v3 comparisons run by default; the
other variants (more compiles) are in the slow tier (`-m slow`).
"""

from __future__ import annotations

from pathlib import Path

import urwpg_jax  # noqa: F401  (XLA flags before jax)
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from urwpg_jax import collisions as R
from urwpg_jax import collisions_fast as CF
from urwpg_jax.params import FIELD_4500, Params
from urwpg_jax.state import BallState, FishState

SLOW = pytest.mark.slow  # each compiles the reference pass (~2 min)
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


def _block_gates_of(params: Params, fish: FishState) -> np.ndarray:
    """(B, 15, 4) each fish pair's 4 block gates (body-body, body-tail, tail-body, tail-tail circles, and-ed
    with the root gate) from the shapes module (not the kernel's own code)."""
    from urwpg_jax.shapes import fish_shape

    g = params.fish
    b, n = fish.pos.shape[:2]
    sh = fish_shape(g, fish.pos.reshape(-1, 2), fish.theta.reshape(-1), fish.tail.reshape(-1, 3))
    c = {k: np.asarray(getattr(sh, k + "_center")).reshape(b, n, 2) for k in ("root", "body", "tail")}
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            def near(r: float, u: str, v: str, i: int = i, j: int = j) -> np.ndarray:
                return np.float32(r) >= np.linalg.norm(c[u][:, i] - c[v][:, j], axis=-1)
            root = near(2 * g.root_radius, "root", "root")
            br, tr = g.body_radius, g.tail_radius
            blocks = [near(br + br, "body", "body"), near(br + tr, "body", "tail"),
                      near(tr + br, "tail", "body"), near(tr + tr, "tail", "tail")]
            out.append(np.stack(blocks, -1) & root[:, None])
    return np.stack(out, 1)


def test_pair_blocks__rows_follow_the_original_pair_order() -> None:
    """The block-by-block first detection visits the 64 part pairs in DetectCollisionBetweenTwoFishes' order:
    its blocks' rows, mapped back to (part of fish 1, part of fish 2), concatenate to R.FISH_PAIRS."""
    got = []
    for (pa, pb), rows in zip(CF._BLOCKS, CF._BLOCK_ROWS, strict=True):
        got += [(pa[r // len(pb)], pb[r % len(pb)]) for r in rows.tolist()]
    assert got == [tuple(x) for x in R.FISH_PAIRS[:, :2].tolist()]


def test_pair_blocks__the_reference_scenes_exercise_every_block() -> None:
    """The crowds that the default-tier reference comparisons use (seeds 0 and 2, above) open each of the
    4 part-pair blocks on its own and together with others, so those comparisons test the block-by-block
    first detection (pair_blocks, the default) on every path."""
    for seed in (0, 2):
        blk = _block_gates_of(P, crowd(seed, 16, 3)[0]).reshape(-1, 4)
        live = blk[blk.any(-1)]
        one = live[live.sum(-1) == 1]
        assert one.any(0).all(), f"seed {seed}: some block is never the only one open: {one.sum(0)}"
        assert (live.sum(-1) >= 2).sum() >= 3, f"seed {seed}: too few pairs with several blocks open"


@pytest.mark.slow  # one more compile of the whole pass
def test_resolve_batch_fast__pair_blocks_equal_all_64_part_pairs() -> None:
    """The block-by-block first detection (each block compacted on its own gate) equals the one that tests
    all 64 part pairs of every root-gated pair, bit for bit, on 64 crowds fed back through 2 passes."""
    fish, balls, order = crowd(7, 64, 3)
    assert (_block_gates_of(P, fish).sum(-1) >= 2).any()
    blocks = jax.jit(lambda a, b, o: CF.resolve_batch_fast(P, a, b, o, capacity=8))
    whole = jax.jit(lambda a, b, o: CF.resolve_batch_fast(P, a, b, o, capacity=8, pair_blocks=False))
    for _ in range(2):
        got = blocks(fish, balls, order)
        assert np.asarray(got[2].fish_fish).any()
        assert_same(got, whole(fish, balls, order))
        fish, balls = got[0], got[1]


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


def test_poly_circle__far_hits_from_a_later_edge_and_padded_parts_equal_the_reference() -> None:
    """The batch-last polygon-circle test stops after the part's n edges (a traced n) and carries each edge's
    direction to the next; it must still give geometry.poly_circle's result, the hits the
    original reports far from the polygon included: its vertex-region miss does not end the scan, so a thin
    triangle with an obtuse vertex "hits" a ball 520 mm away along an edge's line (the last edge's projection
    overlaps). Columns: that triangle with balls along the line and off it, then random padded fish parts."""
    from urwpg_jax import geometry as G
    from urwpg_jax.shapes import PART_SIZES, fish_shape

    rng = np.random.default_rng(7)
    tri = np.array([[0, 0], [100, 0], [50, 5], [50, 5], [50, 5]], np.float32)  # padded to 5 vertices
    d = (tri[2] - tri[0]) / np.linalg.norm(tri[2] - tri[0])
    nrm = np.array([-d[1], d[0]])
    far = [tri[2] + a * d + s * nrm for a in (70, 200, 400, 520, 600) for s in (1.0, -1.0)]
    polys, sizes, centres = [tri] * len(far), [3] * len(far), far
    shp = fish_shape(P.fish, jnp.asarray(rng.uniform(-300, 300, (64, 2)), jnp.float32),
                     jnp.asarray(rng.uniform(-np.pi, np.pi, 64), jnp.float32),
                     jnp.asarray(rng.uniform(-0.6, 0.6, (64, 3)), jnp.float32))
    parts = np.asarray(shp.parts)
    for i in range(64):
        for k in range(8):
            polys.append(parts[i, k])
            sizes.append(PART_SIZES[k])
            centres.append(np.asarray(shp.root_center[i]) + rng.normal(0, 90, 2))
    polys, sizes, centres = np.stack(polys), np.asarray(sizes, np.int32), np.asarray(centres, np.float32)
    def one(p, n, c, static):  # noqa: ANN001, ANN202
        return CF._poly_circle([p[:, v, 0] for v in range(5)], [p[:, v, 1] for v in range(5)], n, c[:, 0], c[:, 1],
                               58, static)

    fast = jax.jit(one, static_argnums=3)
    hits = np.zeros(len(sizes), bool)
    for static in (False, True):
        for n in (3, 4, 5):  # the vertex count traced, as in the fish-ball loop over parts
            sel = sizes == n
            got = fast(polys[sel], jnp.int32(n), centres[sel], static)
            want = G.poly_circle(jnp.asarray(polys[sel]), n, jnp.asarray(centres[sel]), 58, static)
            cols = (want.hit, want.normal[:, 0], want.normal[:, 1], want.mtv[:, 0], want.mtv[:, 1],
                    want.action[:, 0], want.action[:, 1])
            for a, b in zip(got, cols):
                np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
            hits[sel] = np.asarray(got.hit)
    assert hits[:10].tolist() == [True, True, True, True, True, False, True, False, False, False]  # far hits
    assert 0 < hits[10:].mean() < 1  # the random parts give both outcomes


def test_pick__selected_orientation_terms_equal_the_orientation_at_the_selected_heading() -> None:
    """The stage kernels compute fish_orientation at th and at the held heading once and select between them
    (collisions_fast._pick); that must be bit for bit the orientation at where(cur, th, held)."""
    from urwpg_jax.shapes import fish_orientation

    rng = np.random.default_rng(3)
    th, gt = (jnp.asarray(rng.uniform(-4, 4, 256), jnp.float32) for _ in range(2))
    t0, t1, t2 = (jnp.asarray(rng.uniform(-0.9, 0.9, 256), jnp.float32) for _ in range(3))
    cur = jnp.asarray(rng.random(256) < 0.5)
    got = jax.jit(lambda *a: CF._pick(a[0], fish_orientation(P.fish, a[1], *a[3:]),
                                      fish_orientation(P.fish, a[2], *a[3:])))(cur, th, gt, t0, t1, t2)
    want = jax.jit(lambda *a: fish_orientation(P.fish, jnp.where(a[0], a[1], a[2]), *a[3:]))(
        cur, th, gt, t0, t1, t2)
    assert set(got) == set(want)
    for k in want:
        np.testing.assert_array_equal(np.asarray(got[k]), np.asarray(want[k]), err_msg=k)


# --------------------------------------------------------------------------------------------------------
# Many balls of their own radii, rectangular and round obstacles (the other missions' objects)
# --------------------------------------------------------------------------------------------------------
# 抢球博弈 (TheNewMatch2V2BallRace): its 9 balls' RadiusMm and 6 rectangles, as the original constructs them
# (inputs of the recorded /work/oracle-out/missions/mission_ballgame_600.json).
RAINBOW_RADII = (38, 38, 38, 78, 78, 78, 78, 58, 58)
RAINBOW_RECTS = tuple(R.RectSpec(f"obs{i + 1}", x, z, ln, wd) for i, (x, z, ln, wd) in enumerate(
    [(-1065, 532, 174, 50), (-1065, -532, 174, 50), (1065, 532, 174, 50), (1065, -532, 174, 50),
     (-964, 0, 29, 1109), (964, 0, 29, 1109)]))


def obstacle_crowd(seed: int, b: int, f: int, radii: tuple[int, ...], rects: tuple, rounds: tuple = (),  # noqa: ANN201
                   n: int | None = None, box: tuple[float, float, float, float] = (-1440, 1440, -940, 940)):
    """B scenes of 2F fish (or n) and len(radii) balls piled at a rectangle's edge or corner, a round obstacle,
    a wall or a goal block: fish over the rectangles, balls touching each other, the obstacles and the walls.
    box: (left, right, top, bottom) [mm] the centres of the piles are clipped to."""
    rng = np.random.default_rng(seed)
    n, m = 2 * f if n is None else n, len(radii)
    anchors = [(r.x + s * r.length / 2, r.z + t * r.width / 2) for r in rects for s, t in ((1, 0), (-1, 1), (0, -1))]
    anchors += [(r.x + r.radius, r.z) for r in rounds] + [(r.x - r.radius * .7, r.z + r.radius * .7) for r in rounds]
    anchors += [(box[1] - 40, box[3] - 40), (box[0] + 50, 120), (box[1] - 90, -250)]
    pick = rng.integers(0, len(anchors), b)
    c = np.asarray(anchors, np.float64)[pick] + rng.normal(0, 40, (b, 2))
    c[:, 0] = np.clip(c[:, 0], box[0], box[1])
    c[:, 1] = np.clip(c[:, 1], box[2], box[3])
    pos = c[:, None] + rng.normal(0, 1, (b, n, 2)) * 170
    to_c = np.arctan2(c[:, None, 1] - pos[..., 1], c[:, None, 0] - pos[..., 0])
    theta = (to_c + rng.normal(0, 0.8, (b, n)) + np.pi) % (2 * np.pi) - np.pi
    bpos = c[:, None] + rng.normal(0, 1, (b, m, 2)) * 110
    bpos[:, :, 0] = np.clip(bpos[:, :, 0], box[0] - 30, box[1] + 30)
    bpos[:, :, 1] = np.clip(bpos[:, :, 1], box[2] - 30, box[3] + 30)
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    zi = jnp.zeros((b, n), jnp.int32)
    fish = FishState(pos=f32(pos), prev_pos=f32(pos), theta=f32(theta), prev_theta=f32(theta),
                     v=f32(rng.uniform(0, 350, (b, n))), vdir=f32(theta + rng.normal(0, 0.1, (b, n))),
                     omega=f32(np.zeros((b, n))), vcode=zi, tcode=zi, pre_vcode=zi, pre_tcode=zi, target_vcode=zi,
                     target_tcode=zi, tail=f32(rng.uniform(-0.6, 0.6, (b, n, 3))), init_phase=f32(np.zeros((b, n))))
    balls = BallState(pos=f32(bpos), v=f32(rng.uniform(0, 400, (b, m))), vdir=f32(rng.uniform(-np.pi, np.pi, (b, m))))
    order = np.tile(np.arange(n, dtype=np.int32), (b, 1))
    order[rng.random(b) < 0.5] = np.concatenate([np.arange(f, n), np.arange(f)])
    return fish, balls, jnp.asarray(order)


_REF_OBST: dict = {}


def reference_with(params: Params, obstacles, radii, fish, balls, order):  # noqa: ANN001, ANN201
    """collisions.resolve with obstacles and per-ball radii, match by match (one jit per setting)."""
    key = (params.physics, params.field, id(obstacles), radii)
    if key not in _REF_OBST:
        _REF_OBST[key] = (obstacles, jax.jit(lambda f, b, o: R.resolve(params, f, b, o, obstacles, radii)))
    fn = _REF_OBST[key][1]
    outs = [fn(*jax.tree.map(lambda a, i=i: a[i], (fish, balls, order))) for i in range(order.shape[0])]
    return jax.tree.map(lambda *a: np.stack(a), *outs)


def _assert_exercised(contacts, what: tuple[str, ...]) -> None:  # noqa: ANN001
    for name in what:
        assert np.asarray(getattr(contacts, name)).any(), f"no {name} contact: the scene tests nothing"


@pytest.mark.slow  # compiles the unrolled reference pass (minutes); the demo twins' compat cross-checks it
def test_resolve_batch_fast__balls_of_three_radii_and_rectangles() -> None:
    """2v2 among 3 balls of radii 38, 78, 58 and 2 rectangles: ball-rectangle (before ball-ball and after
    ball-border), ball-ball with unequal radii, fish-rectangle, fish-ball with each ball's radius: every output
    leaf bit-identical to the reference."""
    obst = R.Obstacles.from_specs(RAINBOW_RECTS[:1] + RAINBOW_RECTS[4:5])
    radii = (38, 78, 58)
    fish, balls, order = obstacle_crowd(6, 16, 2, radii, RAINBOW_RECTS[:1] + RAINBOW_RECTS[4:5])
    got = jax.jit(lambda a, b, o: CF.resolve_batch_fast(P, a, b, o, obst, radii, capacity=4))(fish, balls, order)
    _assert_exercised(got[2], ("fish_obstacle", "ball_fish", "fish_fish"))
    assert_same(got, reference_with(P, obst, radii, fish, balls, order))


@SLOW
@pytest.mark.parametrize("physics", ["urwpg", "clean"])
def test_resolve_batch_fast__rainbow_ball_race_scene(physics: str) -> None:
    """The rainbow ball race's objects (2v2, its 9 balls of radii 38/78/58 and 6 rectangles), crowded: equal to
    the reference in both physics, several cycles fed back."""
    params = P.replace(physics=physics)
    obst = R.Obstacles.from_specs(RAINBOW_RECTS)
    fish, balls, order = obstacle_crowd(7, 12, 2, RAINBOW_RADII, RAINBOW_RECTS)
    fast = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, obst, RAINBOW_RADII, capacity=4))
    for _ in range(2):
        got = fast(fish, balls, order)
        _assert_exercised(got[2], ("fish_obstacle", "ball_fish"))
        assert_same(got, reference_with(params, obst, RAINBOW_RADII, fish, balls, order))
        fish, balls = got[0], got[1]


@SLOW
@pytest.mark.parametrize("physics", ["urwpg", "clean"])
def test_ball_obstacles__rectangles_and_rounds_equal_the_reference(physics: str) -> None:
    """The ball-obstacle stage alone: balls of several radii against rectangles and round obstacles, positions,
    velocities and ``Ball.Collision == BALL_OBSTACLE`` (the last detection decides)."""
    params = P.replace(physics=physics)
    rounds = (R.RoundSpec("r1", 300.0, 200.0, 60), R.RoundSpec("r2", -500.0, -300.0, 120))
    obst = R.Obstacles.from_specs(RAINBOW_RECTS[:2], rounds)
    radii = (38, 78, 58, 58)
    _, balls, _ = obstacle_crowd(8, 64, 1, radii, RAINBOW_RECTS[:2], rounds)
    m = len(radii)

    def ref_one(bl: BallState) -> tuple:
        st = R._Pass(pos=jnp.zeros((1, 2)), theta=jnp.zeros(1), vdir=jnp.zeros(1), gpos=jnp.zeros((1, 2)),
                     gth=jnp.zeros(1), bpos=bl.pos, bv=bl.v, bvdir=bl.vdir, f_ball=jnp.zeros(1, bool),
                     f_fish=jnp.zeros(1, bool), f_pool=jnp.zeros(1, bool), f_obst=jnp.zeros(1, bool),
                     b_fish=jnp.zeros(m, bool), b_obst=jnp.ones(m, bool), aborted=jnp.zeros((), bool))
        st = R._ball_obstacles(params, st, obst, radii)
        return st.bpos, st.bv, st.bvdir, st.b_obst

    want = jax.jit(jax.vmap(ref_one))(balls)
    st = {"bx": balls.pos[..., 0].T, "bz": balls.pos[..., 1].T, "bv": balls.v.T, "bvd": balls.vdir.T,
          "bo": jnp.ones((m, balls.v.shape[0]), bool)}  # set before: every detection must overwrite it
    out = jax.jit(lambda s: CF._ball_obstacles(params, s, CF._obstacles_of(obst), jnp.asarray(radii, jnp.int32),
                                               "compact", 4))(st)
    got = (np.stack([out["bx"].T, out["bz"].T], -1), out["bv"].T, out["bvd"].T, out["bo"].T)
    moved = np.any(np.asarray(want[0]) != np.asarray(balls.pos), axis=-1)
    assert moved.mean() > 0.1, "few balls touch an obstacle: the scene tests little"
    assert 0 < np.asarray(want[3]).mean() < 1, "BALL_OBSTACLE is all set or all clear: the scene tests little"
    for g, w in zip(got, want):
        assert np.array_equal(np.asarray(g), np.asarray(w))


# --------------------------------------------------------------------------------------------------------
# Every obstacle mission's objects: recorded scenes of the original and random crowds, bit for bit
# --------------------------------------------------------------------------------------------------------
OBSTACLE_MISSIONS = ("ball_race", "rainbow_ball_race", "rescue", "obstacle_race", "obstacle_dribble", "relay",
                     "snooker", "channel_push", "ball_moving", "survival")
GOLDEN_MISSIONS = Path(__file__).parent / "golden" / "missions"


def recorded_scenes(name: str, b: int, seed: int):  # noqa: ANN201
    """B states of mission ``name`` taken from the original's recorded traces of it (tests/golden/missions),
    rows with a recorded collision flag first, half of them as recorded and half nudged by a few mm and
    hundredths of a radian (new overlaps where the original resolved them), in slot order and exchanged."""
    import _mission_replay as MR  # noqa: PLC0415

    rng = np.random.default_rng(seed)
    rows = []
    for path in sorted(GOLDEN_MISSIONS.glob(f"{name}_*.json.gz")):
        g = MR.arrays(MR.load(path.name[: -len(".json.gz")]))
        for i in range(len(g["rem"])):
            rows.append((bool(g["col"][i].any() or g["ball_col"][i].any()), g, i))
    assert rows, f"no recorded trace of {name} in {GOLDEN_MISSIONS}"
    rng.shuffle(rows)
    rows.sort(key=lambda r: not r[0])  # rows with contacts first (stable: shuffled within)
    pick = [rows[i % len(rows)] for i in range(b)]
    x = np.stack([g["X"][i] for _, g, i in pick])
    z = np.stack([g["Z"][i] for _, g, i in pick])
    th = np.stack([g["th"][i] for _, g, i in pick])
    nudge = (np.arange(b) % 2 == 1)[:, None]
    x = x + nudge * rng.normal(0, 6, x.shape)
    z = z + nudge * rng.normal(0, 6, z.shape)
    th = th + nudge * rng.normal(0, 0.03, th.shape)
    n = x.shape[1]
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    zi = jnp.zeros((b, n), jnp.int32)
    pos = np.stack([x, z], -1)
    fish = FishState(pos=f32(pos), prev_pos=f32(pos), theta=f32(th), prev_theta=f32(th),
                     v=f32(np.stack([g["V"][i] for _, g, i in pick])),
                     vdir=f32(np.stack([g["VDir"][i] for _, g, i in pick])), omega=f32(np.zeros((b, n))),
                     vcode=zi, tcode=zi, pre_vcode=zi, pre_tcode=zi, target_vcode=zi, target_tcode=zi,
                     tail=f32(np.stack([g["tail"][i] for _, g, i in pick])), init_phase=f32(np.zeros((b, n))))
    bl = np.stack([g["balls"][i] for _, g, i in pick]).reshape(b, -1, 4)
    bpos = bl[..., :2] + nudge[..., None] * rng.normal(0, 4, bl[..., :2].shape)
    balls = BallState(pos=f32(bpos), v=f32(bl[..., 2]), vdir=f32(bl[..., 3]))
    order = np.tile(np.arange(n, dtype=np.int32), (b, 1))
    if n > 1:
        half = n // 2
        order[rng.random(b) < 0.5] = np.concatenate([np.arange(half, n), np.arange(half)])
    return fish, balls, jnp.asarray(order)


def mission_crowd(mission, seed: int, b: int):  # noqa: ANN001, ANN201
    """B random scenes of the mission's fish and balls piled at its obstacles (edges, corners, round ones)
    and at its walls (:func:`obstacle_crowd` with the mission's objects, clipped to its pool)."""
    obst, fd = mission.obstacles or R.Obstacles.empty(), mission.params.field
    rects = tuple(R.RectSpec("", float(c[0]), float(c[1]), int(ln), int(wd)) for c, ln, wd in zip(
        np.asarray(obst.rect_center), np.asarray(obst.rect_length), np.asarray(obst.rect_width)))
    rounds = tuple(R.RoundSpec("", float(c[0]), float(c[1]), int(r)) for c, r in zip(
        np.asarray(obst.round_center), np.asarray(obst.round_radius)))
    n = mission.fish_per_team * mission.num_teams
    radii = mission.ball_radii or ()
    return obstacle_crowd(seed, b, 1, radii, rects, rounds, n=n,
                          box=(fd.left + 60, fd.right - 60, fd.top + 60, fd.bottom - 60))


def _mission_case(name: str, physics: str = "urwpg", b: int = 24) -> np.ndarray:
    """Fast pass against the reference on the mission's recorded scenes and crowds; returns aborted per scene."""
    from urwpg_jax import missions  # noqa: PLC0415

    mission = missions.make(name)
    params = mission.params.replace(physics=physics, pose_noise=False, obs_noise=False)
    obst, radii = mission.obstacles, mission.ball_radii
    fast = jax.jit(lambda a, bl, o: CF.resolve_batch_fast(params, a, bl, o, obst, radii, capacity=4))
    scenes = [recorded_scenes(name, b, 11), mission_crowd(mission, 12, b)]
    seen = np.zeros(4, bool)
    aborted = []
    for fish, balls, order in scenes:
        for _ in range(2):  # fed back once: held polygons and flags carried over
            got = fast(fish, balls, order)
            want = reference_with(params, obst, radii, fish, balls, order)
            assert_same(got, want)
            c = got[2]
            has_obst = obst is not None and (obst.rect.shape[0] + obst.round_center.shape[0]) > 0
            seen |= [np.asarray(c.fish_obstacle).any() or not has_obst, np.asarray(c.ball_fish).any() or not radii,
                     np.asarray(c.fish_fish).any() or mission.fish_per_team * mission.num_teams < 2,
                     np.asarray(c.fish_pool).any()]
            aborted.append(np.asarray(c.aborted))
            fish, balls = got[0], got[1]
    assert seen.all(), f"{name}: scenes without fish-obstacle / fish-ball / fish-fish / pool contacts {seen}"
    return np.concatenate(aborted)


@pytest.mark.slow  # compiles the unrolled reference pass (minutes); the demo twins' compat cross-checks it
def test_resolve_batch_fast__obstacle_race_round_obstacles_and_throws() -> None:
    """障碍越野: its rectangles and three round obstacles, recorded scenes (the original's throwing runs among
    them) and crowds at the obstacles: every leaf equal to the reference, the aborted cycles included (the
    throw freezes the rest of the pass in its match only)."""
    ab = _mission_case("obstacle_race")
    assert 0 < ab.mean() < 1, f"aborted in {ab.mean():.0%} of the scenes: the throw is not exercised"


@SLOW
@pytest.mark.parametrize("name", [pytest.param(m, marks=() if m == "rainbow_ball_race" else pytest.mark.slow)
                                  for m in OBSTACLE_MISSIONS if m != "obstacle_race"])
def test_resolve_batch_fast__every_obstacle_mission(name: str) -> None:
    """Each mission with obstacles or several balls: its recorded scenes and random crowds, equal to the
    reference bit for bit (positions, velocities, every contact flag, held polygons, aborted)."""
    _mission_case(name)


@SLOW
@pytest.mark.slow
@pytest.mark.parametrize("name", ["obstacle_race", "rainbow_ball_race"])
def test_resolve_batch_fast__obstacle_missions_clean_physics(name: str) -> None:
    """The same in "clean" physics (round obstacles by the polygon-circle test, no throw)."""
    _mission_case(name, "clean")


# --------------------------------------------------------------------------------------------------------
# The batch-wide skips (a stage, or a group of stages, with no live column in the batch: collisions_fast._gated,
# _skip_unless), at the edges of their gates (spd-r5, spd-r6; issue 19)
# --------------------------------------------------------------------------------------------------------
def _quiet_rainbow(b: int):  # noqa: ANN201
    """B copies of a 抢球博弈 scene where no gate of any stage opens: the 9 balls in a row along the top wall,
    300 mm apart, the 4 fish along the bottom, 600 mm apart, heading +x. Returns numpy (pos, theta, bpos)."""
    pos = np.tile(np.array([[-900.0, 780.0], [-300.0, 780.0], [300.0, 780.0], [900.0, 780.0]]), (b, 1, 1))
    theta = np.zeros((b, 4))
    bpos = np.tile(np.stack([np.linspace(-1200.0, 1200.0, 9), np.full(9, -840.0)], -1), (b, 1, 1))
    return pos, theta, bpos


def _scene(pos, theta, bpos):  # noqa: ANN001, ANN202
    b, n = theta.shape
    f32 = lambda a: jnp.asarray(np.asarray(a, np.float32))  # noqa: E731
    zi = jnp.zeros((b, n), jnp.int32)
    fish = FishState(pos=f32(pos), prev_pos=f32(pos), theta=f32(theta), prev_theta=f32(theta),
                     v=f32(np.full((b, n), 120.0)), vdir=f32(theta), omega=f32(np.zeros((b, n))), vcode=zi,
                     tcode=zi, pre_vcode=zi, pre_tcode=zi, target_vcode=zi, target_tcode=zi,
                     tail=f32(np.zeros((b, n, 3))), init_phase=f32(np.zeros((b, n))))
    m = bpos.shape[1]
    k = np.arange(m)
    balls = BallState(pos=f32(bpos), v=f32(np.tile(150.0 + 20 * k, (b, 1))), vdir=f32(np.tile(0.4 - 0.3 * k, (b, 1))))
    return fish, balls, jnp.asarray(np.tile(np.arange(n, dtype=np.int32), (b, 1)))


def _rect0(mission):  # noqa: ANN001, ANN202
    """(centre (2,), reach) [mm] of the mission's rectangle 0 as the batch pass holds them."""
    ob = CF._obstacles_of(mission.obstacles)
    return np.asarray(ob.rect_center)[0], np.float32(np.asarray(ob.rect_reach)[0])


def _ball_rect0_gate(mission, bx, bz) -> np.ndarray:  # noqa: ANN001
    """Whether the pass's ball-rectangle gate for ball 7 (radius 58) against rectangle 0 is open at (bx, bz):
    centre distance <= reach + 1.5 r, in float32 as the pass computes it."""
    f = np.float32
    oc, reach = _rect0(mission)
    d = CF._length(jnp.asarray(bx, jnp.float32) - f(oc[0]), jnp.asarray(bz, jnp.float32) - f(oc[1]))
    return np.asarray(d <= reach + f(1.5) * f(mission.ball_radii[7]))


def _edge(gate, x0: float) -> tuple[float, float]:  # noqa: ANN001
    """Two neighbouring float32 values within 256 steps of x0 where gate flips: (open, shut)."""
    up = np.float32(np.inf)
    x = np.float32(x0)
    for k in range(512):  # x0, x0 + 1 step, x0 - 1 step, ...
        y = x
        for _ in range((k + 1) // 2):
            y = np.nextafter(y, up if k % 2 else -up)
        ny = np.nextafter(y, up)
        if gate(y) != gate(ny):
            return (float(y), float(ny)) if gate(y) else (float(ny), float(y))
    raise AssertionError("the gate does not flip within 256 float32 steps of x0")


def _edge_scenes():  # noqa: ANN202
    """Columns of the quiet 抢球博弈 scene, each with one pair of objects placed exactly at a gate's edge (the
    float32 comparison holds with equality) or one float32 step beyond it. Returns (names, pos, theta, bpos)."""
    from urwpg_jax import missions  # noqa: PLC0415

    mission = missions.make("rainbow_ball_race")
    radii, geom = mission.ball_radii, mission.params.fish
    names, cols = [], []
    beyond = lambda v: float(np.nextafter(np.float32(v), np.float32(np.inf)))  # noqa: E731

    def add(name: str, pos=None, theta=None, balls: dict | None = None) -> None:  # noqa: ANN001
        p, t, bp = (a[0].copy() for a in _quiet_rainbow(1))
        if pos is not None:  # the whole column's fish
            p, t = np.array(pos, float), np.array(theta, float)
        for k, xz in (balls or {}).items():
            bp[k] = xz
        names.append(name)
        cols.append((p, t, bp))

    # ball-ball: balls 3 and 4 (radii 78, 78) touching exactly (integer centres: the distance is exact)
    r34 = radii[3] + radii[4]
    add("ball-ball touching", balls={3: (0.0, 0.0), 4: (float(r34), 0.0)})
    add("ball-ball one step apart", balls={3: (0.0, 0.0), 4: (beyond(r34), 0.0)})
    # ball-rectangle: ball 7 (radius 58) right of the short rectangle at (-1065, 532) (x -1152..-978, z
    # 507..557), on the last float32 x where its gate (centre distance <= reach + 1.5 r) is open, on the next
    # one, and 5 mm into the rectangle
    f = np.float32
    oc0, reach0 = _rect0(mission)
    for name, x in zip(("ball-rect at its gate", "ball-rect one step beyond"),
                       _edge(lambda bx: bool(_ball_rect0_gate(mission, bx, 532.0)),
                             f(oc0[0]) + reach0 + f(1.5) * f(radii[7])), strict=True):
        add(name, balls={7: (x, 532.0)})
    add("ball-rect overlapping", balls={7: (-978.0 + radii[7] - 5, 532.0)})
    # ball-border: ball 0 (radius 38) at the wall band's edge, left + 11 + r
    add("ball-border at its gate", balls={0: (float(mission.params.field.left + 11 + radii[0]), 200.0)})
    # fish-ball: fish 0 heading +x (root circle centre rx, rz = pz), ball 8 (radius 58) ahead of it on the
    # last float32 x where the root gate (root + r >= distance) is open, and on the next one
    pos = np.array([-600.0, 300.0])
    rx = f(CF._root_center(geom, jnp.float32(pos[0]), jnp.float32(pos[1]), jnp.float32(0), jnp.float32(0.5))[0])
    ball_gate = lambda bx: f(geom.root_radius + radii[8]) >= np.abs(rx - f(bx))  # noqa: E731  (rz == pz)
    for name, x in zip(("fish-ball at the root gate", "fish-ball one step beyond"),
                       _edge(ball_gate, rx + f(geom.root_radius + radii[8]))):
        p = _quiet_rainbow(1)[0][0].copy()
        p[0] = pos
        add(name, p, np.zeros(4), {8: (x, 300.0)})
    # fish-rectangle: fish 0 heading +x left of the long rectangle at (964, 0) (CircumcircleRadiusMm 554), on
    # the last float32 x where its root gate is open, and on the next one
    oc = np.asarray(mission.obstacles.rect_center)[5]
    orad = int(np.asarray(mission.obstacles.rect_radius)[5])

    def rect_gate(px: float) -> bool:
        r = CF._root_center(geom, jnp.float32(px), jnp.float32(0), jnp.float32(0), jnp.float32(0.5))
        return bool((f(geom.root_radius) + f(orad)) >= CF._length(r[0] - f(oc[0]), r[1] - f(oc[1])))

    for name, x in zip(("fish-rect at the root gate", "fish-rect one step beyond"),
                       _edge(rect_gate, f(oc[0] - (geom.root_radius + orad) - (rx - f(pos[0]))))):
        p = _quiet_rainbow(1)[0][0].copy()
        p[0] = (x, 0.0)
        add(name, p, np.zeros(4))
    pos, theta, bpos = (np.stack(a) for a in zip(*cols))
    return mission, names, pos, theta, bpos


def test_edge_scenes__sit_on_their_gates() -> None:
    """The scenes below really sit where their gate's float32 comparison holds with equality (open) or fails
    by one step (shut): otherwise the edge test tests nothing."""
    mission, names, pos, theta, bpos = _edge_scenes()
    radii = np.asarray(mission.ball_radii)
    f = np.float32
    d34 = np.sqrt(np.sum((bpos[:, 3].astype(f) - bpos[:, 4].astype(f)) ** 2, -1, dtype=f), dtype=f)
    assert d34[names.index("ball-ball touching")] == f(radii[3] + radii[4])
    assert d34[names.index("ball-ball one step apart")] > f(radii[3] + radii[4])
    near = _ball_rect0_gate(mission, bpos[:, 7, 0], bpos[:, 7, 1])
    assert near[names.index("ball-rect at its gate")] and near[names.index("ball-rect overlapping")]
    assert not near[names.index("ball-rect one step beyond")]
    x_open, x_shut = (f(bpos[names.index(k), 7, 0])
                      for k in ("ball-rect at its gate", "ball-rect one step beyond"))
    assert np.nextafter(x_open, x_shut) == x_shut  # neighbouring float32 values


def _edge_collided(name: str, got, scene) -> None:  # noqa: ANN001
    """The touching balls and the ball 5 mm into the rectangle really collide (a skip one step too eager would
    lose them)."""
    if name == "ball-ball touching":
        assert np.asarray(got[1].v)[0, 3] != np.asarray(scene[1].v)[0, 3], "touching balls: no collision"
    if name == "ball-rect overlapping":
        assert np.asarray(got[1].v)[0, 7] != np.asarray(scene[1].v)[0, 7], "overlapping ball: no hit"


def test_skips__gates_at_their_edges_as_where_nothing_is_skipped() -> None:
    """Each edge scene with quiet columns beside it (so the batch-wide skip of its group and its stage is
    decided by that one column) against the same scene in the batch of all the edge scenes (where the touching
    balls, the overlapping ball, fish 0 at its ball and its rectangle open those groups and stages in some
    column, so they run compacted and the scene's own gate decides): bit for bit, one compile. (The reference
    itself: the slow test below.)"""
    mission, names, pos, theta, bpos = _edge_scenes()
    params = mission.params.replace(pose_noise=False, obs_noise=False)
    obst, radii = mission.obstacles, mission.ball_radii
    fn = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, obst, radii, capacity=2))
    n = len(names)
    whole = fn(*_scene(pos, theta, bpos))
    qp, qt, qb = (np.repeat(a, n - 1, 0) for a in _quiet_rainbow(1))
    for i, name in enumerate(names):
        scene = _scene(np.concatenate([pos[i:i + 1], qp]), np.concatenate([theta[i:i + 1], qt]),
                       np.concatenate([bpos[i:i + 1], qb]))
        got = fn(*scene)
        assert_same(jax.tree.map(lambda a: a[:1], got), jax.tree.map(lambda a, i=i: a[i:i + 1], whole))
        _edge_collided(name, got, scene)


@SLOW
@pytest.mark.parametrize("physics", ["urwpg"])
def test_skips__gates_at_their_edges_equal_the_reference(physics: str) -> None:
    """Each edge scene alone beside a quiet column (so the batch-wide skip of its group is decided by that
    one column): the pass and the reference agree bit for bit."""
    mission, names, pos, theta, bpos = _edge_scenes()
    params = mission.params.replace(physics=physics, pose_noise=False, obs_noise=False)
    obst, radii = mission.obstacles, mission.ball_radii
    fn = jax.jit(lambda a, b, o: CF.resolve_batch_fast(params, a, b, o, obst, radii, capacity=2))
    qp, qt, qb = _quiet_rainbow(1)
    for i, name in enumerate(names):
        scene = _scene(np.concatenate([pos[i:i + 1], qp]), np.concatenate([theta[i:i + 1], qt]),
                       np.concatenate([bpos[i:i + 1], qb]))
        got = fn(*scene)
        assert_same(got, reference_with(params, obst, radii, *scene))
        _edge_collided(name, got, scene)
