"""Learned policies: the fixed-order forward pass, the mission features, the policy families, their files."""

from __future__ import annotations

import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax
from search.loading import load_strategy
from strategies.learned import FILE_VERSION, Architecture, learned, load_policy, save_policy, steer
from urwpg_jax import nn
from urwpg_jax.features import default_policy_features, example_observation, feature_signature, world_tcode
from urwpg_jax.observe import observe


# ------------------------------------------------------------------------------------------------ nn
def _sequential_dense(x: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The documented order, one float32 rounding per product and per sum, as a C# port writes it."""
    out = np.empty(x.shape[:-1] + (w.shape[1],), np.float32)
    for idx in np.ndindex(*x.shape[:-1]):
        for j in range(w.shape[1]):
            acc = np.float32(b[j])
            for i in range(x.shape[-1]):
                acc = np.float32(acc + np.float32(x[idx + (i,)] * w[i, j]))
            out[idx + (j,)] = acc
    return out


def test_dense__bit_identical_to_the_documented_sequential_float32_sum():
    """jit(dense) gives exactly b + x0 w0 + x1 w1 + ... rounded step by step; a reversed sum differs, so the
    test sees the order."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((3, 4, 37)).astype(np.float32) * 5
    w = rng.standard_normal((37, 9)).astype(np.float32)
    b = rng.standard_normal(9).astype(np.float32)
    got = np.asarray(jax.jit(nn.dense)(x, w, b))
    want = _sequential_dense(x, w, b)
    np.testing.assert_array_equal(got, want)
    rev = _sequential_dense(x[..., ::-1], w[::-1], b)
    assert not np.array_equal(rev, want)


def test_mlp__vmapped_over_a_population_equals_each_member():
    """A population of weight sets under vmap (as in a rollout) gives each member's outputs, bit for bit."""
    layout = nn.ParamLayout.for_mlp((6, 5, 3))
    flat = np.stack([nn.init_mlp(layout, s, output_scale=1.0) for s in range(4)])
    x = np.random.default_rng(0).standard_normal((4, 2, 6)).astype(np.float32)
    batched = np.asarray(jax.jit(jax.vmap(lambda p, xx: nn.mlp(p, xx, "tanh")))(layout.unflatten(flat), x))
    for k in range(4):
        one = np.asarray(jax.jit(lambda p, xx: nn.mlp(p, xx, "tanh"))(layout.unflatten(flat[k]), x[k]))
        np.testing.assert_array_equal(batched[k], one)


def test_to_code__middle_ends_and_clipping():
    """o = 0 is gear 7, +-1 the ends 14 and 0; floor(7 o + 7.5) in between; beyond +-1 clipped."""
    o = jnp.array([0.0, 1.0, -1.0, 1 / 14, 0.07, -0.0715, 3.0, -3.0, 0.5], jnp.float32)
    assert np.asarray(nn.to_code(o)).tolist() == [7, 14, 0, 8, 7, 6, 14, 0, 11]


def test_param_layout__roundtrip_and_errors():
    """Flat vectors and weight dicts convert both ways (also with leading axes); bad sizes are named."""
    layout = nn.ParamLayout.for_mlp((4, 3, 2))
    assert layout.names == ("w0", "b0", "w1", "b1") and layout.size == 4 * 3 + 3 + 3 * 2 + 2
    flat = np.arange(layout.size, dtype=np.float32)
    d = layout.unflatten(flat)
    assert d["w0"].shape == (4, 3) and d["b1"].tolist() == [21.0, 22.0]
    np.testing.assert_array_equal(layout.flatten(d), flat)
    assert layout.unflatten(np.stack([flat, flat]))["w1"].shape == (2, 3, 2)
    with pytest.raises(ValueError, match="length 5, expected 23"):
        layout.unflatten(np.zeros(5, np.float32))
    with pytest.raises(ValueError, match="w0 has shape"):
        layout.flatten({**d, "w0": np.zeros((3, 3))})
    with pytest.raises(ValueError, match="at least"):
        nn.ParamLayout.for_mlp((4,))


# ------------------------------------------------------------------------------------------ features
@pytest.fixture(scope="module")
def m3() -> urwpg_jax.missions.Mission:
    return urwpg_jax.make("match3v3", total_seconds=60)


def _obs(mission, fish_rows, balls, exchanged=False, slot=0):
    """Slot ``slot``'s noise-free observation of a hand-placed scene (fish rows [x, z, heading])."""
    st = mission.place(mission.init(jax.random.key(0)), fish=fish_rows, balls=balls)
    st = st.replace(exchanged=jnp.asarray(exchanged))
    return observe(mission.params.replace(obs_noise=False), st, slot, jax.random.key(1))


def _col(feats, name, fish=0):
    return float(feats.fish[fish, feats.names.index(name)])


def test_features__egocentric_geometry_of_a_hand_placed_scene(m3):
    """Fish 0 at the origin facing +x sees a ball at (100, 200) 0.1 ahead and 0.2 to its right (+z); fish 1 at
    (500, 0) facing +z sees it 0.2 ahead and 0.4 to its right (-x); fish 1 sees fish 0 level with it, 500 mm
    to its right, heading 90 degrees to its left; the attacked goal mouth (1500, 0) is 1.5 ahead of fish 0."""
    rows = [
        [0, 0, 0],
        [500, 0, np.pi / 2],
        [-800, 600, 0],
        [900, -600, np.pi],
        [1000, 500, np.pi],
        [-900, 0, 0],
    ]
    f = default_policy_features(m3, _obs(m3, rows, [[100, 200]]))
    assert f.fish.shape == (3, len(f.names)) and f.names == tuple(feature_signature(m3)["names"])
    assert _col(f, "ball0.fwd") == pytest.approx(0.1, abs=2e-4)
    assert _col(f, "ball0.lat") == pytest.approx(0.2, abs=2e-4)
    assert _col(f, "ball0.dist") == pytest.approx(np.hypot(0.1, 0.2), abs=2e-4)
    assert _col(f, "ball0.fwd", 1) == pytest.approx(0.2, abs=2e-4)
    assert _col(f, "ball0.lat", 1) == pytest.approx(0.4, abs=2e-4)
    assert _col(f, "mate0.fwd", 1) == pytest.approx(0.0, abs=2e-4)  # fish 0 is level with fish 1's centre ...
    assert _col(f, "mate0.lat", 1) == pytest.approx(0.5, abs=2e-4)  # ... 500 mm to its right (heading +z)
    assert _col(f, "mate0.sin", 1) == pytest.approx(-1.0, abs=1e-4)  # fish 0 heads 90 degrees to its left
    assert _col(f, "target0.fwd") == pytest.approx(1.5, abs=2e-4) and _col(f, "target0.lat") == pytest.approx(
        0, abs=1e-4
    )
    assert _col(f, "self.id[1]", 1) == 1.0 and _col(f, "self.id[1]", 0) == 0.0
    assert float(f.frame) == 1.0 and _col(f, "time_left") == 1.0 and _col(f, "score_diff") == 0.0
    np.testing.assert_allclose(np.asarray(f.anchors[:2]), [[100, 200], [1500, 0]], atol=1e-3)


def test_features__mirrored_scene_on_the_right_half_gives_the_same_features(m3):
    """The same scene mirrored (x -> -x, heading -> pi - heading) seen by the team on the right half (after
    the exchange) gives the same columns (only ``frame`` differs); turn codes mirror back (t -> 14 - t)."""
    rng = np.random.default_rng(5)
    rows = np.column_stack([rng.uniform(-1200, 1200, 6), rng.uniform(-800, 800, 6), rng.uniform(-3, 3, 6)])
    ball = rng.uniform(-900, 900, (1, 2))
    mir = rows.copy()
    mir[:, 0], mir[:, 2] = -rows[:, 0], np.pi - rows[:, 2]
    fa = default_policy_features(m3, _obs(m3, rows, ball))
    fb = default_policy_features(m3, _obs(m3, mir, ball * [-1, 1], exchanged=True))
    np.testing.assert_allclose(np.asarray(fa.fish), np.asarray(fb.fish), atol=2e-4)
    assert float(fa.frame) == 1.0 and float(fb.frame) == -1.0
    np.testing.assert_allclose(np.asarray(fa.anchors), np.asarray(fb.anchors), atol=2e-3)
    t = jnp.arange(15, dtype=jnp.int32)
    assert np.asarray(world_tcode(t, jnp.float32(-1))).tolist() == list(range(14, -1, -1))
    assert np.asarray(world_tcode(t, jnp.float32(1))).tolist() == list(range(15))


def test_features__water_polo_targets_follow_the_half(m3):
    """Water polo's targets: the attacked goal's centre and posts, then the own goal; they swap sides with
    the half (right-half team: the left goal)."""
    o = example_observation(m3)
    np.testing.assert_array_equal(
        np.asarray(m3.policy_targets(o)), [[1500, 0], [1348, -200], [1348, 200], [-1500, 0]]
    )
    o2 = dataclasses.replace(o, is_left=jnp.asarray(False))
    np.testing.assert_array_equal(
        np.asarray(m3.policy_targets(o2)), [[-1500, 0], [-1348, -200], [-1348, 200], [1500, 0]]
    )


def test_feature_signature__per_mission_sizes():
    """The column count follows the team sizes: 1v1 30, 3v3 49, 5v5 67 (one ball, four targets)."""
    got = {
        n: len(feature_signature(urwpg_jax.make(n))["names"]) for n in ("match1v1", "match3v3", "match5v5")
    }
    # self 6 + ids F (F > 1) + ball 6 + targets 4 x 3 + mates 4 (F - 1) + opponents 4 F + time, score
    assert got == {
        n: 6 + (f if f > 1 else 0) + 6 + 12 + 4 * (f - 1) + 4 * f + 2
        for n, f in (("match1v1", 1), ("match3v3", 3), ("match5v5", 5))
    }


def test_feature_signature__every_mission_traces_its_features():
    """Every mission's features trace (obstacle missions build their scene's points from concrete values
    inside the trace): one anchor per target, and the sizes the signature records are the mission's."""
    for n in urwpg_jax.missions.names():
        m = urwpg_jax.make(n)
        sig = feature_signature(m)
        assert sig["names"] and sig["anchors"] >= 1, n
        assert (sig["fish_per_team"], sig["num_balls"], sig["num_teams"]) == (m.fish_per_team, m.num_balls,
                                                                               m.num_teams), n
        if m.obstacles is not None:
            assert sig["anchors"] >= m.obstacles.rect.shape[0], n  # each obstacle is a target


# ------------------------------------------------------------------------------------------ families
def test_steer__turns_towards_the_target_with_cosine_thresholds():
    """Facing +x: a target straight ahead is TCode 7 at the given VCode; 15 degrees to the right (+z) is a
    turn to larger angles, |t - 7| = 3 (between 0.15 and 0.4 rad); behind on the left: TCode 0, VCode 1."""
    centre = jnp.zeros((3, 2), jnp.float32)
    head = jnp.tile(jnp.array([[1.0, 0.0]], jnp.float32), (3, 1))
    a = np.deg2rad(15)
    dest = jnp.array([[500, 0], [500 * np.cos(a), 500 * np.sin(a)], [-500, -10]], jnp.float32)
    v, t = steer(centre, head, dest, jnp.full((3,), 9, jnp.int32))
    assert np.asarray(v).tolist() == [9, 9, 1] and np.asarray(t).tolist() == [7, 10, 0]


@pytest.mark.parametrize("family", ["mlp", "mlp-pose"])
def test_family__decides_valid_codes_and_mirrors_across_the_halves(m3, family):
    """Both families give (F, 2) int32 codes in 0..14 and their state; mlp's turn codes mirror by half."""
    spec = learned(Architecture(family, hidden=(16,)), m3)
    rng = np.random.default_rng(2)
    params = spec.params(nn.init_mlp(spec.layout, 1, output_scale=3.0))
    rows = np.column_stack([rng.uniform(-1200, 1200, 6), rng.uniform(-800, 800, 6), rng.uniform(-3, 3, 6)])
    obs = _obs(m3, rows, [[50, 60]])
    decide = jax.jit(spec.policy.decide)
    d, st = decide(params, obs, jax.random.key(0), spec.policy.init_state(3))
    d = np.asarray(d)
    assert d.shape == (3, 2) and d.dtype == np.int32 and d.min() >= 0 and d.max() <= 14
    assert jax.tree_util.tree_structure(st) == jax.tree_util.tree_structure(spec.policy.init_state(3))
    if family == "mlp":
        mir = rows.copy()
        mir[:, 0], mir[:, 2] = -rows[:, 0], np.pi - rows[:, 2]
        d2 = np.asarray(
            decide(
                params,
                _obs(m3, mir, [[-50, 60]], exchanged=True),
                jax.random.key(0),
                spec.policy.init_state(3),
            )[0]
        )
        assert d2[:, 0].tolist() == d[:, 0].tolist() and (14 - d2[:, 1]).tolist() == d[:, 1].tolist()


def test_learned__same_arguments_give_the_same_policy_object(m3):
    """The policy of an architecture and mission is one object (rollouts compile once for it)."""
    a = learned(Architecture("mlp", hidden=(8,)), m3)
    assert learned(Architecture("mlp", hidden=(8,)), m3) is a
    assert learned(Architecture("mlp", hidden=(9,)), m3) is not a
    with pytest.raises(ValueError, match="family 'cnn'"):
        Architecture("cnn")
    with pytest.raises(ValueError, match="activation"):
        Architecture("mlp", activation="gelu")


# ------------------------------------------------------------------------------------------ files
def test_learned__an_equal_mission_seen_first_still_gives_one_object_and_shares_the_policy():
    """Two equal mission objects (e.g. made by two commands): each gets one spec object, and both share the
    policy (one compiled program), whichever was seen first."""
    first, second = urwpg_jax.make("match1v1", total_seconds=40), urwpg_jax.make("match1v1", total_seconds=40)
    arch = Architecture("mlp", hidden=(5,))
    a = learned(arch, first)
    b = learned(arch, second)
    assert learned(arch, second) is b and learned(arch, first) is a
    assert b.mission is second and b.policy is a.policy


def test_policy_file__roundtrip_and_specs(tmp_path, m3):
    """A saved policy loads back bit for bit, as a path, as FAMILY@path and with a label; ``mlp`` alone is the
    untrained network."""
    spec = learned(Architecture("mlp", hidden=(8, 4), activation="tanh"), m3)
    flat = nn.init_mlp(spec.layout, 7, output_scale=1.0)
    path = str(tmp_path / "p.npz")
    save_policy(path, spec, flat, {"generation": 3})
    s2, flat2, meta = load_policy(path, m3)
    assert s2 is spec and np.array_equal(flat2, flat) and meta["training"] == {"generation": 3}
    assert meta["version"] == FILE_VERSION and meta["architecture"]["num_params"] == spec.num_params
    for sp, label in ((path, f"mlp@{path}"), (f"mlp@{path}", f"mlp@{path}"), (f"mine={path}", "mine")):
        c = load_strategy(sp, mission=m3)
        assert c.label == label and c.policy is spec.policy and c.base == "mlp"
        np.testing.assert_array_equal(spec.layout.flatten(c.params), flat)
    c = load_strategy("mlp-pose", mission=m3)
    assert c.policy is learned(Architecture("mlp-pose"), m3).policy and c.label == "mlp-pose"


def _rewrite(path, **changes):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(arrays["meta"].tobytes())
    for k, v in changes.items():
        if k == "names":
            meta["features"]["names"] = v
        elif k == "drop":
            arrays.pop(v)
        else:
            meta[k] = v
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    np.savez(path, **arrays)


def test_policy_file__mismatches_are_clear_errors(tmp_path, m3):
    """Another mission, family, format, version, feature columns or weight shapes: a ValueError naming it."""
    spec = learned(Architecture("mlp", hidden=(8,)), m3)
    path = str(tmp_path / "p.npz")
    save_policy(path, spec, spec.init(0))
    with pytest.raises(ValueError, match="trained for mission 'match3v3', not 'match1v1'"):
        load_strategy(path, mission=urwpg_jax.make("match1v1"))
    with pytest.raises(ValueError, match="holds a 'mlp' policy, not 'mlp-pose'"):
        load_strategy(f"mlp-pose@{path}", mission=m3)
    for change, msg in (
        ({"format": "other"}, "format 'other'"),
        ({"version": FILE_VERSION + 1}, "newer"),
        ({"names": spec.signature["names"][:-1] + ["x"]}, "differ from this mission's"),
        ({"drop": "w1"}, "w1 is missing"),
    ):
        bad = str(tmp_path / "bad.npz")
        save_policy(bad, spec, spec.init(0))
        _rewrite(bad, **change)
        with pytest.raises(ValueError, match=msg):
            load_policy(bad, m3)
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="not a readable"):
        load_policy(str(tmp_path / "junk.npz"), m3)
    with pytest.raises(FileNotFoundError):
        load_strategy(str(tmp_path / "none.npz"), mission=m3)
