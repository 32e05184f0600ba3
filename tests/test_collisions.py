"""The collision pass (spec 5): Core responses, Detect* functions and whole recorded cycles of the original."""

from __future__ import annotations

import functools
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax import ball as BA
from urwpg_jax import collisions as C
from urwpg_jax import fish as FI
from urwpg_jax.match_state import teams_ref_order
from urwpg_jax.params import FIELD_4500, Params
from urwpg_jax.shapes import fish_shape
from urwpg_jax.state import BallState, FishState

HERE = pathlib.Path(__file__).parent / "golden"
RESP = json.loads((HERE / "collision_response.json").read_text())["calls"]
DET = json.loads((HERE / "collision_detection.json").read_text())["calls"]
P = Params.default(pose_noise=False, obs_noise=False)
SLOT_OF_NAME = {"Team1": 0, "Team2": 1}


def _v(v: list[float]) -> jax.Array:
    return jnp.asarray(np.float32([v[0], v[2]]))


def _s(x: float) -> jax.Array:
    return jnp.float32(np.float32(x))


def _eq(a: object, b: object) -> None:
    np.testing.assert_array_equal(np.asarray(a, np.float32), np.asarray(b, np.float32))


# --------------------------------------------------------------------------------------------------------
# Core.CollisionResponse and the Detect* functions, called directly (collision_response/detection.json)
# --------------------------------------------------------------------------------------------------------
def _call(fn: str, i: dict) -> list:
    if fn == "CollisionResponseBetweenFishAndBall":
        va, vb, dw = C.response_fish_ball(_v(i["NormalAxis"]), _v(i["velocityA"]), _v(i["velocityB"]),
                                          _v(i["fishHeadPoint"]), _v(i["fishMassCenter"]), _v(i["actionPoint"]),
                                          _s(i["bodyDirectionRad"]))
        return [va, dw, vb, 0.0]
    if fn == "CollisionResponseBetweenFishAndFish":
        va, vb, da, db = C.response_fish_fish(
            _v(i["NormalAxis"]), _v(i["velocityA"]), _v(i["velocityB"]), _v(i["fishAHeadPoint"]),
            _v(i["fishBHeadPoint"]), _v(i["fishAMassCenter"]), _v(i["fishBMassCenter"]), _v(i["actionPoint"]),
            _s(i["bodyDirectionRadA"]), _s(i["bodyDirectionRadB"]))
        return [va, da, vb, db]
    if fn == "CollisionResponseBetweenBallAndBall":
        va, vb = C.response_ball_ball(_v(i["NormalAxis"]), _v(i["velocityA"]), _v(i["velocityB"]))
        return [va, 0.0, vb, 0.0]
    if fn in ("CollisionResponseBetweenBallAndBorder", "CollisionResponseBetweenBallAndObstacle"):
        e = 0.001 if "Border" in fn else 0.1
        return [C.response_ball_static(_v(i["NormalAxis"]), _v(i["velocity"]), e), 0.0, np.zeros(2), 0.0]
    va, dw = C.response_fish_obstacle(_v(i["NormalAxis"]), _v(i["velocity"]), _v(i["fishHeadPoint"]),
                                      _v(i["fishMassCenter"]), _v(i["actionPoint"]), _s(i["bodyDirectionRad"]))
    return [va, dw, np.zeros(2), 0.0]


@pytest.mark.parametrize("case", [c for c in RESP if c["fn"].startswith("CollisionResponse")],
                         ids=lambda c: c["fn"][len("CollisionResponseBetween"):])
def test_response__matches_core_bit_for_bit(case: dict) -> None:
    """Every Core.CollisionResponse call of the golden file, zero normals included, is reproduced exactly."""
    got = _call(case["fn"], case["inputs"])
    r = case["result"]
    exp = [_v(r["velocityAfterCollisionA"]), r["deltaAngularVelocityA"], _v(r["velocityAfterCollisionB"]),
           r["deltaAngularVelocityB"]]
    for a, b in zip(got, exp):
        _eq(a, b)


@pytest.mark.parametrize("case", [c for c in RESP if c["fn"].startswith("Distance")], ids=lambda c: c["fn"])
def test_distance_helpers__match_core(case: dict) -> None:
    """DistanceFishHeadToActionPoint and DistanceFishCenterToNormalAxis equal Core's values."""
    i = case["inputs"]
    if case["fn"] == "DistanceFishHeadToActionPoint":
        got = C.head_distance(_v(i["FishHeadPoint"]), _v(i["ActionPoint"]), _s(i["BodyDirectionRad"]))
    else:
        got = C.center_distance(_v(i["FishMassCenter"]), _v(i["ActionPoint"]), _v(i["NormalAxis"]))
    _eq(got, case["result"])


def _pose(f: dict) -> tuple[jax.Array, jax.Array, jax.Array]:
    return _v(f["PositionMm"]), _s(f["BodyDirectionRad"]), jnp.asarray(np.float32(f["TailToBodyAngle"]))


@pytest.fixture(scope="module")
def ff_jit():  # noqa: ANN201
    return jax.jit(lambda *a: C.detect_fish_fish(P, *a))


@pytest.fixture(scope="module")
def fb_jit():  # noqa: ANN201
    return jax.jit(lambda *a: C.detect_fish_ball(P, *a))


@pytest.mark.parametrize("case", [c for c in DET if c["fn"] == "DetectCollisionBetweenTwoFishes"])
def test_detect_fish_fish__matches_original(case: dict, ff_jit) -> None:  # noqa: ANN001
    """Gates, 64 stale-polygon SATs and the summed corrections equal DetectCollisionBetweenTwoFishes."""
    p1, p2, r, *_ = ff_jit(*_pose(case["inputs"]["fish1"]), *_pose(case["inputs"]["fish2"]))
    exp = case["result"]
    assert bool(r.hit) == exp["Intersect"]
    _eq(r.mtv, _v(exp["MinimumTranslationVector"]))
    _eq(r.normal, _v(exp["NormalAxis"]))
    _eq(p1, _v(case["fish1_after"]["PositionMm"]))
    _eq(p2, _v(case["fish2_after"]["PositionMm"]))


@pytest.mark.parametrize("case", [c for c in DET if c["fn"] == "DetectCollisionBetweenFishAndBall"])
def test_detect_fish_ball__matches_original(case: dict, fb_jit) -> None:  # noqa: ANN001
    """Circle gates, the 8 sequential part tests and the in-place moves (1.5x for pectorals) are exact."""
    p, b, r, *_ = fb_jit(*_pose(case["inputs"]["fish"]), _v(case["inputs"]["ball"]["PositionMm"]))
    exp = case["result"]
    assert bool(r.hit) == exp["Intersect"]
    _eq(r.mtv, _v(exp["MinimumTranslationVector"]))
    _eq(r.normal, _v(exp["NormalAxis"]))
    _eq(r.action, _v(exp["ActionPoint"]))
    _eq(p, _v(case["fish_after"]["PositionMm"]))
    _eq(b, _v(case["ball_after"]["PositionMm"]))


def test_head_point__equals_the_hull_head_of_fish_shape() -> None:
    """The cheap head tip used by the responses is fish_shape's PolygonVertices[0], bit for bit."""
    rng = np.random.default_rng(3)
    pos = rng.uniform(-1400, 1400, (64, 2)).astype(np.float32)
    th = rng.uniform(-np.pi, np.pi, 64).astype(np.float32)
    tail = rng.uniform(-0.5, 0.5, (64, 3)).astype(np.float32)
    ref = fish_shape(P.fish, jnp.asarray(pos), jnp.asarray(th), jnp.asarray(tail)).hull[:, 0]
    _eq(C.head_point(P, jnp.asarray(pos), jnp.asarray(th)), ref)


def test_detect_fish_ball__uses_the_polygons_the_fish_holds() -> None:
    """Stale geometry: the test runs on the polygons held at (gpos, gth); only the current pose is corrected.

    ```
      held polygons:  [fish>)(ball)      current pose: 500 mm to the left, same heading
    ```
    The ball moves as if the fish were at its held pose; the fish's current position moves by the same
    correction, and afterwards its polygons are rebuilt there.
    """
    tail = jnp.zeros(3, jnp.float32)
    held, th, ball = jnp.asarray(np.float32([0, 0])), _s(0.0), jnp.asarray(np.float32([150, 10]))
    p0, b0, r0, *_ = C.detect_fish_ball(P, held, th, tail, ball)
    cur = jnp.asarray(np.float32([-500, 0]))
    p1, b1, r1, gp, gt = C.detect_fish_ball(P, cur, th, tail, ball, held, th)
    assert bool(r0.hit) and bool(r1.hit)
    _eq(b1, b0)
    _eq(r1.mtv, r0.mtv)
    np.testing.assert_allclose(np.asarray(p1 - cur), np.asarray(p0 - held), atol=1e-4)  # same corrections
    _eq(gp, p1)
    _, _, r_cur, *_ = C.detect_fish_ball(P, cur, th, tail, ball)  # fresh polygons at the current pose: miss
    assert not bool(r_cur.hit)


def test_response_fish_ball__zero_normal_stops_the_ball() -> None:
    """The fresh-contact response (zero normal) returns zero velocities: the ball stops, V=0, VDir=+pi/2."""
    _, vb, dw = C.response_fish_ball(jnp.zeros(2), _v([280, 0, 0]), _v([50, 0, 20]), _v([110, 0, 0]),
                                     jnp.zeros(2), _v([110, 0, 0]), _s(0))
    sp, d = C.speed_and_direction(vb, vb[1])
    _eq(sp, 0)
    _eq(d, np.float32(np.pi / 2))
    _eq(dw, 0)


def test_response_fish_fish__clean_conserves_momentum_and_signs_spin() -> None:
    """Clean physics: equal masses conserve normal momentum and the two spins have opposite torque signs.

    ```
      A (head ->)  |N  <- B         contact below both centres: A spins one way, B the other
    ```
    """
    n = jnp.asarray(np.float32([1, 0]))
    va, vb = _v([-200, 0, 30]), _v([150, 0, -10])
    ap = jnp.asarray(np.float32([0, 40]))
    va2, vb2, dwa, dwb = C.response_fish_fish(n, va, vb, _v([-190, 0, 0]), _v([190, 0, 0]), _v([-300, 0, 0]),
                                              _v([300, 0, 0]), ap, _s(np.pi), _s(0), clean=True)
    np.testing.assert_allclose(np.asarray(va2 + vb2), np.asarray(va + vb), rtol=1e-5)
    assert float(dwa) * float(dwb) < 0
    _, _, dwa_u, dwb_u = C.response_fish_fish(n, va, vb, _v([-190, 0, 0]), _v([190, 0, 0]), _v([-300, 0, 0]),
                                              _v([300, 0, 0]), ap, _s(np.pi), _s(0))
    assert float(dwa_u) >= 0 and float(dwb_u) >= 0  # the original's spin is never negative here


def test_ball_border__direction_forced_into_upper_half_unless_clean() -> None:
    """A ball bouncing off the left wall while moving up (-Z) gets VDir in [0, pi] (urwpg); clean keeps -Z."""
    vel = C.velocity_vector(jnp.float32(200), jnp.float32(-2.5))  # moving left and up
    v2 = C.response_ball_static(jnp.asarray(np.float32([1, 0])), vel, 0.001)
    _, d_urwpg = C.speed_and_direction(v2, jnp.float32(0))
    _, d_clean = C.speed_and_direction(v2, v2[1])
    assert 0 <= float(d_urwpg) <= np.pi
    assert float(d_clean) < 0


def test_obstacles__bad_shape_is_refused() -> None:
    """Obstacles.make names the field and the expected shape."""
    with pytest.raises(ValueError, match="rect"):
        C.Obstacles.make(rect=np.zeros((2, 3, 2)))


# --------------------------------------------------------------------------------------------------------
# Whole recorded cycles: rebuild cycle c-1 from the trace, run one cycle, compare cycle c bit for bit
# --------------------------------------------------------------------------------------------------------
MATCHES = ("match3v3_demo_600", "match3v3_chase_600", "match3v3_goal_600", "match3v3_crowd_600",
           "match1v1_chase_600", "match1v1_attack_600", "match5v5_chase_600")
CYCLES_PER_FILE = 40
FLAGS = (("fish_ball", "FISH_BALL"), ("fish_fish", "FISH_FISH"), ("fish_pool", "FISH_POOL"))


def _row_state(row: dict, f: int) -> tuple[FishState, BallState, np.ndarray, list, np.ndarray]:
    """(fish, ball, decisions (2F, 2), col lists, fouled (2F,) bool) of a trace row, fish by strategy slot.

    The recorded gears rebuild the ramp exactly: after a cycle PreTactic equals TargetTactic. prev_pos is not
    recorded; nothing in the collision pass reads it.
    """
    n = 2 * f
    fl: list = [None] * n
    for t in row["teams"]:
        for j, fi in enumerate(t["fish"]):
            fl[SLOT_OF_NAME[t["name"]] * f + j] = fi

    def a(k: str) -> np.ndarray:
        return np.float32([float(x[k]) for x in fl])

    def i(k: str) -> np.ndarray:
        return np.int32([x[k] for x in fl])

    pos = np.stack([a("X"), a("Z")], -1)
    fish = FishState(pos=pos, prev_pos=pos, theta=a("th"), prev_theta=a("th"), v=a("V"), vdir=a("VDir"),
                     omega=a("W"), vcode=i("VC"), tcode=i("TC"), pre_vcode=i("tV"), pre_tcode=i("tT"),
                     target_vcode=i("tV"), target_tcode=i("tT"),
                     tail=np.float32([[float(v) for v in x["tail"]] for x in fl]), init_phase=np.zeros(n, np.float32))
    b = row["ball"]
    balls = BallState(pos=np.float32([[float(b["X"]), float(b["Z"])]]), v=np.float32([float(b["V"])]),
                      vdir=np.float32([float(b["VDir"])]))
    fouled = np.array([x.get("foul", {}).get("FoulFlag", "NONE") != "NONE" for x in fl])
    return fish, balls, np.int32([x["dec"] for x in fl]), [x["col"] for x in fl], fouled


def _rule_free(prev: dict, row: dict) -> bool:
    """No mission rule moved anything in ``row``: no message box, goal, exchange, period change or stop."""
    return (not row.get("pause") and row["running"] and row["exchanged"] == prev["exchanged"]
            and row["period"] == prev["period"]
            and sorted(t["score"] for t in row["teams"]) == sorted(t["score"] for t in prev["teams"]))


@functools.cache
def _cases(name: str) -> dict:
    """CYCLES_PER_FILE rule-free cycles with contacts, evenly spread, stacked along a batch axis."""
    d = json.loads((HERE / f"{name}.json").read_text())
    tr = d["trace"]
    f = len(tr[0]["teams"][0]["fish"])
    good = [c for c in range(1, len(tr)) if _rule_free(tr[c - 1], tr[c])
            and any(x["col"] for t in tr[c]["teams"] for x in t["fish"])]
    pick = [good[k] for k in np.linspace(0, len(good) - 1, CYCLES_PER_FILE).round().astype(int)]
    prev = [_row_state(tr[c - 1], f) for c in pick]
    nxt = [_row_state(tr[c], f) for c in pick]

    def stack(items: list) -> object:
        return jax.tree_util.tree_map(lambda *xs: np.stack(xs), *items)

    return {"f": f, "cycles": pick, "fish": stack([p[0] for p in prev]), "balls": stack([p[1] for p in prev]),
            "dec": np.stack([p[2] for p in prev]),
            "order": np.stack([np.asarray(teams_ref_order(jnp.asarray(tr[c - 1]["exchanged"]), f)) for c in pick]),
            "exp_fish": stack([x[0] for x in nxt]), "exp_balls": stack([x[1] for x in nxt]),
            "col": [x[3] for x in nxt], "fouled": np.stack([x[4] for x in nxt])}


PARKED = np.float32([[20000, 20000], [-20000, 20000], [20000, -20000], [-20000, -20000]])


def _pad_to_3v3(cs: dict) -> dict:
    """1v1 cases as 6-fish scenes: 4 parked fish far outside the pool, last in the order (one compile).

    A parked fish meets nothing (no fish, ball or goal block is within its gates), so the two real fish go
    through exactly the same operations as in a 2-fish pass; only the parked fish's own walls move them.
    """
    b, extra = len(cs["cycles"]), PARKED.shape[0]

    def pad(a: np.ndarray, fill: np.ndarray) -> np.ndarray:
        return np.concatenate([a, np.broadcast_to(fill, (b, extra) + a.shape[2:]).astype(a.dtype)], 1)

    f = cs["fish"]
    parked = FishState.at_rest(PARKED, np.zeros(extra, np.float32))
    fish = jax.tree_util.tree_map(lambda a, z: pad(np.asarray(a), np.asarray(z)), f, parked)
    order = np.concatenate([cs["order"], np.broadcast_to(np.arange(2, 2 + extra), (b, extra))], 1).astype(np.int32)
    dec = pad(cs["dec"], np.int32([0, 7]))
    return dict(cs, fish=fish, order=order, dec=dec)


def _one_cycle(params: Params, fish: FishState, balls: BallState, dec: jax.Array, order: jax.Array) -> tuple:
    """The engine's cycle up to the collision pass, for one match: decisions, locomotion, ball, resolve."""
    n = fish.pos.shape[0]
    fish = FI.locomotion(params, FI.set_decisions(fish, dec), jnp.zeros((n, 3), jnp.float32))
    balls = BA.update_ball(params, balls, jnp.zeros((balls.pos.shape[0],), jnp.float32))
    return C.resolve(params, fish, balls, order)


@functools.cache
def _batched_cycle(field_name: str):  # noqa: ANN202
    """jit(vmap(one cycle)) for the 3000 or 4500 field (one compile per field and fish count)."""
    params = P if field_name == "3000" else P.replace(field=FIELD_4500)
    return jax.jit(jax.vmap(functools.partial(_one_cycle, params)))


@pytest.mark.parametrize("name", MATCHES)
def test_resolve__recorded_cycles_with_contacts_are_bit_exact(name: str) -> None:
    """40 contact cycles per recorded match: fish X/Z/th/VDir, ball X/Z/V/VDir and the col flags are exact.

    Each cycle starts from the recorded previous row (one cycle ahead), so a wrong rule shows at its cycle.
    Fouled 5v5 fish are re-placed by the rules after the pass, so only their flags are compared.
    """
    cs = _cases(name)
    run = _pad_to_3v3(cs) if cs["f"] == 1 else cs
    field = "4500" if cs["f"] == 5 else "3000"
    fish, balls, con = _batched_cycle(field)(run["fish"], run["balls"], run["dec"], run["order"])
    n = 2 * cs["f"]
    fish, con = jax.tree_util.tree_map(lambda a: a[:, :n] if a.ndim >= 2 else a, (fish, con))
    ef, eb = cs["exp_fish"], cs["exp_balls"]
    keep = ~cs["fouled"]
    bad = []
    for b, c in enumerate(cs["cycles"]):
        got = {"pos": np.asarray(fish.pos[b])[keep[b]], "th": np.asarray(fish.theta[b])[keep[b]],
               "vdir": np.asarray(fish.vdir[b]), "ball": np.asarray(balls.pos[b]), "bv": np.asarray(balls.v[b]),
               "bvdir": np.asarray(balls.vdir[b])}
        exp = {"pos": ef.pos[b][keep[b]], "th": ef.theta[b][keep[b]], "vdir": ef.vdir[b], "ball": eb.pos[b],
               "bv": eb.v[b], "bvdir": eb.vdir[b]}
        for k, flag in FLAGS:
            got[k] = np.asarray(getattr(con, k)[b])
            exp[k] = np.array([flag in x for x in cs["col"][b]])
        bad += [f"cycle {c} {k}: ours {got[k].tolist()} original {exp[k].tolist()}"
                for k in got if not np.array_equal(got[k], exp[k])]
    assert not bad, "\n".join(bad[:10])


def test_resolve_batch__equals_resolve_match_by_match() -> None:
    """vmap over 40 different matches gives, match by match, what each match gives batched with itself only.

    Reuses the batch-40 program of the recorded-cycle test (no new compile): batch element i of the mixed
    batch must equal a batch made of 40 copies of match i, so no batch element leaks into another. (The
    unbatched program is checked against the original by the slow-tier replay below.)
    """
    cs = _cases("match3v3_crowd_600")
    args = (cs["fish"], cs["balls"], cs["dec"], cs["order"])
    mixed = _batched_cycle("3000")(*args)
    for i in (0, 13, 27, 39):
        alone = _batched_cycle("3000")(*jax.tree_util.tree_map(
            lambda a, i=i: np.broadcast_to(np.asarray(a)[i], np.asarray(a).shape), args))
        for x, y in zip(jax.tree_util.tree_leaves(alone), jax.tree_util.tree_leaves(mixed)):
            np.testing.assert_array_equal(np.asarray(x)[0], np.asarray(y)[i])


# --------------------------------------------------------------------------------------------------------
# Hand-built scenes (values worked out by hand from spec 5 and the original's source)
# --------------------------------------------------------------------------------------------------------
FAR_FISH = np.float32([[-900, 700]])  # clear of walls, balls and obstacles in every scene below


def _scene(fish_xy: np.ndarray, fish_th: list[float], fish_v: list[float], balls_xy: np.ndarray,
           balls_v: list[float], balls_dir: list[float]) -> tuple[FishState, BallState, jax.Array]:
    fish = FishState.at_rest(fish_xy, np.float32(fish_th))
    fish = fish.replace(v=jnp.asarray(np.float32(fish_v)))
    balls = BallState(pos=jnp.asarray(np.float32(balls_xy)), v=jnp.asarray(np.float32(balls_v)),
                      vdir=jnp.asarray(np.float32(balls_dir)))
    return fish, balls, jnp.arange(fish.pos.shape[0], dtype=jnp.int32)


@pytest.mark.parametrize("physics", ["urwpg", "clean"])
def test_resolve__ball_ball_separates_and_writes_direction_into_the_first_ball(physics: str) -> None:
    """Two overlapping balls: separated by half the overlap each; the original's direction quirk.

    ```
        A (0,0) --> 100 mm/s         B (100,0) moving +Z at 40 mm/s, R = 58: overlap 16 mm
      after: A (-8,0), B (108,0)
    ```
    N = (A-B)/|A-B| = (-1,0), k = -0.005: vAn' = (100 + 0.5)/2 = 50.25, vBn' = (100 - 0.5)/2 = 49.75 (along x),
    tangential parts kept (B keeps 40 along z). So |vA'| = 50.25 with direction 0 and |vB'| =
    sqrt(49.75^2 + 40^2) = 63.836 with direction atan2(40, 49.75) = 0.67715. The original writes B's new
    direction into ball A and leaves B's old pi/2 (spec 5.6); clean writes each into its own ball.
    """
    params = P.replace(physics=physics)
    fish, balls, order = _scene(FAR_FISH, [0.0], [0.0], np.float32([[0, 0], [100, 0]]), [100, 40],
                                [0, np.pi / 2])
    with jax.disable_jit():
        _, b, con = C.resolve(params, fish, balls, order)
    np.testing.assert_allclose(np.asarray(b.pos), [[-8, 0], [108, 0]], atol=1e-4)
    np.testing.assert_allclose(np.asarray(b.v), [50.25, 63.836], rtol=1e-4)
    d_b = np.arctan2(40, 49.75)
    exp_dir = [d_b, np.pi / 2] if physics == "urwpg" else [0.0, d_b]
    np.testing.assert_allclose(np.asarray(b.vdir), exp_dir, atol=1e-5)
    assert not np.asarray(con.ball_fish).any()


def test_resolve__ball_against_obstacles_is_pushed_out_and_bounces_with_restitution_0_1() -> None:
    """A ball 8 mm into a rectangle's left face, a second ball 8 mm into a round obstacle.

    ```
      ball 0 (150,0) -> 100 mm/s   |rect x 200..300, z -50..50|
      ball 1 (100,400) -> 100 mm/s   (round obstacle, centre (200,400), R 50)
    ```
    Rectangle: polygon-circle (static) MTV (8,0), ball -= MTV -> (142,0); v' = -0.1 vn + vt = (-10,0):
    V 10, VDir acos(-1) = pi. Round: |b-c| = 100 <= 58+50, ball += N*(108-100), N = (-1,0) -> (92,400),
    same bounce. The pass runs ball-obstacle again after the fish (spec 5.1); the balls now touch exactly,
    which counts as a hit of depth 0, so each bounces once more: V 0.1*10 = 1, VDir acos(1) = 0, no move.
    """
    obst = C.Obstacles.make(rect=np.float32([[[200, -50], [300, -50], [300, 50], [200, 50]]]),
                            round_center=np.float32([[200, 400]]), round_radius=np.int32([50]))
    fish, balls, order = _scene(FAR_FISH, [0.0], [0.0], np.float32([[150, 0], [100, 400]]), [100, 100], [0, 0])
    with jax.disable_jit():
        _, b, _ = C.resolve(P, fish, balls, order, obst)
    np.testing.assert_allclose(np.asarray(b.pos), [[142, 0], [92, 400]], atol=1e-4)
    np.testing.assert_allclose(np.asarray(b.v), [1, 1], rtol=1e-5)
    np.testing.assert_allclose(np.asarray(b.vdir), [0, 0], atol=1e-5)


def test_resolve__fish_against_rectangle_is_pushed_out_by_the_full_mtv() -> None:
    """A fish whose head tip is 10 mm inside a rectangle (spec 5.5).

    ```
      fish (0,0) heading +X, head tip (110,0), V 100   |rect x 100..200, z -100..100|
    ```
    Gates: circumradius (int)sqrt(100^2+200^2)/2 = 111; root centre (-74,0) is 224 <= 184+111 from the
    rectangle centre (150,0), the body centre (30,0) 120 <= 80+111, the tail centre (-190,0) 340 > 104+111.
    Body SAT: smallest overlap 10 along x, fish += MTV (-10,0). Response: action point = head tip + MTV =
    (100,0) = the rebuilt head, so dHead = 0 and vn' = -0.003*vn: the fish is nudged by 0.01*(-0.3,0).
    The centre lies on the normal through the action point, but XNA normalises by multiplying with 1/|u|, so
    u.N = 0.99999994 and sin(acos(.))*110 = 0.038 mm: dOmega = 0.8*100.3*0.038/6000 = 5.1e-4 rad/s, and the
    heading turns by 0.01 of it.
    """
    obst = C.Obstacles.make(rect=np.float32([[[100, -100], [200, -100], [200, 100], [100, 100]]]))
    fish, balls, order = _scene(np.float32([[0, 0]]), [0.0], [100.0], np.float32([[-600, -500]]), [0], [0])
    with jax.disable_jit():
        f, _, con = C.resolve(P, fish, balls, order, obst)
    np.testing.assert_allclose(np.asarray(f.pos), [[-10.003, 0]], atol=1e-4)
    np.testing.assert_allclose(np.asarray(f.theta), [5.08e-6], rtol=1e-2)
    assert np.asarray(con.fish_obstacle).tolist() == [True]


def test_resolve__clean_fish_against_round_obstacle_is_pushed_out_along_the_centre_line() -> None:
    """physics="clean": a fish whose head tip is 10 mm inside a round obstacle (the circle test).

    ```
      fish (0,0) heading +X, head tip (110,0)    ( obstacle centre (170,0), R 70 )
    ```
    The head tip is 60 mm from the centre: depth 70 - 60 = 10 along the centre line, fish += (-10,0), then
    the response nudge 0.01*vn' with vn' = -0.003*(1 - dHead/300)*vn, about (-0.003,0) at V 100.
    """
    obst = C.Obstacles.make(round_center=np.float32([[170, 0]]), round_radius=np.int32([70]))
    fish, balls, order = _scene(np.float32([[0, 0]]), [0.0], [100.0], np.float32([[-600, -500]]), [0], [0])
    with jax.disable_jit():
        f, _, con = C.resolve(P.replace(physics="clean"), fish, balls, order, obst)
    np.testing.assert_allclose(np.asarray(f.pos), [[-10.003, 0]], atol=2e-3)
    assert np.asarray(con.fish_obstacle).tolist() == [True] and not bool(con.aborted)


ROUND = json.loads((HERE / "round_obstacle_detection.json").read_text())["calls"]


def test_detect_fish_round_obstacle__replays_the_original_bit_for_bit() -> None:
    """480 direct calls of the original's fish / round-obstacle detection (r80 at the origin; fish at 8
    distances x 12 directions x 5 headings, 3 tail shapes): the fish position after the call, the result
    (hit, unnormalised normal, MTV = normal * (R - dist), action point) and whether it threw the
    ArgumentOutOfRangeException of the edge list indexed one past its end (265 calls throw, 16 hit)."""
    x = jnp.asarray(np.asarray([c["in"] for c in ROUND], np.float64).astype(np.float32))

    def one(v: jax.Array) -> tuple:
        p, r, throws, _, _ = C.detect_fish_round_obstacle(P, v[:2], v[2], v[3:6], jnp.zeros(2, jnp.float32),
                                                          jnp.int32(80))
        return p, r, throws

    pos, res, throws = jax.device_get(jax.jit(jax.vmap(one))(x))
    assert sum(c["exc"] is not None for c in ROUND) == 265 and sum(c["hit"] for c in ROUND) == 16
    bad = []
    for i, c in enumerate(ROUND):
        got = (pos[i], res.hit[i], res.normal[i], res.mtv[i], res.action[i], throws[i])
        want = (c["after"], c["hit"], c["n"], c["mtv"], c["act"], c["exc"] == "ArgumentOutOfRangeException")
        if not all(np.array_equal(np.asarray(g, np.float32), np.asarray(w, np.float64).astype(np.float32))
                   for g, w in zip(got, want, strict=True)):
            bad.append((i, c["in"], [np.asarray(g).tolist() for g in got], want))
    assert not bad, bad[:3]


def test_resolve__round_obstacle_exception_skips_the_rest_of_the_pass() -> None:
    """Fish 0 at a pose where the original's round-obstacle routine throws (the first recorded call that
    throws after moving the fish): the pass keeps that correction and stops there. Fish 1, pressed into
    the left wall, is not clamped; the ball outside the pool is not put back; ``aborted`` is set and no
    FISH_OBSTACLE flag is raised for the throwing call."""
    case = next(c for c in ROUND if c["exc"] and c["after"] != c["in"][:2])
    x, z, th, t1, t2, t3 = np.asarray(case["in"], np.float64).astype(np.float32)
    obst = C.Obstacles.make(round_center=np.float32([[0, 0]]), round_radius=np.int32([80]))
    fish, balls, order = _scene(np.float32([[x, z], [-1490, 500]]), [th, np.pi], [0.0, 0.0],
                                np.float32([[2000, 0]]), [0], [0])
    fish = fish.replace(tail=jnp.asarray(np.float32([[t1, t2, t3], [0, 0, 0]])))
    f, b, con = C.resolve(P, fish, balls, order, obst)
    np.testing.assert_array_equal(np.asarray(f.pos), np.float32([case["after"], [-1490, 500]]))
    np.testing.assert_array_equal(np.asarray(b.pos), np.float32([[2000, 0]]))
    assert bool(con.aborted) and np.asarray(con.fish_obstacle).tolist() == [False, False]
    assert not np.asarray(con.fish_pool).any()
    # the same scene in clean physics (the circle test never throws): fish 1 is clamped, the ball put back
    f2, b2, con2 = C.resolve(P.replace(physics="clean"), fish, balls, order, obst)
    assert not bool(con2.aborted) and float(f2.pos[1, 0]) > -1490 and float(b2.pos[0, 0]) < 1500


def test_resolve__ball_obstacle_flag_follows_the_last_ball_obstacle_detection() -> None:
    """``Ball.Collision`` is set (hit) or cleared (miss) by every ball-obstacle detection, so after the pass
    it says BALL_OBSTACLE only for a ball resting against the *last* obstacle of the list.

    ```
      obs1 x 0..100, z -50..50      obs2 x 600..700, z -50..50
      ball A at (158, 0) touches obs1, ball B at (542, 0) touches obs2, ball C at (-900, 0) touches none
    ```
    """
    obst = C.Obstacles.make(rect=np.float32([[[0, -50], [100, -50], [100, 50], [0, 50]],
                                             [[600, -50], [700, -50], [700, 50], [600, 50]]]))
    fish, balls, order = _scene(np.float32([[-600, -500]]), [0.0], [0.0],
                                np.float32([[156, 0], [544, 0], [-900, 0]]), [0, 0, 0], [0, 0, 0])
    _, b, con = jax.jit(lambda f, bl, o: C.resolve(P, f, bl, o, obst))(fish, balls, order)
    assert np.asarray(con.ball_obstacle).tolist() == [False, True, False]
    np.testing.assert_array_equal(np.asarray(b.pos[:2, 0]), [158, 542])  # pushed out to touching


def test_resolve__coincident_centres_give_no_nan() -> None:
    """Two fish on the same pose, two balls on the same point, all at one spot: every output is finite."""
    fish, balls, order = _scene(np.float32([[0, 0], [0, 0]]), [0.0, 0.0], [100.0, 100.0],
                                np.float32([[0, 0], [0, 0]]), [50, 50], [0, 0])
    with jax.disable_jit():
        f, b, con = C.resolve(P, fish, balls, order)
    for leaf in jax.tree_util.tree_leaves((f, b)):
        assert np.isfinite(np.asarray(leaf)).all()
    assert np.asarray(con.fish_fish).all()


# --------------------------------------------------------------------------------------------------------
# Long open-loop replay (slow)
# --------------------------------------------------------------------------------------------------------
@pytest.mark.slow  # compiles the whole pass (~2 min)
def test_resolve__replays_demo_match_open_loop_until_the_exchange() -> None:
    """Open-loop replay of match3v3_demo_600 from its start: fish, ball and flags exact for cycles 1..299."""
    from urwpg_jax import shapes as SH

    tr = json.loads((HERE / "match3v3_demo_600.json").read_text())["trace"]
    fl = [f for t in tr[0]["teams"] for f in t["fish"]]
    nf = len(fl)
    phase = np.float32([i * 5 + j * 5 for i in range(2) for j in range(nf // 2)])
    fish = FishState.at_rest(np.float32([[f["X"], f["Z"]] for f in fl]), np.float32([f["th"] for f in fl]), phase)
    balls = BallState.at_rest(np.float32([[tr[0]["ball"]["X"], tr[0]["ball"]["Z"]]]))
    order = jnp.arange(nf, dtype=jnp.int32)

    @jax.jit
    def step(fish, balls, dec, remaining):  # noqa: ANN001, ANN202
        fish, balls, con = _one_cycle(P, fish, balls, dec, order)
        tail = SH.tail_angles(fish.target_vcode, fish.target_tcode, 600 - remaining, 100, fish.init_phase, False)
        return fish.replace(tail=tail), balls, con

    for c in range(1, 300):
        dec = jnp.asarray(np.int32([f["dec"] for t in tr[c - 1]["teams"] for f in t["fish"]]))
        fish, balls, con = step(fish, balls, dec, tr[c]["remaining"])
        efl = [f for t in tr[c]["teams"] for f in t["fish"]]
        _eq(fish.pos, [[f["X"], f["Z"]] for f in efl])
        _eq(fish.theta, [f["th"] for f in efl])
        b = tr[c]["ball"]
        _eq([balls.pos[0, 0], balls.pos[0, 1], balls.v[0], balls.vdir[0]], [b["X"], b["Z"], b["V"], b["VDir"]])
        for k, flag in FLAGS:
            assert [(flag in f["col"]) for f in efl] == np.asarray(getattr(con, k)).tolist(), (c, flag)
