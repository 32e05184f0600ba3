"""Ball locomotion of ``Core.Locomotion.UpdateBallLocomotionPara`` (spec 3): integer-mm steps, piecewise friction."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .fish import integer_step
from .params import Params
from .state import F32, BallState


def update_ball(params: Params, ball: BallState, noise: jax.Array) -> BallState:
    """One cycle of free ball motion.

    The ball moves only while V > 0, by whole millimetres, plus the ball noise (the same draw on X and Z, as
    the original). Friction is -250 / -100 / -25 / -6.25 mm/s^2 for V >= 100 / 50 / 25 / below; the speed
    never goes negative and the direction resets to 0 when the ball stops. The ``-30.8f`` the mission passes is
    overwritten inside Core, so it is not a parameter here.

    Args:
      ball: (M,) balls. noise: (M,) float32 [mm] the ball component of ``GlobalInterference`` (0 when off).
    """
    t = params.dt
    moving = ball.v > 0
    vt = ball.v * t
    x = ball.pos[:, 0] + integer_step(vt, ball.vdir, jnp.cos) + noise
    z = ball.pos[:, 1] + integer_step(vt, ball.vdir, jnp.sin) + noise
    acc = params.tables.ball_accel
    a = jnp.where(ball.v >= 100, acc[0], jnp.where(ball.v >= 50, acc[1], jnp.where(ball.v >= 25, acc[2], acc[3])))
    v = jnp.maximum(ball.v + a * t, F32(0))
    vdir = jnp.where(v > 0, ball.vdir, F32(0))
    pos = jnp.where(moving[:, None], jnp.stack([x, z], -1), ball.pos)
    return ball.replace(pos=pos, v=jnp.where(moving, v, ball.v), vdir=jnp.where(moving, vdir, ball.vdir))
