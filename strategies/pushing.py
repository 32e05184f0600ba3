"""Shared pieces of the parametric ball-pushing baselines (:mod:`strategies.pocket_pusher`,
:mod:`strategies.rescuer`): push a ball towards a point, go round a wall, steer.

The push (:func:`push_target`) is the recording harness's striker (``HStrike``, the C# prototype of these
baselines, which scored in the original): while the fish lies in a cone behind the ball as seen from the
destination (more than 60 mm behind it, lateral offset < ``cone`` x distance behind + 25 mm) it steers at
the point ``lead_mm`` beyond the ball; otherwise it goes to the approach point ``behind_mm`` behind the ball
on the ball -> destination line, first 1.2 ``behind_mm`` to the side when it is level with or ahead of the
ball. Every fresh fish-ball contact stops the ball dead (spec 5.3), so a ball only travels while a fish keeps
its nose on it. Steering (:func:`codes`) is the harness's proportional ``HGoTo``, on the noise-free hull
pose.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.state import F32, I32


def length(v: jax.Array) -> jax.Array:
    """(...,) length of (..., 2) vectors (written out: sums over the size-2 axis are slow under vmap)."""
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def unit(v: jax.Array) -> jax.Array:
    """(..., 2) unit vectors (zero stays zero)."""
    n = length(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def push_target(pos: jax.Array, ball: jax.Array, ball_dest: jax.Array, behind_mm: jax.Array,
                lead_mm: jax.Array, cone: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Where each fish steers to push its ball towards ``ball_dest`` (HStrike, see the module docstring).

    Args: pos, ball, ball_dest (F, 2) [mm]; behind_mm, lead_mm [mm] and cone (push-cone half-width per mm
      behind the ball) () float32.
    Returns: (dest (F, 2) [mm] the point to steer the centre at, pushing (F,) bool, near (F,) bool: not
      pushing and within 200 mm of the approach point).
    """
    d = unit(ball_dest - ball)
    rel = pos - ball
    along = rel[:, 0] * d[:, 0] + rel[:, 1] * d[:, 1]  # < 0: behind the ball
    lat = -rel[:, 0] * d[:, 1] + rel[:, 1] * d[:, 0]  # signed offset from the line
    pushing = (along < F32(-60)) & (jnp.abs(lat) < cone * (-along) + F32(25))
    side = jnp.where(lat >= 0, F32(1), F32(-1))[:, None]
    perp = jnp.stack([-d[:, 1], d[:, 0]], -1)
    way = ball - d * behind_mm
    # level with or ahead of the ball: to the side first, so the fish does not push the ball backwards
    way = jnp.where((along > F32(-40))[:, None], way + perp * side * F32(1.2) * behind_mm, way)
    near = ~pushing & (length(way - pos) < F32(200))
    dest = jnp.where(pushing[:, None], ball + d * lead_mm, way)
    return dest, pushing, near


def round_walls(pos: jax.Array, dest: jax.Array, walls_x: tuple[float, ...], half_z: float,
                pass_z: float | jax.Array, margin: float = 30.0) -> jax.Array:
    """(F, 2) where to steer instead of ``dest`` when one of the walls x = w, |z| <= half_z (``walls_x``) cuts
    the straight line from the fish to ``dest`` (with ``margin`` mm to spare): the point (w -+ 110, +-pass_z)
    on the fish's side of that wall, at the end the line crosses nearer to (the first wall in order wins).

    Args: pos, dest (F, 2) [mm]; walls_x: static wall positions [mm]; half_z, pass_z, margin [mm].
    """
    out = dest
    done = jnp.zeros(pos.shape[:1], bool)
    for w in walls_x:
        fx, dx = pos[:, 0] - F32(w), dest[:, 0] - F32(w)
        span = dest[:, 0] - pos[:, 0]
        t = jnp.where(span != 0, -fx / jnp.where(span != 0, span, F32(1)), F32(0))
        z_cross = pos[:, 1] + t * (dest[:, 1] - pos[:, 1])
        blocked = (fx * dx < 0) & (jnp.abs(z_cross) < F32(half_z + margin)) & ~done
        zs = jnp.where(z_cross >= 0, F32(1), F32(-1))
        wp = jnp.stack([F32(w) + jnp.where(fx < 0, F32(-110), F32(110)), zs * jnp.asarray(pass_z, F32)], -1)
        out = jnp.where(blocked[:, None], wp, out)
        done = done | blocked
    return out


def codes(pos: jax.Array, theta: jax.Array, dest: jax.Array, vcode: jax.Array, turn_gain: jax.Array
          ) -> jax.Array:
    """(F, 2) int32 [VCode, TCode] steering each fish centre at ``dest`` (the harness's ``HGoTo``).

    TCode 7 + ``turn_gain`` x heading error [rad] (rounded, clipped to 0..14), 15 / 0 beyond +-2.3 rad; VCode
    2 above 1 rad of heading error, 4 above 0.5, 8 above 0.2, else ``vcode`` (at most 8 within 150 mm).
    Proportional, unlike the striker's bang-bang :func:`strategies.striker.steer_codes`: with the 10-cycle
    turn ramp a bang-bang turn in place overshoots and a fish facing away from its point swings for ever.
    Args: pos, dest (F, 2) [mm]; theta (F,) [rad]; vcode (F,) or (); turn_gain () [codes / rad].
    """
    d = dest - pos
    err = jnp.arctan2(d[:, 1], d[:, 0]) - theta
    err = jnp.mod(err + F32(np.pi), F32(2 * np.pi)) - F32(np.pi)
    k = jnp.clip(jnp.round(err * turn_gain), -7, 7).astype(I32)
    t = jnp.where(err > F32(2.3), I32(15), jnp.where(err < F32(-2.3), I32(0), I32(7) + k))
    a = jnp.abs(err)
    v = jnp.where(a > F32(1.0), F32(2), jnp.where(a > F32(0.5), F32(4), jnp.where(a > F32(0.2), F32(8),
                                                                                   jnp.round(vcode))))
    v = jnp.where((length(d) < F32(150)) & (v > 8), F32(8), v)
    return jnp.stack([jnp.clip(v, 0, 14).astype(I32), t], -1)
