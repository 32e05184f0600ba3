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


def fish_orientation(geom: FishGeometry, theta: jax.Array, tail0: jax.Array, tail1: jax.Array,
                     tail2: jax.Array) -> dict[str, jax.Array]:
    """The pose-independent half of ``CalculateFishPostion``: every term that depends on theta and the tail only.

    All the trigonometry lives here, so a fish that only translates (rollbacks, in-place corrections) can reuse
    it; :func:`fish_points` adds the position in the original's operation order.

    Args: theta, tail0, tail1, tail2: float32 [rad], any common shape S.
    Returns: dict of float32 arrays of shape S (``mirrored`` is bool).
    """
    f32 = np.float32  # compile-time constants (jnp scalars would be traced under jit)
    bl, bw, hl = f32(geom.body_length), f32(geom.body_width), geom.head_length
    t1, t2, t3 = (f32(x) for x in geom.tail_joint_lengths)
    hs = _fsin(theta) / F32(2)  # halfSinTheta
    hc = _fcos(theta) / F32(2)
    o: dict[str, jax.Array] = {"hs": hs, "hc": hc, "xbh": hc * bl, "zbh": hs * bl}
    o["blhc"], o["blhs"] = bl * hc, bl * hs
    o["bwhs"], o["bwhc"] = bw * hs, bw * hc
    th1, th2, th3 = theta + tail0, theta + tail1, theta + tail2
    # (float)(Math.Cos(theta + a) * T): product in double, then rounded once.
    o["xt1"] = (jnp.cos(th1.astype(F64)) * float(t1)).astype(F32)
    o["zt1"] = (jnp.sin(th1.astype(F64)) * float(t1)).astype(F32)
    o["xt2"] = (jnp.cos(th2.astype(F64)) * float(t2)).astype(F32)
    o["zt2"] = (jnp.sin(th2.astype(F64)) * float(t2)).astype(F32)
    o["xt3"] = (jnp.cos(th3.astype(F64)) * float(t3)).astype(F32)
    o["zt3"] = (jnp.sin(th3.astype(F64)) * float(t3)).astype(F32)
    half_pi_d = float(np.float32(np.pi)) * 0.5  # (float)Math.PI * 0.5, in double
    hw = (t1 * F32(0.29568) * F32(0.9), t1 * F32(0.274176) * F32(0.8), t2 * F32(0.25704) * F32(0.9),
          t2 * F32(0.2142) * F32(0.7), t3 * F32(0.12852) * F32(0.9), t3 * F32(0.12852) * F32(0.7))
    for k, a in enumerate((tail0, tail1, tail2)):
        ang = ((a + theta).astype(F64) - half_pi_d).astype(F32)
        c, s = _fcos(ang), _fsin(ang)
        for h in (0, 1):
            o[f"ox{k}{h}"], o[f"oz{k}{h}"] = hw[2 * k + h] * c, hw[2 * k + h] * s
    hund = F32(100)
    o["h100hs"], o["h100hc"] = hund * hs, hund * hc
    o["h50hs"], o["h50hc"] = hund * hs / F32(2), hund * hc / F32(2)
    head2 = F32(hl * 2)
    o["headhc"], o["headhs"] = head2 * hc, head2 * hs
    for k in (1.3, 1.6, 1.8, 2.0):
        kk = F32(k)
        o[f"xk{k}"], o[f"zk{k}"] = o["xt3"] * kk, o["zt3"] * kk
    tail_angle = theta + tail2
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
    o["mirrored"] = mirrored
    o["d4hst"], o["d4hct"] = d4 * hst, d4 * hct
    o["d3hst"], o["d3hct"] = d3 * hst, d3 * hct
    o["f30hs"], o["f20hc"] = F32(30) * hs, F32(20) * hc
    o["r2hc"], o["r2hs"] = F32(geom.root_radius * 2) * hc, F32(geom.root_radius * 2) * hs
    o["b2hc"], o["b2hs"] = F32(geom.body_radius * 2) * hc, F32(geom.body_radius * 2) * hs
    return o


Pt = tuple[jax.Array, jax.Array]


def fish_points(px: jax.Array, pz: jax.Array, o: dict[str, jax.Array]) -> dict[str, Pt]:
    """The pose-dependent half of ``CalculateFishPostion``: named (x, z) points from the position [mm].

    Args: px, pz: float32 [mm] of shape S; o: :func:`fish_orientation` of shape S (or broadcastable).
    Returns: dict of (x, z) float32 pairs: the polygon vertices (``p1``, ``ahead``, ...), ``root``, ``body``,
      ``tail`` (circle centres), in the original's operation order.
    """
    p: dict[str, Pt] = {}
    p2x, p2z = px + o["blhc"], pz + o["blhs"]
    p["p1"] = (p2x + o["bwhs"], p2z - o["bwhc"])
    p["p3"] = (p2x - o["bwhs"], p2z + o["bwhc"])
    p4 = (px - o["bwhs"], pz + o["bwhc"])
    p8 = (px + o["bwhs"], pz - o["bwhc"])
    p6x, p6z = px - o["blhc"], pz - o["blhs"]
    p5 = (p6x - o["bwhs"], p6z + o["bwhc"])
    p7 = (p6x + o["bwhs"], p6z - o["bwhc"])
    p["p4"], p["p8"], p["p5"], p["p7"] = p4, p8, p5, p7
    three, five, six, one = F32(3), F32(5), F32(6), F32(1)
    p1 = p["p1"]
    p3 = p["p3"]
    p11 = tuple((p1[k] * three + p8[k] * three) / six for k in (0, 1))
    p12 = tuple((p3[k] * three + p4[k] * three) / six for k in (0, 1))
    p13 = tuple((p4[k] * five + p5[k] * one) / six for k in (0, 1))
    p14 = tuple((p8[k] * five + p7[k] * one) / six for k in (0, 1))
    p["p11"], p["p12"], p["p13"], p["p14"] = p11, p12, p13, p14
    p21 = (px - o["xbh"], pz - o["zbh"])
    p22 = (p21[0] - o["xt1"], p21[1] - o["zt1"])
    p23 = (p22[0] - o["xt2"], p22[1] - o["zt2"])
    p24 = (p23[0] - o["xt3"], p23[1] - o["zt3"])

    def off(q: Pt, k: int, h: int) -> tuple[Pt, Pt]:
        ox, oz = o[f"ox{k}{h}"], o[f"oz{k}{h}"]
        return (q[0] + ox, q[1] + oz), (q[0] - ox, q[1] - oz)

    p["p411"], p["p412"] = off(p21, 0, 0)
    p["p413"], p["p414"] = off(p22, 0, 1)
    p["p421"], p["p422"] = off(p22, 1, 0)
    p["p423"], p["p424"] = off(p23, 1, 1)
    p["p431"], p["p432"] = off(p23, 2, 0)
    p["p433"], p["p434"] = off(p24, 2, 1)
    lfc1 = (p14[0] + o["h100hs"], p14[1] - o["h100hc"])
    lfc2 = (p7[0] + o["h50hs"], p7[1] - o["h50hc"])
    rfc1 = (p13[0] - o["h100hs"], p13[1] + o["h100hc"])
    rfc2 = (p5[0] - o["h50hs"], p5[1] + o["h50hc"])
    ahead = (p2x + o["headhc"], p2z + o["headhs"])
    p["ahead"] = ahead

    def axis(k: float) -> Pt:
        return (p23[0] - o[f"xk{k}"], p23[1] - o[f"zk{k}"])

    ax3, ax4 = axis(1.8), axis(2.0)
    m = o["mirrored"]
    ax3s = (jnp.where(m, ax4[0], ax3[0]), jnp.where(m, ax4[1], ax3[1]))
    ax4s = (jnp.where(m, ax3[0], ax4[0]), jnp.where(m, ax3[1], ax4[1]))
    p["fin_left"] = (ax4s[0] + o["d4hst"], ax4s[1] - o["d4hct"])
    p["fin_right"] = (ax3s[0] - o["d3hst"], ax3s[1] + o["d3hct"])
    p["fin_mid"] = (ax3[0] + o["f30hs"], ax3[1] - o["f20hc"])
    half = F32(0.5)
    p["lp0"] = ((lfc1[0] + lfc2[0]) * half, (lfc1[1] + lfc2[1]) * half)
    p["lp1"] = ((p14[0] + lfc2[0]) / F32(2), (p14[1] + lfc1[1]) / F32(2))
    p["rp0"] = ((rfc1[0] + rfc2[0]) * half, (rfc1[1] + rfc2[1]) * half)
    p["rp1"] = ((p13[0] + rfc2[0]) / F32(2), (p13[1] + rfc1[1]) / F32(2))
    p["root"] = (ahead[0] - o["r2hc"], ahead[1] - o["r2hs"])
    p["body"] = (ahead[0] - o["b2hc"], ahead[1] - o["b2hs"])
    third = F32(1) / F32(3)
    p["tail"] = ((p23[0] - p22[0]) * third + p22[0], (p23[1] - p22[1]) * third + p22[1])
    return p


# Vertex names of each part polygon (true vertices; padded to 5 by repeating the last) and of the hull.
PART_VERTS: tuple[tuple[str, ...], ...] = (
    ("p1", "ahead", "p3", "p5", "p7"),
    ("lp0", "lp1", "p14", "p11"),
    ("rp0", "rp1", "p13", "p12"),
    ("p412", "p411", "p413", "p414"),
    ("p422", "p421", "p423", "p424"),
    ("p432", "p431", "p433", "p434"),
    ("fin_left", "fin_mid", "p434"),
    ("fin_right", "fin_mid", "p433"),
)
HULL_VERTS: tuple[str, ...] = ("ahead", "p1", "lp0", "fin_left", "fin_right", "rp0", "p3")


def fish_shape(geom: FishGeometry, pos: jax.Array, theta: jax.Array, tail: jax.Array) -> FishShape:
    """Build the collision polygons of N fish, as ``CalculateFishPostion`` does.

    Args:
      pos: (N, 2) float32 [mm]. theta: (N,) float32 [rad]. tail: (N, 3) float32 [rad] joint angles.
    """
    o = fish_orientation(geom, theta, tail[:, 0], tail[:, 1], tail[:, 2])
    p = fish_points(pos[:, 0], pos[:, 1], o)

    def pt(name: str) -> jax.Array:
        return jnp.stack(p[name], -1)

    def poly(names: tuple[str, ...]) -> jax.Array:
        names = names + (names[-1],) * (MAX_VERTS - len(names))
        return jnp.stack([pt(n) for n in names], axis=1)  # (N, 5, 2)

    parts = jnp.stack([poly(v) for v in PART_VERTS], axis=1)
    hull = jnp.stack([pt(n) for n in HULL_VERTS], axis=1)
    return FishShape(parts=parts.astype(F32), hull=hull.astype(F32), root_center=pt("root").astype(F32),
                     body_center=pt("body").astype(F32), tail_center=pt("tail").astype(F32))


def shape_of(params: Params, fish: FishState) -> FishShape:
    """:func:`fish_shape` for a :class:`FishState` (its pose and current tail angles)."""
    return fish_shape(params.fish, fish.pos, fish.theta, fish.tail)
