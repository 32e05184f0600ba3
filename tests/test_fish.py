"""Fish locomotion against the spec's golden vectors and the traces recorded from the original (spec 2.3-2.5)."""

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import f32, load

from urwpg_jax import fish as F
from urwpg_jax.params import Params
from urwpg_jax.state import FishState

PARAMS = Params.default(pose_noise=False, obs_noise=False)
NO_NOISE = jnp.zeros((1, 3), jnp.float32)
KIN_FIELDS = {
    "X": lambda s: s.pos[..., 0], "Z": lambda s: s.pos[..., 1], "BodyDirectionRad": lambda s: s.theta,
    "VelocityMmPs": lambda s: s.v, "VelocityDirectionRad": lambda s: s.vdir,
    "AngularVelocityRadPs": lambda s: s.omega, "VCode": lambda s: s.vcode, "TCode": lambda s: s.tcode,
    "PreVCode": lambda s: s.pre_vcode, "PreTCode": lambda s: s.pre_tcode,
    "TargetVCode": lambda s: s.target_vcode, "TargetTCode": lambda s: s.target_tcode,
}


def _targets(case: dict) -> np.ndarray:
    """(cycles, 2) the target gears of each cycle from the case's schedule."""
    sched = case["inputs"]["schedule"]
    out = []
    for c in range(1, case["inputs"]["cycles"] + 1):
        cur = (0, 7)
        for s in sched:
            if c >= s["from_cycle"]:
                cur = (s["VCode"], s["TCode"])
        out.append(cur)
    return np.asarray(out, np.int32)


def _start(case: dict) -> FishState:
    inp, r0 = case["inputs"], case["trace"][0]
    fs = FishState.at_rest(jnp.array([[inp["x0"], inp["z0"]]]), jnp.array([inp["theta0"]]))
    return fs.replace(vdir=jnp.asarray(f32([r0["VelocityDirectionRad"]])))


@jax.jit
def _run(fs: FishState, targets: jax.Array) -> FishState:
    def body(fs, tgt):
        fs = F.set_decisions(fs, tgt[None])
        fs = F.locomotion(PARAMS, fs, NO_NOISE)
        return fs, fs

    return jax.lax.scan(body, fs, targets)[1]


CASES = load("fish_kinematics")["cases"]


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_locomotion__matches_original_trace_bit_for_bit(case):
    """Every recorded kinematics case (26 x 80 cycles) is reproduced exactly under jit."""
    traj = _run(_start(case), jnp.asarray(_targets(case)))
    for name, get in KIN_FIELDS.items():
        want = np.array([r[name] for r in case["trace"][1:]])
        got = np.asarray(get(traj))[:, 0]
        want = want.astype(got.dtype) if got.dtype.kind == "i" else f32(want)
        mism = np.flatnonzero(got != want)
        assert mism.size == 0, f"{name} differs first at cycle {mism[0] + 1}: {got[mism[0]]} != {want[mism[0]]}"


def _steady(v_target: int, t_target: int, cycles: int = 120) -> FishState:
    fs = FishState.at_rest(jnp.zeros((1, 2)), jnp.zeros((1,)))
    return _run(fs, jnp.tile(jnp.array([[v_target, t_target]], jnp.int32), (cycles, 1)))


@pytest.mark.parametrize(
    ("vcode", "steady"),
    [(1, 9.015), (2, 31.553), (4, 88.349), (6, 132.783), (8, 172.905), (10, 268.516), (12, 295.659),
     (14, 303.692), (15, 314.510)],
)
def test_ramp__steady_speed_from_rest(vcode, steady):
    """Spec 2.3: the speed freezes just below the table value (e.g. V14 -> 303.692, not 307)."""
    v = np.asarray(_steady(vcode, 7).v)[:, 0]
    assert v[-1] == pytest.approx(steady, abs=5e-4)
    assert v[-1] == v[-20], "the speed should have frozen"


@pytest.mark.parametrize(("tcode", "steady"), [(0, -0.35520), (1, -0.29212), (6, -0.04688), (8, 0.04688),
                                               (14, 0.34384), (15, 0.34384)])
def test_ramp__steady_turn_rate_from_rest(tcode, steady):
    """Spec 2.3: steady angular speeds from T7 while swimming at V14."""
    w = np.asarray(_steady(14, tcode).omega)[:, 0]
    assert w[-1] == pytest.approx(steady, abs=5e-6)


def test_ramp__rest_to_v14_sequence():
    """Spec 2.3: 30.7, 58.33, 83.197, 105.577, 125.72 ... 273.408 at cycle 21, 276.768 at 22, 303.692 at 43."""
    v = np.asarray(_steady(14, 7, 60).v)[:, 0]
    np.testing.assert_allclose(v[:5], [30.7, 58.33, 83.197, 105.577, 125.72], atol=6e-4)
    assert v[20] == pytest.approx(273.408, abs=6e-4)
    assert v[21] == pytest.approx(276.768, abs=6e-4)
    assert v[42] == pytest.approx(303.692, abs=6e-4)
    assert v[42] == v[59]


def test_ramp__code_snaps_then_is_reestimated():
    """Spec 2.3: at cycle 22 the code snaps to 14 and is then re-estimated from the speed (to 10)."""
    traj = _steady(14, 7, 30)
    codes = np.asarray(traj.vcode)[:, 0]
    assert codes[21] == 14 and codes[22] == 10


def test_no_turn_below_2_mmps():
    """Spec 2.3: |V| < 2 mm/s means no turning, whatever the turn gear."""
    traj = _steady(0, 0, 30)
    assert np.all(np.asarray(traj.omega) == 0) and np.all(np.asarray(traj.theta) == 0)


@pytest.mark.parametrize(("d", "step"), [(3.7, 4), (3.4, 3), (0.5, 1), (-0.4, 0), (-0.5, 0), (-0.7, 0),
                                         (-3.7, -3), (-3.2, -2)])
def test_integer_step__truncates_after_adding_half(d, step):
    """Spec 2.4: trunc(d + 0.5) is round-half-up for d >= -0.5 but biased toward zero below."""
    got = F.integer_step(jnp.float32(abs(d)), jnp.float32(0.0 if d >= 0 else np.pi), jnp.cos)
    assert float(got) == step


@pytest.mark.parametrize(("a", "want"), [(3.0, 3.0), (np.pi, np.pi), (-np.pi, np.pi), (3.2, 3.2 - 2 * np.pi),
                                         (-3.2, -3.2 + 2 * np.pi), (7.0, 7.0 - 2 * np.pi), (0.0, 0.0)])
def test_wrap_angle__into_minus_pi_pi(a, want):
    """XNA WrapAngle maps into (-pi, pi]; -pi itself becomes +pi."""
    got = float(F.wrap_angle(jnp.float32(a)))
    assert got == pytest.approx(want, abs=1e-6)
    assert -np.pi < got <= np.float32(np.pi)


def test_convert_value_to_code__nonmonotonic_table():
    """ConvertValueToCode searches low to high: 296 mm/s maps to 12 (via 11's upper half), 300.6 to 14."""
    tbl = PARAMS.tables.v_table
    got = F.convert_value_to_code(jnp.array([-1.0, 0.0, 4.9, 5.0, 296.0, 297.9, 300.4, 300.6, 316.9, 400.0],
                                            jnp.float32), tbl)
    np.testing.assert_array_equal(np.asarray(got), [0, 0, 0, 1, 12, 12, 13, 14, 15, 15])


def test_set_decisions__clamps_like_the_original():
    """SetDecisionsToFishes clamps VCode and TCode to 0..15."""
    fs = FishState.at_rest(jnp.zeros((3, 2)), jnp.zeros((3,)))
    fs = F.set_decisions(fs, jnp.array([[-4, 20], [16, -1], [9, 3]], jnp.int32))
    np.testing.assert_array_equal(np.asarray(fs.target_vcode), [0, 15, 9])
    np.testing.assert_array_equal(np.asarray(fs.target_tcode), [15, 0, 3])


def test_set_decisions__refuses_floats():
    """Floating-point gears (possibly NaN) are refused, never silently truncated."""
    fs = FishState.at_rest(jnp.zeros((1, 2)), jnp.zeros((1,)))
    with pytest.raises(TypeError, match="integer"):
        F.set_decisions(fs, jnp.array([[np.nan, 7.0]]))


def test_jit_equals_eager():
    """The jitted pose+velocity update equals the eager one."""
    fs = FishState.at_rest(jnp.array([[10.0, -20.0], [0.0, 0.0]]), jnp.array([0.3, -2.0]))
    fs = F.set_decisions(fs, jnp.array([[14, 3], [9, 12]], jnp.int32))
    for _ in range(5):
        fs = F.locomotion(PARAMS, fs, jnp.zeros((2, 3), jnp.float32))
    eager = F.locomotion(PARAMS, fs, jnp.zeros((2, 3), jnp.float32))
    jitted = jax.jit(lambda s: F.locomotion(PARAMS, s, jnp.zeros((2, 3), jnp.float32)))(fs)
    jax.tree_util.tree_map(np.testing.assert_array_equal, eager, jitted)


def test_pose_noise__keyed_reproducible_and_switchable():
    """Same key, same noise; different key, different noise; noise off gives exact zeros."""
    noisy = Params.default()
    v = jnp.full((6,), 300.0, jnp.float32)
    w = jnp.full((6,), 0.3, jnp.float32)
    a = F.pose_noise(noisy, jax.random.key(1), v, w)
    b = F.pose_noise(noisy, jax.random.key(1), v, w)
    c = F.pose_noise(noisy, jax.random.key(2), v, w)
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert not np.array_equal(np.asarray(a), np.asarray(c))
    # magnitudes of GlobalInterference: heading <= v^2/500000, position <= 30|w|, ball <= 1
    assert np.all(np.abs(np.asarray(a[:, 0])) <= 300.0**2 / 500000 + 1e-6)
    assert np.all(np.abs(np.asarray(a[:, 1])) <= 9.0 + 1e-6)
    assert np.all(np.abs(np.asarray(a[:, 2])) <= 1.0)
    assert np.all(np.asarray(F.pose_noise(PARAMS, jax.random.key(1), v, w)) == 0)


def test_vmap_equals_loop():
    """Locomotion vmapped over a batch of fish sets equals a Python loop over them."""
    key = jax.random.key(0)
    pos = jax.random.uniform(key, (4, 3, 2), jnp.float32, -500, 500)
    fss = jax.vmap(lambda p: FishState.at_rest(p, jnp.zeros((3,))))(pos)
    dec = jnp.array([[[14, 3], [9, 12], [2, 7]]] * 4, jnp.int32)
    step = lambda s, d: F.locomotion(PARAMS, F.set_decisions(s, d), jnp.zeros((3, 3), jnp.float32))  # noqa: E731
    batched = jax.vmap(step)(fss, dec)
    for i in range(4):
        one = step(jax.tree_util.tree_map(lambda x: x[i], fss), dec[i])
        jax.tree_util.tree_map(lambda a, b: np.testing.assert_array_equal(a[i], b), batched, one)


def test_no_retrace_across_steps():
    """Stepping many cycles with new values reuses one compiled function."""
    import chex

    step = jax.jit(chex.assert_max_traces(
        lambda s, d: F.locomotion(PARAMS, F.set_decisions(s, d), jnp.zeros((2, 3), jnp.float32)), n=1))
    fs = FishState.at_rest(jnp.zeros((2, 2)), jnp.zeros((2,)))
    for c in range(5):
        fs = step(fs, jnp.array([[c + 3, 7 - c], [14, c]], jnp.int32))
    assert float(fs.pos[0, 0]) > 0


def test_xla_flags__faithful_by_default():
    """Importing urwpg_jax set the XLA options that bit-exactness needs (no FMA, no reassociation)."""
    import os

    from urwpg_jax._xla_setup import FAITHFUL_FLAGS

    for flag in FAITHFUL_FLAGS:
        assert flag in os.environ["XLA_FLAGS"]
    assert jax.config.jax_enable_x64
