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
* A stage whose gate is shut in every column of the batch skips its compaction (a ``lax.cond``), and so does a
  group of stages where each stage moves only its own objects and only where its gate opens (a fish's
  rectangles, a fish's balls, ball-ball, ball-border, the ball-obstacle loops): the group's gates, computed at
  once on the state at its start, are the gates each stage would see (:func:`_skip_unless`). In a mission
  with many objects most stages are empty in most cycles (the ball races' pass: 40 % less CPU).
* XLA's CPU backend has no multi-output fusion, so every array a loop body returns would recompute all it
  depends on; :func:`_barrier` (an identity ``lax.cond``) materialises shared intermediates once. This was
  the dominant cost (the SAT step ran ~8x its work; fixing it made the pair kernel ~10x faster).
* A fish-fish stage's first detection runs block by block (body/tail part group of one fish against that of
  the other: 9, 15, 15 and 25 of the 64 part pairs), each block compacted on its own circle gate, the
  ordered corrections carried from block to block in the original's pair order (``pair_blocks``): in
  striker play a gated pair has one block open two times in three, 22 part pairs on average.
* The rollback and second detection reuse the fish's orientation terms (all the trigonometry of
  ``CalculateFishPostion``, :func:`shapes.fish_orientation`); polygons are rebuilt from the new position with
  :func:`shapes.fish_points`, exactly as the original rebuilds them.

Every mission's objects run here, each stage gated and compacted like the others: any number of balls of
their own radii (a traced gather in the ball loops, so one kernel serves every ball), rectangular obstacles
(ball-rectangle before ball-ball and after ball-border, fish-rectangle first in each fish's turn) and round
obstacles (ball-round with the rectangles; fish-round after the fish's rectangles, with the original's
throwing routine in "urwpg" physics: a throw sets ``Contacts.aborted`` for its match and shuts every later
stage there, as :func:`collisions.resolve` freezes the pass). ``Contacts.ball_obstacle`` is carried as the
reference carries it (the last ball-obstacle detection decides; a fish hit clears it). No configuration falls
back to the reference; a custom ``Mission.collide`` is the engine's business (it vmaps that instead).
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


def _scoped(fn: Callable) -> Callable:
    """Run fn under a named scope of its own name (profiles attribute XLA's kernels to it; no other effect)."""
    @functools.wraps(fn)
    def inner(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        with jax.named_scope(fn.__name__.lstrip("_")):
            return fn(*args, **kwargs)
    return inner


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


def _f32(r: int | Arr) -> Arr:
    """float32 of a radius [mm] given as a Python int or a traced int32 (the same value either way)."""
    return F32(r) if isinstance(r, (int, np.integer)) else jnp.asarray(r).astype(F32)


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


@_scoped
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


@_scoped
def _poly_circle(xs: list[Arr], zs: list[Arr], n: int | Arr, cx: Arr, cz: Arr, radius: int | Arr,
                 static: bool) -> H:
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
    rf = _f32(radius)  # radius: a Python int or a traced int32 (a ball's RadiusMm)
    xv = jnp.stack([jnp.broadcast_to(v, shape) for v in xs])  # (nv, C)
    zv = jnp.stack([jnp.broadcast_to(v, shape) for v in zs])

    def nxt(i: Arr) -> Arr:  # (i + 1) % n for 0 <= i < n
        return where(i + 1 < n, i + 1, 0)

    def edge(i: Arr, c: tuple) -> tuple:
        best, nx, nz, qx, qz, inter, done, ex, ez = c
        j = nxt(i)
        k = nxt(j)
        jx, jz = _row(xv, j), _row(zv, j)
        # ex, ez: this edge's unit direction, carried from the edge before. The original normalises
        # -(edge (i + 1) % n) here; negation is exact in float32 and commutes with _normalize bit for bit
        # (the same squares, sqrt and reciprocal; (-x) * k == -(x * k); a zero edge stays (-0, -0)), so
        # t = -(next edge's unit direction), and that direction is the next edge's e.
        fx, fz = _normalize(_row(xv, k) - jx, _row(zv, k) - jz)
        tx, tz = -fx, -fz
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
        return best, nx, nz, qx, qz, inter, done, fx, fz

    z = jnp.zeros(shape, F32)
    zb = jnp.zeros(shape, bool)
    e0 = _normalize(_row(xv, 1) - _row(xv, 0), _row(zv, 1) - _row(zv, 0))  # edge 0 (n >= 3: no wrap)
    # A traced n runs edges 0 .. n - 1 only: edges i >= n of a padded part are not live (they change nothing;
    # 9 of a fish-ball detection's 40 edge trips). (Also stopping once every column is done was slower in the
    # pass: measured, benchmarks/README.md round 7.)
    init = (jnp.full(shape, INF, F32), z, z, z, z, zb, zb) + e0
    best, nx, nz, qx, qz, inter = jax.lax.fori_loop(0, n, edge, init)[:6]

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


@_scoped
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


@_scoped
def _sub_gates(geom, a: dict, b: dict) -> Arr:  # noqa: ANN001
    """Whether any body/tail circle pair of two fish's held polygons meets (the gates of
    ``DetectCollisionBetweenTwoFishes`` below the root circle): where none does, the stage changes nothing,
    so its columns need no narrow phase (about a third of the root-gated pairs in striker play). The
    centres are the pass's cache of the held polygons' (:func:`_held_centres`, the ops of the detection
    itself), so the booleans are the ones it would compute. a, b: per-fish rows of the pass state."""
    br, tr = geom.body_radius, geom.tail_radius

    def near(r: float, u: str, v: str) -> Arr:
        return F32(r) >= _length(a[u + "x"] - b[v + "x"], a[u + "z"] - b[v + "z"])

    return near(br + br, "bc", "bc") | near(br + tr, "bc", "tc") | near(tr + br, "tc", "bc") | \
        near(tr + tr, "tc", "tc")


@_scoped
def _ball_sub_gates(geom, rb: int | Arr, a: dict, bx: Arr, bz: Arr) -> Arr:  # noqa: ANN001
    """Whether the ball meets the body or tail circle of a fish's held polygons (the gates of
    ``DetectCollisionBetweenFishAndBall`` below the root circle; where neither does, the stage changes
    nothing). Cached centres, as in :func:`_sub_gates`."""
    return (_f32(geom.body_radius + rb) >= _length(a["bcx"] - bx, a["bcz"] - bz)) | \
        (_f32(geom.tail_radius + rb) >= _length(a["tcx"] - bx, a["tcz"] - bz))


@_scoped
def _held_centres(geom, gx: Arr, gz: Arr, gt: Arr, t0: Arr, t1: Arr, t2: Arr) -> tuple[Arr, Arr, Arr, Arr]:  # noqa: ANN001
    """Body and tail circle centres (bcx, bcz, tcx, tcz) of the polygons a fish holds (pose gx, gz, gt; tail
    angles t0..t2), with the ops of :func:`shapes.fish_points` (what the detectors compute)."""
    s = fish_points(gx, gz, fish_orientation(geom, gt, t0, t1, t2))
    return s["body"][0], s["body"][1], s["tail"][0], s["tail"][1]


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
# Measurement only (benchmarks/bench_collisions.py --stages, urwpg bench --breakdown): stage kinds ("pair",
# "pair2", "ball", "border", "rect", "round", "ball_obst", "ball_ball", "ball_border") whose gates are forced
# shut, so their cost can be told apart. Read at trace time; empty in every real use.
PROFILE_SKIP: frozenset[str] = frozenset()
_TAIL_PART = np.arange(8) >= 3  # parts 3..7 are the tail group of the block gates


def _gate_ab(gates: list[Arr]) -> Arr:
    """(8, 8, C) block gate of part pair (a, b) from the 4 block gates (body-body, body-tail, tail-body,
    tail-tail), by broadcasting (XLA's CPU gather is slow for such static permutations)."""
    ta = jnp.asarray(_TAIL_PART)[:, None, None]
    tb = jnp.asarray(_TAIL_PART)[None, :, None]
    g = [q[None, None] for q in gates]
    return jnp.where(ta, jnp.where(tb, g[3], g[2]), jnp.where(tb, g[1], g[0]))




# --------------------------------------------------------------------------------------------------------
# Detectors (CollisionDetection.Detect*), batch-last over C columns
# --------------------------------------------------------------------------------------------------------
@_scoped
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
    gate = _gate_ab(gates)  # (8, 8, C) each part pair's block gate
    all8 = tuple(range(8))
    a = _stack_parts(q1, all8, (8, 1))
    b = _stack_parts(q2, all8, (1, 8))
    ma = [jnp.asarray(_EDGE_MASKS[:, e].reshape(8, 1, 1)) for e in range(5)]
    mb = [jnp.asarray(_EDGE_MASKS[:, e].reshape(1, 8, 1)) for e in range(5)]
    r = _sat(a, b, ma, mb, _centers(q1, all8, (8, 1)), _centers(q2, all8, (1, 8)), static=False)
    # The 64 results (rows a * 8 + b), summed in the original's pair order in a loop of one body (compile time).
    rb_ = H(*(jnp.broadcast_to(a, r.hit.shape).reshape((64,) + r.hit.shape[2:]) for a in r))
    return _ordered_sum(p1, p2, rb_, gate.reshape((64,) + gate.shape[2:]), gate_root.shape)


@_scoped
def _ordered_sum(p1: tuple[Arr, Arr], p2: tuple[Arr, Arr], rb_: H, gate: Arr, shape: tuple[int, ...]
                 ) -> tuple[tuple[Arr, Arr], tuple[Arr, Arr], H, Arr]:
    """The corrections (f1 += MTV/2, f2 -= MTV/2) and the longest MTV over the 64 part-pair results
    (rb_, gate: (64, C), row a * 8 + b for part a of f1 and part b of f2) in the original's pair order, in a
    loop of one body (compile time)."""
    lens = _len64(rb_.mx, rb_.mz)
    hx, hz = rb_.mx * F32(0.5), rb_.mz * F32(0.5)
    rows = jnp.asarray(_FP[:, 0] * 8 + _FP[:, 1], I32)

    def body(k: Arr, c: tuple) -> tuple:  # corrections and the longest MTV depend on the order
        x1, z1, x2, z2, best, maxdis, anyh = c
        q = rows[k]
        rk, gk, lk, hxk, hzk = (jax.tree_util.tree_map(lambda a: _row(a, q), t) for t in (rb_, gate, lens, hx, hz))
        h = gk & rk.hit
        x1, z1 = where(h, x1 + hxk, x1), where(h, z1 + hzk, z1)
        x2, z2 = where(h, x2 - hxk, x2), where(h, z2 - hzk, z2)
        best, maxdis = _keep_longest(best, maxdis, rk, h, lk)
        return x1, z1, x2, z2, best, maxdis, anyh | h

    init = (p1[0], p1[1], p2[0], p2[1], H.none(shape), jnp.zeros(shape, F32), jnp.zeros(shape, bool))
    x1, z1, x2, z2, best, _, anyh = jax.lax.fori_loop(0, 64, body, init)
    return (x1, z1), (x2, z2), best, anyh


# The part-pair blocks of DetectCollisionBetweenTwoFishes (gate 0 body-body, 1 body-tail, 2 tail-body, 3
# tail-tail; R.FISH_PAIRS lists the 64 pairs block by block): the parts of fish 1 and fish 2 each tests, and
# its pairs in the original's order as rows a_local * len(parts of fish 2) + b_local of its SAT result.
_GROUPS = ((BODY, LEFT_PECTORAL, RIGHT_PECTORAL), (TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL))
_BLOCKS = tuple((_GROUPS[k // 2], _GROUPS[k % 2]) for k in range(4))
_BLOCK_ROWS = tuple(
    np.array([pa.index(a) * len(pb) + pb.index(b) for a, b, g in _FP if g == k], np.int32)
    for k, (pa, pb) in enumerate(_BLOCKS))
assert [int(g) for g in _FP[:, 2]] == sorted(int(g) for g in _FP[:, 2])  # block by block, in block order


@_scoped
def _block_gates(geom, a: dict, b: dict) -> list[Arr]:  # noqa: ANN001
    """The 4 block gates of two fish's held polygons (body-body, body-tail, tail-body, tail-tail circles),
    without the root gate: :func:`_sub_gates` one by one (the detection's own booleans, cached centres)."""
    br, tr = geom.body_radius, geom.tail_radius

    def near(r: float, u: str, v: str) -> Arr:
        return F32(r) >= _length(a[u + "x"] - b[v + "x"], a[u + "z"] - b[v + "z"])

    return [near(br + br, "bc", "bc"), near(br + tr, "bc", "tc"), near(tr + br, "tc", "bc"),
            near(tr + tr, "tc", "tc")]


@_scoped
def _block_det(params: Params, k: int, gx1, gz1, gt1, a1, b1, c1, gx2, gz2, gt2, a2, b2, c2,  # noqa: ANN001
               x1, z1, x2, z2, hit, nx, nz, mx, mz, px, pz, maxdis, anyh) -> tuple[Arr, ...]:
    """One part-pair block k of ``DetectCollisionBetweenTwoFishes`` on columns whose block-k gate is open: the
    block's SATs on the held polygons (built at gx, gz, gt with tail angles a, b, c) and its pairs' share of
    the ordered corrections and longest MTV, continuing the carry (x1, z1, x2, z2, result, maxdis, any hit)
    from the blocks before it. Blocks whose gate is shut add nothing (their pairs are gated off), so running
    the open ones in block order gives the 64-pair sums exactly. Returns the carry after the block."""
    geom = params.fish
    pa, pb = _BLOCKS[k]
    o1 = fish_orientation(geom, gt1, a1, b1, c1)
    o2 = fish_orientation(geom, gt2, a2, b2, c2)
    q1 = [_parts(fish_points(gx1, gz1, o1))[i] for i in pa]
    q2 = [_parts(fish_points(gx2, gz2, o2))[i] for i in pb]
    q1, q2 = _barrier((q1, q2))
    na, nb = len(pa), len(pb)
    ia, ib = tuple(range(na)), tuple(range(nb))
    a = _stack_parts(q1, ia, (na, 1))
    b = _stack_parts(q2, ib, (1, nb))
    ma = [jnp.asarray(_EDGE_MASKS[list(pa), e].reshape(na, 1, 1)) for e in range(5)]
    mb = [jnp.asarray(_EDGE_MASKS[list(pb), e].reshape(1, nb, 1)) for e in range(5)]

    def centers(q: list[Poly], parts: tuple[int, ...], shape: tuple[int, ...]) -> tuple[Arr, Arr]:
        cx = jnp.stack([_center(q[i][0], PART_SIZES[p]) for i, p in enumerate(parts)])
        cz = jnp.stack([_center(q[i][1], PART_SIZES[p]) for i, p in enumerate(parts)])
        return cx.reshape(shape + cx.shape[1:]), cz.reshape(shape + cz.shape[1:])

    r = _sat(a, b, ma, mb, centers(q1, pa, (na, 1)), centers(q2, pb, (1, nb)), static=False)
    rb_ = H(*(jnp.broadcast_to(v, r.hit.shape).reshape((na * nb,) + r.hit.shape[2:]) for v in r))
    init = (x1, z1, x2, z2, H(hit, nx, nz, mx, mz, px, pz), maxdis, anyh)
    (x1, z1), (x2, z2), best, maxdis, anyh = _ordered_rows(rb_, _BLOCK_ROWS[k], init)
    return (x1, z1, x2, z2) + tuple(best) + (maxdis, anyh)


@_scoped
def _ordered_rows(rb_: H, rows: np.ndarray, init: tuple) -> tuple:
    """:func:`_ordered_sum` over the given result rows (all gated in), from the carry init = (x1, z1, x2, z2,
    best, maxdis, any hit). Returns ((x1, z1), (x2, z2), best, maxdis, any hit)."""
    lens = _len64(rb_.mx, rb_.mz)
    hx, hz = rb_.mx * F32(0.5), rb_.mz * F32(0.5)
    order = jnp.asarray(rows, I32)

    def body(k: Arr, c: tuple) -> tuple:
        x1, z1, x2, z2, best, maxdis, anyh = c
        q = order[k]
        rk, lk, hxk, hzk = (jax.tree_util.tree_map(lambda a: _row(a, q), t) for t in (rb_, lens, hx, hz))
        h = rk.hit
        x1, z1 = where(h, x1 + hxk, x1), where(h, z1 + hzk, z1)
        x2, z2 = where(h, x2 - hxk, x2), where(h, z2 - hzk, z2)
        best, maxdis = _keep_longest(best, maxdis, rk, h, lk)
        return x1, z1, x2, z2, best, maxdis, anyh | h

    x1, z1, x2, z2, best, maxdis, anyh = jax.lax.fori_loop(0, len(rows), body, init)
    return (x1, z1), (x2, z2), best, maxdis, anyh


_BALL_SEQ = np.array(R.BALL_BODY_PARTS + R.BALL_TAIL_PARTS, np.int32)  # the order parts are tested
_SIZES = np.array(PART_SIZES, np.int32)


def _poly_stack(p: dict) -> tuple[Arr, Arr]:
    """(8, 5, C) x and z of the padded part polygons."""
    parts = _parts(p)
    return (jnp.stack([jnp.stack(q[0]) for q in parts]), jnp.stack([jnp.stack(q[1]) for q in parts]))


@_scoped
def _detect_fish_ball(geom, rb: int | Arr, p: tuple[Arr, Arr], gp: tuple[Arr, Arr], o: dict, o_cur: dict,  # noqa: ANN001
                      b: tuple[Arr, Arr]) -> tuple[tuple[Arr, Arr], tuple[Arr, Arr], H, Arr, Arr]:
    """``DetectCollisionBetweenFishAndBall``: gates and body parts on the held polygons (built at gp with
    orientation o), then the tail parts on polygons rebuilt at the current pose (orientation o_cur) if a body
    part hit; one polygon-circle instance in a loop over the 8 parts.

    Returns (fish pos, ball pos, result, any hit after the body group, any hit at all).
    """
    s = fish_points(gp[0], gp[1], o)
    bx, bz = b

    def near(r: int | Arr, c: str) -> Arr:
        return _f32(r) >= _length(s[c][0] - bx, s[c][1] - bz)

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


@_scoped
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


@_scoped
def _detect_ball_border(params: Params, rb: int | Arr, bx: Arr, bz: Arr) -> tuple[Arr, Arr, Arr, Arr, Arr]:
    """``DetectCollisionBetweenBallAndBorder`` of a ball of radius rb: (x, z, hit, nx, nz) as
    collisions.detect_ball_border."""
    fd = params.field
    kx, kz, q = _block(params, bx, bz)
    r = _poly_circle(kx, kz, 4, bx, bz, rb, static=True)
    x, z = where(r.hit, bx - r.mx, bx), where(r.hit, bz - r.mz, bz)
    hit, nx, nz = r.hit, r.nx, r.nz
    top_half, left_half = q % 2 == 0, q < 2
    zt, zb = _f32(fd.top + 10 + rb), _f32(fd.bottom - 10 - rb)
    xl, xr = _f32(fd.left + 10 + rb), _f32(fd.right - 10 - rb)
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
           cap: int, skip_empty: bool = True) -> tuple[Arr, ...]:
    """outs[c] = kernel(ins[c]) where gate[c], else defaults[c]; all arrays (B,) (kernel is elementwise in c).

    "compact": the live columns are gathered into buffers of ``cap`` columns (as many chunks as needed, none
    when no column is live), the kernel runs on the buffer and the results are scattered back; where no column
    is live in the whole batch, the compaction is skipped (a ``lax.cond``) unless ``skip_empty`` is False (a
    stage live in almost every batch, where the test costs and never skips: the fish-fish stages).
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

    def compacted(_: None) -> tuple:
        idx, count = _compact_index(gate, nchunk_max * cap)
        # The stage loop and the chunk loop are never compiled into one kernel, at any B (geometry.unhoisted).
        count = unhoisted(count)

        # Inputs and outputs travel packed by dtype: one gather and one scatter per dtype instead of one per
        # array (each is a kernel of its own; compile time).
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
        return tuple(o.astype(jnp.result_type(d)) for o, d in zip(_unpack(outs, out_layout), defaults))

    if not skip_empty:
        return compacted(None)
    # No live column in the whole batch (most stages of a mission with many objects, most cycles): the
    # defaults, without the compaction's scan, scatter and packing (tens of small ops each). Measured on a
    # quiet machine: the ball races' pass takes 40 % less CPU with it (benchmarks/README.md, rounds 5-6).
    return jax.lax.cond(jnp.any(gate), compacted, lambda _: tuple(defaults), None)


def _compact_index(live: Arr, size: int) -> tuple[Arr, Arr]:
    """``jnp.nonzero(live, size=size, fill_value=len(live))`` and the number of live entries, for a 1-D bool.

    The running count is an associative scan: XLA's CPU backend lowers ``cumsum`` (which ``nonzero`` uses) to a
    reduce-window that costs O(n^2) (27 us at n = 512, the per-stage compaction of the pass)."""
    n = live.shape[0]
    # materialised first: fused into the scan's slices, the mask's whole expression would be recomputed
    # at every level of the scan
    ones = _barrier(live.astype(I32))
    pos = jax.lax.associative_scan(jnp.add, ones)  # inclusive running count
    tgt = where(live, pos - 1, size)
    idx = jnp.full((size,), n, I32).at[tgt].set(jnp.arange(n, dtype=I32), mode="drop")
    return idx, pos[-1]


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


def _skip_unless(gates: Arr, run: Callable[[dict], dict], st: dict, idle: Callable[[dict], dict] | None = None
                 ) -> dict:
    """``run(st)``, or ``idle(st)`` (default: st as it is) when no entry of ``gates`` is set.

    For a group of stages (a fish's rectangles, its balls; ball-ball; ball-border; the ball-obstacle loops)
    where a stage changes only its own objects, and only in the columns its gate opens: where no gate of the
    group is open on the state at the group's start, no stage moves anything, so every later gate sees the
    same state and stays shut; ``gates`` are those gates, computed with the stages' own operations (the same
    booleans). ``idle`` is what the group leaves where none opens (its flags' defaults)."""
    return jax.lax.cond(jnp.any(gates), run, idle or (lambda s: s), st)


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


def _pair_fns(params: Params, th1, a1, b1, c1, th2, a2, b2, c2, held: tuple[dict, dict] | None = None  # noqa: ANN001
              ) -> Callable:
    """The detection of one fish-fish stage, as a function of the poses (orientation inputs closed over).
    held: the two fish's ``fish_orientation`` at the held headings gt1, gt2 when the caller has them."""
    geom = params.fish

    def det(x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2) -> tuple:  # noqa: ANN001
        o1, o2 = held if held is not None else (fish_orientation(geom, gt1, a1, b1, c1),
                                                fish_orientation(geom, gt2, a2, b2, c2))
        p1, p2, r, anyh = _detect_fish_fish(geom, (x1, z1), (gx1, gz1), o1, (x2, z2), (gx2, gz2), o2)
        # a hit rebuilds both fish's polygons at their corrected pose (CalculateFishPostion)
        return (p1[0], p1[1], where(anyh, p1[0], gx1), where(anyh, p1[1], gz1), where(anyh, th1, gt1),
                p2[0], p2[1], where(anyh, p2[0], gx2), where(anyh, p2[1], gz2), where(anyh, th2, gt2),
                r, anyh)

    return det


@_scoped
def _pair_det(params: Params, x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2,  # noqa: ANN001
              th1, a1, b1, c1, th2, a2, b2, c2, held: tuple[dict, dict] | None = None) -> tuple[Arr, ...]:
    """One fish-fish detection on C columns: 10 poses in (positions, held-polygon poses), 18 out (the 10
    poses after the corrections and the rebuild, the 7 result fields, whether any part pair hit).

    The stage runs it twice (first detection, then after the half-cycle rollback), as one instance in a
    2-step loop (compile time); see :func:`_pass`. held: as in :func:`_pair_fns`.
    """
    det = _pair_fns(params, th1, a1, b1, c1, th2, a2, b2, c2, held)
    d = det(x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2)
    return tuple(d[:10]) + tuple(d[10]) + (d[11],)


def _pair_rollback(d1: tuple[Arr, ...], v1x: Arr, v1z: Arr, v2x: Arr, v2z: Arr) -> tuple[Arr, ...]:
    """The 10 poses of the second detection: the half-cycle rollback of the first one's (spec 5.4); the
    held polygons stay where they are."""
    u1x, u1z, g1x, g1z, g1t, u2x, u2z, g2x, g2z, g2t = d1[:10]
    return (u1x - F32(0.05) * v1x, u1z - F32(0.05) * v1z, g1x, g1z, g1t,
            u2x - v2x * F32(0.05), u2z - v2z * F32(0.05), g2x, g2z, g2t)


@_scoped
def _pair_response(params: Params, th1, vd1, v1x, v1z, th2, vd2, v2x, v2z,  # noqa: ANN001
                   d1: tuple[Arr, ...], d2: tuple[Arr, ...], held: tuple[dict, dict] | None = None
                   ) -> tuple[Arr, ...]:
    """The end of a fish-fish stage from its two detections (each :func:`_pair_det`'s 18 outputs): choice of
    the result, response, new poses and held polygons. Elementwise in the columns. held: the two fish's
    ``fish_orientation`` at the new held headings when the caller has them (their hs, hc are used)."""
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
    if held is None:
        hs1, hc1 = _half_trig(g[4])
        hs2, hc2 = _half_trig(g[9])
    else:  # _half_trig is fish_orientation's hs, hc, bit for bit (the same ops)
        (hs1, hc1), (hs2, hc2) = ((o["hs"], o["hc"]) for o in held)
    return (n1x, n1z, nth1, nvd1, g[2], g[3], g[4], hs1, hc1,
            n2x, n2z, nth2, nvd2, g[7], g[8], g[9], hs2, hc2, hit)


@_scoped
def _pair_second(params: Params, *args: Arr) -> tuple[Arr, ...]:
    """The rest of a fish-fish stage on the columns where the first detection hit: the half-cycle rollback,
    the second detection, the response, and the held polygons' circle centres of both fish.

    args: the first detection's 18 outputs (:func:`_pair_det`), then th1, vd1, th2, vd2, sp2, v1x, v1z and
    the tail angles a1, b1, c1, a2, b2, c2. Returns :func:`_pair_response`'s 19 values and (bcx, bcz, tcx,
    tcz) of fish 1, then of fish 2.
    """
    d1, (th1, vd1, th2, vd2, sp2, v1x, v1z, a1, b1, c1, a2, b2, c2) = args[:18], args[18:]
    v2x, v2z = _vel(sp2, vd2)
    orient = (th1, a1, b1, c1, th2, a2, b2, c2)
    geom = params.fish
    # This runs only where the first detection hit (its gate is d1's any-hit; other columns' results are
    # dropped), and a hit rebuilt both fish's polygons at their current headings: the held headings of the
    # second detection and of the stage's end (d1's, d2's) are th1 and th2 there, so one orientation per
    # fish serves all of them (was four, 64 double sines and cosines per column).
    held = (fish_orientation(geom, th1, a1, b1, c1), fish_orientation(geom, th2, a2, b2, c2))
    d2 = _pair_det(params, *_pair_rollback(d1, v1x, v1z, v2x, v2z), *orient, held=held)
    res = _pair_response(params, th1, vd1, v1x, v1z, th2, vd2, v2x, v2z, d1, d2, held=held)
    s1, s2 = fish_points(res[4], res[5], held[0]), fish_points(res[13], res[14], held[1])  # _held_centres
    return res + (s1["body"][0], s1["body"][1], s1["tail"][0], s1["tail"][1],
                  s2["body"][0], s2["body"][1], s2["tail"][0], s2["tail"][1])


def _pair_kernel(params: Params, x1, z1, th1, vd1, gx1, gz1, gt1, a1, b1, c1, v1x, v1z,  # noqa: ANN001
                 x2, z2, th2, vd2, sp2, gx2, gz2, gt2, a2, b2, c2) -> tuple[Arr, ...]:
    """One whole fish-fish stage (both detections and the response) on the same columns (benchmarks)."""
    v2x, v2z = _vel(sp2, vd2)
    orient = (th1, a1, b1, c1, th2, a2, b2, c2)
    d1 = _pair_det(params, x1, z1, gx1, gz1, gt1, x2, z2, gx2, gz2, gt2, *orient)
    d2 = _pair_det(params, *_pair_rollback(d1, v1x, v1z, v2x, v2z), *orient)
    return _pair_response(params, th1, vd1, v1x, v1z, th2, vd2, v2x, v2z, d1, d2)


@_scoped
def _ball_kernel(params: Params, rb: int | Arr, x, z, th, vd, gx, gz, gt, a, b, c, v1x, v1z, bx, bz, bv,  # noqa: ANN001
                 bvd) -> tuple[Arr, ...]:
    """One fish-ball stage (spec 5.3) against a ball of radius rb: detection, rollback, second detection
    (held polygons), response."""
    det, rollback, respond = _ball_fns(params, rb, th, gt, a, b, c, v1x, v1z, bv, bvd)
    d1, d2 = _twice(det, (x, z, gx, gz, gt, jnp.zeros(x.shape, bool), bx, bz), rollback)
    return respond(x, z, th, vd, bv, bvd, d1, d2)


def _pick(cur: Arr, o_cur: dict, o_held: dict) -> dict:
    """``fish_orientation`` at th where cur, else at the held heading, from the two computed once: the
    orientation is elementwise in the heading, so selecting its terms gives the same bits as computing it
    at the selected heading (16 double sines and cosines per column saved each time)."""
    return {k: where(cur, o_cur[k], o_held[k]) for k in o_cur}


def _ball_fns(params: Params, rb: int | Arr, th, gt, a, b, c, v1x, v1z, bv, bvd  # noqa: ANN001
              ) -> tuple[Callable, Callable, Callable]:
    """(det, rollback, respond) of a fish-ball stage whose polygons are held at heading gt:
    det(x, z, gx, gz, gt, cur, bx, bz) -> (x, z, gx, gz, gt, cur, bx, bz, result, any hit), the half-cycle
    rollback of its output, and the response to the two detections. ``cur``: the held heading is now th
    (a detection that hit rebuilt the polygons at th), so the orientation is computed twice per stage, at
    th and at gt, not once per detection and once more for the held circles."""
    clean = params.physics == "clean"
    geom = params.fish
    o_cur = fish_orientation(geom, th, a, b, c)
    o_held = fish_orientation(geom, gt, a, b, c)

    def det(x, z, gx, gz, gt, cur, bx, bz) -> tuple:  # noqa: ANN001
        p, bb, r, _, anyh = _detect_fish_ball(geom, rb, (x, z), (gx, gz), _pick(cur, o_cur, o_held), o_cur,
                                              (bx, bz))
        return (p[0], p[1], where(anyh, p[0], gx), where(anyh, p[1], gz), where(anyh, th, gt), cur | anyh,
                bb[0], bb[1], r, anyh)

    def rollback(prev: tuple) -> tuple:  # the half-cycle rollback (spec 5.3)
        ux, uz, g1x, g1z, g1t, cur, wx, wz = prev[:8]
        vbx, vbz = _vel(bv, bvd)
        return (ux - F32(0.05) * v1x, uz - F32(0.05) * v1z, g1x, g1z, g1t, cur, wx - vbx * F32(0.05),
                wz - vbz * F32(0.05))

    def respond(x, z, th, vd, bv, bvd, d1, d2) -> tuple:  # noqa: ANN001
        return _ball_response(params, clean, geom, x, z, th, vd, bv, bvd, v1x, v1z, o_cur, o_held, d1, d2)

    return det, rollback, respond


def _ball_response(params: Params, clean: bool, geom, x, z, th, vd, bv, bvd, v1x, v1z, o_cur, o_held,  # noqa: ANN001
                   d1, d2) -> tuple[Arr, ...]:
    """The end of a fish-ball stage from its two detections (each det's 10 outputs of :func:`_ball_fns`)."""
    cur1, cur2 = d1[5], d2[5]
    d1, d2 = d1[:5] + d1[6:], d2[:5] + d2[6:]  # without the cur flags: (x, z, gx, gz, gt, bx, bz, r, anyh)
    vbx, vbz = _vel(bv, bvd)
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
    o = _pick(where(hit, cur2, cur1), o_cur, o_held)  # the orientation at g[2] (th where cur, else held)
    s = fish_points(g[0], g[1], o)  # _held_centres; hs, hc are _half_trig(g[2])
    return (nx, nz, nth, nvd, g[0], g[1], g[2], o["hs"], o["hc"], s["body"][0], s["body"][1], s["tail"][0],
            s["tail"][1], nbx, nbz, nbv, nbvd, hit)


@_scoped
def _border_kernel(params: Params, x, z, th, gx, gz, gt, a, b, c) -> tuple[Arr, ...]:  # noqa: ANN001
    o = fish_orientation(params.fish, gt, a, b, c)
    o_cur = fish_orientation(params.fish, th, a, b, c)
    (nx, nz), flag, inside, block_hit, (xb, zb) = _detect_fish_border(params, (x, z), (gx, gz), o, o_cur)
    reb = ~inside & block_hit
    ngx, ngz, ngt = where(reb, xb, gx), where(reb, zb, gz), where(reb, th, gt)
    on = _pick(reb, o_cur, o)  # the orientation at ngt; its hs, hc are _half_trig(ngt)
    s = fish_points(ngx, ngz, on)  # _held_centres
    return (nx, nz, ngx, ngz, ngt, on["hs"], on["hc"], s["body"][0], s["body"][1], s["tail"][0], s["tail"][1],
            flag)


class _Obst(NamedTuple):
    """A mission's static obstacles as the fast pass uses them (from :class:`collisions.Obstacles`).

    rect (K, 4, 2) float32 vertices [mm], rect_center (K, 2), rect_radius (K,) int32 ``CircumcircleRadiusMm``
    (the fish gates), rect_reach (K,) float32 [mm]: how far from the centre a ball's centre can be and still
    hit (the true circumradius plus 1.5 ball radii and 2 mm; +inf for a quadrilateral that is not a rectangle,
    which is then never skipped), round_center (L, 2), round_radius (L,) int32.
    """

    rect: Arr
    rect_center: Arr
    rect_radius: Arr
    rect_reach: Arr
    round_center: Arr
    round_radius: Arr


def _obstacles_of(obst: R.Obstacles | None) -> _Obst:
    """The fast pass's view of ``obst`` (None: no obstacles)."""
    if obst is None:
        obst = R.Obstacles.empty()
    rect = jnp.asarray(obst.rect, F32)
    centre = jnp.asarray(obst.rect_center, F32)
    circum = jnp.max(jnp.sqrt(jnp.sum((rect - centre[:, None]) ** 2, -1)), -1) if rect.shape[0] else \
        jnp.zeros((0,), F32)
    try:  # a rectangle's far side bounds the ball test's reach (see _ball_rect); other shapes: no skipping
        v = np.asarray(obst.rect, np.float64)
        e = np.roll(v, -1, axis=1) - v
        cos = np.abs(np.sum(e * np.roll(e, -1, axis=1), -1)) / np.maximum(
            np.linalg.norm(e, axis=-1) * np.linalg.norm(np.roll(e, -1, axis=1), axis=-1), 1e-9)
        rectangular = jnp.asarray(np.all(cos < 1e-3, axis=-1))
    except (TypeError, jax.errors.TracerArrayConversionError):  # traced obstacles: no skipping
        rectangular = jnp.zeros((rect.shape[0],), bool)
    reach = where(rectangular, circum + F32(2), F32(np.inf))
    return _Obst(rect=rect, rect_center=centre, rect_radius=jnp.asarray(obst.rect_radius, I32),
                 rect_reach=reach, round_center=jnp.asarray(obst.round_center, F32),
                 round_radius=jnp.asarray(obst.round_radius, I32))


@_scoped
def _ball_rect(params: Params, verts: Arr, rb: Arr, bx: Arr, bz: Arr, bv: Arr, bvd: Arr, bv0: Arr, bvd0: Arr
               ) -> tuple[Arr, ...]:
    """A ball against a rectangle (``Mission.ProcessCollision``'s ball-obstacle stage): circle test (full
    MTV), response with restitution 0.1 to the velocity the ball had before its obstacles (bv0, bvd0),
    circle test again where the first hit. verts: (4, 2) the rectangle. Returns (bx, bz, bv, bvd, whether
    both tests hit: ``Ball.Collision == BALL_OBSTACLE`` after it).

    A ball whose centre is farther than sqrt(2) R from a rectangle cannot hit it: some edge axis with the
    centre outside its end vertex's region separates them (the slab beside an edge: that edge; a corner's
    quadrant: the edge opposite the one it is more than R beyond), which ends the test with no hit; the pass
    skips such balls (``_Obst.rect_reach``).
    """
    clean = params.physics == "clean"
    kx, kz = [verts[v, 0] for v in range(4)], [verts[v, 1] for v in range(4)]
    r = _poly_circle(kx, kz, 4, bx, bz, rb, static=True)
    x, z = where(r.hit, bx - r.mx, bx), where(r.hit, bz - r.mz, bz)
    v2 = R.response_ball_static(_st(r.nx, r.nz), R.velocity_vector(bv0, bvd0), 0.1)
    sp, d = R.speed_and_direction(v2, v2[:, 1] if clean else F32(0))
    r2 = _poly_circle(kx, kz, 4, x, z, rb, static=True)
    again = r.hit & r2.hit
    return (where(again, x - r2.mx, x), where(again, z - r2.mz, z), where(r.hit, sp, bv), where(r.hit, d, bvd),
            again)


def _round_push(rb: Arr, orad: Arr, ocx: Arr, ocz: Arr, bx: Arr, bz: Arr) -> tuple[Arr, ...]:
    """A ball pushed out of a round obstacle (``circle_circle``; depth (R + r) - dist): (x, z, hit, nx, nz)."""
    dx, dz = bx - ocx, bz - ocz
    dist = _length(dx, dz)
    nx, nz = _normalize(dx, dz)
    hit = dist <= _f32(rb + orad)
    depth = _f32(rb + orad) - dist
    return where(hit, bx + nx * depth, bx), where(hit, bz + nz * depth, bz), hit, nx, nz


@_scoped
def _ball_round(params: Params, oc: Arr, orad: Arr, rb: Arr, bx: Arr, bz: Arr, bv: Arr, bvd: Arr, bv0: Arr,
                bvd0: Arr) -> tuple[Arr, ...]:
    """A ball against a round obstacle (centre oc (2,), radius orad): push out, response (restitution 0.1,
    to the velocity before its obstacles), push again where the first hit. Returns (bx, bz, bv, bvd, whether
    both pushes hit)."""
    clean = params.physics == "clean"
    x, z, hit, nx, nz = _round_push(rb, orad, oc[0], oc[1], bx, bz)
    v2 = R.response_ball_static(_st(nx, nz), R.velocity_vector(bv0, bvd0), 0.1)
    sp, d = R.speed_and_direction(v2, v2[:, 1] if clean else F32(0))
    x2, z2, hit2, _, _ = _round_push(rb, orad, oc[0], oc[1], x, z)
    return where(hit, x2, x), where(hit, z2, z), where(hit, sp, bv), where(hit, d, bvd), hit & hit2


@_scoped
def _ball_pair(params: Params, ra: Arr, rm: Arr, ax_: Arr, az_: Arr, bx: Arr, bz: Arr, bvk: Arr, bvdk: Arr,
               bv0: Arr, bvd0: Arr, bvq: Arr, bvdq: Arr) -> tuple[Arr, ...]:
    """Balls k and q (radii ra, rm) in ``_ball_ball``: separation, response (ball k's velocity as it was before
    its partners: bv0, bvd0), the original's direction written to ball k (both to their own ball when clean),
    separation again. Returns (kx, kz, qx, qz, bv_k, bvd_k, bv_q, bvd_q)."""
    clean = params.physics == "clean"

    def sep(ax_: Arr, az_: Arr, bx: Arr, bz: Arr) -> tuple[Arr, ...]:
        dx, dz = ax_ - bx, az_ - bz
        dist = _length(dx, dz)
        nx, nz = _normalize(dx, dz)
        hit = dist <= _f32(ra + rm)
        s_ = (_f32(ra + rm) - dist) / F32(2)
        return (where(hit, ax_ + nx * s_, ax_), where(hit, az_ + nz * s_, az_),
                where(hit, bx - nx * s_, bx), where(hit, bz - nz * s_, bz), hit, nx, nz)

    ax_, az_, bx, bz, hit, nx, nz = sep(ax_, az_, bx, bz)
    va, vb = R.response_ball_ball(_st(nx, nz), R.velocity_vector(bv0, bvd0), R.velocity_vector(bvq, bvdq))
    spa, da = R.speed_and_direction(va, va[:, 1])
    spb, db = R.speed_and_direction(vb, vb[:, 1])
    nvk, nvq = where(hit, spa, bvk), where(hit, spb, bvq)
    if clean:
        ndk, ndq = where(hit, da, bvdk), where(hit, db, bvdq)
    else:  # the original writes ball q's new direction into ball k
        ndk, ndq = where(hit, db, bvdk), bvdq
    a2x, a2z, b2x, b2z, _, _, _ = sep(ax_, az_, bx, bz)
    return (where(hit, a2x, ax_), where(hit, a2z, az_), where(hit, b2x, bx), where(hit, b2z, bz),
            nvk, ndk, nvq, ndq)


_RECT_GROUPS = ((TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL), (BODY, LEFT_PECTORAL, RIGHT_PECTORAL))


@_scoped
def _fish_rect(params: Params, verts: Arr, oc: Arr, orad: Arr, x, z, th, vd, gx, gz, gt, a, b, c, v1x, v1z  # noqa: ANN001
               ) -> tuple[Arr, ...]:
    """A fish against a rectangle (``collisions._fish_obstacles``): the tail group of parts, then the body
    group (each copied when its gate opens, rebuilt after a hit), SAT against the static rectangle with the
    full MTV, then the obstacle response to the longest MTV. verts (4, 2), oc (2,) centre, orad
    ``CircumcircleRadiusMm``. Returns the fish's (x, z, th, vd, gx, gz, gth, hs, hc, bcx, bcz, tcx, tcz, hit)."""
    clean, geom = params.physics == "clean", params.fish
    o_held = fish_orientation(geom, gt, a, b, c)
    o_cur = fish_orientation(geom, th, a, b, c)
    s0 = fish_points(gx, gz, o_held)
    of = jnp.asarray(orad).astype(F32)

    def near(r: int, name: str) -> Arr:
        return (F32(r) + of) >= _length(s0[name][0] - oc[0], s0[name][1] - oc[1])

    gate = near(geom.root_radius, "root")
    gates = (gate & near(geom.tail_radius, "tail"), gate & near(geom.body_radius, "body"))
    kx, kz = [verts[v, 0] for v in range(4)], [verts[v, 1] for v in range(4)]
    blk = (kx + kx[-1:], kz + kz[-1:])
    cb = (_center(kx, 4), _center(kz, 4))
    shape = x.shape
    best, maxdis = H.none(shape), jnp.zeros(shape, F32)
    s = s0
    cur = jnp.zeros(shape, bool)  # the held heading is th (a group hit rebuilt the polygons there)
    for gi, (group, g) in enumerate(zip(_RECT_GROUPS, gates)):
        parts = _parts(s)
        idx = tuple(group)
        pa = _stack_parts(parts, idx, (len(idx),))
        ma = [jnp.asarray(_EDGE_MASKS[list(idx), e].reshape(len(idx), 1)) for e in range(5)]
        r = _sat(pa, blk, ma, [True, True, True, False, True], _centers(parts, idx, (len(idx),)), cb, static=True)
        lens = _len64(r.mx, r.mz)
        anyh = jnp.zeros(shape, bool)
        for k in range(len(idx)):  # in part order: each hit moves the fish before the next part's result
            rk = H(*(q[k] for q in r))
            h = g & rk.hit
            x, z = where(h, x + rk.mx, x), where(h, z + rk.mz, z)
            best, maxdis = _keep_longest(best, maxdis, rk, g, lens[k])
            anyh = anyh | h
        gx, gz, gt = where(anyh, x, gx), where(anyh, z, gz), where(anyh, th, gt)
        cur = cur | anyh
        if gi == 0:  # the body group is copied from the polygons as they are now (rebuilt after a tail hit)
            s = fish_points(gx, gz, {k: where(anyh, o_cur[k], v) for k, v in o_held.items()})
    head = R.head_point(params, _st(gx, gz), gt)
    v2, dw = R.response_fish_obstacle(best.normal(), _st(v1x, v1z), head, _st(x, z), best.action(), th, clean)
    hit = best.hit
    nth, nvd = where(hit, th + dw * F32(0.01), th), where(hit, vd + dw * F32(0.01), vd)
    nx, nz = where(hit, x + v2[:, 0] * F32(0.01), x), where(hit, z + v2[:, 1] * F32(0.01), z)
    og = _pick(cur, o_cur, o_held)  # the orientation at gt; its hs, hc are _half_trig(gt)
    sg = fish_points(gx, gz, og)  # _held_centres
    return (nx, nz, nth, nvd, gx, gz, gt, og["hs"], og["hc"], sg["body"][0], sg["body"][1], sg["tail"][0],
            sg["tail"][1], hit)


@_scoped
def _poly_round(xs: list[Arr], zs: list[Arr], n: Arr, cx: Arr, cz: Arr, orad: Arr) -> tuple[H, Arr]:
    """``collisions.poly_round_obstacle`` batch-last (the original's polygon / round-obstacle routine, its
    in-place edge negation, unnormalised normal, sticky ``Intersect`` and throw included), in its float32
    operation order. xs, zs: a part polygon's 5 vertices, padded by repeating the last; n: its vertex count,
    a traced int32 in {3, 4, 5} (edges i >= n - 1 are not visited, so one instance serves every part);
    (cx, cz) the obstacle centre, orad its int32 ``RadiusMm``. Returns (result, throws); the result is the
    default where it throws.
    """
    shape = jnp.broadcast_shapes(xs[0].shape, cx.shape)
    rf = _f32(orad)

    def vert(v: list[Arr], k: int) -> Arr:  # vertex k of the true polygon, k <= n (k == n wraps to 0)
        return v[0] if k >= 5 else where(k < n, v[k], v[0])

    geo = []
    for i in range(4):  # edges 0 .. n - 2 (the loop's `next` = i + 1 never wraps)
        j = i + 1
        ex, ez = xs[j] - xs[i], zs[j] - zs[i]  # Edges[i] (i + 1 < n: no wrap)
        if i:  # negated in place by the previous iteration
            ex, ez = -ex, -ez
        ex, ez = _normalize(ex, ez)
        tx, tz = _normalize(-(vert(xs, j + 1) - xs[j]), -(vert(zs, j + 1) - zs[j]))
        dx, dz = cx - xs[j], cz - zs[j]
        vx, vz = _normalize(dx, dz)
        geo.append((ex, ez, dx, dz, vx, vz, tx, tz))
    regions = _voronoi_regions([(_clamp_unit(ex * vx + ez * vz), _clamp_unit(tx * vx + tz * vz),
                                 _clamp_unit(ex * tx + ez * tz)) for ex, ez, _, _, vx, vz, tx, tz in geo])
    zb, zf = jnp.zeros(shape, bool), jnp.zeros(shape, F32)
    done, inter, hit, nx, nz, depth = zb, zb, zb, zf, zf, zf
    for i, ((ex, ez, dx, dz, _, _, _, _), in_region) in enumerate(zip(geo, regions)):
        dist = _length(dx, dz)
        vhit = jnp.trunc(dist).astype(I32) <= orad  # (int)distance <= RadiusMm
        axx, axz = _normalize(-ez, ex)
        min_a, max_a = _minmax([axx * xs[q] + axz * zs[q] for q in range(5)])  # padding: same min and max
        b0 = axx * (cx - axx * rf) + axz * (cz - axz * rf)
        b1 = axx * (cx + axx * rf) + axz * (cz + axz * rf)
        min_b, max_b = jnp.minimum(b0, b1), jnp.maximum(b0, b1)
        over = where(min_a < min_b, min_b - max_a <= 0, min_a - max_b <= 0)
        go = ~done & (i < n - 1)
        v_sel = go & in_region & vhit
        sat = go & ~in_region
        stop_gap = sat & ~over & ~inter
        nx, nz = where(v_sel, dx, nx), where(v_sel, dz, nz)
        depth = where(v_sel, rf - dist, depth)
        hit = hit | v_sel
        inter = inter | (sat & over)
        done = done | v_sel | stop_gap

    def ctr(v: list[Arr]) -> Arr:  # the centroid of the true n vertices, summed in order
        s3 = (v[0] + v[1]) + v[2]
        s4 = s3 + v[3]
        s5 = s4 + v[4]
        return where(n == 3, s3, where(n == 4, s4, s5)) / n.astype(F32)

    flip = ((ctr(xs) - cx) * nx + (ctr(zs) - cz) * nz) < 0
    nx, nz = where(flip, -nx, nx), where(flip, -nz, nz)
    zero = F32(0)
    nx, nz = where(hit, nx, zero), where(hit, nz, zero)
    mx, mz = nx * depth, nz * depth
    return H(hit, nx, nz, mx, mz, where(hit, cx + mx, zero), where(hit, cz + mz, zero)), ~done


# Parts in the order DetectCollisionBetweenFishAndObstacle(RoundedObstacle) tests them: the body group (body,
# left and right pectoral), then the tail group (tail 1-3, left and right caudal): parts 0 .. 7 in index order.
assert (BODY, LEFT_PECTORAL, RIGHT_PECTORAL, TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL) == tuple(range(8))


@_scoped
def _fish_round(params: Params, oc: Arr, orad: Arr, x, z, th, vd, gx, gz, gt, a, b, c, v1x, v1z  # noqa: ANN001
                ) -> tuple[Arr, ...]:
    """A fish against a round obstacle (``collisions.detect_fish_round_obstacle`` then the obstacle response):
    the body group of parts (held polygons), then the tail group (rebuilt after a body hit), each part moving
    the fish by its MTV at once (tail 1 by the running result's MTV, unless clean); "urwpg" tests a part with
    :func:`_poly_round` (which can throw: the call stops there, keeping the corrections made, and gives no
    result), "clean" with the polygon-circle test. One part test in a loop over the 8 parts (compile time).
    oc (2,) centre, orad int32 ``RadiusMm``.
    Returns the fish's (x, z, th, vd, gx, gz, gth, hs, hc, bcx, bcz, tcx, tcz, hit, throws)."""
    clean, geom = params.physics == "clean", params.fish
    o_held = fish_orientation(geom, gt, a, b, c)
    o_cur = fish_orientation(geom, th, a, b, c)
    s0 = fish_points(gx, gz, o_held)
    of = jnp.asarray(orad).astype(F32)
    shape = x.shape
    cx, cz = jnp.broadcast_to(oc[0], shape), jnp.broadcast_to(oc[1], shape)

    def near(r: int, name: str) -> Arr:
        return (F32(r) + of) >= _length(s0[name][0] - oc[0], s0[name][1] - oc[1])

    gate = near(geom.root_radius, "root")
    gate_body, gate_tail = gate & near(geom.body_radius, "body"), gate & near(geom.tail_radius, "tail")
    sizes = jnp.asarray(_SIZES)
    nb = 3  # parts 0..2 are the body group

    def body(k: Arr, cr: tuple) -> tuple:
        x, z, gx, gz, gt, best, maxdis, polys, anyh, ab = cr
        # end of the body group: CalculateFishPostion after a hit; the tail group copies the polygons then
        first_tail = k == nb
        gx, gz, gt = where(first_tail & anyh, x, gx), where(first_tail & anyh, z, gz), \
            where(first_tail & anyh, th, gt)
        polys = jax.lax.cond(first_tail, lambda _: tuple(where(anyh, q, p_) for q, p_ in zip(
            _poly_stack(fish_points(x, z, o_cur)), polys)), lambda _: polys, None)
        anyh = anyh & ~first_tail
        px, pz = _row(polys[0], k), _row(polys[1], k)
        xs, zs = [px[v] for v in range(5)], [pz[v] for v in range(5)]
        g = where(k < nb, gate_body, gate_tail)
        go = g & ~ab
        if clean:
            r = _poly_circle(xs, zs, sizes[k], cx, cz, orad, static=True)
        else:
            r, throws = _poly_round(xs, zs, sizes[k], cx, cz, orad)
            ab = ab | (go & throws)
            go = go & ~throws
        r = H(*_barrier(tuple(r), k))
        h = go & r.hit
        bug = (k == TAIL1) & (not clean)  # the tail-1 branch adds the running result's MTV
        sx, sz = where(bug, best.mx, r.mx), where(bug, best.mz, r.mz)
        x, z = where(h, x + sx, x), where(h, z + sz, z)
        best, maxdis = _keep_longest(best, maxdis, r, go)
        return x, z, gx, gz, gt, best, maxdis, polys, anyh | h, ab

    zb = jnp.zeros(shape, bool)
    init = (x, z, gx, gz, gt, H.none(shape), jnp.zeros(shape, F32), _poly_stack(s0), zb, zb)
    x, z, gx, gz, gt, best, _, _, anyh, ab = jax.lax.fori_loop(0, 8, body, init)
    gx, gz, gt = where(anyh, x, gx), where(anyh, z, gz), where(anyh, th, gt)  # end of the tail group
    best = best.where(~ab, H.none(shape))
    head = R.head_point(params, _st(gx, gz), gt)
    v2, dw = R.response_fish_obstacle(best.normal(), _st(v1x, v1z), head, _st(x, z), best.action(), th, clean)
    hit = best.hit
    nth, nvd = where(hit, th + dw * F32(0.01), th), where(hit, vd + dw * F32(0.01), vd)
    nx, nz = where(hit, x + v2[:, 0] * F32(0.01), x), where(hit, z + v2[:, 1] * F32(0.01), z)
    hs, hc = _half_trig(gt)
    return (nx, nz, nth, nvd, gx, gz, gt, hs, hc) + _held_centres(geom, gx, gz, gt, a, b, c) + (hit, ab)


# --------------------------------------------------------------------------------------------------------
# The pass
# --------------------------------------------------------------------------------------------------------
def _row(a: Arr, i: Arr) -> Arr:
    return jax.lax.dynamic_index_in_dim(a, i, 0, keepdims=False)


def _set(a: Arr, i: Arr, v: Arr) -> Arr:
    return jax.lax.dynamic_update_index_in_dim(a, v.astype(a.dtype), i, 0)


def _pass(params: Params, st: dict[str, Arr], obst: _Obst, radii: Arr, gating: str, cap: int,
          sub_gates: bool = True, pair_blocks: bool = True) -> dict[str, Arr]:
    """``Mission.ProcessCollision`` (spec 5.1): ball-obstacle, ball-ball, the fish loop (rectangles, round
    obstacles, fish pairs, balls, border), ball-border, ball-obstacle again. st holds (N, B) / (M, B)
    batch-last arrays and ``ab`` (B,) (the cycle was aborted by a throw); radii: (M,) int32 each ball's
    ``RadiusMm`` (read in the ball loops: one kernel serves every ball).

    A fish-round detection that throws (``collisions.poly_round_obstacle``) sets ``ab`` for its column; every
    later stage of the pass is then shut for that column (its gate is and-ed with ``~ab``), as the original's
    server skips the rest of the cycle. Only "urwpg" physics with round obstacles can throw (``can_throw``);
    elsewhere the gates are left as they are."""
    geom = params.fish
    n, m = st["x"].shape[0], st["bx"].shape[0]
    can_throw = obst.round_center.shape[0] > 0 and params.physics != "clean"

    def live(gate: Arr, st: dict) -> Arr:  # a stage runs only where the cycle was not aborted
        return gate & ~st["ab"] if can_throw else gate

    st = _ball_obstacles(params, st, obst, radii, gating, cap)
    st = _ball_ball(params, st, radii, gating, cap)
    det_k = functools.partial(_pair_det, params)
    border_k = functools.partial(_border_kernel, params)

    fd = params.field

    def rows(st: dict, i: Arr, keys: tuple) -> dict:
        return {k: _row(st[k], i) for k in keys}

    def put(st: dict, i: Arr, keys: tuple, vals: tuple) -> dict:
        for k, v in zip(keys, vals):
            st[k] = _set(st[k], i, v)
        return st

    ckeys = ("bcx", "bcz", "tcx", "tcz")  # held polygons' body and tail circle centres (cached)
    fkeys = ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2", "hs", "hc", "sp") + ckeys
    okeys = ("x", "z", "th", "vd", "gx", "gz", "gth", "hs", "hc") + ckeys
    second_k = functools.partial(_pair_second, params)

    def root_of(a: dict) -> tuple[Arr, Arr]:  # root circle of the held polygons
        return _root_center(geom, a["gx"], a["gz"], a["hs"], a["hc"])

    def per_fish(i: Arr, st: dict) -> dict:
        g = rows(st, i, ("sp", "vd"))
        v1x, v1z = _vel(g["sp"], g["vd"])  # once per fish, before its obstacles and pairs

        def rect(r: Arr, st: dict) -> dict:  # fish i against rectangle r, in obstacle order
            a = rows(st, i, fkeys)
            verts, oc, orad = _row(obst.rect, r), _row(obst.rect_center, r), _row(obst.rect_radius, r)
            rx, rz = root_of(a)
            of = orad.astype(F32)
            # the gates of the tail and body groups (the detection's own booleans, from the cached centres)
            gate = (F32(geom.root_radius) + of) >= _length(rx - oc[0], rz - oc[1])
            gate = gate & (((F32(geom.tail_radius) + of) >= _length(a["tcx"] - oc[0], a["tcz"] - oc[1]))
                           | ((F32(geom.body_radius) + of) >= _length(a["bcx"] - oc[0], a["bcz"] - oc[1])))
            ins = tuple(a[q] for q in ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2")) + (v1x, v1z)
            if "rect" in PROFILE_SKIP:
                gate = gate & False
            o = _gated(live(gate, st), ins, tuple(a[q] for q in okeys) + (jnp.zeros_like(gate),),
                       functools.partial(_fish_rect, params, verts, oc, orad), gating, cap)
            st = put(dict(st), i, okeys, o[:13])
            st["fo"] = _set(st["fo"], i, _row(st["fo"], i) | o[13])
            return st

        def rnd(r: Arr, st: dict) -> dict:  # fish i against round obstacle r, in obstacle order
            a = rows(st, i, fkeys)
            oc, orad = _row(obst.round_center, r), _row(obst.round_radius, r)
            rx, rz = root_of(a)
            of = orad.astype(F32)
            gate = (F32(geom.root_radius) + of) >= _length(rx - oc[0], rz - oc[1])
            gate = gate & (((F32(geom.body_radius) + of) >= _length(a["bcx"] - oc[0], a["bcz"] - oc[1]))
                           | ((F32(geom.tail_radius) + of) >= _length(a["tcx"] - oc[0], a["tcz"] - oc[1])))
            ins = tuple(a[q] for q in ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2")) + (v1x, v1z)
            zb = jnp.zeros_like(gate)
            if "round" in PROFILE_SKIP:
                gate = gate & False
            o = _gated(live(gate, st), ins, tuple(a[q] for q in okeys) + (zb, zb),
                       functools.partial(_fish_round, params, oc, orad), gating, cap)
            st = put(dict(st), i, okeys, o[:13])
            st["fo"] = _set(st["fo"], i, _row(st["fo"], i) | o[13])
            st["ab"] = st["ab"] | o[14]
            return st

        if obst.rect.shape[0]:
            # every rectangle's gate at once (the rect stage's own booleans, rectangles down the first axis)
            a = rows(st, i, fkeys)
            rx, rz = root_of(a)
            oc, of = obst.rect_center[:, :, None], obst.rect_radius.astype(F32)[:, None]
            gs = (F32(geom.root_radius) + of) >= _length(rx - oc[:, 0], rz - oc[:, 1])
            gs = gs & (((F32(geom.tail_radius) + of) >= _length(a["tcx"] - oc[:, 0], a["tcz"] - oc[:, 1]))
                       | ((F32(geom.body_radius) + of) >= _length(a["bcx"] - oc[:, 0], a["bcz"] - oc[:, 1])))
            if "rect" in PROFILE_SKIP:
                gs = gs & False
            st = _skip_unless(live(gs, st), lambda s: jax.lax.fori_loop(0, obst.rect.shape[0], rect, s), st)
        if obst.round_center.shape[0]:
            st = jax.lax.fori_loop(0, obst.round_center.shape[0], rnd, st)

        def blocks(held: tuple[Arr, ...], start: tuple[Arr, ...], th: tuple[Arr, Arr], gates: list[Arr]
                   ) -> tuple[Arr, ...]:
            # The first detection block by block, each block on the columns whose block gate is open (in
            # striker play one block in two thirds of them; 22 of the 64 part pairs on average): the carry
            # runs through the blocks in the original's order. held: the 12 held poses and tail angles of
            # both fish; start: (x1, z1, x2, z2); th: the current headings (a hit rebuilds the polygons
            # there). Returns the 18 outputs of _pair_det. (The second detection stays whole: split the same
            # way it cost more in gated calls than it saved, measured in rollouts; it runs on a third as many
            # columns.)
            zf, zb = jnp.zeros(start[0].shape, F32), jnp.zeros(start[0].shape, bool)
            carry = tuple(start) + (zb,) + (zf,) * 7 + (zb,)
            for k, gk in enumerate(gates):
                kern = functools.partial(_block_det, params, k)
                carry = _gated(gk, held + carry, carry, kern, gating, cap, skip_empty=False)
            x1, z1, x2, z2 = carry[:4]
            anyh = carry[12]
            h1 = (where(anyh, x1, held[0]), where(anyh, z1, held[1]), where(anyh, th[0], held[2]))
            h2 = (where(anyh, x2, held[6]), where(anyh, z2, held[7]), where(anyh, th[1], held[8]))
            return (x1, z1) + h1 + (x2, z2) + h2 + carry[4:11] + (anyh,)

        def pair(j: Arr, st: dict) -> dict:
            a, b = rows(st, i, fkeys), rows(st, j, fkeys)
            r1x, r1z = root_of(a)
            r2x, r2z = root_of(b)
            gate = F32(2 * geom.root_radius) >= _length(r1x - r2x, r1z - r2z)
            if sub_gates:
                gate = gate & _sub_gates(geom, a, b)
            if "pair" in PROFILE_SKIP:
                gate = gate & False
            gate = live(gate, st)
            orient = (a["th"], a["t0"], a["t1"], a["t2"], b["th"], b["t0"], b["t1"], b["t2"])
            start = tuple(a[k] for k in ("x", "z", "gx", "gz", "gth")) + tuple(b[k] for k in ("x", "z", "gx", "gz", "gth"))
            zf, zb = jnp.zeros(gate.shape, F32), jnp.zeros_like(gate)
            # First detection on the columns whose circles meet; the rest of the stage (rollback, second
            # detection, response) on those where a part pair hit (about 1 in 3 of them in striker play).
            if pair_blocks:
                held = tuple(a[k] for k in ("gx", "gz", "gth", "t0", "t1", "t2")) + \
                    tuple(b[k] for k in ("gx", "gz", "gth", "t0", "t1", "t2"))
                d1 = blocks(held, (a["x"], a["z"], b["x"], b["z"]), (a["th"], b["th"]),
                            [gate & gk for gk in _block_gates(geom, a, b)])
            else:
                d1 = _gated(gate, start + orient, (zf,) * 10 + (zb,) + (zf,) * 6 + (zb,), det_k, gating, cap,
                            skip_empty=False)
            ins = d1 + (a["th"], a["vd"], b["th"], b["vd"], b["sp"], v1x, v1z, a["t0"], a["t1"], a["t2"],
                        b["t0"], b["t1"], b["t2"])
            dflt = tuple(a[k] for k in okeys[:9]) + tuple(b[k] for k in okeys[:9]) + (zb,) + \
                tuple(a[k] for k in ckeys) + tuple(b[k] for k in ckeys)
            g2 = d1[17] & False if "pair2" in PROFILE_SKIP else d1[17]
            o = _gated(g2, ins, dflt, second_k, gating, cap, skip_empty=False)
            st = put(put(dict(st), i, okeys, o[:9] + o[19:23]), j, okeys, o[9:18] + o[23:27])
            st["ff"] = _set(_set(st["ff"], i, _row(st["ff"], i) | o[18]), j, _row(st["ff"], j) | o[18])
            return st

        st = jax.lax.fori_loop(i + 1, n, pair, st)

        def ball(k: Arr, st: dict) -> dict:  # fish i against ball k, in ball order (a loop: compile time)
            a = rows(st, i, fkeys)
            bx, bz, bv, bvd = (_row(st[q], k) for q in ("bx", "bz", "bv", "bvd"))
            rb = radii[k]
            rx, rz = root_of(a)
            gate = _f32(geom.root_radius + rb) >= _length(rx - bx, rz - bz)
            if sub_gates:
                gate = gate & _ball_sub_gates(geom, rb, a, bx, bz)
            if "ball" in PROFILE_SKIP:
                gate = gate & False
            gate = live(gate, st)
            ins = tuple(a[q] for q in ("x", "z", "th", "vd", "gx", "gz", "gth", "t0", "t1", "t2")) + \
                (v1x, v1z, bx, bz, bv, bvd)
            dflt = tuple(a[q] for q in okeys) + (bx, bz, bv, bvd, jnp.zeros_like(gate))
            o = _gated(gate, ins, dflt, functools.partial(_ball_kernel, params, rb), gating, cap)
            st = put(dict(st), i, okeys, o[:13])
            st = put(st, k, ("bx", "bz", "bv", "bvd"), o[13:17])
            st["fb"] = _set(st["fb"], i, _row(st["fb"], i) | o[17])
            st["bf"] = _set(st["bf"], k, _row(st["bf"], k) | o[17])
            st["bo"] = _set(st["bo"], k, _row(st["bo"], k) & ~o[17])  # a fish hit: Ball.Collision = FISH_BALL
            return st

        if m:  # (a loop body over no balls would still be traced, indexing an empty array)
            # every ball's gate at once (the ball stage's own booleans, balls down the first axis): a stage
            # moves only fish i and its ball, so a ball's gate is the same at its turn where none opened before
            a = rows(st, i, fkeys)
            rx, rz = root_of(a)
            rbs = radii[:, None]
            gs = _f32(geom.root_radius + rbs) >= _length(rx - st["bx"], rz - st["bz"])
            if sub_gates:
                gs = gs & _ball_sub_gates(geom, rbs, a, st["bx"], st["bz"])
            if "ball" in PROFILE_SKIP:
                gs = gs & False
            st = _skip_unless(live(gs, st), lambda s: jax.lax.fori_loop(0, m, ball, s), st)
        a = rows(st, i, fkeys)
        rx, rz = root_of(a)
        inside = ((rx > F32(fd.left + fd.goal_depth + geom.root_radius))
                  & (rx < F32(fd.right - fd.goal_depth - geom.root_radius))
                  & (rz > F32(fd.top + geom.root_radius)) & (rz < F32(fd.bottom - geom.root_radius)))
        bkeys = ("x", "z", "gx", "gz", "gth", "hs", "hc") + ckeys
        if "border" in PROFILE_SKIP:
            inside = inside | True
        o = _gated(live(~inside, st), tuple(a[q] for q in ("x", "z", "th", "gx", "gz", "gth", "t0", "t1", "t2")),
                   tuple(a[q] for q in bkeys) + (jnp.zeros_like(inside),), border_k, gating, cap)
        st = put(dict(st), i, bkeys, o[:11])
        st["fp"] = _set(st["fp"], i, _row(st["fp"], i) | o[11])
        return st

    st = jax.lax.fori_loop(0, n, per_fish, st)

    def ball_border(k: Arr, st: dict) -> dict:  # spec 5.6: detection, response (restitution 0.001), detection
        vals = tuple(_row(st[q], k) for q in ("bx", "bz", "bv", "bvd"))
        rb = radii[k]
        near = _ball_border_live(params, rb, vals[0], vals[1])
        if "ball_border" in PROFILE_SKIP:
            near = near & False
        o = _gated(live(near, st), vals, vals,
                   functools.partial(_ball_border_kernel, params, rb), gating, cap)
        return put(dict(st), k, ("bx", "bz", "bv", "bvd"), o)

    if m:
        near = _ball_border_live(params, radii[:, None], st["bx"], st["bz"])  # (M, B): each ball's own gate
        if "ball_border" in PROFILE_SKIP:
            near = near & False
        st = _skip_unless(live(near, st), lambda s: jax.lax.fori_loop(0, m, ball_border, s), dict(st))
    return _ball_obstacles(params, st, obst, radii, gating, cap, frozen=st["ab"] if can_throw else None)


@_scoped
def _ball_border_kernel(params: Params, rb: Arr, bx: Arr, bz: Arr, bv: Arr, bvd: Arr) -> tuple[Arr, ...]:
    """Ball-border (spec 5.6) of a ball of radius rb: detection, response (restitution 0.001), detection
    again where the first hit. Returns (bx, bz, bv, bvd)."""
    clean = params.physics == "clean"
    first, second = _twice(functools.partial(_detect_ball_border, params, rb), (bx, bz), lambda d: d[:2])
    x, z, hit, nx, nz = first
    v2 = R.response_ball_static(_st(nx, nz), R.velocity_vector(bv, bvd), 0.001)
    sp, d = R.speed_and_direction(v2, v2[:, 1] if clean else F32(0))
    return where(hit, second[0], x), where(hit, second[1], z), where(hit, sp, bv), where(hit, d, bvd)


def _ball_border_live(params: Params, rb: Arr, bx: Arr, bz: Arr) -> Arr:
    """Whether ball-border can change a ball of radius rb at (bx, bz): near a wall (the clamps) or a goal block
    (within sqrt(2) R of it, see :func:`_ball_rect`); elsewhere the stage leaves the ball as it is."""
    fd = params.field
    r = _f32(rb)
    near_wall = (bx <= _f32(fd.left + 11 + rb)) | (bx >= _f32(fd.right - 11 - rb)) | \
        (bz <= _f32(fd.top + 11 + rb)) | (bz >= _f32(fd.bottom - 11 - rb))
    blocks = np.asarray(params.field.goal_blocks_array(), np.float64)  # (4, 4, 2) static rectangles
    near = near_wall
    for blk in blocks:
        c = blk.mean(axis=0)
        e = np.roll(blk, -1, axis=0) - blk
        square = np.all(np.abs(np.sum(e * np.roll(e, -1, axis=0), -1)) <
                        1e-3 * np.linalg.norm(e, axis=-1) * np.linalg.norm(np.roll(e, -1, axis=0), axis=-1))
        if not square:  # not a rectangle: never skipped
            return jnp.ones(bx.shape, bool)
        reach = np.float32(np.max(np.linalg.norm(blk - c, axis=-1)) + 2.0)
        near = near | (_length(bx - np.float32(c[0]), bz - np.float32(c[1])) <= reach + F32(1.5) * r)
    return near


@_scoped
def _ball_obstacles(params: Params, st: dict[str, Arr], obst: _Obst, radii: Arr, gating: str, cap: int,
                    frozen: Arr | None = None) -> dict[str, Arr]:
    """Every ball against the rectangles then the round obstacles (``collisions._ball_obstacles``), each
    response to the velocity the ball had before its obstacles; a stage runs only on the columns where its
    ball can touch its obstacle. ``st["bo"]`` (M, B) is ``Ball.Collision == BALL_OBSTACLE``: every detection
    sets it to whether it (and, after a hit, the detection again) hit, so a skipped column gets False.
    frozen: (B,) bool columns left entirely as they are (an aborted cycle), or None."""
    m, nr, nc = st["bx"].shape[0], obst.rect.shape[0], obst.round_center.shape[0]
    if m == 0 or nr + nc == 0:
        return st
    keys = ("bx", "bz", "bv", "bvd", "bo")

    def gated(gate: Arr, vals: tuple, extra: tuple, kernel: Callable) -> tuple:
        if "ball_obst" in PROFILE_SKIP:
            gate = gate & False
        if frozen is None:
            return _gated(gate, vals[:4] + extra, vals[:4] + (jnp.zeros_like(gate),), kernel, gating, cap)
        return _gated(gate & ~frozen, vals[:4] + extra, vals[:4] + (vals[4] & frozen,), kernel, gating, cap)

    def per_ball(k: Arr, st: dict) -> dict:
        rb = radii[k]
        bv0, bvd0 = _row(st["bv"], k), _row(st["bvd"], k)

        def rect(r: Arr, st: dict) -> dict:
            vals = tuple(_row(st[q], k) for q in keys)
            c = _row(obst.rect_center, r)
            gate = _length(vals[0] - c[0], vals[1] - c[1]) <= _row(obst.rect_reach, r) + F32(1.5) * _f32(rb)
            o = gated(gate, vals, (bv0, bvd0), functools.partial(_ball_rect, params, _row(obst.rect, r), rb))
            return _put_rows(st, k, keys, o)

        def rnd(r: Arr, st: dict) -> dict:
            vals = tuple(_row(st[q], k) for q in keys)
            oc, orad = _row(obst.round_center, r), _row(obst.round_radius, r)
            gate = _round_push(rb, orad, oc[0], oc[1], vals[0], vals[1])[2]
            o = gated(gate, vals, (bv0, bvd0), functools.partial(_ball_round, params, oc, orad, rb))
            return _put_rows(st, k, keys, o)

        if nr:
            st = jax.lax.fori_loop(0, nr, rect, st)
        return jax.lax.fori_loop(0, nc, rnd, st) if nc else st

    # Every (ball, obstacle) gate at once, on the balls as they are now (a ball's stages move only that ball,
    # so where none of its gates opens it stays put and they stay shut); where none opens anywhere, every
    # stage would leave the balls as they are and write its default flag.
    bx, bz = st["bx"][:, None], st["bz"][:, None]  # (M, 1, B)
    r15 = F32(1.5) * _f32(radii)[:, None, None]
    gs = [_length(bx - obst.rect_center[:, 0, None], bz - obst.rect_center[:, 1, None])
          <= obst.rect_reach[:, None] + r15] if nr else []
    if nc:
        reach = _f32(radii[:, None] + obst.round_radius[None, :])[:, :, None]  # (M, L, 1)
        gs.append(_length(bx - obst.round_center[:, 0, None], bz - obst.round_center[:, 1, None]) <= reach)
    gates = jnp.concatenate(gs, 1)
    if "ball_obst" in PROFILE_SKIP:
        gates = gates & False
    if frozen is not None:
        gates = gates & ~frozen

    def idle(st: dict) -> dict:
        return dict(st, bo=jnp.zeros_like(st["bo"]) if frozen is None else st["bo"] & frozen)

    return _skip_unless(gates, lambda s: jax.lax.fori_loop(0, m, per_ball, s), dict(st), idle)


def _put_rows(st: dict[str, Arr], i: Arr, keys: tuple[str, ...], vals: tuple[Arr, ...]) -> dict[str, Arr]:
    st = dict(st)
    for k, v in zip(keys, vals):
        st[k] = _set(st[k], i, v)
    return st


@_scoped
def _ball_ball(params: Params, st: dict[str, Arr], radii: Arr, gating: str, cap: int) -> dict[str, Arr]:
    """Ball-ball for k < q (collisions._ball_ball, batch-last), the original's direction quirk kept; a pair
    runs only on the columns where the two balls overlap."""
    m = st["bx"].shape[0]
    if m < 2:
        return st
    keys = ("bx", "bz", "bv", "bvd")

    def per_k(k: Arr, st: dict) -> dict:
        bv0, bvd0 = _row(st["bv"], k), _row(st["bvd"], k)  # ball k's velocity before its partners

        def per_q(q: Arr, st: dict) -> dict:
            a = tuple(_row(st[x], k) for x in keys)
            b = tuple(_row(st[x], q) for x in keys)
            gate = _length(a[0] - b[0], a[1] - b[1]) <= _f32(radii[k] + radii[q])
            if "ball_ball" in PROFILE_SKIP:
                gate = gate & False
            o = _gated(gate, (a[0], a[1], b[0], b[1], a[2], a[3], bv0, bvd0, b[2], b[3]),
                       (a[0], a[1], b[0], b[1], a[2], a[3], b[2], b[3]),
                       functools.partial(_ball_pair, params, radii[k], radii[q]), gating, cap)
            st = _put_rows(st, k, keys, (o[0], o[1], o[4], o[5]))
            return _put_rows(st, q, keys, (o[2], o[3], o[6], o[7]))

        return jax.lax.fori_loop(k + 1, m, per_q, st)

    # Every pair's gate at once: a pair moves only its two balls, and only where they overlap, so where no
    # pair overlaps now none does at its turn either.
    ka, qa = np.triu_indices(m, 1)
    gates = _length(st["bx"][ka] - st["bx"][qa], st["bz"][ka] - st["bz"][qa]) <= _f32(radii[ka] + radii[qa])[:, None]
    if "ball_ball" in PROFILE_SKIP:
        gates = gates & False
    return _skip_unless(gates, lambda s: jax.lax.fori_loop(0, m, per_k, s), dict(st))


def default_capacity(batch: int) -> int:
    """Compaction buffer size: 32 columns, whatever the batch.

    Measured on recorded striker-play states with the small-while-loop kernels of ``_xla_setup``: 32 beats 16,
    64 and 128 at B = 512, 1024 and 2048 (a stage has ~0.1 B live columns; a bigger chunk mostly computes
    padding, a smaller one pays the per-chunk overhead more often). batch: columns of the pass (unused)."""
    del batch
    return 32


def resolve_batch_fast(params: Params, fish: FishState, balls: BallState, order: jax.Array,
                       obstacles: R.Obstacles | None = None, ball_radii: tuple[int, ...] | None = None,
                       gating: str = "compact", capacity: int | None = None, sub_gates: bool = True,
                       pair_blocks: bool = True) -> tuple[FishState, BallState, Contacts]:
    """``jax.vmap(collisions.resolve, in_axes=(None, 0, 0, 0, None))``, bit for bit, but batch-last and gated.

    Args:
      params: constants (static geometry; ``params.physics`` "urwpg" or "clean").
      fish: FishState with leading batch axis: pos (B, N, 2), theta/v/vdir (B, N), tail (B, N, 3), ...
      balls: BallState: pos (B, M, 2), v/vdir (B, M).
      order: (B, N) int32 fish indices in ``TeamsRef`` order per match.
      obstacles: static obstacles or None (rectangles and round obstacles, any number of each).
      ball_radii: (M,) static ``RadiusMm`` per ball (None: ``params.ball_radius``).
      gating: "compact" (default), "cond" or "select" (see the module docstring); results are identical.
      capacity: columns per compaction chunk (default :func:`default_capacity`).
      sub_gates: gate fish-fish and fish-ball stages on the body/tail circles too, not only the root circle
        (results are identical; False only to measure what it saves, benchmarks/bench_collisions.py).
      pair_blocks: run a fish-fish stage's first detection block by block (body/tail x body/tail part
        groups), each block only on the columns whose block gate is open (with sub_gates); False: all 64
        part pairs on every root-gated column. Results are identical.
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
              bvd=jnp.moveaxis(balls.vdir.astype(F32), 0, -1), fb=zn, ff=zn, fp=zn, fo=zn, bf=zm, bo=zm,
              ab=jnp.zeros((bsz,), bool))
    st.update(zip(("bcx", "bcz", "tcx", "tcz"), _held_centres(params.fish, st["gx"], st["gz"], st["gth"],
                                                            st["t0"], st["t1"], st["t2"])))
    st = _pass(params, st, _obstacles_of(obstacles), jnp.asarray(radii, I32).reshape(m), gating, cap, sub_gates,
               pair_blocks and sub_gates)
    fish = fish.replace(pos=jnp.stack([back(st["x"]), back(st["z"])], -1), theta=back(st["th"]),
                        vdir=back(st["vd"]))
    balls = balls.replace(pos=jnp.moveaxis(jnp.stack([st["bx"], st["bz"]], 1), -1, 0),
                          v=jnp.moveaxis(st["bv"], -1, 0), vdir=jnp.moveaxis(st["bvd"], -1, 0))
    contacts = Contacts(fish_ball=back(st["fb"]), fish_fish=back(st["ff"]), fish_pool=back(st["fp"]),
                        fish_obstacle=back(st["fo"]), ball_fish=jnp.moveaxis(st["bf"], -1, 0),
                        polygon_pos=jnp.stack([back(st["gx"]), back(st["gz"])], -1),
                        polygon_theta=back(st["gth"]), polygon_tail=fish.tail.astype(F32),
                        ball_obstacle=jnp.moveaxis(st["bo"], -1, 0), aborted=st["ab"])
    return fish, balls, contacts
