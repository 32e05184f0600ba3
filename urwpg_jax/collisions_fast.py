"""Batched, batch-last implementation of the original's collision pass (spec 5), bit-identical to
``jax.vmap(collisions.resolve)``.

Why a second implementation (spec/performance.md): written for one match and vmapped, the narrow phase runs
batch-major with tiny reductions and gathers, ~1 % of peak, and the unrolled pass compiles for minutes. Here:

* Every array is structure-of-arrays with the batch on the LAST axis: fish rows ``(N, B)``, polygon vertices as
  Python lists of arrays, the 8x8 part pairs of a fish-fish SAT as ``(8, 8, C)`` broadcasts (so the projections
  of a part onto its own axes are computed once per part, not once per pair). The 5-vertex min/max/argmin and
  the 10-axis scan are written out as elementwise chains in the original's float32 operation order
  (``collisions.py``/``geometry.py``; XLA runs without FMA contraction or algebraic simplification, so the
  order written is the order executed).
* Fish are permuted into ``TeamsRef`` order once, so every stage (f1, f2) is static in canonical order; the
  pass is a ``fori_loop`` over f1 with an inner ``fori_loop`` over f2, so each stage kernel compiles once.
* Each stage is gated across the batch by its necessary circle test (root circles for fish-fish and
  fish-ball, "root circle not strictly inside the pool" for fish-border): the columns whose gate passes are
  compacted into a fixed-capacity buffer, the narrow phase runs on the buffer, and results are scattered back;
  more live columns than capacity run as extra chunks (``gating="compact"``). ``gating="select"`` computes all
  columns and selects (the vmap semantics); ``"cond"`` skips a stage only when no column needs it.
* XLA's CPU backend has no multi-output fusion, so every array a loop body returns would recompute all it
  depends on; :func:`_barrier` (an identity ``lax.cond``) materialises shared intermediates once. This was
  the dominant cost (the SAT step ran ~8x its work; fixing it made the pair kernel ~10x faster).
* The rollback and second detection reuse the fish's orientation terms (all the trigonometry of
  ``CalculateFishPostion``, :func:`shapes.fish_orientation`); polygons are rebuilt from the new position with
  :func:`shapes.fish_points`, exactly as the original rebuilds them.

Obstacles and balls of different radii are not implemented in the fast kernels yet: with non-empty obstacles
or unequal ball radii :func:`resolve_batch_fast` falls back to the vmapped reference (correct, slow).
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from . import collisions as R
from .geometry import F32, F64, I32, INF, unhoisted
from .ops import where
from .params import Params
from .shapes import (BODY, HULL_VERTS, LEFT_CAUDAL, LEFT_PECTORAL, PART_SIZES, PART_VERTS, RIGHT_CAUDAL,
                     RIGHT_PECTORAL, TAIL1, TAIL2, TAIL3, fish_orientation, fish_points)
from .state import BallState, Contacts, FishState

Arr = jax.Array
GATINGS = ("compact", "cond", "select")


# --------------------------------------------------------------------------------------------------------
# Batch-last primitives (same float32 operation order as geometry.py)
# --------------------------------------------------------------------------------------------------------
def _length(x: Arr, z: Arr) -> Arr:
    return jnp.sqrt(x * x + z * z)


def _normalize(x: Arr, z: Arr) -> tuple[Arr, Arr]:
    n = _length(x, z)
    ok = n != 0
    k = F32(1) / where(ok, n, F32(1))
    return where(ok, x * k, x), where(ok, z * k, z)


def _clamp_unit(c: Arr) -> Arr:
    return where(c > 1, F32(1), where(c < -1, F32(-1), c))


def _acos_d(c: Arr) -> Arr:
    return jnp.arccos(c.astype(F64))


class H(NamedTuple):
    """A detection result, batch-last: hit (bool), normal (nx, nz), MTV (mx, mz), action point (px, pz)."""

    hit: Arr
    nx: Arr
    nz: Arr
    mx: Arr
    mz: Arr
    px: Arr
    pz: Arr

    @staticmethod
    def none(shape: tuple[int, ...]) -> H:
        z = jnp.zeros(shape, F32)
        return H(jnp.zeros(shape, bool), z, z, z, z, z, z)

    def where(self, c: Arr, other: H) -> H:
        return H(*(where(c, a, b) for a, b in zip(self, other)))

    def normal(self) -> Arr:
        return jnp.stack([self.nx, self.nz], -1)

    def action(self) -> Arr:
        return jnp.stack([self.px, self.pz], -1)


def _finish(hit: Arr, nx: Arr, nz: Arr, depth: Arr, px: Arr, pz: Arr) -> H:
    zero = F32(0)
    depth = where(hit, depth, zero)
    nx, nz = where(hit, nx, zero), where(hit, nz, zero)
    return H(hit, nx, nz, nx * depth, nz * depth, where(hit, px, zero), where(hit, pz, zero))


Poly = tuple[list[Arr], list[Arr]]  # (x of 5 vertices, z of 5 vertices), padded by repeating the last


def _min_arg(d: list[Arr], xs: list[Arr], zs: list[Arr], less: bool) -> tuple[Arr, Arr, Arr]:
    """min (less) or max of d with the x, z of its first occurrence (argmin/argmax of the strict scan)."""
    m, px, pz = d[0], xs[0], zs[0]
    for v in range(1, len(d)):
        b = (d[v] < m) if less else (d[v] > m)
        m, px, pz = where(b, d[v], m), where(b, xs[v], px), where(b, zs[v], pz)
    return m, px, pz


def _barrier(xs, key: Arr | None = None):  # noqa: ANN001, ANN201
    """Identity that XLA cannot fuse across, so shared intermediates are computed once (values unchanged).

    XLA's CPU fusion has no multi-output fusion: every array a loop body returns becomes its own fusion that
    recomputes all it depends on, and the CPU pipeline drops ``optimization_barrier``. A conditional's
    operands are materialised; key (any traced int that is never negative; by default derived from the
    first array) keeps XLA from folding the predicate. xs: any pytree of arrays.
    """
    if key is None:
        v = jax.tree_util.tree_leaves(xs)[0].reshape(-1)[0]
        if v.dtype == jnp.bool_:
            key = v.astype(I32)
        else:  # sign bit shifted down: 0 or -1, so -key >= 0 always; no XLA pass can fold it
            key = -(jax.lax.bitcast_convert_type(v.astype(F32), I32) >> 31)
    # The branches differ (XLA merges identical ones); the false one never runs.
    return jax.lax.cond(key >= 0, lambda t: t, lambda t: jax.tree_util.tree_map(jnp.zeros_like, t), xs)


def _minmax(d: list[Arr]) -> tuple[Arr, Arr]:
    mn, mx = d[0], d[0]
    for v in d[1:]:
        mn, mx = jnp.minimum(mn, v), jnp.maximum(mx, v)
    return mn, mx


def _sat(a: Poly, b: Poly, mask_a: list, mask_b: list, ca: tuple[Arr, Arr], cb: tuple[Arr, Arr],
         static: bool) -> H:
    """``geometry.sat`` batch-last: polygons as 5-vertex lists of broadcastable arrays.

    mask_a, mask_b: per edge, a Python bool or a bool array broadcastable to the batch shape (real edges).
    The 10-axis scan runs as two 5-step loops (A's edges, then B's), each of one small body: compile time.
    """
    ax_, az_ = a
    bx_, bz_ = b
    v = len(ax_)
    dcx, dcz = ca[0] - cb[0], ca[1] - cb[1]
    shape = jnp.broadcast_shapes(ax_[0].shape, bx_[0].shape)
    ones = jnp.ones(shape, bool)

    def step(own: tuple[Arr, Arr], masks: Arr, i: Arr, c: tuple) -> tuple:
        # The barriers materialise the axis, the projections and the interval terms once: without them each
        # of the six carries becomes its own fusion recomputing all of it (measured 8x the work, ~10x time).
        alive, best, nx, nz, cpx, cpz = c
        j = (i + 1) % v
        ex, ez = _row(own[0], j) - _row(own[0], i), _row(own[1], j) - _row(own[1], i)
        real = _row(masks, i)
        axx, axz = _barrier(_normalize(-ez, ex), i)
        da = [axx * ax_[k] + axz * az_[k] for k in range(v)]
        db = [axx * bx_[k] + axz * bz_[k] for k in range(v)]
        da, db = _barrier((da, db), i)
        min_a, pmx, pmz = _min_arg(da, ax_, az_, True)
        max_a, pMx, pMz = _min_arg(da, ax_, az_, False)
        min_b, max_b = _minmax(db)
        min_a, pmx, pmz, max_a, pMx, pMz, min_b, max_b = _barrier(
            (min_a, pmx, pmz, max_a, pMx, pMz, min_b, max_b), i)
        case1 = min_a < min_b
        gap = where(case1, min_b - max_a, min_a - max_b)
        over = gap <= 0
        ptx, ptz = where(case1, pMx, pmx), where(case1, pMz, pmz)
        g = jnp.abs(gap)
        upd = real & alive & over & (g < best)
        flip = (dcx * axx + dcz * axz) < 0
        upd, flip, g, ptx, ptz, over = _barrier((upd, flip, g, ptx, ptz, over), i)
        best = where(upd, g, best)
        nx = where(upd, where(flip, -axx, axx), nx)
        nz = where(upd, where(flip, -axz, axz), nz)
        cpx = where(upd, ptx, cpx)
        cpz = where(upd, ptz, cpz)
        alive = alive & (over | ~real)
        return alive, best, nx, nz, cpx, cpz

    def stack_masks(m: list) -> Arr:
        return jnp.stack([jnp.broadcast_to(jnp.asarray(x), shape) for x in m])

    z = jnp.zeros(shape, F32)
    c = (ones, jnp.full(shape, INF, F32), z, z, z, z)
    own_a = (jnp.stack([jnp.broadcast_to(q, ax_[0].shape) for q in ax_]),
             jnp.stack([jnp.broadcast_to(q, az_[0].shape) for q in az_]))
    own_b = (jnp.stack([jnp.broadcast_to(q, bx_[0].shape) for q in bx_]),
             jnp.stack([jnp.broadcast_to(q, bz_[0].shape) for q in bz_]))
    ma, mb = stack_masks(mask_a), stack_masks(mask_b)
    c = jax.lax.fori_loop(0, v, lambda i, c: step(own_a, ma, i, c), c)
    alive, best, nx, nz, cpx, cpz = jax.lax.fori_loop(0, v, lambda i, c: step(own_b, mb, i, c), c)
    out = _finish(alive, nx, nz, best, cpx, cpz)
    if static:
        ax2, az2 = out.mx + out.px, out.mz + out.pz
    else:
        ax2, az2 = out.px + out.mx * F32(0), out.pz + out.mz * F32(0)
    return out._replace(px=where(alive, ax2, F32(0)), pz=where(alive, az2, F32(0)))


def _poly_circle(xs: list[Arr], zs: list[Arr], n: int | Arr, cx: Arr, cz: Arr, radius: int, static: bool) -> H:
    """``geometry.poly_circle`` batch-last (lists of (C,) vertex arrays).

    n: the polygon's vertex count, a Python int (exactly n vertices, e.g. a goal block), or a traced int in
    {3, 4, 5} for a padded 5-vertex part polygon: then edges i >= n are skipped, so one instance serves every
    fish part (compile time) with the same arithmetic. Edge i runs from vertex i to vertex (i + 1) % n. The
    edges are tested in order in a loop of one body (compile time: five unrolled edges were most of the
    fish-ball stage's code). static: the action point uses the full MTV (a static polygon) or half of it.
    """
    nv = n if isinstance(n, int) else 5
    xs, zs = xs[:nv], zs[:nv]
    shape = cx.shape
    rf = F32(radius)
    xv = jnp.stack([jnp.broadcast_to(v, shape) for v in xs])  # (nv, C)
    zv = jnp.stack([jnp.broadcast_to(v, shape) for v in zs])

    def nxt(i: Arr) -> Arr:  # (i + 1) % n for 0 <= i < n
        return where(i + 1 < n, i + 1, 0)

    def edge(i: Arr, c: tuple) -> tuple:
        best, nx, nz, qx, qz, inter, done = c
        j = nxt(i)
        k = nxt(j)
        jx, jz = _row(xv, j), _row(zv, j)
        ex, ez = _normalize(jx - _row(xv, i), jz - _row(zv, i))
        tx, tz = _normalize(-(_row(xv, k) - jx), -(_row(zv, k) - jz))  # -(edge (i + 1) % n)
        dx, dz = cx - jx, cz - jz
        vx, vz = _normalize(dx, dz)
        (in_region,) = _voronoi_regions([(_clamp_unit(ex * vx + ez * vz), _clamp_unit(tx * vx + tz * vz),
                                          _clamp_unit(ex * tx + ez * tz))])
        dist = _length(dx, dz)
        vhit = jnp.trunc(dist).astype(I32) <= radius
        axx, axz = _normalize(-ez, ex)
        da = [axx * xs[q] + axz * zs[q] for q in range(nv)]  # padding repeats the last vertex: same min/argmin
        min_a, pmx, pmz = _min_arg(da, xs, zs, True)
        max_a, pMx, pMz = _min_arg(da, xs, zs, False)
        mnx, mnz = cx - axx * rf, cz - axz * rf
        mxx, mxz = cx + axx * rf, cz + axz * rf
        b0, b1 = axx * mnx + axz * mnz, axx * mxx + axz * mxz
        min_b, max_b = jnp.minimum(b0, b1), jnp.maximum(b0, b1)
        case1 = min_a < min_b
        gap = where(case1, min_b - max_a, min_a - max_b)
        over = gap <= 0
        ptx, ptz = where(case1, pMx, pmx), where(case1, pMz, pmz)
        g = jnp.abs(gap)
        # materialise the shared terms once (see _barrier)
        in_region, vhit, dist, vx, vz, axx, axz, g, over, ptx, ptz = _barrier(
            (in_region, vhit, dist, vx, vz, axx, axz, g, over, ptx, ptz), i)
        live = ~done & (i < n)
        v_sel = live & in_region & vhit
        s_sel = live & ~in_region
        s_upd = s_sel & over & (g < best)
        best = where(v_sel, rf - dist, where(s_upd, g, best))
        nx = where(v_sel, vx, where(s_upd, axx, nx))
        nz = where(v_sel, vz, where(s_upd, axz, nz))
        qx = where(v_sel, jx, where(s_upd, ptx, qx))
        qz = where(v_sel, jz, where(s_upd, ptz, qz))
        inter = where(live, where(in_region, vhit, over), inter)
        done = done | v_sel | (s_sel & ~over)
        return best, nx, nz, qx, qz, inter, done

    z = jnp.zeros(shape, F32)
    zb = jnp.zeros(shape, bool)
    best, nx, nz, qx, qz, inter, _ = jax.lax.fori_loop(0, nv, edge, (jnp.full(shape, INF, F32), z, z, z, z, zb, zb))

    def ctr(v: list[Arr]) -> Arr:  # the centroid of the true n vertices, summed in order
        s3 = (v[0] + v[1]) + v[2]
        s4 = s3 + v[3]
        s5 = s4 + v[4]
        return where(n == 3, s3, where(n == 4, s4, s5)) / n.astype(F32)

    ctx, ctz = (_center(xs, n), _center(zs, n)) if isinstance(n, int) else (ctr(xs), ctr(zs))
    flip = ((ctx - cx) * nx + (ctz - cz) * nz) < 0
    nx, nz = where(flip, -nx, nx), where(flip, -nz, nz)
    out = _finish(inter, nx, nz, best, qx, qz)
    hx, hz = (out.mx, out.mz) if static else (out.mx * F32(0.5), out.mz * F32(0.5))
    return out._replace(px=where(inter, cx - hx, F32(0)), pz=where(inter, cz - hz, F32(0)))


def _voronoi_regions(cosines: list[tuple[Arr, Arr, Arr]]) -> list[Arr]:
    """Per edge, ``acos(a) <= acos(s) & acos(b) <= acos(s)`` in double, as the original tests the vertex region.

    acos is strictly decreasing with slope <= -1, so the test is ``a >= s & b >= s`` on the float32 cosines,
    except where two distinct cosines differ by <= 1e-14 (possible only within ~1e-7 of 0), where their double
    acos could round to the same value (its ulp is 4.4e-16): only then (never seen in play) the whole chunk
    takes the acos path. This drops 3 double acos per edge, 240 per fish-ball stage (12 % of a collision pass
    in striker play). cosines: per edge (a, b, s), float32 arrays of one shape.
    """
    fast = [(a >= s) & (b >= s) for a, b, s in cosines]
    tie = F32(1e-14)
    near = [((jnp.abs(a - s) <= tie) & (a != s)) | ((jnp.abs(b - s) <= tie) & (b != s)) for a, b, s in cosines]
    any_near = functools.reduce(jnp.logical_or, near)

    def exact(_: None) -> list[Arr]:
        return [(_acos_d(a) <= _acos_d(s)) & (_acos_d(b) <= _acos_d(s)) for a, b, s in cosines]

    return jax.lax.cond(jnp.any(any_near), exact, lambda _: fast, None)


def _center(vs: list[Arr], n: int) -> Arr:
    s = vs[0]
    for i in range(1, n):
        s = s + vs[i]
    return s / F32(n)


def _len64(mx: Arr, mz: Arr) -> Arr:
    return jnp.sqrt((mx * mx + mz * mz).astype(F64))


def _keep_longest(best: H, maxdis: Arr, new: H, active: Arr, l: Arr | None = None) -> tuple[H, Arr]:
    l = _len64(new.mx, new.mz) if l is None else l
    better = active & new.hit & (l > maxdis.astype(F64))
    return new.where(better, best), where(better, l.astype(F32), maxdis)


# --------------------------------------------------------------------------------------------------------
# Fish geometry, batch-last
# --------------------------------------------------------------------------------------------------------
def _half_trig(theta: Arr) -> tuple[Arr, Arr]:
    """(halfSin, halfCos) of the heading, as shapes.fish_orientation computes them."""
    return (jnp.sin(theta.astype(F64)).astype(F32) / F32(2), jnp.cos(theta.astype(F64)).astype(F32) / F32(2))


def _root_center(geom, px: Arr, pz: Arr, hs: Arr, hc: Arr) -> tuple[Arr, Arr]:  # noqa: ANN001
    """Root-circle centre from the cached half trig (the ops of shapes.fish_points)."""
    bl, head2, r2 = np.float32(geom.body_length), F32(geom.head_length * 2), F32(geom.root_radius * 2)
    ax_ = (px + bl * hc) + head2 * hc
    az_ = (pz + bl * hs) + head2 * hs
    return ax_ - r2 * hc, az_ - r2 * hs


def _sub_gates(geom, a: dict, b: dict) -> Arr:  # noqa: ANN001
    """Whether any body/tail circle pair of two fish's held polygons meets (the gates of
    ``DetectCollisionBetweenTwoFishes`` below the root circle): where none does, the stage changes nothing,
    so its columns need no narrow phase (about a third of the root-gated pairs in striker play). The
    centres are built with the ops of the detection itself, so the booleans are the ones it would compute.
    a, b: per-fish rows of the pass state (held pose gx, gz, gth and tail angles t0..t2)."""
    c1, c2 = _held_centres(geom, a), _held_centres(geom, b)
    br, tr = geom.body_radius, geom.tail_radius

    def near(r: float, u: str, v: str) -> Arr:
        return F32(r) >= _length(c1[u][0] - c2[v][0], c1[u][1] - c2[v][1])

    return near(br + br, "body", "body") | near(br + tr, "body", "tail") | near(tr + br, "tail", "body") | \
        near(tr + tr, "tail", "tail")


def _ball_sub_gates(geom, rb: int, a: dict, bx: Arr, bz: Arr) -> Arr:  # noqa: ANN001
    """Whether the ball meets the body or tail circle of a fish's held polygons (the gates of
    ``DetectCollisionBetweenFishAndBall`` below the root circle; where neither does, the stage changes
    nothing). Same ops as the detection, as in :func:`_sub_gates`."""
    s = _held_centres(geom, a)
    return (F32(geom.body_radius + rb) >= _length(s["body"][0] - bx, s["body"][1] - bz)) | \
        (F32(geom.tail_radius + rb) >= _length(s["tail"][0] - bx, s["tail"][1] - bz))


def _held_centres(geom, f: dict) -> dict:  # noqa: ANN001
    """Body and tail circle centres of the polygons a fish holds (pose gx, gz, gth; tail angles t0..t2)."""
    s = fish_points(f["gx"], f["gz"], fish_orientation(geom, f["gth"], f["t0"], f["t1"], f["t2"]))
    return {"body": s["body"], "tail": s["tail"]}


def _parts(p: dict) -> list[Poly]:
    out = []
    for names in PART_VERTS:
        names = names + (names[-1],) * (5 - len(names))
        out.append(([p[k][0] for k in names], [p[k][1] for k in names]))
    return out


def _stack_parts(parts: list[Poly], idx: tuple[int, ...], axis_shape: tuple[int, ...]) -> Poly:
    """Stack parts idx along a new leading axis, reshaped to axis_shape + batch."""
    xs = [jnp.stack([parts[i][0][v] for i in idx]).reshape(axis_shape + parts[0][0][v].shape) for v in range(5)]
    zs = [jnp.stack([parts[i][1][v] for i in idx]).reshape(axis_shape + parts[0][1][v].shape) for v in range(5)]
    return xs, zs


def _centers(parts: list[Poly], idx: tuple[int, ...], axis_shape: tuple[int, ...]) -> tuple[Arr, Arr]:
    cx = jnp.stack([_center(parts[i][0], PART_SIZES[i]) for i in idx])
    cz = jnp.stack([_center(parts[i][1], PART_SIZES[i]) for i in idx])
    return cx.reshape(axis_shape + cx.shape[1:]), cz.reshape(axis_shape + cz.shape[1:])


_EDGE_MASKS = np.stack([np.r_[np.arange(4) < n - 1, True] for n in PART_SIZES])  # (8, 5) real edges
_FP = R.FISH_PAIRS


# --------------------------------------------------------------------------------------------------------
# Detectors (CollisionDetection.Detect*), batch-last over C columns
# --------------------------------------------------------------------------------------------------------
def _detect_fish_fish(geom, p1: tuple[Arr, Arr], g1: tuple[Arr, Arr], o1: dict, p2: tuple[Arr, Arr],  # noqa: ANN001
                      g2: tuple[Arr, Arr], o2: dict) -> tuple[tuple[Arr, Arr], tuple[Arr, Arr], H, Arr]:
    """``DetectCollisionBetweenTwoFishes`` on C columns: gates, the 8x8 SAT as one broadcast, ordered sums.

    The polygons are those the fish hold, built at g1/g2 with orientation terms o1/o2; corrections move p1/p2.
    Returns (p1, p2, result, any part pair hit) (a hit makes CalculateFishPostion rebuild the polygons).
    """
    s1, s2 = _barrier((fish_points(g1[0], g1[1], o1), fish_points(g2[0], g2[1], o2)))
    rr, br, tr = F32(2 * geom.root_radius), geom.body_radius, geom.tail_radius

    def near(r: float, a: str, b: str) -> Arr:
        return F32(r) >= _length(s1[a][0] - s2[b][0], s1[a][1] - s2[b][1])

    gate_root = rr >= _length(s1["root"][0] - s2["root"][0], s1["root"][1] - s2["root"][1])
    gates = [near(br + br, "body", "body") & gate_root, near(br + tr, "body", "tail") & gate_root,
             near(tr + br, "tail", "body") & gate_root, near(tr + tr, "tail", "tail") & gate_root]
    gates = _barrier(gates)
    q1, q2 = _parts(s1), _parts(s2)
    all8 = tuple(range(8))
    a = _stack_parts(q1, all8, (8, 1))
    b = _stack_parts(q2, all8, (1, 8))
    ma = [jnp.asarray(_EDGE_MASKS[:, e].reshape(8, 1, 1)) for e in range(5)]
    mb = [jnp.asarray(_EDGE_MASKS[:, e].reshape(1, 8, 1)) for e in range(5)]
    r = _sat(a, b, ma, mb, _centers(q1, all8, (8, 1)), _centers(q2, all8, (1, 8)), static=False)
    # The 64 results in the original's pair order, summed in a loop of one body (compile time).
    flat = np.asarray(_FP[:, 0] * 8 + _FP[:, 1])
    gate = jnp.stack(gates)[np.asarray(_FP[:, 2])]  # (64, C)

    def ordered(a: Arr) -> Arr:
        return a.reshape((64,) + a.shape[2:])[flat]

    rb_ = H(*(ordered(jnp.broadcast_to(a, r.hit.shape)) for a in r))
    lens = _len64(rb_.mx, rb_.mz)
    hx, hz = rb_.mx * F32(0.5), rb_.mz * F32(0.5)

    def body(k: Arr, c: tuple) -> tuple:  # corrections and the longest MTV depend on the order
        x1, z1, x2, z2, best, maxdis, anyh = c
        rk, gk, lk, hxk, hzk = (jax.tree_util.tree_map(lambda a: _row(a, k), t) for t in (rb_, gate, lens, hx, hz))
        h = gk & rk.hit
        x1, z1 = where(h, x1 + hxk, x1), where(h, z1 + hzk, z1)
        x2, z2 = where(h, x2 - hxk, x2), where(h, z2 - hzk, z2)
        best, maxdis = _keep_longest(best, maxdis, rk, h, lk)
        return x1, z1, x2, z2, best, maxdis, anyh | h

    init = (p1[0], p1[1], p2[0], p2[1], H.none(gate_root.shape), jnp.zeros(gate_root.shape, F32),
            jnp.zeros(gate_root.shape, bool))
    x1, z1, x2, z2, best, _, anyh = jax.lax.fori_loop(0, 64, body, init)
    return (x1, z1), (x2, z2), best, anyh


_BALL_SEQ = np.array(R.BALL_BODY_PARTS + R.BALL_TAIL_PARTS, np.int32)  # the order parts are tested
_SIZES = np.array(PART_SIZES, np.int32)


def _poly_stack(p: dict) -> tuple[Arr, Arr]:
    """(8, 5, C) x and z of the padded part polygons."""
    parts = _parts(p)
    return (jnp.stack([jnp.stack(q[0]) for q in parts]), jnp.stack([jnp.stack(q[1]) for q in parts]))


def _detect_fish_ball(geom, rb: int, p: tuple[Arr, Arr], gp: tuple[Arr, Arr], o: dict, o_cur: dict,  # noqa: ANN001
                      b: tuple[Arr, Arr]) -> tuple[tuple[Arr, Arr], tuple[Arr, Arr], H, Arr, Arr]:
    """``DetectCollisionBetweenFishAndBall``: gates and body parts on the held polygons (built at gp with
    orientation o), then the tail parts on polygons rebuilt at the current pose (orientation o_cur) if a body
    part hit; one polygon-circle instance in a loop over the 8 parts.

    Returns (fish pos, ball pos, result, any hit after the body group, any hit at all).
    """
    s = fish_points(gp[0], gp[1], o)
    bx, bz = b

    def near(r: int, c: str) -> Arr:
        return F32(r) >= _length(s[c][0] - bx, s[c][1] - bz)

    gate_root = near(geom.root_radius + rb, "root")
    gate_body = gate_root & near(geom.body_radius + rb, "body")
    gate_tail = gate_root & near(geom.tail_radius + rb, "tail")
    seq, sizes = jnp.asarray(_BALL_SEQ), jnp.asarray(_SIZES)

    nb = len(R.BALL_BODY_PARTS)

    def body(k: Arr, c: tuple) -> tuple:
        x, z, bx, bz, best, maxdis, polys, anyh, anyb = c
        anyb = where(k == nb, anyh, anyb)
        polys = jax.lax.cond(k == nb, lambda _: tuple(where(anyh, a, b) for a, b in zip(
            _poly_stack(fish_points(x, z, o_cur)), polys)), lambda _: polys, None)
        part = seq[k]
        px, pz = _row(polys[0], part), _row(polys[1], part)
        r = _poly_circle([px[v] for v in range(5)], [pz[v] for v in range(5)], sizes[part], bx, bz, rb,
                         static=False)
        r = H(*_barrier(tuple(r), k))
        is_body = k < len(R.BALL_BODY_PARTS)
        gate = where(is_body, gate_body, gate_tail)
        h = gate & r.hit
        x, z = where(h, x + r.mx * F32(0.5), x), where(h, z + r.mz * F32(0.5), z)
        pec = is_body & (part != BODY)  # the pectorals push the ball 1.5 times harder
        ux = where(pec, (F32(1.5) * r.mx) * F32(0.5), r.mx * F32(0.5))
        uz = where(pec, (F32(1.5) * r.mz) * F32(0.5), r.mz * F32(0.5))
        bx, bz = where(h, bx - ux, bx), where(h, bz - uz, bz)
        best, maxdis = _keep_longest(best, maxdis, r, gate)
        return x, z, bx, bz, best, maxdis, polys, anyh | h, anyb

    zb = jnp.zeros(bx.shape, bool)
    init = (p[0], p[1], bx, bz, H.none(bx.shape), jnp.zeros(bx.shape, F32), _poly_stack(s), zb, zb)
    x, z, bx, bz, best, _, _, anyh, anyb = jax.lax.fori_loop(0, len(_BALL_SEQ), body, init)
    return (x, z), (bx, bz), best, anyb, anyh


def _block(params: Params, x: Arr, z: Arr) -> tuple[list[Arr], list[Arr], Arr]:
    """Goal block of the quadrant of (x, z): 4 vertices (x list, z list) and the quadrant q (LT, LB, RT, RB)."""
    blocks = params.field.goal_blocks_array()  # (4, 4, 2)
    q = where((x <= 0) & (z <= 0), 0, where((x >= 0) & (z <= 0), 2, where((x <= 0) & (z >= 0), 1, 3)))

    def sel(v: int, c: int) -> Arr:
        k = blocks[:, v, c]
        return where(q == 0, k[0], where(q == 1, k[1], where(q == 2, k[2], k[3]))).astype(F32)

    return [sel(v, 0) for v in range(4)], [sel(v, 1) for v in range(4)], q


def _arg_first(vals: list[Arr], less: bool) -> Arr:
    m, k = vals[0], jnp.zeros(vals[0].shape, I32)
    for i in range(1, len(vals)):
        b = (vals[i] < m) if less else (vals[i] > m)
        m, k = where(b, vals[i], m), where(b, I32(i), k)
    return k


def _take(vals: list[Arr], k: Arr) -> Arr:
    out = vals[-1]
    for i in range(len(vals) - 2, -1, -1):
        out = where(k == i, vals[i], out)
    return out


def _detect_fish_border(params: Params, p: tuple[Arr, Arr], gp: tuple[Arr, Arr], o: dict, o_cur: dict
                        ) -> tuple[tuple[Arr, Arr], Arr, Arr, Arr]:
    """``DetectCollisionBetweenFishAndBorder``: quadrant goal block (SAT, full MTV), then the hull clamp.

    Skip test, parts and extreme-vertex indices from the held polygons (gp, o); the quadrant from the current
    position; the clamps read the hull rebuilt at the current pose (o_cur) after a block hit.
    Returns (pos, FISH_POOL flag, inside, block hit).
    """
    fd, fg = params.field, params.fish
    x0, z0 = p
    s = fish_points(gp[0], gp[1], o)
    rcx, rcz = s["root"]
    inside = ((rcx > F32(fd.left + fd.goal_depth + fg.root_radius))
              & (rcx < F32(fd.right - fd.goal_depth - fg.root_radius))
              & (rcz > F32(fd.top + fg.root_radius)) & (rcz < F32(fd.bottom - fg.root_radius)))
    hx0 = [s[n][0] for n in HULL_VERTS]
    hz0 = [s[n][1] for n in HULL_VERTS]
    i_max_x, i_min_x = _arg_first(hx0, False), _arg_first(hx0, True)
    i_max_z, i_min_z = _arg_first(hz0, False), _arg_first(hz0, True)
    bxs, bzs, q = _block(params, x0, z0)
    blk = (bxs + bxs[-1:], bzs + bzs[-1:])
    cb = (_center(bxs, 4), _center(bzs, 4))
    parts = _parts(s)
    idx = R.BORDER_PARTS
    a = _stack_parts(parts, idx, (8,))
    ma = [jnp.asarray(_EDGE_MASKS[list(idx), e].reshape(8, 1)) for e in range(5)]
    mb = [True, True, True, False, True]
    r = _sat(a, blk, ma, mb, _centers(parts, idx, (8,)), cb, static=True)
    lens = _len64(r.mx, r.mz)

    def part(i: Arr, c: tuple) -> tuple:  # in part order (a loop of one body: compile time)
        x, z, best, maxdis = c
        ri = H(*(_row(a, i) for a in r))
        x, z = where(ri.hit, x + ri.mx, x), where(ri.hit, z + ri.mz, z)
        best, maxdis = _keep_longest(best, maxdis, ri, ri.hit, _row(lens, i))
        return x, z, best, maxdis

    x, z, best, _ = jax.lax.fori_loop(0, 8, part, (x0, z0, H.none(x0.shape), jnp.zeros(x0.shape, F32)))
    xb, zb = x, z  # the pose the polygons are rebuilt at after a block hit (the wall clamps rebuild nothing)
    block_hit = jnp.any(r.hit, axis=0)
    s2 = fish_points(x, z, o_cur)  # rebuilt by CalculateFishPostion after any block hit
    hx = [where(block_hit, s2[n][0], s[n][0]) for n in HULL_VERTS]
    hz = [where(block_hit, s2[n][1], s[n][1]) for n in HULL_VERTS]
    mx, mz = best.mx, best.mz
    top_half = q % 2 == 0
    left_half = q < 2
    hz_min, hz_max = _take(hz, i_min_z), _take(hz, i_max_z)
    hx_min, hx_max = _take(hx, i_min_x), _take(hx, i_max_x)
    hit_top = top_half & (hz_min + mz <= F32(fd.top + 5))
    hit_bot = ~top_half & (hz_max + mz >= F32(fd.bottom - 5))
    z = where(hit_top, z + ((F32(fd.top + 5) - hz_min) - mz), z)
    z = where(hit_bot, z + ((F32(fd.bottom - 5) - hz_max) - mz), z)
    hit_left = left_half & (hx_min + mx <= F32(fd.left + 5))
    hit_right = ~left_half & (hx_max + mx >= F32(fd.right - 5))
    x = where(hit_left, x + ((F32(fd.left + 5) - hx_min) - mx), x)
    x = where(hit_right, x - (((hx_max + mx) - F32(fd.right)) + F32(5)), x)
    flag = best.hit | hit_top | hit_bot | hit_left | hit_right
    return (where(inside, x0, x), where(inside, z0, z)), ~inside & flag, inside, block_hit, (xb, zb)


def _detect_ball_border(params: Params, bx: Arr, bz: Arr) -> tuple[Arr, Arr, Arr, Arr, Arr]:
    """``DetectCollisionBetweenBallAndBorder``: (x, z, hit, nx, nz) as collisions.detect_ball_border."""
    fd, rb = params.field, params.ball_radius
    kx, kz, q = _block(params, bx, bz)
    r = _poly_circle(kx, kz, 4, bx, bz, rb, static=True)
    x, z = where(r.hit, bx - r.mx, bx), where(r.hit, bz - r.mz, bz)
    hit, nx, nz = r.hit, r.nx, r.nz
    top_half, left_half = q % 2 == 0, q < 2
    zt, zb = F32(fd.top + 10 + rb), F32(fd.bottom - 10 - rb)
    xl, xr = F32(fd.left + 10 + rb), F32(fd.right - 10 - rb)
    h_top = top_half & (z <= zt)
    h_bot = ~top_half & (z >= zb)
    z = where(h_top, zt, where(h_bot, zb, z))
    nx = where(h_top, F32(0), where(h_bot, F32(0), nx))
    nz = where(h_top, F32(1), where(h_bot, F32(-1), nz))
    h_left = left_half & (x <= xl)
    h_right = ~left_half & (x >= xr)
    x = where(h_left, xl, where(h_right, xr, x))
    nx = where(h_left, F32(1), where(h_right, F32(-1), nx))
    nz = where(h_left, F32(0), where(h_right, F32(0), nz))
    return x, z, hit | h_top | h_bot | h_left | h_right, nx, nz


# --------------------------------------------------------------------------------------------------------
# Stage gating across the batch
# --------------------------------------------------------------------------------------------------------
def _gated(gate: Arr, ins: tuple[Arr, ...], defaults: tuple[Arr, ...], kernel: Callable, gating: str,
           cap: int) -> tuple[Arr, ...]:
    """outs[c] = kernel(ins[c]) where gate[c], else defaults[c]; all arrays (B,) (kernel is elementwise in c).

    "compact": the live columns are gathered into buffers of ``cap`` columns (as many chunks as needed, none
    when no column is live), the kernel runs on the buffer and the results are scattered back.
    """
    b = gate.shape[0]
    if gating == "select":
        outs = kernel(*ins)
        return tuple(where(gate, o, d) for o, d in zip(outs, defaults))
    cap = min(cap, b)  # a batch smaller than a chunk still compacts, into one chunk (see the sort below)
    if gating == "cond":
        def run(_: None) -> tuple:
            outs = kernel(*ins)
            return tuple(where(gate, o, d) for o, d in zip(outs, defaults))
        return jax.lax.cond(jnp.any(gate), run, lambda _: tuple(defaults), None)
    nchunk_max = -(-b // cap)
    idx = jnp.nonzero(gate, size=nchunk_max * cap, fill_value=b)[0].astype(I32)
    # The stage loop and the chunk loop are never compiled into one kernel, at any B (see geometry.unhoisted).
    count = unhoisted(jnp.sum(gate.astype(I32)))

    # Inputs and outputs travel packed by dtype: one gather and one scatter per dtype instead of one per array
    # (each is a kernel of its own; compile time).
    in_packed = _pack(ins)
    out_dtypes = [jnp.result_type(d) for d in defaults]

    def body(c: tuple) -> tuple:
        k, outs = c
        cols = jax.lax.dynamic_slice_in_dim(idx, k * cap, cap)
        safe = jnp.minimum(cols, b - 1)
        res = kernel(*_unpack({t: a[:, safe] for t, a in in_packed[0].items()}, in_packed[1]))
        res_packed, _ = _pack(tuple(r.astype(t) for r, t in zip(res, out_dtypes)))
        outs = {t: o.at[:, cols].set(res_packed[t], mode="drop") for t, o in outs.items()}
        return unhoisted(k + 1), outs

    out_packed, out_layout = _pack(tuple(defaults))
    _, outs = jax.lax.while_loop(lambda c: c[0] * cap < count, body, (I32(0), out_packed))
    return _unpack(outs, out_layout)


def _pack(arrs: tuple[Arr, ...]) -> tuple[dict, list]:
    """(B,) arrays -> ({dtype name: (K, B) stacked}, layout to undo it)."""
    groups: dict[str, list[Arr]] = {}
    layout = []
    for a in arrs:
        t = jnp.result_type(a).name
        layout.append((t, len(groups.setdefault(t, []))))
        groups[t].append(a)
    return {t: jnp.stack(v) for t, v in groups.items()}, layout


def _unpack(packed: dict, layout: list) -> tuple[Arr, ...]:
    return tuple(packed[t][i] for t, i in layout)


# --------------------------------------------------------------------------------------------------------
# Stage kernels (elementwise in the column axis)
# --------------------------------------------------------------------------------------------------------
def _vel(v: Arr, d: Arr) -> tuple[Arr, Arr]:
    return v * jnp.cos(d.astype(F64)).astype(F32), v * jnp.sin(d.astype(F64)).astype(F32)


def _st(x: Arr, z: Arr) -> Arr:
    return jnp.stack([x, z], -1)


def _twice(det: Callable, start: tuple, rollback: Callable) -> tuple:
    """(det(start), det(rollback(det(start)))) with one instance of det (a 2-step scan: compile time); the
    carry is det's next input, so det is traced once (no shape probe)."""
    def body(inp: tuple, _: Arr) -> tuple:
        out = det(*inp)
        return tuple(rollback(out)), out

    _, ys = jax.lax.scan(body, tuple(start), jnp.arange(2))
    return jax.tree_util.tree_map(lambda a: a[0], ys), jax.tree_util.tree_map(lambda a: a[1], ys)


def _pair_fns(params: Params, th1, a1, b1, c1, th2, a2, b2, c2) -> Callable:  # noqa: ANN001
    """The detection of one fish-fish stage, as a function of the poses (orientation inputs closed over)."""
    geom = params.fish

    def det(x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2) -> tuple:  # noqa: ANN001
        o1 = fish_orientation(geom, gt1, a1, b1, c1)
        o2 = fish_orientation(geom, gt2, a2, b2, c2)
        p1, p2, r, anyh = _detect_fish_fish(geom, (x1, z1), (gx1, gz1), o1, (x2, z2), (gx2, gz2), o2)
        # a hit rebuilds both fish's polygons at their corrected pose (CalculateFishPostion)
        return (p1[0], p1[1], where(anyh, p1[0], gx1), where(anyh, p1[1], gz1), where(anyh, th1, gt1),
                p2[0], p2[1], where(anyh, p2[0], gx2), where(anyh, p2[1], gz2), where(anyh, th2, gt2),
                r, anyh)

    return det


def _pair_det(params: Params, x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2,  # noqa: ANN001
              th1, a1, b1, c1, th2, a2, b2, c2) -> tuple[Arr, ...]:
    """One fish-fish detection on C columns: 10 poses in (positions, held-polygon poses), 18 out (the 10
    poses after the corrections and the rebuild, the 7 result fields, whether any part pair hit).

    The stage runs it twice (first detection, then after the half-cycle rollback), as one instance in a
    2-step loop (compile time); see :func:`_pass`.
    """
    det = _pair_fns(params, th1, a1, b1, c1, th2, a2, b2, c2)
    d = det(x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2)
    return tuple(d[:10]) + tuple(d[10]) + (d[11],)


def _pair_rollback(d1: tuple[Arr, ...], v1x: Arr, v1z: Arr, v2x: Arr, v2z: Arr) -> tuple[Arr, ...]:
    """The 10 poses of the second detection: the half-cycle rollback of the first one's (spec 5.4); the
    held polygons stay where they are."""
    u1x, u1z, g1x, g1z, g1t, u2x, u2z, g2x, g2z, g2t = d1[:10]
    return (u1x - F32(0.05) * v1x, u1z - F32(0.05) * v1z, g1x, g1z, g1t,
            u2x - v2x * F32(0.05), u2z - v2z * F32(0.05), g2x, g2z, g2t)


def _pair_response(params: Params, th1, vd1, v1x, v1z, th2, vd2, v2x, v2z,  # noqa: ANN001
                   d1: tuple[Arr, ...], d2: tuple[Arr, ...]) -> tuple[Arr, ...]:
    """The end of a fish-fish stage from its two detections (each :func:`_pair_det`'s 18 outputs): choice of
    the result, response, new poses and held polygons. Elementwise in the columns."""
    clean = params.physics == "clean"
    r1, r2 = H(*d1[10:17]), H(*d2[10:17])
    h2 = r2.hit
    f1x, f1z = where(h2, d2[0], d1[0]), where(h2, d2[1], d1[1])
    f2x, f2z = where(h2, d2[5], d1[5]), where(h2, d2[6], d1[6])
    res = r2.where(h2, r1) if clean else r2
    hd1 = R.head_point(params, _st(d2[2], d2[3]), d2[4])  # PolygonVertices[0] as held
    hd2 = R.head_point(params, _st(d2[7], d2[8]), d2[9])
    va, vb, dwa, dwb = R.response_fish_fish(res.normal(), _st(v1x, v1z), _st(v2x, v2z), hd1, hd2,
                                            _st(f1x, f1z), _st(f2x, f2z), res.action(), th1, th2, clean)
    hit = r1.hit
    nth1 = where(hit, th1 + dwa * F32(0.01), th1)
    nvd1 = where(hit, vd1 + dwa * F32(0.01), vd1)
    nth2 = where(hit, th2 + dwb * F32(0.01), th2)
    nvd2 = where(hit, vd2 + dwb * F32(0.01), vd2)
    n1x, n1z = where(hit, f1x + va[:, 0] * F32(0.01), d1[0]), where(hit, f1z + va[:, 1] * F32(0.01), d1[1])
    n2x, n2z = where(hit, f2x + vb[:, 0] * F32(0.01), d1[5]), where(hit, f2z + vb[:, 1] * F32(0.01), d1[6])
    g = [where(hit, b, a) for a, b in zip(d1[:10], d2[:10])]
    hs1, hc1 = _half_trig(g[4])
    hs2, hc2 = _half_trig(g[9])
    return (n1x, n1z, nth1, nvd1, g[2], g[3], g[4], hs1, hc1,
            n2x, n2z, nth2, nvd2, g[7], g[8], g[9], hs2, hc2, hit)


def _pair_kernel(params: Params, x1, z1, th1, vd1, gx1, gz1, gt1, a1, b1, c1, v1x, v1z,  # noqa: ANN001
                 x2, z2, th2, vd2, sp2, gx2, gz2, gt2, a2, b2, c2) -> tuple[Arr, ...]:
    """One whole fish-fish stage (both detections and the response) on the same columns (benchmarks)."""
    v2x, v2z = _vel(sp2, vd2)
    orient = (th1, a1, b1, c1, th2, a2, b2, c2)
    d1 = _pair_det(params, x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2, *orient)
    d2 = _pair_det(params, *_pair_rollback(d1, v1x, v1z, v2x, v2z), *orient)
    return _pair_response(params, th1, vd1, v1x, v1z, th2, vd2, v2x, v2z, d1, d2)


def _ball_kernel(params: Params, x, z, th, vd, gx, gz, gt, a, b, c, v1x, v1z, bx, bz, bv, bvd  # noqa: ANN001
                 ) -> tuple[Arr, ...]:
    """One fish-ball stage (spec 5.3): detection, rollback, second detection (held polygons), response."""
    clean = params.physics == "clean"
    geom, rb = params.fish, params.ball_radius
    o_cur = fish_orientation(geom, th, a, b, c)
    vbx, vbz = _vel(bv, bvd)

    def det(x, z, gx, gz, gt, bx, bz) -> tuple:  # noqa: ANN001
        o = fish_orientation(geom, gt, a, b, c)
        p, bb, r, _, anyh = _detect_fish_ball(geom, rb, (x, z), (gx, gz), o, o_cur, (bx, bz))
        return (p[0], p[1], where(anyh, p[0], gx), where(anyh, p[1], gz), where(anyh, th, gt),
                bb[0], bb[1], r)

    def rollback(prev: tuple) -> tuple:  # the half-cycle rollback (spec 5.3)
        ux, uz, g1x, g1z, g1t, wx, wz, _ = prev
        return (ux - F32(0.05) * v1x, uz - F32(0.05) * v1z, g1x, g1z, g1t, wx - vbx * F32(0.05), wz - vbz * F32(0.05))

    d1, d2 = _twice(det, (x, z, gx, gz, gt, bx, bz), rollback)
    r1, r2 = d1[7], d2[7]
    h2 = r2.hit
    pfx, pfz = where(h2, d2[0], d1[0]), where(h2, d2[1], d1[1])
    pbx, pbz = where(h2, d2[5], d1[5]), where(h2, d2[6], d1[6])
    res = r2.where(h2, r1) if clean else r2
    head = R.head_point(params, _st(d2[2], d2[3]), d2[4])
    vf2, vb2, dw = R.response_fish_ball(res.normal(), _st(v1x, v1z), _st(vbx, vbz), head, _st(pfx, pfz),
                                        res.action(), th, clean)
    sp, d = R.speed_and_direction(vb2, vb2[:, 1])
    hit = r1.hit
    nth = where(hit, th + dw * F32(0.01), th)
    nx = where(hit, pfx + vf2[:, 0] * F32(0.01), d1[0])
    nz = where(hit, pfz + vf2[:, 1] * F32(0.01), d1[1])
    nvd = where(hit, vd + dw * F32(0.01), vd)
    nbx, nbz = where(hit, pbx, d1[5]), where(hit, pbz, d1[6])
    nbv, nbvd = where(hit, sp, bv), where(hit, d, bvd)
    g = [where(hit, q, p_) for p_, q in zip(d1[2:5], d2[2:5])]
    hs, hc = _half_trig(g[2])
    return nx, nz, nth, nvd, g[0], g[1], g[2], hs, hc, nbx, nbz, nbv, nbvd, hit


def _border_kernel(params: Params, x, z, th, gx, gz, gt, a, b, c) -> tuple[Arr, ...]:  # noqa: ANN001
    o = fish_orientation(params.fish, gt, a, b, c)
    o_cur = fish_orientation(params.fish, th, a, b, c)
    (nx, nz), flag, inside, block_hit, (xb, zb) = _detect_fish_border(params, (x, z), (gx, gz), o, o_cur)
    reb = ~inside & block_hit
    ngx, ngz, ngt = where(reb, xb, gx), where(reb, zb, gz), where(reb, th, gt)
    hs, hc = _half_trig(ngt)
    return nx, nz, ngx, ngz, ngt, hs, hc, flag


# --------------------------------------------------------------------------------------------------------
# The pass
# --------------------------------------------------------------------------------------------------------
def _row(a: Arr, i: Arr) -> Arr:
    return jax.lax.dynamic_index_in_dim(a, i, 0, keepdims=False)


def _set(a: Arr, i: Arr, v: Arr) -> Arr:
    return jax.lax.dynamic_update_index_in_dim(a, v.astype(a.dtype), i, 0)


def _pass(params: Params, st: dict[str, Arr], gating: str, cap: int, sub_gates: bool = True) -> dict[str, Arr]:
    """Fish loop, ball-ball before it and ball-border after it; st holds (N, B) / (M, B) batch-last arrays."""
    geom, rb = params.fish, params.ball_radius
    n, m = st["x"].shape[0], st["bx"].shape[0]
    clean = params.physics == "clean"
    st = _ball_ball(params, st)
    det_k = functools.partial(_pair_det, params)
    ball_k = functools.partial(_ball_kernel, params)
    border_k = functools.partial(_border_kernel, params)

    fd = params.field

    def rows(st: dict, i: Arr, keys: tuple) -> dict:
        return {k: _row(st[k], i) for k in keys}

    def put(st: dict, i: Arr, keys: tuple, vals: tuple) -> dict:
        for k, v in zip(keys, vals):
            st[k] = _set(st[k], i, v)
        return st

    fkeys = ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2", "hs", "hc", "sp")
    okeys = ("x", "z", "th", "vd", "gx", "gz", "gth", "hs", "hc")

    def root_of(a: dict) -> tuple[Arr, Arr]:  # root circle of the held polygons
        return _root_center(geom, a["gx"], a["gz"], a["hs"], a["hc"])

    def per_fish(i: Arr, st: dict) -> dict:
        g = rows(st, i, ("sp", "vd"))
        v1x, v1z = _vel(g["sp"], g["vd"])  # once per fish, before its pairs

        def pair(j: Arr, st: dict) -> dict:
            a, b = rows(st, i, fkeys), rows(st, j, fkeys)
            r1x, r1z = root_of(a)
            r2x, r2z = root_of(b)
            gate = F32(2 * geom.root_radius) >= _length(r1x - r2x, r1z - r2z)
            if sub_gates:
                gate = gate & _sub_gates(geom, a, b)
            v2x, v2z = _vel(b["sp"], b["vd"])
            orient = (a["th"], a["t0"], a["t1"], a["t2"], b["th"], b["t0"], b["t1"], b["t2"])
            start = tuple(a[k] for k in ("x", "z", "gx", "gz", "gth")) + tuple(b[k] for k in ("x", "z", "gx", "gz", "gth"))
            zf, zb = jnp.zeros(gate.shape, F32), jnp.zeros_like(gate)
            zeros = (zf,) * 10 + (zb,) + (zf,) * 6 + (zb,)

            # Both detections share one kernel instance (compile time): step 0 runs on the columns whose root
            # circles meet, step 1 (after the rollback) on those where a part pair hit (about 1 in 3 in a crowd).
            def detect(prev: tuple, k: Arr) -> tuple:
                back = _pair_rollback(prev, v1x, v1z, v2x, v2z)
                ins = tuple(where(k == 0, p0, p1) for p0, p1 in zip(start, back)) + orient
                out = _gated(where(k == 0, gate, prev[17]), ins, zeros, det_k, gating, cap)
                return out, out

            _, ds = jax.lax.scan(detect, zeros, jnp.arange(2))
            d1, d2 = tuple(q[0] for q in ds), tuple(q[1] for q in ds)
            res = _pair_response(params, a["th"], a["vd"], v1x, v1z, b["th"], b["vd"], v2x, v2z, d1, d2)
            dflt = tuple(a[k] for k in okeys) + tuple(b[k] for k in okeys) + (zb,)
            o = tuple(where(d1[17], r, q) for r, q in zip(res, dflt))
            st = put(put(dict(st), i, okeys, o[:9]), j, okeys, o[9:18])
            st["ff"] = _set(_set(st["ff"], i, _row(st["ff"], i) | o[18]), j, _row(st["ff"], j) | o[18])
            return st

        st = jax.lax.fori_loop(i + 1, n, pair, st)

        def ball(k: Arr, st: dict) -> dict:  # fish i against ball k, in ball order (a loop: compile time)
            a = rows(st, i, fkeys)
            bx, bz, bv, bvd = (_row(st[q], k) for q in ("bx", "bz", "bv", "bvd"))
            rx, rz = root_of(a)
            gate = F32(geom.root_radius + rb) >= _length(rx - bx, rz - bz)
            if sub_gates:
                gate = gate & _ball_sub_gates(geom, rb, a, bx, bz)
            ins = tuple(a[q] for q in ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2")) + \
                (v1x, v1z, bx, bz, bv, bvd)
            dflt = tuple(a[q] for q in okeys) + (bx, bz, bv, bvd, jnp.zeros_like(gate))
            o = _gated(gate, ins, dflt, ball_k, gating, cap)
            st = put(dict(st), i, okeys, o[:9])
            st = put(st, k, ("bx", "bz", "bv", "bvd"), o[9:13])
            st["fb"] = _set(st["fb"], i, _row(st["fb"], i) | o[13])
            st["bf"] = _set(st["bf"], k, _row(st["bf"], k) | o[13])
            return st

        st = jax.lax.fori_loop(0, m, ball, st)
        a = rows(st, i, fkeys)
        rx, rz = root_of(a)
        inside = ((rx > F32(fd.left + fd.goal_depth + geom.root_radius))
                  & (rx < F32(fd.right - fd.goal_depth - geom.root_radius))
                  & (rz > F32(fd.top + geom.root_radius)) & (rz < F32(fd.bottom - geom.root_radius)))
        bkeys = ("x", "z", "gx", "gz", "gth", "hs", "hc")
        o = _gated(~inside, tuple(a[q] for q in ("x", "z", "th", "gx", "gz", "gth", "t0", "t1", "t2")),
                   tuple(a[q] for q in bkeys) + (jnp.zeros_like(inside),), border_k, gating, cap)
        st = put(dict(st), i, bkeys, o[:7])
        st["fp"] = _set(st["fp"], i, _row(st["fp"], i) | o[7])
        return st

    st = jax.lax.fori_loop(0, n, per_fish, st)

    def ball_border(k: Arr, st: dict) -> dict:  # spec 5.6: detection, response (restitution 0.001), detection
        bx, bz, bv, bvd = (_row(st[q], k) for q in ("bx", "bz", "bv", "bvd"))
        first, second = _twice(functools.partial(_detect_ball_border, params), (bx, bz), lambda d: d[:2])
        x, z, hit, nx, nz = first
        v2 = R.response_ball_static(_st(nx, nz), R.velocity_vector(bv, bvd), 0.001)
        sp, d = R.speed_and_direction(v2, v2[:, 1] if clean else F32(0))
        vals = (where(hit, second[0], x), where(hit, second[1], z), where(hit, sp, bv),
                where(hit, d, bvd))
        return put(dict(st), k, ("bx", "bz", "bv", "bvd"), vals)

    st = jax.lax.fori_loop(0, m, ball_border, dict(st))
    return st


def _ball_ball(params: Params, st: dict[str, Arr]) -> dict[str, Arr]:
    """Ball-ball for k < m (collisions._ball_ball, batch-last); the original's direction quirk kept."""
    clean = params.physics == "clean"
    rb = params.ball_radius
    m = st["bx"].shape[0]
    if m < 2:
        return st
    st = dict(st)
    for k in range(m):
        vk = R.velocity_vector(st["bv"][k], st["bvd"][k])
        for q in range(k + 1, m):
            vm = R.velocity_vector(st["bv"][q], st["bvd"][q])

            def sep(ax_: Arr, az_: Arr, bx: Arr, bz: Arr) -> tuple[Arr, ...]:
                dx, dz = ax_ - bx, az_ - bz
                dist = _length(dx, dz)
                nx, nz = _normalize(dx, dz)
                hit = dist <= (rb + rb)
                s = (F32(rb + rb) - dist) / F32(2)
                return (where(hit, ax_ + nx * s, ax_), where(hit, az_ + nz * s, az_),
                        where(hit, bx - nx * s, bx), where(hit, bz - nz * s, bz), hit, nx, nz)
            ax_, az_, bx, bz, hit, nx, nz = sep(st["bx"][k], st["bz"][k], st["bx"][q], st["bz"][q])
            va, vb = R.response_ball_ball(_st(nx, nz), vk, vm)
            spa, da = R.speed_and_direction(va, va[:, 1])
            spb, db = R.speed_and_direction(vb, vb[:, 1])
            bv = st["bv"].at[k].set(where(hit, spa, st["bv"][k])).at[q].set(where(hit, spb, st["bv"][q]))
            bvd = st["bvd"].at[k].set(where(hit, da, st["bvd"][k]))
            if clean:
                bvd = bvd.at[q].set(where(hit, db, bvd[q]))
            else:
                bvd = bvd.at[k].set(where(hit, db, bvd[k]))
            a2x, a2z, b2x, b2z, _, _, _ = sep(ax_, az_, bx, bz)
            st["bx"] = st["bx"].at[k].set(where(hit, a2x, ax_)).at[q].set(where(hit, b2x, bx))
            st["bz"] = st["bz"].at[k].set(where(hit, a2z, az_)).at[q].set(where(hit, b2z, bz))
            st["bv"], st["bvd"] = bv, bvd
    return st


def default_capacity(batch: int) -> int:
    """Compaction buffer size: 32 columns, whatever the batch.

    Measured on recorded striker-play states with the small-while-loop kernels of ``_xla_setup``: 32 beats 16,
    64 and 128 at B = 512, 1024 and 2048 (a stage has ~0.1 B live columns; a bigger chunk mostly computes
    padding, a smaller one pays the per-chunk overhead more often). batch: columns of the pass (unused)."""
    del batch
    return 32


def resolve_batch_fast(params: Params, fish: FishState, balls: BallState, order: jax.Array,
                       obstacles: R.Obstacles | None = None, ball_radii: tuple[int, ...] | None = None,
                       gating: str = "compact", capacity: int | None = None, sub_gates: bool = True
                       ) -> tuple[FishState, BallState, Contacts]:
    """``jax.vmap(collisions.resolve, in_axes=(None, 0, 0, 0, None))``, bit for bit, but batch-last and gated.

    Args:
      params: constants (static geometry; ``params.physics`` "urwpg" or "clean").
      fish: FishState with leading batch axis: pos (B, N, 2), theta/v/vdir (B, N), tail (B, N, 3), ...
      balls: BallState: pos (B, M, 2), v/vdir (B, M).
      order: (B, N) int32 fish indices in ``TeamsRef`` order per match.
      obstacles: static obstacles or None; non-empty obstacles fall back to the vmapped reference.
      ball_radii: (M,) static ``RadiusMm`` per ball (None: ``params.ball_radius``); unequal radii fall back
        to the vmapped reference.
      gating: "compact" (default), "cond" or "select" (see the module docstring); results are identical.
      capacity: columns per compaction chunk (default :func:`default_capacity`).
      sub_gates: gate fish-fish and fish-ball stages on the body/tail circles too, not only the root circle
        (results are identical; False only to measure what it saves, benchmarks/bench_collisions.py).
    Returns: (fish, balls, :class:`~urwpg_jax.state.Contacts`) with the same batch axis.
    """
    if gating not in GATINGS:
        raise ValueError(f"gating={gating!r} is not one of {GATINGS}")
    if fish.pos.ndim != 3 or fish.pos.shape[-1] != 2:
        raise ValueError(f"fish.pos has shape {fish.pos.shape}; it must be (B, N, 2): a leading batch axis")
    bsz, n = fish.pos.shape[:2]
    if order.shape != (bsz, n):
        raise ValueError(f"order has shape {order.shape}; it must be (B, N) = {(bsz, n)} (TeamsRef order per match)")
    radii = R.ball_radii_of(params, balls.pos.shape[1], ball_radii)
    if (obstacles is not None and (obstacles.rect.shape[0] or obstacles.round_center.shape[0])) or \
            len(set(radii)) > 1:
        return R.resolve_batch(params, fish, balls, order, obstacles, radii)
    if radii and radii[0] != params.ball_radius:  # one radius for every ball: the kernels read params
        params = params.replace(ball_radius=radii[0])
    cap = default_capacity(bsz) if capacity is None else int(capacity)
    if cap < 1:
        raise ValueError(f"capacity={capacity} must be >= 1 (columns per compaction chunk)")
    order = jnp.asarray(order, I32)
    inv = jnp.argsort(order, axis=1).astype(I32)

    def canon(a: Arr) -> Arr:  # (B, N, ...) -> TeamsRef order, batch last: (N, ..., B)
        a = jnp.take_along_axis(a, order.reshape(order.shape + (1,) * (a.ndim - 2)), axis=1)
        return jnp.moveaxis(a, 0, -1)

    def back(a: Arr) -> Arr:  # (N, B) -> (B, N) in fish-index order
        a = jnp.moveaxis(a, -1, 0)
        return jnp.take_along_axis(a, inv, axis=1)

    pos = canon(fish.pos.astype(F32))
    tail = canon(fish.tail.astype(F32))
    th = canon(fish.theta.astype(F32))
    hs, hc = _half_trig(th)
    bpos = jnp.moveaxis(balls.pos.astype(F32), 0, -1)  # (M, 2, B)
    m = bpos.shape[0]
    zn, zm = jnp.zeros((n, bsz), bool), jnp.zeros((m, bsz), bool)
    st = dict(x=pos[:, 0], z=pos[:, 1], th=th, gx=pos[:, 0], gz=pos[:, 1], gth=th, vd=canon(fish.vdir.astype(F32)), sp=canon(fish.v.astype(F32)),
              t0=tail[:, 0], t1=tail[:, 1], t2=tail[:, 2], hs=hs, hc=hc,
              bx=bpos[:, 0], bz=bpos[:, 1], bv=jnp.moveaxis(balls.v.astype(F32), 0, -1),
              bvd=jnp.moveaxis(balls.vdir.astype(F32), 0, -1), fb=zn, ff=zn, fp=zn, bf=zm)
    st = _pass(params, st, gating, cap, sub_gates)
    fish = fish.replace(pos=jnp.stack([back(st["x"]), back(st["z"])], -1), theta=back(st["th"]),
                        vdir=back(st["vd"]))
    balls = balls.replace(pos=jnp.moveaxis(jnp.stack([st["bx"], st["bz"]], 1), -1, 0),
                          v=jnp.moveaxis(st["bv"], -1, 0), vdir=jnp.moveaxis(st["bvd"], -1, 0))
    contacts = Contacts(fish_ball=back(st["fb"]), fish_fish=back(st["ff"]), fish_pool=back(st["fp"]),
                        fish_obstacle=jnp.zeros((bsz, n), bool), ball_fish=jnp.moveaxis(st["bf"], -1, 0),
                        ball_obstacle=jnp.zeros((bsz, m), bool),
                        polygon_pos=jnp.stack([back(st["gx"]), back(st["gz"])], -1),
                        polygon_theta=back(st["gth"]), polygon_tail=fish.tail.astype(F32),
                        aborted=jnp.zeros((bsz,), bool))
    return fish, balls, contacts
