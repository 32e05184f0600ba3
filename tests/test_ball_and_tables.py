"""Ball deceleration and the Core tables against the traces recorded from the original (spec 2.2, 3)."""

import urwpg_jax  # noqa: F401

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load

from urwpg_jax import ball as B
from urwpg_jax.params import Params
from urwpg_jax.state import BallState

PARAMS = Params.default(pose_noise=False, obs_noise=False)
CASES = load("ball_deceleration")["cases"]


@functools.partial(jax.jit, static_argnums=1)
def _run(ball: BallState, n: int = 60) -> BallState:
    def body(b, _):
        b = B.update_ball(PARAMS, b, jnp.zeros((1,), jnp.float32))
        return b, b

    return jax.lax.scan(body, ball, None, length=n)[1]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_ball__decelerates_like_the_original(case):
    """Integer-mm steps and the -250/-100/-25/-6.25 mm/s^2 friction, bit for bit until it stops."""
    inp, rows = case["inputs"], case["trace"][1:]
    ball = BallState(pos=jnp.asarray(f32([[inp["x0"], inp["z0"]]])), v=jnp.asarray(f32([inp["VelocityMmPs"]])),
                     vdir=jnp.asarray(f32([inp["VelocityDirectionRad"]])))
    traj = _run(ball, len(rows))
    got = {"X": traj.pos[:, 0, 0], "Z": traj.pos[:, 0, 1], "VelocityMmPs": traj.v[:, 0],
           "VelocityDirectionRad": traj.vdir[:, 0]}
    for name, g in got.items():
        np.testing.assert_array_equal(np.asarray(g), f32([r[name] for r in rows]), err_msg=name)


def test_ball__never_negative_and_direction_resets():
    """A slow ball stops at exactly 0 and its direction resets to 0 (spec 3)."""
    ball = BallState(pos=jnp.zeros((1, 2), jnp.float32), v=jnp.array([3.0], jnp.float32),
                     vdir=jnp.array([1.0], jnp.float32))
    traj = _run(ball, 10)
    assert float(traj.v[-1, 0]) == 0.0 and float(traj.vdir[-1, 0]) == 0.0


def test_tables__equal_the_shipped_core():
    """The gear tables, switch-cycle tables and ball friction equal Core.DataBasedOnExperiment."""
    g = load("tables")
    tb = PARAMS.tables
    np.testing.assert_array_equal(np.asarray(tb.v_table), f32(g["VCodeAndVelocityTable"]))
    np.testing.assert_array_equal(np.asarray(tb.t_table), f32(g["TCodeAndAngularVelocityTable"]))
    np.testing.assert_array_equal(np.asarray(tb.v_switch), np.asarray(g["VCodeSwitchCycleCntTable"]))
    np.testing.assert_array_equal(np.asarray(tb.t_switch), np.asarray(g["TCodeSwitchCycleCntTable"]))
    np.testing.assert_array_equal(np.asarray(tb.ball_accel), f32(g["BallAccelerationTable"]))


def test_params__bad_values_are_refused():
    """A physics variant or cycle length outside the allowed set names the field and the choices."""
    with pytest.raises(ValueError, match="physics"):
        Params.default(physics="newtonian")
    with pytest.raises(ValueError, match="ms_per_cycle"):
        Params.default(ms_per_cycle=0)
