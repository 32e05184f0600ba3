"""Fish locomotion of ``URWPGSim2D.Core.Locomotion``: the gear ramp and the pose update (spec 2.3-2.5).

Float32 where the original is float32, float64 where it computes in double. Bit-exactness also needs
``XLA_FLAGS=--xla_cpu_max_isa=AVX`` (set by importing :mod:`urwpg_jax`), because XLA would otherwise fuse
``theta + W*t`` into one FMA rounding.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .params import Params
from .state import F32, I32, FishState

F64 = jnp.float64
_TWO_PI_D = 6.2831854820251465  # the double XNA's WrapAngle divides by
_PI_F = np.float32(3.14159274)
_TWO_PI_F = np.float32(6.28318548)


def wrap_angle(angle: jax.Array) -> jax.Array:
    """XNA ``MathHelper.WrapAngle``: (-pi, pi] via ``Math.IEEERemainder`` in double, then a +-2pi fix-up.

    Args: angle: float32 [rad], any shape. Returns: float32, same shape.
    """
    a = jnp.asarray(angle, F32).astype(F64)
    # IEEERemainder(x, y) = x - y * round_half_even(x / y); exact for |x| < 3y (Sterbenz).
    r = (a - _TWO_PI_D * jnp.round(a / _TWO_PI_D)).astype(F32)
    r = jnp.where(r <= -_PI_F, r + _TWO_PI_F, jnp.where(r > _PI_F, r - _TWO_PI_F, r))
    return r


def convert_value_to_code(value: jax.Array, table: jax.Array) -> jax.Array:
    """``ConvertValueToCode``: the gear whose table entry the value is nearest, searched low to high.

    0 if value < table[0]; else the first i in 0..14 with table[i] <= v < mid(i, i+1) (-> i) or
    mid <= v < table[i+1] (-> i+1); 15 if none matched (the table is not monotonic, so order matters).

    Args: value: (...,) float32. table: (16,) float32. Returns: (...,) int32 in 0..15.
    """
    v = value[..., None]
    lo, hi = table[:-1], table[1:]
    mid = (lo + hi) / F32(2)
    hit_lo = (lo <= v) & (v < mid)
    hit_hi = (mid <= v) & (v < hi)
    hit = hit_lo | hit_hi
    first = jnp.argmax(hit, axis=-1)
    code = jnp.where(jnp.take_along_axis(hit_hi, first[..., None], -1)[..., 0], first + 1, first)
    code = jnp.where(jnp.any(hit, axis=-1), code, 15)
    return jnp.where(value < table[0], 0, code).astype(I32)


def ramp(cur: jax.Array, code: jax.Array, pre: jax.Array, dest: jax.Array, table: jax.Array,
         switch: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """``CalcFishVelocityOrAngularVelocity``: one cycle of the gear-change ramp (flag = 1).

    Args:
      cur: (N,) float32 current value (speed [mm/s] or angular speed [rad/s]).
      code, pre, dest: (N,) int32 internal code, previous target, target.
      table: (16,) float32 gear table. switch: (16, 16) int32 ramp lengths.
    Returns: (cur, code, pre) updated.
    """
    code = jnp.where((dest != pre) & (dest == code), pre, code)
    drift = jnp.abs(cur - table[code]).astype(F64) > 0.01
    code = jnp.where((code == pre) & (code == dest) & drift, convert_value_to_code(cur, table), code)
    moving = dest != code
    n = switch[code, dest].astype(F32)
    n_safe = jnp.where(moving, n, F32(1))
    target = table[dest]
    new_cur = cur + (target - cur) / n_safe
    snapped = ~(jnp.abs(target - new_cur) > jnp.abs(target - table[code]) / n_safe)
    cur = jnp.where(moving, new_cur, cur)
    code = jnp.where(moving & snapped, dest, code)
    return cur, code, dest


def update_velocity(params: Params, fish: FishState) -> FishState:
    """``UpdateFishVelocityAndAngularVelocity``: speed and turn ramps, the |V| < 2 mm/s rule, VDir = heading."""
    tb = params.tables
    v, vcode, pre_v = ramp(fish.v, fish.vcode, fish.pre_vcode, fish.target_vcode, tb.v_table, tb.v_switch)
    w, tcode, pre_t = ramp(fish.omega, fish.tcode, fish.pre_tcode, fish.target_tcode, tb.t_table,
                           tb.t_switch)
    w = jnp.where(jnp.abs(v) < F32(2.0), F32(0), w)  # no turning when (almost) stopped
    return fish.replace(v=v, vcode=vcode, pre_vcode=pre_v, omega=w, tcode=tcode, pre_tcode=pre_t,
                        vdir=wrap_angle(fish.theta))


def integer_step(dist_f32: jax.Array, angle_f32: jax.Array, trig: object) -> jax.Array:
    """``(float)(int)((double)d * Math.Cos(a) + 0.5)``: integer-mm displacement, truncated toward zero.

    Args: dist_f32: float32 [mm] (V*t). angle_f32: float32 [rad]. trig: jnp.cos or jnp.sin.
    Returns: float32 whole millimetres.
    """
    d = dist_f32.astype(F64) * trig(angle_f32.astype(F64)) + 0.5  # type: ignore[operator]
    return jnp.trunc(d).astype(F32)


def pose_noise(params: Params, key: jax.Array, v: jax.Array, w: jax.Array) -> jax.Array:
    """``GlobalInterference(v, w)`` drawn from a JAX key: (..., 3) = heading [rad], position [mm], ball [mm].

    The original seeds a fresh ``System.Random`` from the tick count on every call, so in practice all
    objects share one draw per cycle and runs cannot be repeated. We draw independent uniforms per object from
    ``key`` (reproducible); with ``params.pose_noise`` off every component is exactly 0.
    """
    if not params.pose_noise:
        return jnp.zeros(v.shape + (3,), F32)
    u = (F32(1) - F32(2) * jax.random.uniform(key, v.shape + (3,), F32))
    n0 = u[..., 0] * v * v / F32(500000)
    n1 = w * F32(30) * u[..., 1]
    return jnp.stack([n0, n1, u[..., 2]], axis=-1)


def update_pose(params: Params, fish: FishState, noise: jax.Array) -> FishState:
    """``UpdateFishPose``: move by last cycle's V and VDir in whole millimetres, turn by last cycle's omega.

    Args: noise: (N, 3) float32 from :func:`pose_noise` (zeros when noise is off).
    """
    t = params.dt
    vt = fish.v * t
    dx = integer_step(vt, fish.vdir, jnp.cos)
    dz = integer_step(vt, fish.vdir, jnp.sin)
    x = fish.pos[:, 0] + dx + noise[:, 1] * F32(0.3)
    z = fish.pos[:, 1] + dz + noise[:, 1] * F32(0.7)
    theta = wrap_angle(fish.theta + fish.omega * t + noise[:, 0])
    return fish.replace(prev_pos=fish.pos, prev_theta=fish.theta, pos=jnp.stack([x, z], -1), theta=theta)


def set_decisions(fish: FishState, decisions: jax.Array) -> FishState:
    """``SetDecisionsToFishes``: TargetTactic = decision, clamped to 0..15 as the original does.

    Args: decisions: (N, 2) integer [VCode, TCode]. Floating-point decisions are refused (the original's
      ``Decision`` holds ints; validate host input with :func:`urwpg_jax.validate.check_decisions`).
    """
    decisions = jnp.asarray(decisions)
    if not jnp.issubdtype(decisions.dtype, jnp.integer):
        raise TypeError(
            f"decisions must be an integer array of [VCode, TCode] in 0..15, got dtype {decisions.dtype}; "
            "use urwpg_jax.validate.check_decisions to convert and check strategy output"
        )
    d = jnp.clip(decisions.astype(I32), 0, 15)
    return fish.replace(target_vcode=d[:, 0], target_tcode=d[:, 1])


def locomotion(params: Params, fish: FishState, noise: jax.Array) -> FishState:
    """``ProcessFishLocomotion`` for every fish: pose first, then velocities (shapes are rebuilt by callers)."""
    return update_velocity(params, update_pose(params, fish, noise))
