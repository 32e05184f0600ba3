"""The original's collision pass, ``Mission.ProcessCollision`` (spec 5), for one match.

Order (spec 5.1): ball-obstacle (rect, round), ball-ball, then for each fish f1 in ``TeamsRef`` order:
fish-rect obstacle, fish-round obstacle, fish-fish against later fish, fish-ball, fish-border; then
ball-border and ball-obstacle again. Everything updates in place, in that order.

Stale geometry (as the original): each fish's collision polygons are rebuilt only when a detector calls
``fish.CalculateFishPostion`` after one of its own corrections. Every ``CalculateFishPostion`` call in
``Mission.ProcessCollision`` goes through a fresh ``RoboFish`` (``roboFish.CalculateFishPostion(.., ref f1)``)
whose method writes the *fresh object's* fields, so it changes nothing on the fish: after the half-cycle
rollback the second detection still sees the polygons the first one left, and a response nudge, heading change
or wall clamp is not seen by later tests of the same cycle. The pass therefore carries, per fish, the pose its
polygons were built at (``_Pass.gpos/gth``); the detectors take it as optional ``gpos``/``gth`` arguments.
Inside the detectors the polygons are also copied before the corrections, as the original does.

The response formulas are those of ``URWPGSim2D.Core.CollisionResponse`` (spec 5.3-5.6), in its float32
operation order: velocities are split into normal and tangential parts through angles from ``acos``.

Exceptions: the original's fish / round-obstacle routine throws for most poses that pass its gates
(:func:`poly_round_obstacle`); its server then skips the rest of the cycle. The pass keeps what was done
before the throw, freezes every later stage (the fish's other tests, later fish, ball-border, the second
ball-obstacle stage) and sets ``Contacts.aborted`` (the engine then skips the rules and ``Draw``).

``params.physics == "clean"`` fixes four quirks (docs/physics.md): the ball direction sign after bounces, the
zero-normal response on fresh contacts, the always-positive spin and the ball-ball direction written to the
wrong ball; it also tests round obstacles with the polygon-circle test (no exception).
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from . import geometry as g
from .geometry import F32, F64, Hit
from .params import Params
from .shapes import (BODY, LEFT_CAUDAL, LEFT_PECTORAL, PART_SIZES, RIGHT_CAUDAL, RIGHT_PECTORAL, TAIL1, TAIL2,
                     TAIL3, fish_shape)
from .state import BallState, Contacts, FishState

# Fish-fish part pairs of DetectCollisionBetweenTwoFishes, in the original's order: (part of f1, part of f2,
# gate) with gate 0 body-body, 1 body1-tail2, 2 tail1-body2, 3 tail-tail.
FISH_PAIRS = np.array(
    [(1, 2, 0), (2, 1, 0), (1, 1, 0), (2, 2, 0), (0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0), (0, 2, 0),
     (1, 3, 1), (1, 4, 1), (1, 5, 1), (1, 6, 1), (1, 7, 1), (2, 3, 1), (2, 4, 1), (2, 5, 1), (2, 6, 1),
     (2, 7, 1), (0, 6, 1), (0, 7, 1), (0, 5, 1), (0, 4, 1), (0, 3, 1),
     (3, 1, 2), (4, 1, 2), (5, 1, 2), (6, 1, 2), (7, 1, 2), (3, 2, 2), (4, 2, 2), (5, 2, 2), (6, 2, 2),
     (7, 2, 2), (6, 0, 2), (7, 0, 2), (5, 0, 2), (4, 0, 2), (3, 0, 2),
     (5, 3, 3), (5, 4, 3), (5, 5, 3), (5, 6, 3), (5, 7, 3), (4, 3, 3), (4, 4, 3), (4, 5, 3), (4, 6, 3),
     (4, 7, 3), (3, 3, 3), (3, 4, 3), (3, 5, 3), (3, 6, 3), (3, 7, 3), (6, 3, 3), (6, 4, 3), (6, 5, 3),
     (6, 6, 3), (6, 7, 3), (7, 3, 3), (7, 4, 3), (7, 5, 3), (7, 6, 3), (7, 7, 3)],
    dtype=np.int32,
)
BORDER_PARTS = (TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL, BODY, LEFT_PECTORAL, RIGHT_PECTORAL)
BALL_BODY_PARTS = (BODY, LEFT_PECTORAL, RIGHT_PECTORAL)
BALL_TAIL_PARTS = (TAIL3, TAIL2, TAIL1, LEFT_CAUDAL, RIGHT_CAUDAL)
PART_EDGE_MASKS = np.stack([g.edge_mask(n) for n in PART_SIZES])  # (8, 5)


# --------------------------------------------------------------------------------------------------------
# Obstacles and contacts
# --------------------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RectSpec:
    """A ``RectangularObstacle`` as a mission constructs it (``new RectangularObstacle(name, position, ...,
    lengthMm, widthMm, directionDeg)``). x, z: ``PositionMm`` [mm] (float32); length, width: [mm] (int);
    direction_deg: [deg] (float32)."""

    name: str
    x: float
    z: float
    length: int
    width: int
    direction_deg: float = 0.0
    color: str = ""  # '#rrggbb' for drawing ('' = the viewer's default)


@dataclasses.dataclass(frozen=True)
class RoundSpec:
    """A ``RoundedObstacle``: name, centre x, z [mm] (float32), radius [mm] (int)."""

    name: str
    x: float
    z: float
    radius: int
    color: str = ""  # '#rrggbb' for drawing ('' = the viewer's default)


def rect_vertices(spec: RectSpec) -> tuple[np.ndarray, np.float32, int]:
    """``RectangularStatic.CalculateCollisionDetectionParas`` in float32: ((4, 2) vertices [mm], DirectionRad,
    CircumcircleRadiusMm). Vertex order as the original's: (-L/2, -W/2), (+L/2, -W/2), (+L/2, +W/2), (-L/2, +W/2)
    in the rectangle's frame."""
    f32 = np.float32
    d = f32(spec.direction_deg) * f32(0.0174532924)  # MathHelper.ToRadians
    sine, cosine = f32(np.sin(np.float64(d))), f32(np.cos(np.float64(d)))
    ln, wd = f32(spec.length), f32(spec.width)
    x, z = f32(spec.x), f32(spec.z)
    two = f32(2)
    lc, ws, ls, wc = ln * cosine / two, wd * sine / two, ln * sine / two, wd * cosine / two
    verts = np.array([[x - lc + ws, z - ls - wc], [x + lc + ws, z + ls - wc],
                      [x + lc - ws, z + ls + wc], [x - lc - ws, z - ls + wc]], np.float32)
    radius = int(np.sqrt(np.float64(spec.length * spec.length + spec.width * spec.width))) // 2
    return verts, d, radius


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Obstacles:
    """Static obstacles of a mission (possibly none).

    Attributes:
      rect: (K, 4, 2) float32 [mm] rectangle vertices in the original's order.
      rect_center: (K, 2) float32 [mm] ``PositionMm`` of each rectangle (its centre).
      rect_radius: (K,) int32 [mm] ``CircumcircleRadiusMm`` = (int)sqrt(L^2 + W^2) / 2.
      rect_length, rect_width: (K,) int32 [mm] ``LengthMm``/``WidthMm``; rect_direction: (K,) float32 [rad].
      round_center: (L, 2) float32 [mm]. round_radius: (L,) int32 [mm].
      rect_names, round_names, rect_colors, round_colors: static names and drawing colours.
    """

    rect: jax.Array
    rect_center: jax.Array
    rect_radius: jax.Array
    round_center: jax.Array
    round_radius: jax.Array
    rect_length: jax.Array = None  # type: ignore[assignment]
    rect_width: jax.Array = None  # type: ignore[assignment]
    rect_direction: jax.Array = None  # type: ignore[assignment]
    rect_names: tuple[str, ...] = dataclasses.field(default=(), metadata={"static": True})
    round_names: tuple[str, ...] = dataclasses.field(default=(), metadata={"static": True})
    rect_colors: tuple[str, ...] = dataclasses.field(default=(), metadata={"static": True})
    round_colors: tuple[str, ...] = dataclasses.field(default=(), metadata={"static": True})

    @staticmethod
    def make(rect: np.ndarray | None = None, round_center: np.ndarray | None = None,
             round_radius: np.ndarray | None = None) -> Obstacles:
        """Build from rectangle vertices (K, 4, 2) and circles; centre, sizes and circumradius are derived."""
        r = np.zeros((0, 4, 2), np.float32) if rect is None else np.asarray(rect, np.float32)
        if r.ndim != 3 or r.shape[1:] != (4, 2):
            raise ValueError(f"rect has shape {r.shape}; it must be (K, 4, 2) rectangle vertices [mm]")
        rc = np.zeros((0, 2), np.float32) if round_center is None else np.asarray(round_center, np.float32)
        rr = np.zeros((0,), np.int32) if round_radius is None else np.asarray(round_radius, np.int32)
        if rc.shape != (rr.shape[0], 2):
            raise ValueError(f"round_center {rc.shape} and round_radius {rr.shape} must be (L, 2) and (L,)")
        side1 = np.linalg.norm(r[:, 1] - r[:, 0], axis=-1)
        side2 = np.linalg.norm(r[:, 2] - r[:, 1], axis=-1)
        rad = (np.sqrt(side1**2 + side2**2)).astype(np.int64) // 2
        k = r.shape[0]
        direction = np.arctan2(r[:, 1, 1] - r[:, 0, 1], r[:, 1, 0] - r[:, 0, 0]).astype(np.float32)
        return Obstacles(rect=jnp.asarray(r), rect_center=jnp.asarray(r.mean(axis=1)),
                         rect_radius=jnp.asarray(rad.astype(np.int32)), round_center=jnp.asarray(rc),
                         round_radius=jnp.asarray(rr), rect_length=jnp.asarray(np.rint(side1).astype(np.int32)),
                         rect_width=jnp.asarray(np.rint(side2).astype(np.int32)),
                         rect_direction=jnp.asarray(direction),
                         rect_names=tuple(f"obs{i + 1}" for i in range(k)),
                         round_names=tuple(f"round{i + 1}" for i in range(rr.shape[0])))

    @staticmethod
    def from_specs(rects: tuple[RectSpec, ...] = (), rounds: tuple[RoundSpec, ...] = ()) -> Obstacles:
        """Build as the original constructs them (vertices by ``CalculateCollisionDetectionParas``)."""
        vs = [rect_vertices(r) for r in rects]
        k, n = len(rects), len(rounds)
        return Obstacles(
            rect=jnp.asarray(np.stack([v for v, _, _ in vs]) if vs else np.zeros((0, 4, 2), np.float32)),
            rect_center=jnp.asarray(np.array([[r.x, r.z] for r in rects], np.float32).reshape(k, 2)),
            rect_radius=jnp.asarray(np.array([rad for _, _, rad in vs], np.int32).reshape(k)),
            round_center=jnp.asarray(np.array([[r.x, r.z] for r in rounds], np.float32).reshape(n, 2)),
            round_radius=jnp.asarray(np.array([r.radius for r in rounds], np.int32).reshape(n)),
            rect_length=jnp.asarray(np.array([r.length for r in rects], np.int32).reshape(k)),
            rect_width=jnp.asarray(np.array([r.width for r in rects], np.int32).reshape(k)),
            rect_direction=jnp.asarray(np.array([d for _, d, _ in vs], np.float32).reshape(k)),
            rect_names=tuple(r.name for r in rects), round_names=tuple(r.name for r in rounds),
            rect_colors=tuple(r.color for r in rects), round_colors=tuple(r.color for r in rounds),
        )

    @staticmethod
    def empty() -> Obstacles:
        return Obstacles.make()


# --------------------------------------------------------------------------------------------------------
# Core.CollisionResponse (spec 5.3-5.6), float32 in the IL's operation order
# --------------------------------------------------------------------------------------------------------
def _basis(n: jax.Array) -> tuple[jax.Array, ...]:
    """Normalised N and T = (-N.z, N.x), and the cos/sin of their angles from +X (acos, sign from z)."""
    tx, tz = g.normalize(-n[..., 1], n[..., 0])
    nx, nz = g.normalize(n[..., 0], n[..., 1])
    a2 = g.acos_d(g.clamp_unit(nx)).astype(F32)
    a2 = jnp.where(nz < 0, -a2, a2)
    a3 = g.acos_d(g.clamp_unit(tx)).astype(F32)
    a3 = jnp.where(tz < 0, -a3, a3)
    c2, s2 = jnp.cos(a2.astype(F64)).astype(F32), jnp.sin(a2.astype(F64)).astype(F32)
    c3, s3 = jnp.cos(a3.astype(F64)).astype(F32), jnp.sin(a3.astype(F64)).astype(F32)
    return nx, nz, tx, tz, c2, s2, c3, s3


def _split(b: tuple[jax.Array, ...], v: jax.Array) -> tuple[jax.Array, jax.Array]:
    """(normal part, tangential part) of v, each (..., 2)."""
    nx, nz, tx, tz, c2, s2, c3, s3 = b
    dn = g.dot(nx, nz, v[..., 0], v[..., 1])
    dt = g.dot(tx, tz, v[..., 0], v[..., 1])
    return jnp.stack([dn * c2, dn * s2], -1), jnp.stack([dt * c3, dt * s3], -1)


def head_distance(head: jax.Array, action: jax.Array, theta: jax.Array) -> jax.Array:
    """``DistanceFishHeadToActionPoint``: |dir . head - dir . action| [mm], dir = (cos, sin) of theta."""
    cx, sz = jnp.cos(theta.astype(F64)).astype(F32), jnp.sin(theta.astype(F64)).astype(F32)
    return jnp.abs(g.dot(cx, sz, head[..., 0], head[..., 1]) - g.dot(cx, sz, action[..., 0], action[..., 1]))


def center_distance(p: jax.Array, action: jax.Array, n: jax.Array) -> jax.Array:
    """``DistanceFishCenterToNormalAxis``: sin(acos(u . N)) * |P - action|, u the unit P - action.

    Mathematically >= 0; it is negative only when the float32 acos rounds to pi (sin(float pi) < 0).
    """
    ux, uz = p[..., 0] - action[..., 0], p[..., 1] - action[..., 1]
    lu = g.length(ux, uz)
    hx, hz = g.normalize(ux, uz)
    nx, nz = g.normalize(n[..., 0], n[..., 1])
    a = g.acos_d(g.clamp_unit(g.dot(hx, hz, nx, nz))).astype(F32)
    return jnp.sin(a.astype(F64)).astype(F32) * lu


def _spin(dv: jax.Array, p: jax.Array, action: jax.Array, n_unit: jax.Array, clean: bool,
          sign: float = 1.0) -> jax.Array:
    """Delta omega [rad/s]: dv * |dist| / 6000, signed as the original (by dist) or, clean, by r x N."""
    d = center_distance(p, action, n_unit)
    t = dv * jnp.abs(d)
    if clean:
        rx, rz = action[..., 0] - p[..., 0], action[..., 1] - p[..., 1]
        cross = rx * n_unit[..., 1] - rz * n_unit[..., 0]
        s = jnp.where(cross * F32(sign) < 0, F32(-1), F32(1))
        return s * t / F32(6000)
    neg = ~(d >= 0)  # clt.un: negative or NaN
    return jnp.where(neg, -t, t) / F32(6000)


def response_fish_ball(n: jax.Array, vf: jax.Array, vb: jax.Array, head: jax.Array, p: jax.Array,
                       action: jax.Array, theta: jax.Array, clean: bool = False
                       ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``CollisionResponseBetweenFishAndBall``: masses 0.8 (fish) and 0.49 (ball), e ~ -0.005.

    Args: n, vf, vb, head, p, action: (..., 2) float32; theta: (...,) float32.
    Returns: (fish velocity after (..., 2) [mm/s], ball velocity after (..., 2), delta omega (...,) [rad/s]).
    """
    b = _basis(n)
    vfn, vft = _split(b, vf)
    vbn, vbt = _split(b, vb)
    k = F32(-0.005) * (F32(1) - head_distance(head, action, theta) / F32(300))
    inv = F32(1) / F32(1.29)
    k2 = k[..., None]
    vfn2 = (vfn * F32(0.8) + F32(0.49) * (vbn + k2 * (vbn - vfn))) * inv
    vbn2 = (vbn * F32(0.49) + F32(0.8) * (vfn + k2 * (vfn - vbn))) * inv
    dd = vbn2 - vbn
    dv = jnp.abs(g.length(dd[..., 0], dd[..., 1]) * F32(0.49))
    nunit = jnp.stack(b[:2], -1)
    return vft + vfn2, vbt + vbn2, _spin(dv, p, action, nunit, clean)


def response_fish_fish(n: jax.Array, va: jax.Array, vb: jax.Array, head_a: jax.Array, head_b: jax.Array,
                       p_a: jax.Array, p_b: jax.Array, action: jax.Array, theta_a: jax.Array,
                       theta_b: jax.Array, clean: bool = False) -> tuple[jax.Array, ...]:
    """``CollisionResponseBetweenFishAndFish``: equal masses, e = 1 - (dHeadA + dHeadB)/600.

    Returns: (va', vb' (..., 2) [mm/s], delta omega A, delta omega B (...,) [rad/s]).
    """
    bs = _basis(n)
    van, vat = _split(bs, va)
    vbn, vbt = _split(bs, vb)
    e = F32(1) - (head_distance(head_a, action, theta_a) + head_distance(head_b, action, theta_b)) / F32(600)
    k = (F32(-0.005) * e)[..., None]
    van2 = ((van + vbn) + k * (vbn - van)) * F32(0.5)
    vbn2 = ((vbn + van) + k * (van - vbn)) * F32(0.5)
    dd = vbn2 - vbn
    dv = jnp.abs(g.length(dd[..., 0], dd[..., 1]) * F32(0.8))
    nunit = jnp.stack(bs[:2], -1)
    return (vat + van2, vbt + vbn2, _spin(dv, p_a, action, nunit, clean),
            _spin(dv, p_b, action, nunit, clean, sign=-1.0))


def response_ball_ball(n: jax.Array, va: jax.Array, vb: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``CollisionResponseBetweenBallAndBall``: equal masses, e ~ -0.005. Returns (va', vb') [mm/s]."""
    bs = _basis(n)
    van, vat = _split(bs, va)
    vbn, vbt = _split(bs, vb)
    k = F32(-0.005)
    return vat + ((van + vbn) + k * (vbn - van)) * F32(0.5), vbt + ((vbn + van) + k * (van - vbn)) * F32(0.5)


def response_ball_static(n: jax.Array, v: jax.Array, restitution: float) -> jax.Array:
    """``CollisionResponseBetweenBallAndBorder`` (restitution 0.001) / ``...AndObstacle`` (0.1): -e*vn + vt."""
    vn, vt = _split(_basis(n), v)
    return F32(-restitution) * vn + vt


def response_fish_obstacle(n: jax.Array, v: jax.Array, head: jax.Array, p: jax.Array, action: jax.Array,
                           theta: jax.Array, clean: bool = False) -> tuple[jax.Array, jax.Array]:
    """``CollisionResponseBetweenFishAndObstacle`` (and ``...FishAndBorder``, identical and unused).

    vn' = -0.003 (1 - dHead/300) vn. Returns (v' (..., 2) [mm/s], delta omega (...,) [rad/s]).
    """
    bs = _basis(n)
    vn, vt = _split(bs, v)
    k = (F32(-0.003) * (F32(1) - head_distance(head, action, theta) / F32(300)))[..., None]
    vn2 = k * vn
    dd = vn2 - vn
    dv = jnp.abs(F32(0.8) * g.length(dd[..., 0], dd[..., 1]))
    return vn2 + vt, _spin(dv, p, action, jnp.stack(bs[:2], -1), clean)


def velocity_vector(v: jax.Array, vdir: jax.Array) -> jax.Array:
    """(V*(float)cos(VDir), V*(float)sin(VDir)) [mm/s], as Mission builds every velocity vector."""
    return jnp.stack([v * jnp.cos(vdir.astype(F64)).astype(F32), v * jnp.sin(vdir.astype(F64)).astype(F32)], -1)


def speed_and_direction(vel: jax.Array, sign_from: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Mission's ``V = |v|; VDir = +-acos(v_hat . x)`` with the sign taken from ``sign_from < 0``."""
    sp = g.length(vel[..., 0], vel[..., 1])
    ux, _ = g.normalize(vel[..., 0], vel[..., 1])
    a = g.acos_d(g.clamp_unit(ux)).astype(F32)
    return sp, jnp.where(sign_from < 0, -a, a)


# --------------------------------------------------------------------------------------------------------
# Detection (CollisionDetection.Detect*), one fish / one ball
# --------------------------------------------------------------------------------------------------------
def _shape1(params: Params, pos: jax.Array, theta: jax.Array, tail: jax.Array):  # noqa: ANN202
    s = fish_shape(params.fish, pos[None], theta[None], tail[None])
    return jax.tree_util.tree_map(lambda a: a[0], s)


def head_point(params: Params, pos: jax.Array, theta: jax.Array) -> jax.Array:
    """``PolygonVertices[0]``, the head tip, of polygons built at (pos, theta): (..., 2) [mm].

    The same float32 operations as ``shapes.fish_shape`` (``P + BL*h + 2*HL*h``, h = (float)cos/2), without
    building the other polygons (tests check it equals ``fish_shape(...).hull[:, 0]`` bit for bit).
    """
    fg = params.fish
    hs = jnp.sin(theta.astype(F64)).astype(F32) / F32(2)
    hc = jnp.cos(theta.astype(F64)).astype(F32) / F32(2)
    bl, head2 = np.float32(fg.body_length), F32(fg.head_length * 2)
    p2x, p2z = pos[..., 0] + bl * hc, pos[..., 1] + bl * hs
    return jnp.stack([p2x + head2 * hc, p2z + head2 * hs], -1)


def _head1(params: Params, pos: jax.Array, theta: jax.Array, tail: jax.Array) -> jax.Array:
    """(2,) ``PolygonVertices[0]`` of one fish whose polygons were built at (pos, theta) (tail-independent)."""
    del tail
    return head_point(params, pos, theta)


def _part_centers(parts: jax.Array) -> jax.Array:
    """(8, 2) vertex means of the 8 part polygons (true sizes)."""
    return jnp.stack([g.center(parts[i], n) for i, n in enumerate(PART_SIZES)])


def _len64(m: jax.Array) -> jax.Array:
    """``Math.Sqrt(mtv.X*mtv.X + mtv.Z*mtv.Z)`` (float32 sum, double root)."""
    return jnp.sqrt((m[..., 0] * m[..., 0] + m[..., 1] * m[..., 1]).astype(F64))


def _keep_longest(best: Hit, maxdis: jax.Array, new: Hit, active: jax.Array) -> tuple[Hit, jax.Array]:
    """The detectors keep the hit with the largest |MTV| (strict >, starting from 0)."""
    l = _len64(new.mtv)
    better = active & new.hit & (l > maxdis.astype(F64))
    return new.where(better, best), jnp.where(better, l.astype(F32), maxdis)


def _geo(pos: jax.Array, theta: jax.Array, gpos: jax.Array | None, gth: jax.Array | None
         ) -> tuple[jax.Array, jax.Array]:
    """The pose the fish's polygons were built at; None means fresh (built at the current pose)."""
    return (pos if gpos is None else gpos), (theta if gth is None else gth)


def _rebuilt(hit: jax.Array, pos: jax.Array, theta: jax.Array, gpos: jax.Array, gth: jax.Array
             ) -> tuple[jax.Array, jax.Array]:
    """After ``fish.CalculateFishPostion`` (called on every hit) the polygons follow the current pose."""
    return jnp.where(hit, pos, gpos), jnp.where(hit, theta, gth)


def _ball_radius(params: Params, radius: int | jax.Array | None) -> int | jax.Array:
    """A ball's ``RadiusMm``: ``params.ball_radius`` for None, a Python int as given, or a traced int32 (the
    ball loops of :func:`resolve` index the radii when they differ)."""
    if radius is None:
        return int(params.ball_radius)
    return radius if isinstance(radius, jax.Array) else int(radius)


def _f32(v: int | jax.Array) -> jax.Array | np.float32:
    """An integer sum [mm] as float32 (exact: |v| < 2^24), for a Python int or a traced int32."""
    return v.astype(F32) if isinstance(v, jax.Array) else np.float32(v)


def detect_fish_ball(params: Params, pos: jax.Array, theta: jax.Array, tail: jax.Array, bpos: jax.Array,
                     gpos: jax.Array | None = None, gth: jax.Array | None = None,
                     radius: int | jax.Array | None = None
                     ) -> tuple[jax.Array, jax.Array, Hit, jax.Array, jax.Array]:
    """``DetectCollisionBetweenFishAndBall`` for one fish and one ball: gates, 8 parts, in-place corrections.

    The fish's polygons are those it holds, built at the pose (gpos, gth), which the collision pass may have
    moved the fish away from (stale geometry, see :func:`resolve`); corrections move ``pos``.

    Args: pos (2,), theta (), tail (3,) of the fish; bpos (2,) ball; gpos (2,), gth () the pose of its
      polygons (None: the current pose); radius: the ball's ``RadiusMm`` (None: ``params.ball_radius``; a
      traced int32 inside the ball loops of balls of several radii).
    Returns: (fish pos, ball pos, result, gpos, gth) with the polygon pose after the call.
    """
    fg, rb = params.fish, _ball_radius(params, radius)
    gpos, gth = _geo(pos, theta, gpos, gth)
    shp = _shape1(params, gpos, gth, tail)
    gate_root = _f32(fg.root_radius + rb) >= g.length(*(shp.root_center - bpos))
    gate_body = gate_root & (_f32(fg.body_radius + rb) >= g.length(*(shp.body_center - bpos)))
    gate_tail = gate_root & (_f32(fg.tail_radius + rb) >= g.length(*(shp.tail_center - bpos)))
    best, maxdis = Hit.none(), F32(0)
    any_hit = jnp.zeros((), bool)
    for part in BALL_BODY_PARTS:  # the three body polygons are copied before any correction; the ball moves
        r = g.poly_circle(shp.parts[part], PART_SIZES[part], bpos, rb, static=False)
        h = gate_body & r.hit
        pos = jnp.where(h, pos + r.mtv * F32(0.5), pos)
        push = (F32(1.5) * r.mtv) * F32(0.5) if part != BODY else r.mtv * F32(0.5)
        bpos = jnp.where(h, bpos - push, bpos)
        best, maxdis = _keep_longest(best, maxdis, r, gate_body)
        any_hit = any_hit | h
    gpos, gth = _rebuilt(any_hit, pos, theta, gpos, gth)
    parts = _shape1(params, gpos, gth, tail).parts  # the tail polygons are copied after the body part
    for part in BALL_TAIL_PARTS:
        r = g.poly_circle(parts[part], PART_SIZES[part], bpos, rb, static=False)
        h = gate_tail & r.hit
        pos = jnp.where(h, pos + r.mtv * F32(0.5), pos)
        bpos = jnp.where(h, bpos - r.mtv * F32(0.5), bpos)
        best, maxdis = _keep_longest(best, maxdis, r, gate_tail)
        any_hit = any_hit | h
    gpos, gth = _rebuilt(any_hit, pos, theta, gpos, gth)
    return pos, bpos, best, gpos, gth


def detect_fish_fish(params: Params, pos1: jax.Array, th1: jax.Array, tail1: jax.Array, pos2: jax.Array,
                     th2: jax.Array, tail2: jax.Array, gpos1: jax.Array | None = None,
                     gth1: jax.Array | None = None, gpos2: jax.Array | None = None,
                     gth2: jax.Array | None = None) -> tuple[jax.Array, ...]:
    """``DetectCollisionBetweenTwoFishes``: circle gates, 64 part-pair SATs on polygons copied once.

    Because the polygons are not rebuilt between the 64 tests, the tests are independent and run as one
    batch; only the corrections (f1 += MTV/2, f2 -= MTV/2) are summed in the original's order. The polygons
    and gate circles are those each fish holds, built at (gpos, gth) (None: the current pose).
    Returns (pos1, pos2, result, gpos1, gth1, gpos2, gth2), the normal pointing f2 -> f1.
    """
    fg = params.fish
    gpos1, gth1 = _geo(pos1, th1, gpos1, gth1)
    gpos2, gth2 = _geo(pos2, th2, gpos2, gth2)
    s1 = _shape1(params, gpos1, gth1, tail1)
    s2 = _shape1(params, gpos2, gth2, tail2)
    rr, br, tr = F32(2 * fg.root_radius), fg.body_radius, fg.tail_radius
    gate_root = rr >= g.length(*(s1.root_center - s2.root_center))
    gates = jnp.stack([
        F32(br + br) >= g.length(*(s1.body_center - s2.body_center)),
        F32(br + tr) >= g.length(*(s1.body_center - s2.tail_center)),
        F32(tr + br) >= g.length(*(s1.tail_center - s2.body_center)),
        F32(tr + tr) >= g.length(*(s1.tail_center - s2.tail_center)),
    ]) & gate_root
    ia, ib, ig = FISH_PAIRS[:, 0], FISH_PAIRS[:, 1], FISH_PAIRS[:, 2]
    c1, c2 = _part_centers(s1.parts), _part_centers(s2.parts)
    r = g.sat(s1.parts[ia], s2.parts[ib], jnp.asarray(PART_EDGE_MASKS[ia]), jnp.asarray(PART_EDGE_MASKS[ib]),
              c1[ia], c2[ib], static=False)
    active = gates[ig] & r.hit  # (64,)

    def body(i: int, carry: tuple) -> tuple:  # noqa: ANN001
        p1, p2, best, maxdis = carry
        ri = jax.tree_util.tree_map(lambda a: a[i], r)
        h = active[i]
        half = ri.mtv * F32(0.5)
        p1 = jnp.where(h, p1 + half, p1)
        p2 = jnp.where(h, p2 - half, p2)
        best, maxdis = _keep_longest(best, maxdis, ri, h)
        return p1, p2, best, maxdis

    pos1, pos2, best, _ = jax.lax.fori_loop(0, FISH_PAIRS.shape[0], body, (pos1, pos2, Hit.none(), F32(0)))
    any_hit = jnp.any(active)
    gpos1, gth1 = _rebuilt(any_hit, pos1, th1, gpos1, gth1)
    gpos2, gth2 = _rebuilt(any_hit, pos2, th2, gpos2, gth2)
    return pos1, pos2, best, gpos1, gth1, gpos2, gth2


def _goal_block(params: Params, p: jax.Array) -> jax.Array:
    """The quadrant's goal block (4, 2) for a position: LT if x<=0,z<=0; RT if x>=0,z<=0; LB; RB."""
    blocks = jnp.asarray(params.field.goal_blocks_array())  # LT, LB, RT, RB
    x, z = p[0], p[1]
    q = jnp.where((x <= 0) & (z <= 0), 0, jnp.where((x >= 0) & (z <= 0), 2, jnp.where((x <= 0) & (z >= 0), 1, 3)))
    return blocks[q], q


def _pad5(poly4: jax.Array) -> jax.Array:
    return jnp.concatenate([poly4, poly4[-1:]], 0)


def detect_fish_border(params: Params, pos: jax.Array, theta: jax.Array, tail: jax.Array,
                       gpos: jax.Array | None = None, gth: jax.Array | None = None
                       ) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """``DetectCollisionBetweenFishAndBorder``: goal block of the quadrant (full MTV), then the hull clamp.

    Positional only (Mission never calls the border response). The skip test, the part polygons and the
    extreme-vertex indices come from the polygons the fish holds (built at (gpos, gth)); the quadrant comes
    from the current position. The wall clamps read the hull as rebuilt after a block hit, else the held one.
    Returns (pos, FISH_POOL flag, gpos, gth).
    """
    fd, fg = params.field, params.fish
    gpos, gth = _geo(pos, theta, gpos, gth)
    shp = _shape1(params, gpos, gth, tail)
    rc = shp.root_center
    inside = ((rc[0] > F32(fd.left + fd.goal_depth + fg.root_radius))
              & (rc[0] < F32(fd.right - fd.goal_depth - fg.root_radius))
              & (rc[1] > F32(fd.top + fg.root_radius)) & (rc[1] < F32(fd.bottom - fg.root_radius)))
    hull0 = shp.hull
    i_max_x, i_min_x = jnp.argmax(hull0[:, 0]), jnp.argmin(hull0[:, 0])
    i_max_z, i_min_z = jnp.argmax(hull0[:, 1]), jnp.argmin(hull0[:, 1])
    block, q = _goal_block(params, pos)
    idx = np.array(BORDER_PARTS)
    blk5 = _pad5(block)
    cb = g.center(block, 4)
    cparts = _part_centers(shp.parts)
    r = g.sat(shp.parts[idx], jnp.broadcast_to(blk5, (8, 5, 2)), jnp.asarray(PART_EDGE_MASKS[idx]),
              jnp.asarray(np.broadcast_to(g.edge_mask(4), (8, 5))), cparts[idx], jnp.broadcast_to(cb, (8, 2)),
              static=True)
    best, maxdis = Hit.none(), F32(0)
    p = pos
    for i in range(8):
        ri = jax.tree_util.tree_map(lambda a, i=i: a[i], r)
        p = jnp.where(ri.hit, p + ri.mtv, p)
        best, maxdis = _keep_longest(best, maxdis, ri, ri.hit)
    block_hit = jnp.any(r.hit)
    gp, gt = _rebuilt(block_hit, p, theta, gpos, gth)
    hull = jnp.where(block_hit, _shape1(params, p, theta, tail).hull, hull0)
    mx, mz = best.mtv[0], best.mtv[1]
    top_half = q % 2 == 0  # LT, RT
    left_half = q < 2
    hz_min, hz_max = hull[i_min_z, 1], hull[i_max_z, 1]
    hx_min, hx_max = hull[i_min_x, 0], hull[i_max_x, 0]
    hit_top = top_half & (hz_min + mz <= F32(fd.top + 5))
    hit_bot = ~top_half & (hz_max + mz >= F32(fd.bottom - 5))
    z = p[1]
    z = jnp.where(hit_top, z + ((F32(fd.top + 5) - hz_min) - mz), z)
    z = jnp.where(hit_bot, z + ((F32(fd.bottom - 5) - hz_max) - mz), z)
    hit_left = left_half & (hx_min + mx <= F32(fd.left + 5))
    hit_right = ~left_half & (hx_max + mx >= F32(fd.right - 5))
    x = p[0]
    x = jnp.where(hit_left, x + ((F32(fd.left + 5) - hx_min) - mx), x)
    x = jnp.where(hit_right, x - (((hx_max + mx) - F32(fd.right)) + F32(5)), x)
    out = jnp.stack([x, z])
    flag = best.hit | hit_top | hit_bot | hit_left | hit_right
    return (jnp.where(inside, pos, out), ~inside & flag, jnp.where(inside, gpos, gp),
            jnp.where(inside, gth, gt))


def detect_ball_border(params: Params, bpos: jax.Array, radius: int | jax.Array | None = None
                       ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``DetectCollisionBetweenBallAndBorder``: goal block (circle test, ball -= MTV), then wall clamps.

    Args: bpos (2,) [mm]; radius: the ball's ``RadiusMm`` (None: ``params.ball_radius``).
    Returns (ball pos, hit, normal (2,)): the normal of the last test that hit (walls override the block).
    """
    fd, rb = params.field, _ball_radius(params, radius)
    block, q = _goal_block(params, bpos)
    r = g.poly_circle(block, 4, bpos, rb, static=True)
    b = jnp.where(r.hit, bpos - r.mtv, bpos)
    hit, n = r.hit, r.normal
    top_half, left_half = q % 2 == 0, q < 2
    zt, zb = _f32(fd.top + 10 + rb), _f32(fd.bottom - 10 - rb)
    xl, xr = _f32(fd.left + 10 + rb), _f32(fd.right - 10 - rb)
    h_top = top_half & (b[1] <= zt)
    h_bot = ~top_half & (b[1] >= zb)
    bz = jnp.where(h_top, zt, jnp.where(h_bot, zb, b[1]))
    n = jnp.where(h_top, jnp.array([0, 1], F32), jnp.where(h_bot, jnp.array([0, -1], F32), n))
    h_left = left_half & (b[0] <= xl)
    h_right = ~left_half & (b[0] >= xr)
    bx = jnp.where(h_left, xl, jnp.where(h_right, xr, b[0]))
    n = jnp.where(h_left, jnp.array([1, 0], F32), jnp.where(h_right, jnp.array([-1, 0], F32), n))
    return jnp.stack([bx, bz]), hit | h_top | h_bot | h_left | h_right, n


# --------------------------------------------------------------------------------------------------------
# ProcessCollision
# --------------------------------------------------------------------------------------------------------
@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class _Pass:
    """Mutable state of the pass (one match).

    ``gpos``/``gth`` are the pose each fish's collision polygons were last built at. Only the detectors'
    own ``fish.CalculateFishPostion`` calls rebuild them: Mission's calls go through a fresh ``RoboFish``
    and write its fields, not the fish's (docs/physics.md), so rollbacks and responses leave them stale.
    """

    pos: jax.Array  # (N, 2)
    theta: jax.Array  # (N,)
    vdir: jax.Array  # (N,)
    gpos: jax.Array  # (N, 2)
    gth: jax.Array  # (N,)
    bpos: jax.Array  # (M, 2)
    bv: jax.Array  # (M,)
    bvdir: jax.Array  # (M,)
    f_ball: jax.Array  # (N,) bool
    f_fish: jax.Array
    f_pool: jax.Array
    f_obst: jax.Array
    b_fish: jax.Array  # (M,)
    b_obst: jax.Array  # (M,) bool Ball.Collision == BALL_OBSTACLE (the last ball-obstacle detection decides)
    aborted: jax.Array  # () bool a detection threw: everything after it in the cycle is skipped


def _select(cond: jax.Array, a: _Pass, b: _Pass) -> _Pass:
    """``a`` where ``cond`` (a () bool) else ``b``, field by field."""
    return jax.tree_util.tree_map(lambda x, y: jnp.where(cond, x, y), a, b)


def _loop(count: int, body, st: _Pass) -> _Pass:  # noqa: ANN001
    """``body(i, st)`` for i = 0 .. count-1 in order: a ``fori_loop`` (one body instance: compile time) whose
    counter is kept out of one-kernel loop compilation (:func:`geometry.unhoisted`); inline for 0 or 1."""
    if count == 0:
        return st
    if count == 1:
        return body(0, st)
    return jax.lax.fori_loop(0, count, lambda i, s: body(g.unhoisted(i), s), st)


def _ball_loop(radii: tuple[int, ...], body, st: _Pass) -> _Pass:  # noqa: ANN001
    """``body(k, RadiusMm, st)`` for every ball in order, one loop (one compiled body instance): the radius
    is the static int when all balls share it, else the ball's entry of a constant int32 table (traced: the
    detections turn it into the same float32 values)."""
    if len(set(radii)) <= 1:
        return _loop(len(radii), lambda k, s: body(k, radii[0], s), st)
    rad = jnp.asarray(radii, jnp.int32)
    return _loop(len(radii), lambda k, s: body(k, rad[k], s), st)


def _set_ball_velocity(st: _Pass, k: int | jax.Array, vel: jax.Array, sign_from: jax.Array,
                       hit: jax.Array) -> _Pass:
    sp, d = speed_and_direction(vel, sign_from)
    return dataclasses.replace(st, bv=st.bv.at[k].set(jnp.where(hit, sp, st.bv[k])),
                               bvdir=st.bvdir.at[k].set(jnp.where(hit, d, st.bvdir[k])))


def _ball_obstacles(params: Params, st: _Pass, obst: Obstacles, radii: tuple[int, ...]) -> _Pass:
    """Ball-rectangle then ball-round obstacles (response with restitution 0.1, detection again).

    Every detection sets ``Ball.Collision`` to BALL_OBSTACLE on a hit and NONE on a miss, so the last one
    decides (``b_obst``): the second detection of the last obstacle when the first hit, else the first.
    """
    clean = params.physics == "clean"

    def one_ball(k: jax.Array | int, rb: int | jax.Array, st: _Pass) -> _Pass:
        vel = velocity_vector(st.bv[k], st.bvdir[k])  # computed once per ball, before the obstacles

        def rect(n: jax.Array | int, st: _Pass) -> _Pass:
            r = g.poly_circle(obst.rect[n], 4, st.bpos[k], rb, static=True)
            b = jnp.where(r.hit, st.bpos[k] - r.mtv, st.bpos[k])
            v2 = response_ball_static(r.normal, vel, 0.1)
            st = _set_ball_velocity(st, k, v2, v2[1] if clean else F32(0), r.hit)
            r2 = g.poly_circle(obst.rect[n], 4, b, rb, static=True)
            b = jnp.where(r.hit & r2.hit, b - r2.mtv, b)
            return dataclasses.replace(st, bpos=st.bpos.at[k].set(b), b_obst=st.b_obst.at[k].set(r.hit & r2.hit))

        def round_(n: jax.Array | int, st: _Pass) -> _Pass:
            def push(b: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
                hit, nrm, dist = g.circle_circle(b, rb, obst.round_center[n], obst.round_radius[n])
                depth = (rb + obst.round_radius[n]).astype(F32) - dist
                return jnp.where(hit, b + nrm * depth, b), hit, nrm
            b, hit, nrm = push(st.bpos[k])
            v2 = response_ball_static(nrm, vel, 0.1)
            st = _set_ball_velocity(st, k, v2, v2[1] if clean else F32(0), hit)
            b2, hit2, _ = push(b)
            return dataclasses.replace(st, bpos=st.bpos.at[k].set(jnp.where(hit, b2, b)),
                                       b_obst=st.b_obst.at[k].set(hit & hit2))

        st = _loop(obst.rect.shape[0], rect, st)
        return _loop(obst.round_center.shape[0], round_, st)

    return _ball_loop(radii, one_ball, st)


def _ball_ball(params: Params, st: _Pass, radii: tuple[int, ...]) -> _Pass:
    """Ball-ball for k < m; the original writes ball m's new direction into ball k (fixed when clean)."""
    clean = params.physics == "clean"
    m_balls = st.bpos.shape[0]
    uniform = len(set(radii)) <= 1

    def pair(k: jax.Array | int, m: jax.Array | int, ra: int | jax.Array, rm: int | jax.Array, vk: jax.Array,
             st: _Pass) -> _Pass:
        vm = velocity_vector(st.bv[m], st.bvdir[m])

        def sep(a: jax.Array, b: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
            hit, nrm, dist = g.circle_circle(a, ra, b, rm)
            s = (_f32(ra + rm) - dist) / F32(2)
            return jnp.where(hit, a + nrm * s, a), jnp.where(hit, b - nrm * s, b), hit, nrm
        a, b, hit, nrm = sep(st.bpos[k], st.bpos[m])
        va, vb = response_ball_ball(nrm, vk, vm)
        spa, da = speed_and_direction(va, va[1])
        spb, db = speed_and_direction(vb, vb[1])
        bv = st.bv.at[k].set(jnp.where(hit, spa, st.bv[k])).at[m].set(jnp.where(hit, spb, st.bv[m]))
        bvdir = st.bvdir.at[k].set(jnp.where(hit, da, st.bvdir[k]))
        if clean:
            bvdir = bvdir.at[m].set(jnp.where(hit, db, bvdir[m]))
        else:
            bvdir = bvdir.at[k].set(jnp.where(hit, db, bvdir[k]))
        a2, b2, _, _ = sep(a, b)
        bpos = st.bpos.at[k].set(jnp.where(hit, a2, a)).at[m].set(jnp.where(hit, b2, b))
        return dataclasses.replace(st, bv=bv, bvdir=bvdir, bpos=bpos)

    if m_balls > 2:  # one pair body: k, then every later m, in order (radii traced when they differ)
        rad = None if uniform else jnp.asarray(radii, jnp.int32)

        def radius(i: jax.Array) -> int | jax.Array:
            return radii[0] if rad is None else rad[i]

        def per_k(k: jax.Array, st: _Pass) -> _Pass:
            vk = velocity_vector(st.bv[k], st.bvdir[k])  # once per ball k, before its partners
            return _loop(m_balls, lambda m, s: jax.lax.cond(
                m > k, lambda s2: pair(k, m, radius(k), radius(m), vk, s2), lambda s2: s2, s), st)
        return _loop(m_balls, per_k, st)
    for k in range(m_balls):
        vk = velocity_vector(st.bv[k], st.bvdir[k])  # once per ball k, before its partners
        for m in range(k + 1, m_balls):
            st = pair(k, m, radii[k], radii[m], vk, st)
    return st


_TAIL_GROUP = (TAIL1, TAIL2, TAIL3, LEFT_CAUDAL, RIGHT_CAUDAL)
_BODY_GROUP = (BODY, LEFT_PECTORAL, RIGHT_PECTORAL)
_NO_THROW = np.bool_(False)


def _detect_groups(params: Params, pos: jax.Array, th: jax.Array, tail: jax.Array, gp: jax.Array,
                   gt: jax.Array, order: tuple, gates: tuple, test, tail1_bug: bool,  # noqa: ANN001
                   ab: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array, Hit, jax.Array]:
    """One fish-obstacle detector call: its part groups in order, each part's correction applied at once.

    ``test(part_poly, part) -> (Hit, throws)``; a part whose test throws stops the call (and the cycle):
    the corrections made before it stay, nothing after it happens, and the result is the default (no hit).
    ``ab`` says the cycle was already aborted (then nothing happens at all).
    Returns (pos, gpos, gth, result, aborted).
    """
    clean = params.physics == "clean"
    best, maxdis = Hit.none(), F32(0)
    for group, gi in order:
        parts = _shape1(params, gp, gt, tail).parts  # each group is copied when its gate opens
        any_hit = jnp.zeros((), bool)
        for part in group:
            r, throws = test(parts[part], part)
            live = gates[gi] & ~ab
            ab = ab | (live & throws)
            live = live & ~throws
            h = live & r.hit
            step = best.mtv if (part == TAIL1 and tail1_bug and not clean) else r.mtv
            pos = jnp.where(h, pos + step, pos)
            best, maxdis = _keep_longest(best, maxdis, r, live)
            any_hit = any_hit | h
        gp, gt = _rebuilt(any_hit, pos, th, gp, gt)
    return pos, gp, gt, best.where(~ab, Hit.none()), ab


def _round_gates(params: Params, shp, center: jax.Array, radius: jax.Array) -> tuple:  # noqa: ANN001
    """(body gate, tail gate) of ``DetectCollisionBetweenFishAndObstacle(fish, RoundedObstacle)``."""
    fg, of = params.fish, jnp.asarray(radius).astype(F32)
    gate = (F32(fg.root_radius) + of) >= g.length(*(shp.root_center - center))
    return (gate & ((F32(fg.body_radius) + of) >= g.length(*(shp.body_center - center))),
            gate & ((F32(fg.tail_radius) + of) >= g.length(*(shp.tail_center - center))))


def _round_test(params: Params, center: jax.Array, radius: jax.Array):  # noqa: ANN202
    def test(part_poly: jax.Array, part: int) -> tuple[Hit, jax.Array]:
        if params.physics == "clean":  # the circle test (MTV obstacle -> fish), which never throws
            return g.poly_circle(part_poly, PART_SIZES[part], center, radius, static=True), _NO_THROW
        return poly_round_obstacle(part_poly, PART_SIZES[part], center, radius)
    return test


def detect_fish_round_obstacle(params: Params, pos: jax.Array, theta: jax.Array, tail: jax.Array,
                               center: jax.Array, radius: jax.Array, gpos: jax.Array | None = None,
                               gth: jax.Array | None = None) -> tuple[jax.Array, Hit, jax.Array, jax.Array, jax.Array]:
    """``DetectCollisionBetweenFishAndObstacle(ref fish, RoundedObstacle)`` for one fish.

    Gates (root, then body and tail circles, all from the polygons the fish holds); the body group (body,
    left and right pectoral, copied before any correction), then the tail group (tail 1-3, caudal fins,
    copied after the body group's rebuild), each part by :func:`poly_round_obstacle` with ``fish += MTV``
    at once; the tail-1 branch adds the running result's MTV instead of its own (unless clean). A part that
    throws ends the call with the corrections made so far (``throws``).

    Args: pos (2,), theta (), tail (3,) of the fish; center (2,) [mm], radius () int [mm] of the obstacle;
      gpos (2,), gth () the pose of the fish's polygons (None: the current pose).
    Returns: (fish pos, result, throws, gpos, gth).
    """
    gpos, gth = _geo(pos, theta, gpos, gth)
    gates = _round_gates(params, _shape1(params, gpos, gth, tail), center, radius)
    p, gp, gt, best, ab = _detect_groups(params, pos, theta, tail, gpos, gth, ((_BODY_GROUP, 0), (_TAIL_GROUP, 1)),
                                         gates, _round_test(params, center, radius), True, jnp.zeros((), bool))
    return p, best, ab, gp, gt


def _fish_obstacles(params: Params, st: _Pass, fish: FishState, f1: jax.Array, vel: jax.Array,
                    obst: Obstacles) -> _Pass:
    """Fish f1 against rectangles (SAT, tail group then body group) and round obstacles, each detection
    followed by its response; a round-obstacle detection that throws sets ``st.aborted`` (see
    :func:`poly_round_obstacle`) and skips its response and everything after it."""
    clean = params.physics == "clean"
    fg = params.fish
    tail = fish.tail[f1]

    def apply(st: _Pass, res: Hit) -> _Pass:
        head = _head1(params, st.gpos[f1], st.gth[f1], tail)  # f1.PolygonVertices[0], as held
        v2, dw = response_fish_obstacle(res.normal, vel, head, st.pos[f1], res.action, st.theta[f1], clean)
        h = res.hit
        th = jnp.where(h, st.theta[f1] + dw * F32(0.01), st.theta[f1])
        p = jnp.where(h, st.pos[f1] + v2 * F32(0.01), st.pos[f1])
        vd = jnp.where(h, st.vdir[f1] + dw * F32(0.01), st.vdir[f1])
        return dataclasses.replace(st, theta=st.theta.at[f1].set(th), pos=st.pos.at[f1].set(p),
                                   vdir=st.vdir.at[f1].set(vd), f_obst=st.f_obst.at[f1].set(st.f_obst[f1] | h))

    def detect(st: _Pass, order: tuple, gates: tuple, test, tail1_bug: bool) -> _Pass:  # noqa: ANN001
        pos, gp, gt, best, ab = _detect_groups(params, st.pos[f1], st.theta[f1], tail, st.gpos[f1], st.gth[f1],
                                               order, gates, test, tail1_bug, st.aborted)
        st = dataclasses.replace(st, pos=st.pos.at[f1].set(pos), gpos=st.gpos.at[f1].set(gp),
                                 gth=st.gth.at[f1].set(gt), aborted=ab)
        return apply(st, best)

    def rect(n: jax.Array | int, st: _Pass) -> _Pass:
        oc, orad = obst.rect_center[n], obst.rect_radius[n].astype(F32)
        poly, pc = _pad5(obst.rect[n]), g.center(obst.rect[n], 4)
        shp = _shape1(params, st.gpos[f1], st.gth[f1], tail)
        gate = (F32(fg.root_radius) + orad) >= g.length(*(shp.root_center - oc))
        gates = (gate & ((F32(fg.tail_radius) + orad) >= g.length(*(shp.tail_center - oc))),
                 gate & ((F32(fg.body_radius) + orad) >= g.length(*(shp.body_center - oc))))

        def sat_rect(part_poly, part):  # noqa: ANN001, ANN202
            return g.sat(part_poly, poly, jnp.asarray(PART_EDGE_MASKS[part]), jnp.asarray(g.edge_mask(4)),
                         g.center(part_poly, PART_SIZES[part]), pc, static=True), _NO_THROW
        return detect(st, ((_TAIL_GROUP, 0), (_BODY_GROUP, 1)), gates, sat_rect, False)

    def round_(n: jax.Array | int, st: _Pass) -> _Pass:
        oc, orad = obst.round_center[n], obst.round_radius[n]
        gates = _round_gates(params, _shape1(params, st.gpos[f1], st.gth[f1], tail), oc, orad)
        return detect(st, ((_BODY_GROUP, 0), (_TAIL_GROUP, 1)), gates, _round_test(params, oc, orad), True)

    st = _loop(obst.rect.shape[0], rect, st)
    return _loop(obst.round_center.shape[0], round_, st)


def poly_round_obstacle(poly: jax.Array, n: int, oc: jax.Array, orad: jax.Array) -> tuple[Hit, jax.Array]:
    """``CollisionBetweenPolygonAndRoundedObstacle(polygon, roundedObstacle)`` as shipped, quirks included.

    Edge by edge (i = 0, 1, ...), with ``next = i + 1`` (never wrapped): the loop first negates edge ``next``
    of the polygon's edge list **in place**, so from the second iteration on the edge read is the negated one;
    then the vertex-region test at vertex ``next`` between the (normalised) current edge and the negated next
    edge (angles by double ``acos`` of clamped float32 cosines). In the region with ``(int)dist <= R`` it is a
    hit with the *unnormalised* normal obstacle - vertex and depth R - dist, and the loop stops. Out of the
    region, a SAT test on the edge's normal: a gap stops the loop with no hit while no earlier edge overlapped;
    once one overlapped, ``Intersect`` stays true and later gaps no longer stop it. A loop that is not stopped
    reaches the last edge, whose ``next`` indexes one past the end of the edge list: the original throws an
    ``ArgumentOutOfRangeException`` there (``throws``). A hit's normal is flipped to point obstacle ->
    polygon, MTV = normal * depth (so |MTV| = dist * (R - dist)), action point = obstacle + MTV.

    Args:
      poly: (V, 2) float32 [mm] with V >= n (the first n vertices are the polygon).
      n: vertex count (static). oc: (2,) float32 [mm] obstacle centre. orad: () int32 [mm] ``RadiusMm``.
    Returns:
      (Hit, throws () bool). When it throws the Hit is the default (no hit).
    """
    px, pz = poly[:n, 0], poly[:n, 1]
    cx, cz = oc[0], oc[1]
    rf = jnp.asarray(orad).astype(F32)
    cur = [(px[(i + 1) % n] - px[i], pz[(i + 1) % n] - pz[i]) for i in range(n)]  # BuildEdges
    done = jnp.zeros((), bool)
    inter = jnp.zeros((), bool)
    hit = jnp.zeros((), bool)
    nx, nz, depth = F32(0), F32(0), F32(0)
    for i in range(n - 1):
        j = i + 1
        ex, ez = g.normalize(*cur[i])
        cur[j] = (-cur[j][0], -cur[j][1])  # polygon.Edges[next] = -polygon.Edges[next]
        dx, dz = cx - px[j], cz - pz[j]
        vx, vz = g.normalize(dx, dz)
        tx, tz = g.normalize(*cur[j])
        ang_a = g.acos_d(g.clamp_unit(g.dot(ex, ez, vx, vz)))
        ang_b = g.acos_d(g.clamp_unit(g.dot(tx, tz, vx, vz)))
        ang_s = g.acos_d(g.clamp_unit(g.dot(ex, ez, tx, tz)))
        in_region = (ang_a <= ang_s) & (ang_b <= ang_s)
        dist = g.length(dx, dz)
        vhit = jnp.trunc(dist).astype(jnp.int32) <= orad  # (int)distance <= RadiusMm
        axx, axz = g.normalize(-ez, ex)
        da = axx * px + axz * pz
        min_a, max_a = jnp.min(da), jnp.max(da)
        b0 = g.dot(axx, axz, cx - axx * rf, cz - axz * rf)
        b1 = g.dot(axx, axz, cx + axx * rf, cz + axz * rf)
        min_b, max_b = jnp.minimum(b0, b1), jnp.maximum(b0, b1)
        over = jnp.where(min_a < min_b, min_b - max_a <= 0, min_a - max_b <= 0)
        live = ~done
        v_sel = live & in_region & vhit
        sat = live & ~in_region
        stop_gap = sat & ~over & ~inter
        nx, nz = jnp.where(v_sel, dx, nx), jnp.where(v_sel, dz, nz)
        depth = jnp.where(v_sel, rf - dist, depth)
        hit = hit | v_sel
        inter = inter | (sat & over)
        done = done | v_sel | stop_gap
    throws = ~done
    ctr = g.center(poly, n)
    flip = g.dot(ctr[0] - cx, ctr[1] - cz, nx, nz) < 0
    nx, nz = jnp.where(flip, -nx, nx), jnp.where(flip, -nz, nz)
    zero = F32(0)
    nx, nz = jnp.where(hit, nx, zero), jnp.where(hit, nz, zero)
    mx, mz = nx * depth, nz * depth
    res = Hit(hit=hit, normal=jnp.stack([nx, nz]), mtv=jnp.stack([mx, mz]),
              action=jnp.where(hit, jnp.stack([cx + mx, cz + mz]), zero))
    return res, throws


def _fish_fish_pair(params: Params, st: _Pass, fish: FishState, f1: jax.Array, f2: jax.Array,
                    v1: jax.Array) -> _Pass:
    """One f1-f2 pair: detection, half-cycle rollback and second detection, response.

    The second detection runs on the polygons left by the first (Mission's rebuild after the rollback does
    not reach the fish), so only the positions it corrects are rolled back.
    """
    clean = params.physics == "clean"
    t1, t2 = fish.tail[f1], fish.tail[f2]
    v2 = velocity_vector(fish.v[f2], st.vdir[f2])
    th1, th2 = st.theta[f1], st.theta[f2]
    p1, p2, r1, g1, gt1, g2, gt2 = detect_fish_fish(params, st.pos[f1], th1, t1, st.pos[f2], th2, t2,
                                                    st.gpos[f1], st.gth[f1], st.gpos[f2], st.gth[f2])

    def hit_branch(_: None) -> tuple:
        q1 = p1 - F32(0.05) * v1
        q2 = p2 - v2 * F32(0.05)
        q1b, q2b, r2, g1b, gt1b, g2b, gt2b = detect_fish_fish(params, q1, th1, t1, q2, th2, t2, g1, gt1, g2, gt2)
        a1 = jnp.where(r2.hit, q1b, p1)
        a2 = jnp.where(r2.hit, q2b, p2)
        res = r2.where(r2.hit, r1) if clean else r2
        h1 = _head1(params, g1b, gt1b, t1)  # PolygonVertices[0] as the fish holds it
        h2 = _head1(params, g2b, gt2b, t2)
        va, vb, dwa, dwb = response_fish_fish(res.normal, v1, v2, h1, h2, a1, a2, res.action, th1, th2, clean)
        return (a1 + va * F32(0.01), a2 + vb * F32(0.01), th1 + dwa * F32(0.01), th2 + dwb * F32(0.01),
                st.vdir[f1] + dwa * F32(0.01), st.vdir[f2] + dwb * F32(0.01), r2.hit, g1b, gt1b, g2b, gt2b)

    def miss_branch(_: None) -> tuple:
        return (p1, p2, th1, th2, st.vdir[f1], st.vdir[f2], jnp.zeros((), bool), g1, gt1, g2, gt2)

    a1, a2, n1, n2, vd1, vd2, h2, g1, gt1, g2, gt2 = jax.lax.cond(r1.hit, hit_branch, miss_branch, None)
    flag = r1.hit | h2
    return dataclasses.replace(
        st, pos=st.pos.at[f1].set(a1).at[f2].set(a2), theta=st.theta.at[f1].set(n1).at[f2].set(n2),
        vdir=st.vdir.at[f1].set(vd1).at[f2].set(vd2), gpos=st.gpos.at[f1].set(g1).at[f2].set(g2),
        gth=st.gth.at[f1].set(gt1).at[f2].set(gt2),
        f_fish=st.f_fish.at[f1].set(st.f_fish[f1] | flag).at[f2].set(st.f_fish[f2] | flag))


def _fish_ball(params: Params, st: _Pass, fish: FishState, f1: jax.Array, k: jax.Array | int, v1: jax.Array,
               rb: int | jax.Array) -> _Pass:
    """Fish f1 and ball k: detection, rollback, second detection (on the held polygons), response (spec 5.3)."""
    clean = params.physics == "clean"
    tail = fish.tail[f1]
    vb = velocity_vector(st.bv[k], st.bvdir[k])
    th = st.theta[f1]
    p, b, r1, gp, gt = detect_fish_ball(params, st.pos[f1], th, tail, st.bpos[k], st.gpos[f1], st.gth[f1], rb)

    def hit_branch(_: None) -> tuple:
        q = p - F32(0.05) * v1
        c = b - vb * F32(0.05)
        q2, c2, r2, gp2, gt2 = detect_fish_ball(params, q, th, tail, c, gp, gt, rb)
        pf = jnp.where(r2.hit, q2, p)
        pb = jnp.where(r2.hit, c2, b)
        res = r2.where(r2.hit, r1) if clean else r2
        head = _head1(params, gp2, gt2, tail)
        vf2, vb2, dw = response_fish_ball(res.normal, v1, vb, head, pf, res.action, th, clean)
        sp, d = speed_and_direction(vb2, vb2[1])
        return (th + dw * F32(0.01), pf + vf2 * F32(0.01), st.vdir[f1] + dw * F32(0.01), pb, sp, d, r2.hit,
                gp2, gt2)

    def miss_branch(_: None) -> tuple:
        return th, p, st.vdir[f1], b, st.bv[k], st.bvdir[k], jnp.zeros((), bool), gp, gt

    th2, pf, vd, pb, sp, d, h2, gp, gt = jax.lax.cond(r1.hit, hit_branch, miss_branch, None)
    flag = r1.hit | h2
    return dataclasses.replace(
        st, theta=st.theta.at[f1].set(th2), pos=st.pos.at[f1].set(pf), vdir=st.vdir.at[f1].set(vd),
        gpos=st.gpos.at[f1].set(gp), gth=st.gth.at[f1].set(gt),
        bpos=st.bpos.at[k].set(pb), bv=st.bv.at[k].set(sp), bvdir=st.bvdir.at[k].set(d),
        f_ball=st.f_ball.at[f1].set(st.f_ball[f1] | flag), b_fish=st.b_fish.at[k].set(st.b_fish[k] | flag),
        b_obst=st.b_obst.at[k].set(st.b_obst[k] & ~flag))  # a hit sets Ball.Collision = FISH_BALL


def _ball_border(params: Params, st: _Pass, radii: tuple[int, ...]) -> _Pass:
    """Ball-border for every ball: detection, response (restitution 0.001), detection again."""
    clean = params.physics == "clean"

    def one_ball(k: jax.Array | int, rb: int | jax.Array, st: _Pass) -> _Pass:
        vel = velocity_vector(st.bv[k], st.bvdir[k])
        b, hit, n = detect_ball_border(params, st.bpos[k], rb)
        v2 = response_ball_static(n, vel, 0.001)
        # The original takes the sign from velocityAfterCollisionB.Z, which is always 0 (spec 5.6).
        st = _set_ball_velocity(st, k, v2, v2[1] if clean else F32(0), hit)
        b2, _, _ = detect_ball_border(params, b, rb)
        return dataclasses.replace(st, bpos=st.bpos.at[k].set(jnp.where(hit, b2, b)))

    return _ball_loop(radii, one_ball, st)


def ball_radii_of(params: Params, num_balls: int, ball_radii: tuple[int, ...] | None) -> tuple[int, ...]:
    """Each ball's ``RadiusMm`` (python ints): ``ball_radii`` or ``params.ball_radius`` for every ball."""
    if ball_radii is None:
        return (int(params.ball_radius),) * num_balls
    radii = tuple(int(r) for r in ball_radii)
    if len(radii) != num_balls:
        raise ValueError(f"ball_radii has {len(radii)} entries for {num_balls} balls; give one RadiusMm per ball")
    return radii


def resolve(params: Params, fish: FishState, balls: BallState, order: jax.Array,
            obstacles: Obstacles | None = None, ball_radii: tuple[int, ...] | None = None
            ) -> tuple[FishState, BallState, Contacts]:
    """``Mission.ProcessCollision`` for one match (spec 5.1), sequential and in place.

    Geometry: each fish enters with polygons built at its current pose (``ProcessFishLocomotion`` rebuilt
    them). Inside the pass they are rebuilt only by the detectors, on a hit; every other move (rollback,
    response nudge, wall clamp, heading change) leaves them where they were, and later tests of the same cycle
    see them there, as in the original.

    Args:
      params: constants (``params.physics`` selects "urwpg" or "clean").
      fish: (N,) fish after this cycle's locomotion; ``fish.tail`` holds the tail angles in force.
      balls: (M,) balls after this cycle's ball update.
      order: (N,) int32 fish indices in ``TeamsRef`` order (``match_state.teams_ref_order``).
      obstacles: static obstacles, or None.
      ball_radii: (M,) static ``RadiusMm`` per ball (None: ``params.ball_radius`` for every ball).
    Returns: (fish with pos/theta/vdir corrected, balls with pos/v/vdir, :class:`Contacts`). Fish speeds are
      never changed by collisions (the original only nudges positions and headings).
    """
    n = fish.pos.shape[0]
    m = balls.pos.shape[0]
    radii = ball_radii_of(params, m, ball_radii)
    obst = Obstacles.empty() if obstacles is None else obstacles
    zn, zm = jnp.zeros((n,), bool), jnp.zeros((m,), bool)
    pos, theta = fish.pos.astype(F32), fish.theta.astype(F32)
    st = _Pass(pos=pos, theta=theta, vdir=fish.vdir.astype(F32), gpos=pos, gth=theta,
               bpos=balls.pos.astype(F32), bv=balls.v.astype(F32), bvdir=balls.vdir.astype(F32),
               f_ball=zn, f_fish=zn, f_pool=zn, f_obst=zn, b_fish=zm, b_obst=zm, aborted=jnp.zeros((), bool))
    # Only the original's fish-round obstacle routine can throw (clean physics uses the circle test).
    can_throw = obst.round_center.shape[0] > 0 and params.physics != "clean"
    st = _ball_obstacles(params, st, obst, radii)
    st = _ball_ball(params, st, radii)
    order = jnp.asarray(order, jnp.int32)

    def per_fish(i: jax.Array, st_in: _Pass) -> _Pass:
        f1 = order[g.unhoisted(i)]  # the fish and pair loops stay out of one-kernel compilation (compile time)
        v1 = velocity_vector(fish.v[f1], st_in.vdir[f1])  # once per fish, before its obstacles
        st = _fish_obstacles(params, st_in, fish, f1, v1, obst)
        if not can_throw:
            return _fish_rest(st, f1, v1, i)
        # a throw skips the rest of the pass: this fish's later stages and every later fish
        return _select(st_in.aborted, st_in, _select(st.aborted, st, _fish_rest(st, f1, v1, i)))

    def _fish_rest(st: _Pass, f1: jax.Array, v1: jax.Array, i: jax.Array) -> _Pass:
        def pair(j: jax.Array, st: _Pass) -> _Pass:
            j = g.unhoisted(j)
            f2 = order[j]
            return jax.lax.cond(j > i, lambda s: _fish_fish_pair(params, s, fish, f1, f2, v1), lambda s: s, st)

        st = jax.lax.fori_loop(0, n, pair, st)
        st = _ball_loop(radii, lambda k, rb, s: _fish_ball(params, s, fish, f1, k, v1, rb), st)
        p, flag, gp, gt = detect_fish_border(params, st.pos[f1], st.theta[f1], fish.tail[f1], st.gpos[f1],
                                             st.gth[f1])
        return dataclasses.replace(st, pos=st.pos.at[f1].set(p), gpos=st.gpos.at[f1].set(gp),
                                   gth=st.gth.at[f1].set(gt), f_pool=st.f_pool.at[f1].set(st.f_pool[f1] | flag))

    st = jax.lax.fori_loop(0, n, per_fish, st)
    end = _ball_obstacles(params, _ball_border(params, st, radii), obst, radii)
    st = _select(st.aborted, st, end) if can_throw else end
    out_fish = fish.replace(pos=st.pos, theta=st.theta, vdir=st.vdir)
    balls = balls.replace(pos=st.bpos, v=st.bv, vdir=st.bvdir)
    return out_fish, balls, Contacts(fish_ball=st.f_ball, fish_fish=st.f_fish, fish_pool=st.f_pool,
                                     fish_obstacle=st.f_obst, ball_fish=st.b_fish, polygon_pos=st.gpos,
                                     polygon_theta=st.gth, polygon_tail=fish.tail.astype(F32),
                                     ball_obstacle=st.b_obst, aborted=st.aborted)


def resolve_batch(params: Params, fish: FishState, balls: BallState, order: jax.Array,
                  obstacles: Obstacles | None = None, ball_radii: tuple[int, ...] | None = None
                  ) -> tuple[FishState, BallState, Contacts]:
    """:func:`resolve` over a leading batch axis B of fish, balls and order (obstacles shared)."""
    return jax.vmap(lambda f, b, o: resolve(params, f, b, o, obstacles, ball_radii))(fish, balls, order)
