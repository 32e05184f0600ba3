"""Built-in strategies: the registry, the demo templates (spec 9) and the parametric striker team."""

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _golden import load

import strategies
from strategies import striker as S
from urwpg_jax import fish as FM
from urwpg_jax.observe import Observation, TeamView
from urwpg_jax.params import FIELD_4500, FieldGeometry, Params
from urwpg_jax.shapes import fish_shape
from urwpg_jax.state import FishState

PARAMS = Params.default(pose_noise=False, obs_noise=False)
KEY = jax.random.key(0)


def _view(pos: list, theta: list) -> TeamView:
    fs = FishState.at_rest(jnp.asarray(pos, jnp.float32), jnp.asarray(theta, jnp.float32))
    return _VIEW(fs)


def _view_of(fs: FishState) -> TeamView:
    """The noiseless TeamView of fish ``fs`` (hull from the fish geometry)."""
    hull = fish_shape(PARAMS.fish, fs.pos, fs.theta, fs.tail).hull
    return TeamView(pos=fs.pos, theta=fs.theta, v=fs.v, vdir=fs.vdir, omega=fs.omega, hull=hull)


_VIEW = jax.jit(_view_of)


def _obs(own: TeamView, ball: tuple, is_left: bool, opp: TeamView | None = None) -> Observation:
    f = own.pos.shape[0]
    opp = opp if opp is not None else _view([[1200.0, 800.0 - 100 * j] for j in range(f)], [0.0] * f)
    i = jnp.int32(0)
    return Observation(
        own=own, opp=opp, ball_pos=jnp.asarray([ball], jnp.float32), ball_v=jnp.zeros((1,), jnp.float32),
        ball_vdir=jnp.zeros((1,), jnp.float32), team_id=jnp.where(jnp.asarray(is_left), 0, 1).astype(jnp.int32),
        is_left=jnp.asarray(is_left), exchanged=jnp.asarray(False), remaining_cycles=jnp.int32(600),
        total_seconds=jnp.int32(60), period=i, own_score=i, opp_score=i)


def _mirror(pos: list, theta: list) -> tuple[list, list]:
    """The same layout seen from the other half: x -> -x, heading -> pi - heading."""
    return [[-x, z] for x, z in pos], [float(np.arctan2(np.sin(np.pi - t), np.cos(np.pi - t))) for t in theta]


# ---------------------------------------------------------------- registry

def test_registry__names_get_and_istrategy() -> None:
    """The registry lists the built-ins, returns one Policy object per (name, field) and the twins."""
    assert {"demo_1v1", "demo_3v3", "demo_5v5", "striker"} <= set(strategies.names())
    assert strategies.names("match3v3") == ("demo_3v3", "striker")
    assert strategies.get("striker") is strategies.get("striker")
    assert strategies.get("striker", field=FIELD_4500) is not strategies.get("striker")
    assert strategies.get("demo_3v3").name == "demo_3v3"
    assert strategies.istrategy("striker") is None
    assert strategies.istrategy("demo_3v3")().GetTeamName() == "水球3VS3 Test Team"


def test_registry__unknown_name_lists_the_known_ones() -> None:
    """An unknown name is refused with the list of built-in names."""
    with pytest.raises(KeyError, match="demo_1v1, demo_3v3, demo_5v5, .*striker"):
        strategies.get("demo_7v7")


# ---------------------------------------------------------------- demo templates

def test_demo_3v3__reproduces_the_recorded_template_decisions() -> None:
    """Every decision of the recorded 3v3 demo match (600 cycles, exchange at 300) from the team's half alone."""
    pol = strategies.get("demo_3v3")
    decide = jax.jit(lambda is_left: pol.decide((), _obs(_view([[0.0, 0.0]] * 3, [0.0] * 3), (0.0, 0.0),
                                                              is_left), KEY, pol.init_state(3))[0])
    by_half = {h: np.asarray(decide(jnp.asarray(h == 0))) for h in (0, 1)}
    rows = load("match3v3_demo_600")["trace"][1:]
    halves_seen = set()
    for row in rows:
        for team in row["teams"]:
            halves_seen.add((team["name"], team["half"]))
            np.testing.assert_array_equal(by_half[team["half"]], [f["dec"] for f in team["fish"]])
    assert halves_seen == {("Team1", 0), ("Team1", 1), ("Team2", 0), ("Team2", 1)}  # both sides of the exchange
    assert by_half[0].tolist() == [[12, 8], [0, 7], [0, 7]] and by_half[1].tolist() == [[3, 6], [0, 7], [0, 7]]


@pytest.mark.parametrize(("name", "f", "dec"), [("demo_1v1", 1, [1, 8]), ("demo_5v5", 5, [0, 0])])
def test_demo_1v1_and_5v5__constant_template_decisions(name: str, f: int, dec: list) -> None:
    """1v1: V1/T8 for every fish; 5v5: the untouched C# Decision[] default, V0/T0, on both halves."""
    pol = strategies.get(name)
    for is_left in (True, False):
        out, _ = pol.decide((), _obs(_view([[0.0, 0.0]] * f, [0.0] * f), (0.0, 0.0), is_left), KEY,
                            pol.init_state(f))
        assert out.dtype == jnp.int32 and out.shape == (f, 2)
        np.testing.assert_array_equal(out, [dec] * f)


@pytest.mark.parametrize(("name", "f"), [("demo_1v1", 1), ("demo_3v3", 3), ("demo_5v5", 5)])
def test_demo_twins__istrategy_matches_the_policy_on_both_halves(name: str, f: int) -> None:
    """The IStrategy twin, called on a reference Mission for each teamId and half, equals the JAX policy."""
    ref = pytest.importorskip("urwpg_jax.reference", reason="the reference object model is not written yet")
    twin, pol = strategies.istrategy(name)(), strategies.get(name)
    for exchanged in (False, True):
        teams = []
        for k in range(2):
            para = ref.TeamCommonPara(FishCount=f, MyHalfCourt=ref.HalfCourt(k), Name=f"Team{k + 1}")
            teams.append(ref.Team(Para=para, Fishes=[ref.RoboFish() for _ in range(f)]))
        mission = ref.Mission(
            CommonPara=ref.MissionCommonPara(FishCntPerTeam=f, TotalSeconds=60, RemainingCycles=100,
                                             IsExchangedHalfCourt=exchanged),
            TeamsRef=teams, EnvRef=ref.SimEnvironment(Balls=[ref.Ball()]))
        for team_id in (0, 1):
            got = [[d.VCode, d.TCode] for d in twin.GetDecision(mission, team_id)]
            want, _ = pol.decide((), _obs(_view([[0.0, 0.0]] * f, [0.0] * f), (0.0, 0.0), team_id == 0), KEY,
                                 pol.init_state(f))
            assert got == np.asarray(want).tolist(), (name, exchanged, team_id)


# ---------------------------------------------------------------- striker team

PLAN = jax.jit(lambda g, obs: S.plan(g, obs, FieldGeometry()))
G = jax.tree_util.tree_map(float, S.default_gains())  # the defaults as Python floats
STRIKER = strategies.get("striker")
DECIDE = jax.jit(STRIKER.decide)


def test_striker__bounds_contain_defaults_and_are_a_gains_pytree() -> None:
    """bounds() gives (lower, upper) with the gains' structure, lower < upper, defaults inside."""
    lo, hi = S.bounds()
    g = S.default_gains()
    assert jax.tree_util.tree_structure(lo) == jax.tree_util.tree_structure(g)
    for a, b, c in zip(*(jax.tree_util.tree_leaves(t) for t in (lo, g, hi)), strict=True):
        assert a.dtype == jnp.float32 and a.shape == ()
        assert a < b or a == b
        assert b <= c and a < c
    with pytest.raises(ValueError, match="unknown striker gains"):
        S.StrikerGains.from_values({"speed": 3.0})


@pytest.mark.parametrize("is_left", [True, False])
def test_striker__heads_for_the_point_behind_the_ball(is_left: bool) -> None:
    """Far from the ball, the striker's waypoint is on the ball->opponent-goal line, behind the ball.

    ::

        LEFT team (attacks +x):    striker .        . ball ------> opponent goal (+1500, 0)
                                      waypoint = ball - approach_dis_mm along that line
    """
    pos, th = [[-900.0, 500.0], [-1100.0, 0.0]], [0.0, 0.0]
    ball = (300.0, -200.0)
    if not is_left:
        pos, th = _mirror(pos, th)
        ball = (-ball[0], ball[1])
    p = PLAN(S.default_gains(), _obs(_view(pos, th), ball, is_left))
    goal = np.array([1500.0 if is_left else -1500.0, 0.0])
    u = (goal - ball) / np.linalg.norm(goal - ball)
    assert int(p.mode[0]) == S.MODE_STEER
    np.testing.assert_allclose(p.steer_dest[0], np.asarray(ball) - G.approach_dis_mm * u, atol=1e-3)


def test_striker__in_front_of_the_ball_detours_beside_it() -> None:
    """A striker between the ball and the opponent goal steers to a point beside the ball, not behind it."""
    p = PLAN(S.default_gains(), _obs(_view([[400.0, 50.0], [-1100.0, 0.0]], [np.pi, 0.0]), (0.0, 0.0), True))
    assert int(p.mode[0]) == S.MODE_STEER
    np.testing.assert_allclose(p.steer_dest[0], [0.0, 300.0], atol=1e-3)  # on its own side (z > 0)


@pytest.mark.parametrize("is_left", [True, False])
def test_striker__lined_up_behind_the_ball_pushes_towards_the_goal(is_left: bool) -> None:
    """On the ball->goal line behind the ball, facing the goal (open: the aim is the goal centre): the head is
    on the line, so the push heads at the goal turned by push_bias_deg = -10 (world frame, on both halves:
    contacts always turn a fish to +theta); steer_dest lies 1000 mm along that heading from the fish centre.
    The head is within charge_mm of the ball, so VCode = push_vcode = 9; the -10 deg error exceeds
    0.4 rad x turn_scale = 0.164 rad, so TCode = 7 - 5 = 2 (a right turn, towards -theta).
    """
    pos, th = [[-250.0, 0.0], [-1100.0, 0.0]], [0.0, 0.0]
    if not is_left:
        pos, th = _mirror(pos, th)
    obs = _obs(_view(pos, th), (0.0, 0.0), is_left)
    p = PLAN(S.default_gains(), obs)
    assert int(p.mode[0]) == S.MODE_PUSH
    np.testing.assert_allclose(p.aim, [1500.0 if is_left else -1500.0, 0.0], atol=1e-3)
    h = (0.0 if is_left else np.pi) + np.deg2rad(-10.0)
    np.testing.assert_allclose(p.steer_dest[0], np.asarray(pos[0]) + 1000.0 * np.array([np.cos(h), np.sin(h)]),
                               atol=1e-2)
    dec, (times, ball, seen) = DECIDE(STRIKER.default_params, obs, KEY, STRIKER.init_state(2))
    assert dec[0].tolist() == [9, 2]
    assert int(times[0]) == 0
    assert bool(seen) and ball.tolist() == [0.0, 0.0]  # the first observation sets the ball estimate


@pytest.mark.parametrize(("pos", "theta", "mode"), [
    ((-250.0, 60.0), np.pi / 2, S.MODE_PUSH),  # 78 mm from the waypoint (< reach_mm = 90); head 302 mm away
    ((-500.0, 40.0), 0.0, S.MODE_PUSH),  # 303 mm from it, 4.6 deg off the line (< line_deg = 7.2)
    ((-150.0, 100.0), 0.0, S.MODE_PUSH),  # 33.7 deg off (< keep_deg = 45), head ~108 mm away (< keep_mm)
    ((-200.0, 260.0), np.pi / 2, S.MODE_STEER),  # 260 mm from it and 52.4 deg off the line: not yet
])
def test_striker__push_starts_at_the_waypoint_or_close_behind_the_ball(pos: tuple, theta: float,
                                                                       mode: int) -> None:
    """Ball (0, 0), waypoint (-approach_dis_mm, 0) = (-200, 0), goal (+1500, 0): the striker pushes within
    reach_mm of the waypoint, within line_deg of the line, or within keep_deg of it with its head (110 mm ahead
    of its centre) within keep_mm = 300 of the ball; otherwise it steers to the waypoint. The push heads its
    head at (push_lead_mm, 0), over-corrected push_gain times, clipped to +-90 deg off the aim direction,
    plus push_bias_deg."""
    p = PLAN(S.default_gains(), _obs(_view([list(pos), [-1100.0, 0.0]], [theta, 0.0]), (0.0, 0.0), True))
    assert int(p.mode[0]) == mode
    if mode == S.MODE_PUSH:
        head = np.asarray(pos) + 110.0 * np.array([np.cos(theta), np.sin(theta)])
        want_h = (np.clip(G.push_gain * np.arctan2(-head[1], G.push_lead_mm - head[0]), -np.pi / 2, np.pi / 2)
                  + np.deg2rad(G.push_bias_deg))
        d = np.asarray(p.steer_dest[0]) - np.asarray(pos)
        np.testing.assert_allclose(np.linalg.norm(d), 1000.0, rtol=1e-4)
        np.testing.assert_allclose(np.arctan2(d[1], d[0]), want_h, atol=1e-4)
    else:
        np.testing.assert_allclose(p.steer_dest[0], [-G.approach_dis_mm, 0.0], atol=1e-3)


def test_striker__steer_codes_turn_by_heading_error_thresholds() -> None:
    """Steer with turn_scale 1 (thresholds 0.05/0.15/0.4/0.8 rad): errors 0.03/0.12/0.35/0.6/1.0 rad left of
    the heading give TCode 7/8/10/12/14 at V12, the 1.0 rad one (57 deg > slow_deg = 40) at V1; errors to the
    right mirror the turn (TCode < 7); turn_scale 2 doubles the thresholds (0.1/0.3/0.8/1.6 rad)."""
    err = np.array([0.03, 0.12, 0.35, 0.6, 1.0, -0.12, -0.6, -1.0], np.float32)
    pos = jnp.zeros((8, 2), jnp.float32)
    dest = jnp.asarray(1000.0 * np.stack([np.cos(err), np.sin(err)], -1), jnp.float32)  # heading 0: error = angle
    theta = jnp.zeros((8,), jnp.float32)
    vc, tc = S.steer_codes(pos, theta, dest, jnp.float32(12), jnp.float32(40), jnp.float32(1))
    assert tc.tolist() == [7, 8, 10, 12, 14, 6, 2, 0]
    assert vc.tolist() == [12, 12, 12, 12, 1, 12, 12, 1]
    _, tc2 = S.steer_codes(pos, theta, dest, jnp.float32(12), jnp.float32(40), jnp.float32(2))
    assert tc2.tolist() == [7, 8, 10, 10, 12, 6, 4, 2]


@pytest.mark.parametrize(("is_left", "ball"), [(True, (-300.0, 400.0)), (False, (300.0, -500.0)),
                                               (True, (800.0, 0.0))])
def test_striker__defender_stays_between_ball_and_own_goal(is_left: bool, ball: tuple) -> None:
    """The last fish holds a point on the segment from its own goal centre to the ball, facing the ball."""
    own_goal = np.array([-1500.0 if is_left else 1500.0, 0.0])
    pos = [[0.0, -600.0], [0.0, 600.0], [own_goal[0] * 0.5, 0.0]]
    p = PLAN(S.default_gains(), _obs(_view(pos, [0.0, 0.0, 0.0]), ball, is_left))
    d = np.asarray(p.pose_dest[2]) - own_goal
    to_ball = np.asarray(ball) - own_goal
    assert int(p.mode[2]) == S.MODE_POSE
    cross = d[0] * to_ball[1] - d[1] * to_ball[0]
    np.testing.assert_allclose(cross / np.linalg.norm(to_ball), 0.0, atol=1e-2)  # on the line
    assert 0 < d @ to_ball < to_ball @ to_ball  # between the goal and the ball
    np.testing.assert_allclose(np.linalg.norm(d), 400.0, rtol=1e-5)  # guard_radius_mm
    want_dir = np.arctan2(to_ball[1], to_ball[0])
    assert abs(np.angle(np.exp(1j * (float(p.pose_dir[2]) - want_dir)))) < 1e-5


def test_striker__defender_clears_a_ball_at_its_head() -> None:
    """With the ball just in front of its head (on its goal side), the defender pushes it away."""
    p = PLAN(S.default_gains(), _obs(_view([[0.0, -600.0], [-1100.0, 0.0]], [0.0, 0.0]), (-900.0, 0.0), True))
    assert int(p.mode[1]) == S.MODE_PUSH


def test_striker__5v5_respects_the_foul3_zones() -> None:
    """5v5: the defender is fish 1; fish 1-2 targets stay at own-view x <= 350, fish 3-4 at x >= -350."""
    assert S.roles(5).tolist() == [S.STRIKER, S.DEFENDER, S.SUPPORT, S.SUPPORT, S.SUPPORT]
    plan5 = jax.jit(lambda g, obs: S.plan(g, obs, FIELD_4500))
    pos = [[-1800.0, 0.0], [-1500.0, 300.0], [-1000.0, -500.0], [-200.0, 800.0], [-300.0, -800.0]]
    for is_left, ball in ((True, (1500.0, 300.0)), (True, (-1700.0, 0.0)), (False, (1500.0, 300.0))):
        pp, th = (pos, [0.0] * 5) if is_left else _mirror(pos, [0.0] * 5)
        p = plan5(S.default_gains(), _obs(_view(pp, th), ball, is_left))
        x_own = np.asarray(p.pose_dest[:, 0]) * (1 if is_left else -1)
        assert (x_own[1:3] <= 350.0 + 1e-3).all() and (x_own[3:5] >= -350.0 - 1e-3).all(), (is_left, x_own)
    # A blocker deep in the opponent half: fish 2 (zone x <= 350) rams only at its zone limit.
    opp = _view([[1300.0, 280.0], [1900.0, 1300.0], [1900.0, -1300.0], [2000.0, 1200.0], [2000.0, -1200.0]],
                [np.pi] * 5)
    p = plan5(S.default_gains(), _obs(_view(pos, [0.0] * 5), (600.0, 300.0), True, opp))
    ram = np.asarray(p.mode) == S.MODE_RAM
    assert ram[2:].all() and not ram[:2].any(), p.mode
    x_ram = np.asarray(p.steer_dest[:, 0])
    assert x_ram[2] <= 350.0 + 1e-3 and x_ram[3] > 1000.0, x_ram


def test_striker__aims_at_the_open_part_of_the_goal_mouth() -> None:
    """A parked opponent just off the ball->goal-centre line (z = +40 at x = 900) blocks the centre and the
    +z side: the aim moves to the -z edge of the mouth (-aim_spread_mm = -230), whose line from the ball
    clears every fish by more than the ball radius; with the opponent gone the aim is the goal centre."""
    opp = _view([[900.0, 40.0], [1200.0, 800.0]], [np.pi, 0.0])
    own = _view([[-300.0, 0.0], [-1100.0, 0.0]], [0.0, 0.0])
    p = PLAN(S.default_gains(), _obs(own, (0.0, 0.0), True, opp))
    np.testing.assert_allclose(p.aim, [1500.0, -230.0], atol=1e-3)
    clear = S._segment_dist(jnp.zeros(2), p.aim, opp.hull.reshape(-1, 2))
    assert float(clear.min()) > 58.0
    far = _view([[1200.0, 700.0], [1200.0, 800.0]], [0.0, 0.0])
    np.testing.assert_allclose(PLAN(S.default_gains(), _obs(own, (0.0, 0.0), True, far)).aim, [1500.0, 0.0],
                               atol=1e-3)


def test_striker__segment_distance_by_hand() -> None:
    """Segment (0, 0) -> (100, 0); points, worked out by hand:

        (-10, 0)   behind the start     -> inf (does not block)
        (50, 30)   beside the middle    -> 30
        (150, 40)  past the end         -> |(50, 40)| = 64.0312
        (0, 20)    level with the start -> inf (t = 0 is not strictly ahead)
    and the same for a batch of two segments under vmap (the batched layout the policy runs in)."""
    q = jnp.asarray([[-10.0, 0.0], [50.0, 30.0], [150.0, 40.0], [0.0, 20.0]], jnp.float32)
    d = np.asarray(S._segment_dist(jnp.zeros(2), jnp.asarray([100.0, 0.0]), q))
    np.testing.assert_allclose(d, [np.inf, 30.0, np.hypot(50, 40), np.inf], rtol=1e-6)
    a = jnp.zeros((2, 2))
    b = jnp.asarray([[100.0, 0.0], [0.0, 100.0]])
    got = np.asarray(jax.vmap(S._segment_dist, (0, 0, None))(a, b, q))
    np.testing.assert_allclose(got[0], d, rtol=1e-6)
    # along (0, 0) -> (0, 100): t = 0 (inf), 0.3 (50 aside), 0.4 (150 aside), 0.2 (on the segment)
    np.testing.assert_allclose(got[1], [np.inf, 50.0, 150.0, 0.0], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("is_left", [True, False])
def test_striker__supporter_rams_a_fish_blocking_the_ball(is_left: bool) -> None:
    """3v3: an opponent parked on the ball->aim line (both aims blocked) is rammed by the supporter (fish 1):
    MODE_RAM, steering at the point ram_side_mm = 350 beyond the blocker's centre, away from the attack line,
    at ram_vcode; the striker still goes for the ball and the defender keeps guarding."""
    pos, th = [[-300.0, 0.0], [-200.0, 500.0], [-1200.0, 0.0]], [0.0, 0.0, 0.0]
    opp_pos, opp_th = [[800.0, 30.0], [1020.0, -135.0], [1020.0, 135.0]], [np.pi] * 3
    ball = (0.0, 0.0)
    if not is_left:
        pos, th = _mirror(pos, th)
        opp_pos, opp_th = _mirror(opp_pos, opp_th)
    p = PLAN(S.default_gains(), _obs(_view(pos, th), ball, is_left, _view(opp_pos, opp_th)))
    assert p.mode.tolist() == [S.MODE_PUSH, S.MODE_RAM, S.MODE_POSE]
    a = np.asarray(p.aim)
    u = a / np.linalg.norm(a)
    n = np.array([-u[1], u[0]])
    blocker = np.asarray(opp_pos[0])
    s = 1.0 if blocker @ n >= 0 else -1.0
    np.testing.assert_allclose(p.steer_dest[1], blocker + 350.0 * s * n, atol=0.5)
    assert float(p.steer_v[1]) == 11.0  # ram_vcode


def test_striker__hull_pose_undoes_the_observation_noise() -> None:
    """The hull is handed out exact while PositionMm and the heading carry the observation noise (spec 2.6):
    hull_pose gives back the true centre and heading from a view whose pos/theta were perturbed."""
    pos = jnp.array([[100.0, -200.0], [-700.0, 300.0]], jnp.float32)
    theta = jnp.array([0.7, -2.5], jnp.float32)
    v = _view(pos.tolist(), theta.tolist())
    noisy = TeamView(pos=v.pos + 30.0, theta=v.theta + 0.08, v=v.v, vdir=v.vdir, omega=v.omega, hull=v.hull)
    hp, ht = S.hull_pose(noisy)
    np.testing.assert_allclose(hp, pos, atol=1e-2)
    np.testing.assert_allclose(ht, theta, atol=1e-4)


def test_striker__ball_estimate_is_smoothed_and_snaps_on_jumps() -> None:
    """The ball estimate moves ball_filter = 0.37 of the way to each observation, and is reset to an
    observation more than BALL_SNAP_MM away (a kick-off or a goal reset)."""
    own = _view([[-900.0, 500.0], [-1100.0, 0.0]], [0.0, 0.0])
    state = STRIKER.init_state(2)
    _, state = DECIDE(STRIKER.default_params, _obs(own, (100.0, 0.0), True), KEY, state)
    assert state[1].tolist() == [100.0, 0.0]
    _, state = DECIDE(STRIKER.default_params, _obs(own, (140.0, 20.0), True), KEY, state)
    np.testing.assert_allclose(state[1], [114.8, 7.4], atol=1e-4)
    _, state = DECIDE(STRIKER.default_params, _obs(own, (-200.0, 100.0), True), KEY, state)
    assert state[1].tolist() == [-200.0, 100.0]  # 329 mm away: a reset, not a drift


def test_striker__decide_is_jittable_and_vmaps_over_a_gains_population() -> None:
    """(F, 2) int32 decisions in 0..15 for a population of gains sampled in the bounds, under one vmap."""
    lo, hi = S.bounds()
    u = jax.random.uniform(jax.random.key(1), (8, len(jax.tree_util.tree_leaves(lo))), jnp.float32)
    leaves = [a + (b - a) * u[:, k] for k, (a, b) in
              enumerate(zip(jax.tree_util.tree_leaves(lo), jax.tree_util.tree_leaves(hi), strict=True))]
    pop = jax.tree_util.tree_unflatten(jax.tree_util.tree_structure(lo), leaves)
    obs = _obs(_view([[-900.0, 500.0], [-300.0, -200.0], [-1100.0, 0.0]], [0.5, -2.0, 0.0]), (300.0, -200.0), True)
    dec, (times, ball, seen) = jax.jit(jax.vmap(STRIKER.decide, in_axes=(0, None, None, None)))(
        pop, obs, KEY, STRIKER.init_state(3))
    assert dec.shape == (8, 3, 2) and dec.dtype == jnp.int32 and times.shape == (8, 3)
    assert ball.shape == (8, 2) and seen.shape == (8,)
    assert int(dec.min()) >= 0 and int(dec.max()) <= 15


def test_striker__closed_loop_reaches_the_ball_from_behind() -> None:
    """Kinematics only (no collisions, ball fixed): starting on the goal side, facing away, the striker first
    reaches the ball (head within 120 mm) from behind it, heading within 45 deg of the goal direction."""
    opp = _view([[1300.0, 900.0]], [0.0])
    ball = jnp.array([0.0, 0.0], jnp.float32)

    @jax.jit
    def run(fs: FishState) -> tuple[jax.Array, jax.Array, jax.Array]:
        def body(carry: tuple, _: None) -> tuple:
            fs, times = carry
            dec, times = STRIKER.decide(STRIKER.default_params, _obs(_view_of(fs), (0.0, 0.0), True, opp), KEY,
                                        times)
            fs = FM.locomotion(PARAMS, FM.set_decisions(fs, dec), jnp.zeros((1, 3), jnp.float32))
            head = fish_shape(PARAMS.fish, fs.pos, fs.theta, fs.tail).hull[0, 0]
            return (fs, times), (fs.pos[0], fs.theta[0], jnp.linalg.norm(head - ball))

        return jax.lax.scan(body, (fs, STRIKER.init_state(1)), None, length=300)[1]

    pos, theta, head_d = (np.asarray(a) for a in run(FishState.at_rest(jnp.array([[600.0, 100.0]]),
                                                                       jnp.array([3.1]))))
    first = int(np.argmax(head_d < 120.0))
    assert head_d[first] < 120.0, "the striker never reached the ball"
    assert pos[first, 0] < 0.0  # behind the ball (the goal is at +x)
    assert abs(theta[first]) < np.deg2rad(45.0)


def test_striker__default_gains_score_against_the_demo_on_both_halves() -> None:
    """60-s 3v3 without noise (so every seed plays the same match; two keys only check the batch): the default
    striker scores against the demo's parked defence at least once in each half (attacking the right goal,
    then the left one after the half-court exchange at cycle 300) and concedes nothing."""
    from urwpg_jax.rollout import rollout

    mission = urwpg_jax.make("match3v3", noise=False, total_seconds=60)
    res = rollout(mission, (STRIKER, strategies.get("demo_3v3")), keys=jax.random.split(jax.random.key(0), 2),
                  num_cycles=600)
    scores, cycles, slots = (np.asarray(a) for a in (res.scores, res.goal_cycles, res.goal_slots))
    assert (scores[:, 1] == 0).all(), scores
    for m in range(2):
        ours = cycles[m][(slots[m] == 0) & (cycles[m] >= 0)]
        assert (ours < 300).any() and (ours >= 300).any(), (scores, cycles, slots)
