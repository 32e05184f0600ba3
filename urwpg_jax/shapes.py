"""Fish shape: tail animation and the collision polygons of ``RoboFish.CalculateFishPostion`` (spec 2.7-2.8).

The original computes these in a mix of float32 and double (``(float)Math.Cos(double)``, ``float * int``);
each step below follows it so the vertices match bit for bit. XNA's ``Vector3 / f`` multiplies by the
reciprocal, which matters for the tail-circle centre (``/ 3``).

Part order in :attr:`FishShape.parts` (padded to 5 vertices by repeating the last one):
``PART_NAMES`` = body (5), left pectoral (4), right pectoral (4), tail1 (4), tail2 (4), tail3 (4),
left caudal (3), right caudal (3).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from .params import FishGeometry, Params
from .state import F32, I32, FishState

F64 = jnp.float64

PART_NAMES: tuple[str, ...] = (
    "body", "left_pectoral", "right_pectoral", "tail1", "tail2", "tail3", "left_caudal", "right_caudal",
)
PART_SIZES: tuple[int, ...] = (5, 4, 4, 4, 4, 4, 3, 3)
BODY, LEFT_PECTORAL, RIGHT_PECTORAL, TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL = range(8)
MAX_VERTS = 5

# DeflectionAngleOfJoint1 tables (spec 2.8).
_AMP_C = np.array([0.1, 0.15, 0.2, 0.25, 0.3, 0.35] + [0.3] * 10, dtype=np.float32)
_AMP_J = np.array([10, 10, 8], dtype=np.float32)
_FREQ_HZ = np.array(
    [0, .375, .5, .625, .75, .875, 1.0, 1.125, 1.5, 1.625, 1.75, 1.875, 2.0, 2.125, 2.125, 2.125], dtype=np.float32
)
_LAG = np.array([0, 80, 59], dtype=np.float64)  # integers added to a radian argument, as in the original
_TURN_S = np.array([-1, -.9, -.8, -.7, -.5, -.3, -.1, 0, .1, .2, .3, .5, .7, .8, .9, 1], dtype=np.float32)
_TURN_J = np.array([1, .85, .4], dtype=np.float32)
_AMPLITUDE = (_AMP_C[:, None] * np.float32(20) + _AMP_J[None, :]).astype(np.float32)  # (16, 3) degrees
_TURN = ((np.float32(60) * _TURN_S)[:, None] * _TURN_J[None, :]).astype(np.float32)  # (16, 3) degrees


def tail_angles(target_vcode: jax.Array, target_tcode: jax.Array, cycle: jax.Array, ms_per_cycle: int,
                init_phase: jax.Array, clear: jax.Array | bool = False) -> jax.Array:
    """``DeflectionAngleOfJoint1``: the three tail-joint angles the animation sets each cycle.

    ``out[i] = rad(A[v, 2-i] * sin(2 pi f[v] t + phase + lag[i]) - Turn[tc, 2-i] * 0.4) * 1.2``, t in s.

    Args:
      target_vcode, target_tcode: (N,) int32 the fish's ``TargetTactic``.
      cycle: () int32 ``TotalSeconds*1000/MsPerCycle - RemainingCycles``.
      init_phase: (N,) float32. clear: straighten the tail (``IsPauseNeeded``), all angles 0.
    Returns: (N, 3) float32 [rad] ``TailToBodyAngle1..3``.
    """
    v = jnp.asarray(target_vcode, I32)
    tc = jnp.asarray(target_tcode, I32)
    t = (jnp.asarray(cycle).astype(F32) * F32(ms_per_cycle) / F32(1000)).astype(F64)
    amp = jnp.asarray(_AMPLITUDE)[v][:, ::-1]  # (N, 3): joint i uses column 2 - i
    turn = jnp.asarray(_TURN)[tc][:, ::-1]
    freq = jnp.asarray(_FREQ_HZ)[v].astype(F64)
    arg = (2 * np.pi * freq * t)[:, None] + jnp.asarray(init_phase, F32).astype(F64)[:, None] + _LAG[None, :]
    sn = jnp.sin(arg).astype(F32)
    deg = amp * sn - turn * F32(0.4)
    out = deg * F32(0.0174532924) * F32(1.2)
    return jnp.where(jnp.asarray(clear), F32(0), out).astype(F32)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FishShape:
    """Collision geometry of N fish (``RoboFish`` polygon lists and bounding circles).

    Attributes:
      parts: (N, 8, 5, 2) float32 [mm] part polygons in ``PART_NAMES`` order, padded by repeating the last
        vertex (true sizes in ``PART_SIZES``).
      hull: (N, 7, 2) float32 [mm] ``PolygonVertices``: head tip, head-left, left pectoral tip, left caudal
        tip, right caudal tip, right pectoral tip, head-right. ``hull[:, 0]`` is the head point.
      root_center, body_center, tail_center: (N, 2) float32 [mm] bounding-circle centres (radii in
        :class:`~urwpg_jax.params.FishGeometry`).
    """

    parts: jax.Array
    hull: jax.Array
    root_center: jax.Array
    body_center: jax.Array
    tail_center: jax.Array

    @property
    def head(self) -> jax.Array:
        """(N, 2) ``PolygonVertices[0]``, the head tip."""
        return self.hull[:, 0]


def _fcos(a: jax.Array) -> jax.Array:
    return jnp.cos(a.astype(F64)).astype(F32)


def _fsin(a: jax.Array) -> jax.Array:
    return jnp.sin(a.astype(F64)).astype(F32)


def fish_shape(geom: FishGeometry, pos: jax.Array, theta: jax.Array, tail: jax.Array) -> FishShape:
    """Build the collision polygons of N fish, as ``CalculateFishPostion`` does.

    Args:
      pos: (N, 2) float32 [mm]. theta: (N,) float32 [rad]. tail: (N, 3) float32 [rad] joint angles.
    """
    f32 = np.float32  # compile-time constants (jnp scalars would be traced under jit)
    bl, bw, hl = f32(geom.body_length), f32(geom.body_width), geom.head_length
    t1, t2, t3 = (f32(x) for x in geom.tail_joint_lengths)
    px, pz = pos[:, 0], pos[:, 1]
    hs = _fsin(theta) / F32(2)  # halfSinTheta
    hc = _fcos(theta) / F32(2)
    xbh, zbh = hc * bl, hs * bl

    def pt(x: jax.Array, z: jax.Array) -> jax.Array:
        return jnp.stack([x, z], -1)

    p2x, p2z = px + bl * hc, pz + bl * hs
    p1 = pt(p2x + bw * hs, p2z - bw * hc)
    p3 = pt(p2x - bw * hs, p2z + bw * hc)
    p4 = pt(px - bw * hs, pz + bw * hc)
    p8 = pt(px + bw * hs, pz - bw * hc)
    p6x, p6z = px - bl * hc, pz - bl * hs
    p5 = pt(p6x - bw * hs, p6z + bw * hc)
    p7 = pt(p6x + bw * hs, p6z - bw * hc)
    three, five, six = F32(3), F32(5), F32(6)
    p11 = (p1 * three + p8 * three) / six
    p12 = (p3 * three + p4 * three) / six
    p13 = (p4 * five + p5 * F32(1)) / six
    p14 = (p8 * five + p7 * F32(1)) / six

    th1 = theta + tail[:, 0]
    th2 = theta + tail[:, 1]
    th3 = theta + tail[:, 2]
    # (float)(Math.Cos(theta + a) * T): product in double, then rounded once.
    xt1 = (jnp.cos(th1.astype(F64)) * float(t1)).astype(F32)
    zt1 = (jnp.sin(th1.astype(F64)) * float(t1)).astype(F32)
    xt2 = (jnp.cos(th2.astype(F64)) * float(t2)).astype(F32)
    zt2 = (jnp.sin(th2.astype(F64)) * float(t2)).astype(F32)
    xt3 = (jnp.cos(th3.astype(F64)) * float(t3)).astype(F32)
    zt3 = (jnp.sin(th3.astype(F64)) * float(t3)).astype(F32)
    p21 = pt(px - xbh, pz - zbh)
    p22 = pt(px - xbh - xt1, pz - zbh - zt1)
    p23 = pt(px - xbh - xt1 - xt2, pz - zbh - zt1 - zt2)
    p24 = pt(px - xbh - xt1 - xt2 - xt3, pz - zbh - zt1 - zt2 - zt3)

    half_pi_d = float(np.float32(np.pi)) * 0.5  # (float)Math.PI * 0.5, in double
    ups = []
    for a in (tail[:, 0], tail[:, 1], tail[:, 2]):
        ang = ((a + theta).astype(F64) - half_pi_d).astype(F32)
        ups.append((_fcos(ang), _fsin(ang)))
    (c1, s1), (c2, s2), (c3, s3) = ups
    hw1a = t1 * F32(0.29568) * F32(0.9)
    hw1b = t1 * F32(0.274176) * F32(0.8)
    hw2a = t2 * F32(0.25704) * F32(0.9)
    hw2b = t2 * F32(0.2142) * F32(0.7)
    hw3a = t3 * F32(0.12852) * F32(0.9)
    hw3b = t3 * F32(0.12852) * F32(0.7)

    def off(p: jax.Array, hw: jax.Array, c: jax.Array, s: jax.Array, sign: int) -> jax.Array:
        if sign > 0:
            return pt(p[:, 0] + hw * c, p[:, 1] + hw * s)
        return pt(p[:, 0] - hw * c, p[:, 1] - hw * s)

    p411, p412 = off(p21, hw1a, c1, s1, 1), off(p21, hw1a, c1, s1, -1)
    p413, p414 = off(p22, hw1b, c1, s1, 1), off(p22, hw1b, c1, s1, -1)
    p421, p422 = off(p22, hw2a, c2, s2, 1), off(p22, hw2a, c2, s2, -1)
    p423, p424 = off(p23, hw2b, c2, s2, 1), off(p23, hw2b, c2, s2, -1)
    p431, p432 = off(p23, hw3a, c3, s3, 1), off(p23, hw3a, c3, s3, -1)
    p433, p434 = off(p24, hw3b, c3, s3, 1), off(p24, hw3b, c3, s3, -1)

    hund = F32(100)
    lfc1 = pt(p14[:, 0] + hund * hs, p14[:, 1] - hund * hc)
    lfc2 = pt(p7[:, 0] + hund * hs / F32(2), p7[:, 1] - hund * hc / F32(2))
    rfc1 = pt(p13[:, 0] - hund * hs, p13[:, 1] + hund * hc)
    rfc2 = pt(p5[:, 0] - hund * hs / F32(2), p5[:, 1] + hund * hc / F32(2))
    head2 = F32(hl * 2)
    ahead = pt(p2x + head2 * hc, p2z + head2 * hs)

    def axis(k: float) -> jax.Array:
        kk = F32(k)
        return pt(px - xbh - xt1 - xt2 - xt3 * kk, pz - zbh - zt1 - zt2 - zt3 * kk)

    ax1, ax2, ax3, ax4 = axis(1.3), axis(1.6), axis(1.8), axis(2.0)
    tail_angle = theta + tail[:, 2]
    two_pi_f = F32(np.float32(np.pi) * np.float32(2))
    ta64 = tail_angle.astype(F64)
    tail_angle = jnp.where(ta64 < -np.pi, tail_angle + two_pi_f,
                           jnp.where(ta64 > np.pi, tail_angle - two_pi_f, tail_angle))
    scale = jnp.abs(jnp.cos(tail_angle.astype(F64))).astype(F32)
    hst = _fsin(tail_angle) / F32(2) * scale
    hct = _fcos(tail_angle) / F32(2) * scale
    mirrored = jnp.abs(tail_angle.astype(F64)) > np.pi / 2
    d3 = jnp.where(mirrored, F32(100), F32(70))
    d4 = jnp.where(mirrored, F32(70), F32(100))
    ax3s = jnp.where(mirrored[:, None], ax4, ax3)
    ax4s = jnp.where(mirrored[:, None], ax3, ax4)
    fin_left = pt(ax4s[:, 0] + d4 * hst, ax4s[:, 1] - d4 * hct)
    fin_right = pt(ax3s[:, 0] - d3 * hst, ax3s[:, 1] + d3 * hct)
    fin_mid = pt(ax3[:, 0] + F32(30) * hs, ax3[:, 1] - F32(20) * hc)

    lp0 = (lfc1 + lfc2) * F32(0.5)
    lp1 = pt((p14[:, 0] + lfc2[:, 0]) / F32(2), (p14[:, 1] + lfc1[:, 1]) / F32(2))
    rp0 = (rfc1 + rfc2) * F32(0.5)
    rp1 = pt((p13[:, 0] + rfc2[:, 0]) / F32(2), (p13[:, 1] + rfc1[:, 1]) / F32(2))

    def poly(*vs: jax.Array) -> jax.Array:
        vs = vs + (vs[-1],) * (MAX_VERTS - len(vs))
        return jnp.stack(vs, axis=1)  # (N, 5, 2)

    parts = jnp.stack(
        [
            poly(p1, ahead, p3, p5, p7),
            poly(lp0, lp1, p14, p11),
            poly(rp0, rp1, p13, p12),
            poly(p412, p411, p413, p414),
            poly(p422, p421, p423, p424),
            poly(p432, p431, p433, p434),
            poly(fin_left, fin_mid, p434),
            poly(fin_right, fin_mid, p433),
        ],
        axis=1,
    )
    hull = jnp.stack([ahead, p1, lp0, fin_left, fin_right, rp0, p3], axis=1)
    r2 = F32(geom.root_radius * 2)
    b2 = F32(geom.body_radius * 2)
    root = pt(ahead[:, 0] - r2 * hc, ahead[:, 1] - r2 * hs)
    body = pt(ahead[:, 0] - b2 * hc, ahead[:, 1] - b2 * hs)
    tail_c = (p23 - p22) * (F32(1) / F32(3)) + p22
    return FishShape(parts=parts.astype(F32), hull=hull.astype(F32), root_center=root.astype(F32),
                     body_center=body.astype(F32), tail_center=tail_c.astype(F32))


def shape_of(params: Params, fish: FishState) -> FishShape:
    """:func:`fish_shape` for a :class:`FishState` (its pose and current tail angles)."""
    return fish_shape(params.fish, fish.pos, fish.theta, fish.tail)
