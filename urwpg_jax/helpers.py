"""PoseToPose and Dribble of the original ``URWPGSim2D.StrategyHelper`` in JAX (spec 7).

Both functions decide the gears of **one** fish and are pure, so ``jax.vmap`` runs them over a team's fish
(``in_axes=0`` on a :class:`~urwpg_jax.observe.TeamView`) and over a population of gains. They reproduce the
original's arithmetic operation by operation: the terms the original computes in C# ``double`` are computed in
float64 here (``jax_enable_x64`` is on, see :mod:`urwpg_jax._xla_setup`), the ``float`` terms in float32, and
the gear searches (``while`` loops over the non-monotone speed table) keep their exact stopping rule. Divisions
by zero are left to IEEE semantics on purpose: the original's branches then see ``inf``/``NaN`` and so do ours
(the outputs are integer codes, so no NaN escapes).

The constants hard-coded inside the original functions are the defaults of :class:`PoseToPoseGains` and
:class:`DribbleGains`, so a search can tune them; the original's call arguments (thresholds, VCode1/2,
cycles) stay arguments. Integer-valued gains are rounded to the nearest integer before use.

Conventions (spec 4): +X right, +Z down, angles clockwise from +X in (-pi, pi]; positions [x, z] in mm.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from .observe import TeamView
from .params import Tables
from .state import F32, I32

F64 = jnp.float64

DEG_TO_RAD_F = np.float32(0.0174532924)  # XNA MathHelper.ToRadians multiplies by this float
_PI = np.pi  # System.Math.PI (double)


def _g(x: float, dtype: type = F32) -> jax.Array:
    return jnp.asarray(x, dtype)


def _field(x: float, dtype: type = F32) -> dataclasses.Field:  # type: ignore[type-arg]
    return dataclasses.field(default_factory=lambda: _g(x, dtype))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PoseToPoseGains:
    """The constants inside the original ``PoseToPose``; the defaults are the original's.

    Attributes (all () arrays):
      k1, k2, k3: float32 phase-2 control gains (0.6, 12, 18).
      lambda_gain: float32 phase-1 line-of-sight-rate gain (50).
      far_vcode: float32 (integer-valued) phase-1 VCode (8).
      turn_vcode: float32 (integer-valued) VCode when the heading error exceeds the angle threshold (1).
      tmp_ratio: **float64** fraction of ``disThreshold`` within which the temporary point counts as reached
        (0.2, a C# double constant: float32 would move the phase boundary).
      stop_radius_mm: float32 [mm] phase-2 stop radius (150).
      stop_angle_deg: float32 [deg] phase-2 stop heading error (10).
    """

    k1: jax.Array = _field(0.6)
    k2: jax.Array = _field(12.0)
    k3: jax.Array = _field(18.0)
    lambda_gain: jax.Array = _field(50.0)
    far_vcode: jax.Array = _field(8.0)
    turn_vcode: jax.Array = _field(1.0)
    tmp_ratio: jax.Array = _field(0.2, F64)
    stop_radius_mm: jax.Array = _field(150.0)
    stop_angle_deg: jax.Array = _field(10.0)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class DribbleGains:
    """The constants inside the original ``Dribble``; the defaults are the original's.

    Attributes (all () float32 arrays):
      near_mm: [mm] below this distance the fish steers along ``destDirRad`` instead of at the point (30).
      horizon_cycles: [cycles] cap of the distance-based time estimate, 15 cycles = 1.5 s at 100 ms (15).
      vcode_cap: (integer-valued) highest VCode of the speed search (10).
      turn_vcode: (integer-valued) VCode when the heading error exceeds ``angleTheta2`` (1).
    """

    near_mm: jax.Array = _field(30.0)
    horizon_cycles: jax.Array = _field(15.0)
    vcode_cap: jax.Array = _field(10.0)
    turn_vcode: jax.Array = _field(1.0)


def _code(x: jax.Array) -> jax.Array:
    """An integer-valued gain as a gear code: nearest integer, clipped to the tables' 0..15."""
    return jnp.clip(jnp.round(jnp.asarray(x, F32)), 0, 15).astype(I32)


def get_angle_degree(v: jax.Array) -> jax.Array:
    """``GetAngleDegree``: the direction of the vector ``v`` [x, z] in degrees, as the original computes it.

    Args:
      v: (..., 2) float32 [mm].
    Returns:
      (...) float32 [deg] in (-180, 180]; 0 for the zero vector. atan(z/x) in double from the float32
      quotient, rounded to float32, then +-180 in float32 for x < 0.
    """
    v = jnp.asarray(v, F32)
    x, y = v[..., 0], v[..., 1]
    x_is_0 = x == 0  # |x| < float.Epsilon (the smallest denormal) only holds for 0
    q = y / jnp.where(x_is_0, F32(1), x)  # float32 quotient, as C# float / float
    base = (F64(180) * jnp.arctan(q.astype(F64)) / F64(_PI)).astype(F32)
    neg_x = jnp.where(y >= 0, base + F32(180), base - F32(180))
    on_axis = jnp.where(y > 0, F32(90), jnp.where(y < 0, F32(-90), F32(0)))
    return jnp.where(x_is_0, on_axis, jnp.where(x < 0, neg_x, base))


def to_radians(deg: jax.Array) -> jax.Array:
    """XNA ``MathHelper.ToRadians`` (float32 product with 0.0174532924f)."""
    return jnp.asarray(deg, F32) * DEG_TO_RAD_F


def _norm_delta(d: jax.Array) -> jax.Array:
    """A float64 angle difference moved into (-pi, pi] by a single +-2pi, as the original does."""
    return jnp.where(d > _PI, d - 2 * _PI, jnp.where(d < -_PI, d + 2 * _PI, d))


def _dist_d(a: jax.Array, b: jax.Array) -> jax.Array:
    """sqrt(pow(ax-bx, 2) + pow(az-bz, 2)): float32 differences, squared and summed in double."""
    d = (jnp.asarray(a, F32) - jnp.asarray(b, F32)).astype(F64)
    return jnp.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1])


def _leading_true(mask: jax.Array) -> jax.Array:
    """How many entries at the start of ``mask`` (last axis, static length <= 15) are True: the step count of
    a ``while``. Written out elementwise: a cumprod along a tiny axis, batched under vmap, is slow on CPU."""
    alive = jnp.ones(mask.shape[:-1], bool)
    count = jnp.zeros(mask.shape[:-1], I32)
    for i in range(mask.shape[-1]):
        alive = alive & mask[..., i]
        count = count + alive.astype(I32)
    return count


def _search_up(table: jax.Array, start: int, stop: jax.Array, target: jax.Array) -> jax.Array:
    """``c = start; while (c < stop && table[c] < target) c++`` for a traced ``stop`` in start..15."""
    idx = jnp.arange(start, 15, dtype=I32)
    mask = (idx < stop) & (table[start:15].astype(F64) < target)
    return I32(start) + _leading_true(mask)


def _turn_search(t_table: jax.Array, target: jax.Array, left: jax.Array) -> jax.Array:
    """The TCode search from 7: down while ``T[c] > target`` (to 0) when ``left``, else up while ``T[c] < target``
    (to 14). ``target`` is float64; the table's float32 values are compared in double, as the original does."""
    t = t_table.astype(F64)
    down = I32(7) - _leading_true(t[7:0:-1] > target)  # checks T[7], T[6], ..., T[1]
    up = I32(7) + _leading_true(t[7:14] < target)  # checks T[7], ..., T[13]
    return jnp.where(left, down, up)


def _tables(tables: Tables | None) -> Tables:
    return Tables.default() if tables is None else tables


def pose_to_pose(
    fish: TeamView,
    dest: jax.Array,
    dest_dir: jax.Array,
    ang_thr_deg: jax.Array,
    dis_thr: jax.Array,
    times: jax.Array,
    *,
    ms_per_cycle: int = 100,
    tables: Tables | None = None,
    gains: PoseToPoseGains | None = None,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``Helpers.PoseToPose``: steer one fish to the pose (``dest``, ``dest_dir``).

    Phase 1 (the fish is farther than ``tmp_ratio*dis_thr`` from the temporary point ``dis_thr`` behind the
    destination, and ``times == 0``): aim at the temporary point with VCode ``far_vcode`` and a turn from the
    line-of-sight rate. Phase 2: the closed-loop pose stabiliser; it increments ``times``, which the original
    never resets by itself (a strategy resets it). A heading error over ``ang_thr_deg`` overrides both with the
    sharp turn (VCode ``turn_vcode``, TCode 1 left / 13 right) and leaves ``times`` alone.

    Args:
      fish: one fish's view (leaves without the fish axis: pos (2,), theta (), v (), omega (), hull (7, 2)).
      dest: (2,) float32 [mm] destination. dest_dir: () float32 [rad] destination heading.
      ang_thr_deg: () float32 [deg] (the original's ``angThreshold``). dis_thr: () float32 [mm].
      times: () int32 the ``ref int times`` counter (keep it in the policy state).
      ms_per_cycle: static cycle length [ms]. tables: gear tables (default: the shipped Core's).
      gains: the function's internal constants (default: the original's).
    Returns:
      (vcode () int32, tcode () int32, times () int32).
    """
    tb, g = _tables(tables), PoseToPoseGains() if gains is None else gains
    src = jnp.asarray(fish.pos, F32)
    dest = jnp.asarray(dest, F32)
    dest_dir = jnp.asarray(dest_dir, F32)
    theta, v = jnp.asarray(fish.theta, F32), jnp.asarray(fish.v, F32)
    dis_thr = jnp.asarray(dis_thr, F32)
    times = jnp.asarray(times, I32)

    dist = _dist_d(dest, src)
    dd = dest_dir.astype(F64)
    tmp = jnp.stack([(dest[0].astype(F64) - dis_thr.astype(F64) * jnp.cos(dd)).astype(F32),
                     (dest[1].astype(F64) - dis_thr.astype(F64) * jnp.sin(dd)).astype(F32)])
    phase1 = (_dist_d(tmp, src) > jnp.asarray(g.tmp_ratio, F64) * dis_thr.astype(F64)) & (times == 0)
    aim = jnp.where(phase1, tmp, dest)

    dir_rad = to_radians(get_angle_degree(aim - src)).astype(F64)
    dtheta = _norm_delta(dir_rad - theta.astype(F64))
    left = dtheta <= 0
    sharp = jnp.abs(dtheta) > jnp.asarray(ang_thr_deg, F32).astype(F64) * _PI / 180.0

    # Phase 1: turn rate from the line-of-sight rate, all in float32 (the original's `float lamdadot`).
    dx, dz = aim[0] - src[0], aim[1] - src[1]
    sin_t = jnp.sin(theta.astype(F64)).astype(F32)
    cos_t = jnp.cos(theta.astype(F64)).astype(F32)
    num = dx * (v * sin_t) - (-aim[1] + src[1]) * (v * cos_t)
    den = dx * dx + dz * dz  # (float)pow(float, 2) is the correctly rounded float square
    lamdadot = num / jnp.where(phase1, den, F32(1))  # den > 0 whenever phase 1 is taken
    t1 = _turn_search(tb.t_table, (jnp.asarray(g.lambda_gain, F32) * lamdadot).astype(F64), left)

    # Phase 2: the pose stabiliser in the destination's frame (world -> local, Common/Helpers.cs).
    times2 = times + 1
    thetae = dest_dir - theta  # float, not normalised
    c, s = jnp.cos(dd).astype(F32), jnp.sin(dd).astype(F32)
    xw, zw, x0, z0 = src[0], src[1], dest[0], dest[1]
    x_loc = xw * c + zw * s - x0 * c - z0 * s
    z_loc = -xw * s + zw * c + x0 * s - z0 * c
    arg = (times2 * ms_per_cycle).astype(F32) / F32(1000)
    sin_a = jnp.sin(arg.astype(F64))
    u1 = -jnp.asarray(g.k1, F32) * x_loc * (sin_a * sin_a).astype(F32)
    tan_e = jnp.tan(thetae.astype(F64)).astype(F32)
    u2 = u1 * jnp.asarray(g.k2, F32) * z_loc + u1 * jnp.asarray(g.k3, F32) * tan_e
    cos_e = jnp.cos(thetae.astype(F64))
    v_target = u1.astype(F64) / cos_e
    w_target = u2.astype(F64) * (cos_e * cos_e)
    stop = (dist < jnp.asarray(g.stop_radius_mm, F32).astype(F64)) & (
        jnp.abs(dtheta) < jnp.asarray(g.stop_angle_deg, F32).astype(F64) * _PI / 180.0)
    v2 = jnp.where(stop, I32(0), _search_up(tb.v_table, 2, I32(14), v_target))
    t2 = jnp.where(stop, I32(7), _turn_search(tb.t_table, w_target, left))

    vcode = jnp.where(sharp, _code(g.turn_vcode), jnp.where(phase1, _code(g.far_vcode), v2))
    tcode = jnp.where(sharp, jnp.where(left, I32(1), I32(13)), jnp.where(phase1, t1, t2))
    times_out = jnp.where(sharp, times, jnp.where(phase1, I32(0), times2))
    return vcode.astype(I32), tcode.astype(I32), times_out.astype(I32)


def dribble(
    fish: TeamView,
    dest: jax.Array,
    dest_dir: jax.Array,
    theta1_deg: jax.Array,
    theta2_deg: jax.Array,
    dis_thr: jax.Array,
    vcode1: jax.Array,
    vcode2: jax.Array,
    cycles: jax.Array,
    *,
    flag: bool | jax.Array = True,
    ms_per_cycle: int = 100,
    tables: Tables | None = None,
    gains: DribbleGains | None = None,
) -> tuple[jax.Array, jax.Array]:
    """``Helpers.Dribble``: steer one fish (and the ball it pushes) at ``dest``.

    The speed is the slowest gear that covers the distance in the time a full-rate turn needs, replaced by
    ``turn_vcode`` when the heading error exceeds ``theta2_deg`` and by ``vcode1`` (far) / ``vcode2`` (within
    ``dis_thr``) when it is under ``theta1_deg``. The turn is the gear nearest the rate that closes the error
    within the distance-based time, replaced by the opposite second-sharpest gear (TCode 12 / 2) when the
    current turn rate over ``cycles`` cycles would overshoot.

    Args:
      fish: one fish's view (leaves without the fish axis). dest: (2,) float32 [mm]. dest_dir: () [rad].
      theta1_deg, theta2_deg: () float32 [deg] (``angleTheta1/2``). dis_thr: () float32 [mm].
      vcode1, vcode2: () integer-valued (int or float, rounded and clipped to 0..15).
      cycles: () [cycles] gear-switch estimate (the original: an int, 5..20 advised); float values allowed.
      flag: True measures the distance from ``PositionMm``, False from the head ``PolygonVertices[0]``.
      ms_per_cycle: static [ms]. tables: gear tables. gains: the function's internal constants.
    Returns:
      (vcode () int32, tcode () int32).
    """
    tb, g = _tables(tables), DribbleGains() if gains is None else gains
    pos = jnp.asarray(fish.pos, F32)
    src = jnp.where(jnp.asarray(flag), pos, jnp.asarray(fish.hull, F32)[0])
    dest = jnp.asarray(dest, F32)
    theta, omega = jnp.asarray(fish.theta, F32), jnp.asarray(fish.omega, F32)
    ms = F64(ms_per_cycle)
    secs1 = jnp.asarray(g.horizon_cycles, F32).astype(F64) * ms / 1000.0
    secs2 = jnp.asarray(cycles, F32).astype(F64) * ms / 1000.0

    dist = _dist_d(dest, src)
    dir_rad = to_radians(get_angle_degree(dest - pos)).astype(F64)  # from PositionMm whatever the flag
    dir_rad = jnp.where(dist < jnp.asarray(g.near_mm, F32).astype(F64), jnp.asarray(dest_dir, F32).astype(F64),
                        dir_rad)
    dtheta = _norm_delta(dir_rad - theta.astype(F64))
    abs_dt = jnp.abs(dtheta)

    w_max = (jnp.abs(tb.t_table[0]) + jnp.abs(tb.t_table[14])) / F32(2)  # float
    v_target = dist / jnp.abs(dtheta / w_max.astype(F64))
    vc = _search_up(tb.v_table, 1, _code(g.vcode_cap), v_target)
    near_code = jnp.where(dist > jnp.asarray(dis_thr, F32).astype(F64), _code(vcode1), _code(vcode2))
    vc = jnp.where(abs_dt > jnp.asarray(theta2_deg, F32).astype(F64) * _PI / 180.0, _code(g.turn_vcode),
                   jnp.where(abs_dt < jnp.asarray(theta1_deg, F32).astype(F64) * _PI / 180.0, near_code, vc))

    t_dist = jnp.minimum(dist / tb.v_table[14].astype(F64), secs1)  # `if (t > s1) t = s1`
    w_target = dtheta / t_dist
    left = dtheta <= 0
    tc = _turn_search(tb.t_table, w_target, left)
    drift = omega.astype(F64) * secs2
    tc = jnp.where(left, jnp.where(drift < dtheta, I32(12), tc), jnp.where(drift > dtheta, I32(2), tc))
    return vc.astype(I32), tc.astype(I32)


def fish_of(team: TeamView, i: int | jax.Array) -> TeamView:
    """Fish ``i`` of a team view, as the one-fish view that :func:`pose_to_pose` and :func:`dribble` take."""
    return jax.tree_util.tree_map(lambda a: a[i], team)
