"""Collision primitives of ``Common/CollisionDetection.cs`` (spec 5.2), float32 in the original's operation order.

Vectors are split into their x and z components (the original's Y is always 0, and ``a.Y*b.Y`` adds an exact 0).
XNA's ``Length``/``Normalize`` are ``(float)sqrt((double)(x*x + z*z))`` and a multiply by ``1f/len``; the original
always guards ``Normalize`` with ``Length() != 0``, so a zero vector stays zero (no NaN).

Functions take leading batch dimensions (``...``), so one call tests many pairs at once.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

F32 = jnp.float32
F64 = jnp.float64
I32 = jnp.int32
INF = np.float32(np.inf)


def unhoisted(i: jax.Array) -> jax.Array:
    """i (an integer scalar, unchanged), through a 2-element sort, to keep the loop it is in out of one kernel.

    XLA's small-while-loop pass (``_xla_setup``) compiles every loop touching few bytes into one kernel, but
    never a loop holding a sort. That is what the collision pass wants for its inner loops (SAT axes,
    polygon edges, parts), not for its fish and chunk loops: at a small batch those are small too, and one
    kernel for the whole pass takes far longer to compile (a B=8 rollout: 43 s instead of 18 s; the
    one-match reference step 50 s instead of 24 s). Small scatters are expanded into loops first, so they
    do not stop it.
    """
    return jnp.sort(jnp.stack([i, i]))[0]


def length(x: jax.Array, z: jax.Array) -> jax.Array:
    """``Vector3.Length()``: float32 [mm], any shape."""
    return jnp.sqrt(x * x + z * z)


def normalize(x: jax.Array, z: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``if (v.Length() != 0) v.Normalize()``: unit vector, or the zero vector unchanged."""
    n = length(x, z)
    ok = n != 0
    k = F32(1) / jnp.where(ok, n, F32(1))
    return jnp.where(ok, x * k, x), jnp.where(ok, z * k, z)


def dot(ax: jax.Array, az: jax.Array, bx: jax.Array, bz: jax.Array) -> jax.Array:
    """``Vector3.Dot`` in the x-z plane."""
    return ax * bx + az * bz


def clamp_unit(c: jax.Array) -> jax.Array:
    """The original's ``if (c > 1) c = 1; else if (c < -1) c = -1`` before every ``Math.Acos``."""
    return jnp.where(c > 1, F32(1), jnp.where(c < -1, F32(-1), c))


def acos_d(c: jax.Array) -> jax.Array:
    """``Math.Acos((double)c)`` as a float64 (callers round to float32 where the original does)."""
    return jnp.arccos(c.astype(F64))


def center(poly: jax.Array, n: int) -> jax.Array:
    """``CollisionModelPolygon.Center``: running float32 sum of the first n vertices, divided by n.

    Args: poly: (..., V, 2) float32 with V >= n. Returns: (..., 2).
    """
    s = poly[..., 0, :]
    for i in range(1, n):
        s = s + poly[..., i, :]
    return s / F32(n)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Hit:
    """A ``CollisionDetectionResult`` (zeros where there is no hit, as the default struct).

    Attributes:
      hit: (...,) bool ``Intersect``.
      normal: (..., 2) float32 ``NormalAxis`` (unit, or zero).
      mtv: (..., 2) float32 [mm] ``MinimumTranslationVector``.
      action: (..., 2) float32 [mm] ``ActionPoint``.
    """

    hit: jax.Array
    normal: jax.Array
    mtv: jax.Array
    action: jax.Array

    @staticmethod
    def none(shape: tuple[int, ...] = ()) -> Hit:
        z2 = jnp.zeros(shape + (2,), F32)
        return Hit(hit=jnp.zeros(shape, bool), normal=z2, mtv=z2, action=z2)

    def where(self, cond: jax.Array, other: Hit) -> Hit:
        """``cond ? self : other`` leaf by leaf (cond broadcasts over the last axis of vectors)."""
        c2 = cond[..., None]
        return Hit(hit=jnp.where(cond, self.hit, other.hit), normal=jnp.where(c2, self.normal, other.normal),
                   mtv=jnp.where(c2, self.mtv, other.mtv), action=jnp.where(c2, self.action, other.action))


def _finish(hit: jax.Array, nx: jax.Array, nz: jax.Array, depth: jax.Array, px: jax.Array, pz: jax.Array) -> Hit:
    zero = F32(0)
    depth = jnp.where(hit, depth, zero)
    nx, nz = jnp.where(hit, nx, zero), jnp.where(hit, nz, zero)
    mx, mz = nx * depth, nz * depth
    return Hit(hit=hit, normal=jnp.stack([nx, nz], -1), mtv=jnp.stack([mx, mz], -1),
               action=jnp.stack([jnp.where(hit, px, zero), jnp.where(hit, pz, zero)], -1))


def edge_mask(n: int, width: int = 5) -> np.ndarray:
    """Static (width,) mask of the real edges of an n-gon padded to ``width`` by repeating its last vertex.

    Padded edge i is ``p[i+1] - p[i]`` (wrapping), so edges 0..n-2 and the closing edge ``width-1`` are real
    and edges n-1..width-2 are the zero edges the padding adds; they keep the original's edge order.
    """
    m = np.zeros(width, bool)
    m[: n - 1] = True
    m[width - 1] = True
    return m


def sat(pa: jax.Array, pb: jax.Array, mask_a: jax.Array, mask_b: jax.Array, ca: jax.Array, cb: jax.Array,
        static: bool) -> Hit:
    """``CollisionBetweenTwoPolygons(A, B, static)``: separating axes over every edge normal of A then B.

    An axis overlaps when ``minB - maxA <= 0`` (or ``minA - maxB <= 0``; equality counts); the smallest overlap
    wins (strict ``<``, first axis on ties) and its normal is flipped to point B -> A (``(cA - cB) . N >= 0``).
    The action point is the contact vertex plus the MTV if B is static; otherwise the MTV times ``1 / 2``,
    which is C# integer division, so 0.

    Args:
      pa, pb: (..., V, 2) float32 [mm] padded polygons (last vertex repeated; V = 5 in practice).
      mask_a, mask_b: (..., V) bool real-edge masks (:func:`edge_mask`); a padding edge is skipped.
      ca, cb: (..., 2) float32 vertex means of the true vertices (:func:`center`).
      static: B is static (goal block, obstacle).
    Returns: :class:`Hit` with batch shape (...,).
    """
    v = pa.shape[-2]
    ax_, az_ = pa[..., 0], pa[..., 1]
    bx_, bz_ = pb[..., 0], pb[..., 1]
    dcx, dcz = ca[..., 0] - cb[..., 0], ca[..., 1] - cb[..., 1]
    batch = ax_.shape[:-1]
    alive = jnp.ones(batch, bool)
    best = jnp.full(batch, INF, F32)
    nx = jnp.zeros(batch, F32)
    nz = jnp.zeros(batch, F32)
    cpx = jnp.zeros(batch, F32)
    cpz = jnp.zeros(batch, F32)
    for e in range(2 * v):
        px, pz, m = (ax_, az_, mask_a) if e < v else (bx_, bz_, mask_b)
        i = e % v
        j = (i + 1) % v
        ex, ez = px[..., j] - px[..., i], pz[..., j] - pz[..., i]
        axx, axz = normalize(-ez, ex)
        da = axx[..., None] * ax_ + axz[..., None] * az_
        db = axx[..., None] * bx_ + axz[..., None] * bz_
        ia_min, ia_max = jnp.argmin(da, -1), jnp.argmax(da, -1)  # first occurrence, as the strict < / > scan
        min_a = jnp.min(da, -1)
        max_a = jnp.max(da, -1)
        min_b = jnp.min(db, -1)
        max_b = jnp.max(db, -1)
        case1 = min_a < min_b
        gap = jnp.where(case1, min_b - max_a, min_a - max_b)
        over = gap <= 0
        idx = jnp.where(case1, ia_max, ia_min)
        ptx = jnp.take_along_axis(ax_, idx[..., None], -1)[..., 0]
        ptz = jnp.take_along_axis(az_, idx[..., None], -1)[..., 0]
        real = m[..., i]
        g = jnp.abs(gap)
        upd = real & alive & over & (g < best)
        flip = dot(dcx, dcz, axx, axz) < 0
        best = jnp.where(upd, g, best)
        nx = jnp.where(upd, jnp.where(flip, -axx, axx), nx)
        nz = jnp.where(upd, jnp.where(flip, -axz, axz), nz)
        cpx = jnp.where(upd, ptx, cpx)
        cpz = jnp.where(upd, ptz, cpz)
        alive = alive & (over | ~real)
    out = _finish(alive, nx, nz, best, cpx, cpz)
    if static:
        action = out.mtv + out.action
    else:
        action = out.action + out.mtv * F32(0)
    return dataclasses.replace(out, action=jnp.where(alive[..., None], action, F32(0)))


def poly_circle(poly: jax.Array, n: int, c: jax.Array, radius: int | jax.Array, static: bool) -> Hit:
    """``CollisionBetweenPolygonAndCircle(poly, ball, static)`` for a polygon of exactly n vertices.

    Edge by edge: if the centre lies in the Voronoi region of the edge's end vertex (angles via acos, in
    double) and ``(int)dist <= R``, it is a hit along centre - vertex with depth R - dist, and the scan stops.
    A vertex region that misses leaves ``Intersect`` false for that edge and the scan goes on (so the last edge
    decides). Otherwise the edge normal is a SAT axis; a gap ends the scan with no hit. The normal is flipped to
    point circle -> polygon; the action point is centre - MTV (static) or centre - MTV/2.

    Args:
      poly: (..., V, 2) float32 [mm] with V >= n (only the first n vertices are used).
      c: (..., 2) float32 [mm] circle centre. radius: int [mm] (a traced int32 for obstacles).
    Returns: :class:`Hit` with batch shape (...,).
    """
    px, pz = poly[..., :n, 0], poly[..., :n, 1]
    cx, cz = c[..., 0], c[..., 1]
    batch = cx.shape
    rf = jnp.asarray(radius).astype(F32)
    done = jnp.zeros(batch, bool)
    inter = jnp.zeros(batch, bool)
    best = jnp.full(batch, INF, F32)
    nx = jnp.zeros(batch, F32)
    nz = jnp.zeros(batch, F32)
    qx = jnp.zeros(batch, F32)
    qz = jnp.zeros(batch, F32)
    edges = [(px[..., (i + 1) % n] - px[..., i], pz[..., (i + 1) % n] - pz[..., i]) for i in range(n)]
    for i in range(n):
        j = (i + 1) % n
        ex, ez = normalize(*edges[i])
        tx, tz = normalize(-edges[j][0], -edges[j][1])
        vx, vz = normalize(cx - px[..., j], cz - pz[..., j])
        ang_a = acos_d(clamp_unit(dot(ex, ez, vx, vz)))
        ang_b = acos_d(clamp_unit(dot(tx, tz, vx, vz)))
        ang_s = acos_d(clamp_unit(dot(ex, ez, tx, tz)))
        in_region = (ang_a <= ang_s) & (ang_b <= ang_s)
        dist = length(cx - px[..., j], cz - pz[..., j])
        vhit = jnp.trunc(dist).astype(I32) <= radius  # (int)distance <= RadiusMm
        # SAT on this edge's normal.
        axx, axz = normalize(-ez, ex)
        da = axx[..., None] * px + axz[..., None] * pz
        min_a, max_a = jnp.min(da, -1), jnp.max(da, -1)
        ia_min, ia_max = jnp.argmin(da, -1), jnp.argmax(da, -1)
        mnx, mnz = cx - axx * rf, cz - axz * rf
        mxx, mxz = cx + axx * rf, cz + axz * rf
        b0, b1 = dot(axx, axz, mnx, mnz), dot(axx, axz, mxx, mxz)
        min_b, max_b = jnp.minimum(b0, b1), jnp.maximum(b0, b1)
        case1 = min_a < min_b
        gap = jnp.where(case1, min_b - max_a, min_a - max_b)
        over = gap <= 0
        idx = jnp.where(case1, ia_max, ia_min)
        ptx = jnp.take_along_axis(px, idx[..., None], -1)[..., 0]
        ptz = jnp.take_along_axis(pz, idx[..., None], -1)[..., 0]
        g = jnp.abs(gap)
        live = ~done
        v_sel = live & in_region & vhit
        s_sel = live & ~in_region
        s_upd = s_sel & over & (g < best)
        vnx, vnz = normalize(cx - px[..., j], cz - pz[..., j])
        best = jnp.where(v_sel, rf - dist, jnp.where(s_upd, g, best))
        nx = jnp.where(v_sel, vnx, jnp.where(s_upd, axx, nx))
        nz = jnp.where(v_sel, vnz, jnp.where(s_upd, axz, nz))
        qx = jnp.where(v_sel, px[..., j], jnp.where(s_upd, ptx, qx))
        qz = jnp.where(v_sel, pz[..., j], jnp.where(s_upd, ptz, qz))
        inter = jnp.where(live, jnp.where(in_region, vhit, over), inter)
        done = done | v_sel | (s_sel & ~over)
    ctr = center(poly, n)
    flip = dot(ctr[..., 0] - cx, ctr[..., 1] - cz, nx, nz) < 0
    nx, nz = jnp.where(flip, -nx, nx), jnp.where(flip, -nz, nz)
    out = _finish(inter, nx, nz, best, qx, qz)
    half = out.mtv if static else out.mtv * F32(0.5)
    action = jnp.where(inter[..., None], c - half, F32(0))
    return dataclasses.replace(out, action=action)


def circle_circle(c1: jax.Array, r1: int | jax.Array, c2: jax.Array, r2: int | jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Distance test of two circles: (hit = dist <= r1 + r2, unit normal c1 - c2 (or 0), dist [mm])."""
    dx, dz = c1[..., 0] - c2[..., 0], c1[..., 1] - c2[..., 1]
    dist = length(dx, dz)
    nx, nz = normalize(dx, dz)
    return dist <= (r1 + r2), jnp.stack([nx, nz], -1), dist
