"""生存挑战 (``survival``, MatchTransfer): recorded runs of the original replayed bit for bit, the catch rules on
hand-built scenes, the conformance checker, and its strategies.

Pool 4500 x 3000 (+Z down); three 400 x 400 squares at x = 0; first half (slot 0 hunts)::

        H  >                 [obs2]             Y1 (1600, -800)
    (-1770, 0)               [obs1]   < D (450, 0)   Y2 (1600, 0)
                             [obs3]             Y3 (1600, 800)
    R1 R2 R3 parked at z = 1591 (outside)      caught Y_j parked at (2415 - 300 j, 1591)
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import _mission_replay as R  # noqa: N812
from _mission_replay import placed_match, play_cli
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.survival import MatchTransfer
from urwpg_jax.rules.common import HALF_PI_F, PI_F
from urwpg_jax.testing import check_mission

RECORDINGS = ("survival_scripted_600", "survival_catch3_401")
F = 4


@pytest.fixture(scope="module")
def mission() -> MatchTransfer:
    return urwpg_jax.make("survival", noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replays(mission):
    recs = [R.load(n) for n in RECORDINGS]
    gs = [R.arrays(r) for r in recs]
    decs = [np.asarray(g["dec"][: len(r["trace"]) - 1]) for g, r in zip(gs, recs, strict=True)]
    return recs, gs, [R.replay(mission, g, d) for g, d in zip(gs, decs, strict=True)]


def _private(st) -> list:
    r = st.rules
    return [np.asarray(r.caught[1]).tolist(), np.asarray(r.caught[0]).tolist(), int(r.catch_ms[0]),
            int(r.catch_ms[1])]


def test_survival__names_layout_and_obstacles(mission):
    """make() by its three names; SetMission's layout, headings, InitPhase and obstacles are the recorded ones."""
    for name in ("survival", "MatchTransfer", "生存挑战"):
        assert urwpg_jax.make(name).name == "survival"
    rec = R.load(RECORDINGS[0])
    s = mission.init(jax.random.key(0))
    ini = np.float32(R.initial(R.arrays(rec))["fish"])
    np.testing.assert_array_equal(np.asarray(s.fish.pos), ini[:, :2])
    np.testing.assert_array_equal(np.asarray(s.fish.theta), ini[:, 2])
    phases = {(f["team"], f["fish"]): f["InitPhase"] for f in rec["inputs"]["fish"]}
    np.testing.assert_array_equal(np.asarray(s.fish.init_phase), [phases[(i // F, i % F)] for i in range(8)])
    want = [o["PolygonVertices"] for o in rec["inputs"]["obstacles"]["ObstaclesRect"]]
    np.testing.assert_array_equal(np.asarray(mission.obstacles.rect), np.float32(want))
    np.testing.assert_array_equal(np.asarray(mission.obstacles.rect_radius),
                                  [o["CircumcircleRadiusMm"] for o in rec["inputs"]["obstacles"]["ObstaclesRect"]])
    assert mission.mission_variables(s) == rec["trace"][0]["ht"]
    assert _private(s) == rec["trace"][0]["pv"][:4]
    assert mission.num_balls == 0 and len(rec["inputs"]["balls"]) == 0


@pytest.mark.parametrize("i", range(len(RECORDINGS)))
def test_survival__recorded_run_replays_bit_exact(mission, replays, i):
    """Every cycle: fish (catch corrections, parking), collision bits, tails, scores, clock, exchange,
    HtMissionVariables and the catch flags and times."""
    recs, gs, trajs = replays
    bad = R.compare(mission, trajs[i], gs[i], done="stopped", private=_private)
    assert not bad, bad[:6]


def test_survival__recorded_halves_and_winners(mission, replays):
    """Scripted run: 1-1, halves at cycle 300, the faster catch wins (ltime 18100 < rtime 26100: slot 0).
    Three-catch run: the first half ends at the 3rd catch (cycle 224, clock 2776 -> 1500), two fish are caught
    in one cycle (401), the second half's 3rd catch ends the match (clock 0); 3-3, rtime 17700 < ltime 22400."""
    recs, gs, trajs = replays
    last = [jax.tree_util.tree_map(lambda a: a[-1], t) for t in trajs]
    assert np.asarray(last[0].scores).tolist() == [1, 1] and np.asarray(last[0].rules.catch_ms).tolist() == [18100,
                                                                                                            26100]
    assert int(mission.winner(last[0])) == 0
    t1 = trajs[1]
    assert int(t1.remaining_cycles[224]) == 1500 and bool(t1.exchanged[224]) and not bool(t1.exchanged[223])
    assert np.asarray(t1.scores[401]).tolist() == [3, 3] and np.asarray(t1.scores[400]).tolist() == [3, 1]
    assert bool(t1.done[401]) and not bool(t1.done[400]) and int(t1.remaining_cycles[401]) == 0
    assert np.asarray(last[1].rules.catch_ms).tolist() == [22400, 17700] and int(mission.winner(last[1])) == 1
    m = np.asarray(mission.measure(last[1]))
    assert m[1] > m[0] > 3  # equal catches: the faster side measures higher


# ------------------------------------------------------------------------------------------- rule scenes
@pytest.fixture(scope="module")
def bare() -> MatchTransfer:
    """Collision pass off: the catch test is the rules' own fish-fish detection."""
    return urwpg_jax.make("survival", noise=False, collide=no_collisions, total_seconds=60)


@pytest.fixture(scope="module")
def run(bare):
    rest = jnp.tile(jnp.array([0, 7], jnp.int32), (2, F, 1))

    @jax.jit
    def _run(state, n, dec):
        return jax.lax.fori_loop(0, n, lambda i, s: bare.step(jax.random.key(0), s, dec), state)

    return lambda state, n=1, dec=rest: _run(state, jnp.asarray(n, jnp.int32), jnp.asarray(dec, jnp.int32))


def _move(state, fish: dict[int, tuple[float, float, float]], **fields):
    pos, th = np.asarray(state.fish.pos).copy(), np.asarray(state.fish.theta).copy()
    for i, (x, z, t) in fish.items():
        pos[i], th[i] = (x, z), t
    return state.replace(fish=state.fish.replace(pos=jnp.asarray(pos, jnp.float32),
                                                 theta=jnp.asarray(th, jnp.float32)), **fields)


def test_catch__hunter_touching_prey_scores_and_parks_it(bare, run):
    """The hunter's head on yellow fish 2's side (slot 1, j=2): +1 for slot 0, IsYellowFish3Caught "1", the
    fish parked at (1815, 1591) facing 0 at rest, the catch time stamped, the tails straightened."""
    s0 = bare.init(jax.random.key(0))
    s = run(_move(s0, {0: (1000.0, 300.0, 0.0), 6: (1100.0, 300.0, float(HALF_PI_F))}))
    assert np.asarray(s.scores).tolist() == [1, 0]
    assert np.asarray(s.rules.caught).tolist() == [[0, 0, 0], [0, 1, 0]]
    np.testing.assert_array_equal(np.asarray(s.fish.pos[6]), [1815, 1591])
    assert float(s.fish.theta[6]) == 0 and float(s.fish.v[6]) == 0
    assert bare.mission_variables(s)["IsYellowFish3Caught"] == "1" and int(s.rules.catch_ms[0]) == 100
    assert bool(s.contacts.fish_fish[0]) and bool(s.contacts.fish_fish[6])
    assert np.all(np.asarray(s.fish.tail) == 0)
    s2 = run(_move(s, {0: (1715.0, 1591.0, 0.0)}))  # on the parked, caught fish again: no second point
    assert bool(s2.contacts.fish_fish[0])
    assert np.asarray(s2.scores).tolist() == [1, 0]


def test_catch__head_on_touch_misses_the_root_gate(bare, run):
    """Noses overlapping by 20 mm head on: the root circles (radius 184, centred 74 mm behind each body
    centre, 388 mm apart) do not meet, so the original's detection never looks closer: no catch."""
    s0 = bare.init(jax.random.key(0))
    s = run(_move(s0, {0: (1000.0, 300.0, 0.0), 6: (1240.0, 300.0, float(PI_F))}))
    assert np.asarray(s.scores).tolist() == [0, 0] and not bool(s.contacts.fish_fish[0])


def test_catch__defender_is_no_prey(bare, run):
    """The hunter touching the defender (slot 1 fish 0) scores nothing: GoalHandler tests prey 1-3 only (with
    the collision pass off, nothing else flags the contact)."""
    s0 = bare.init(jax.random.key(0))
    s = run(_move(s0, {0: (1000.0, 300.0, 0.0), 4: (1100.0, 300.0, float(HALF_PI_F))}))
    assert np.asarray(s.scores).tolist() == [0, 0] and not bool(s.contacts.fish_fish[0])


def test_catch__third_catch_ends_the_half_and_then_the_match(bare, run):
    """Three catches in one cycle: clock to the half-way mark, exchange and re-placement in the same cycle
    (slot 1 now hunts from the left); three second-half catches: clock 0, the match is over."""
    s0 = bare.init(jax.random.key(0))
    prey = {5: (1100.0, -700.0, float(HALF_PI_F)), 6: (1100.0, 0.0, float(HALF_PI_F)), 7: (1100.0, 700.0, float(HALF_PI_F))}
    hunter = {0: (1000.0, 0.0, 0.0)}
    # prey placed around the hunter; the detection moves the hunter, so stack them on its nose one at a time
    s = run(_move(s0, {**hunter, 6: prey[6]}))
    s = run(_move(s, {0: (1000.0, -700.0, 0.0), 5: prey[5]}))
    assert int(s.scores[0]) == 2 and int(s.remaining_cycles) == 598
    s = run(_move(s, {0: (1000.0, 700.0, 0.0), 7: prey[7]}))
    assert int(s.scores[0]) == 3 and int(s.remaining_cycles) == 300 and bool(s.exchanged)
    np.testing.assert_array_equal(np.asarray(s.fish.pos[4]), [-1770, 0])  # slot 1's hunter on the left
    np.testing.assert_array_equal(np.asarray(s.fish.pos[:4]), [[450, 0], [1600, -800], [1600, 0], [1600, 800]])
    assert np.asarray(s.fish.theta).tolist() == [float(PI_F)] * 4 + [0.0] * 4
    for k, j in enumerate((1, 2, 3)):
        s = run(_move(s, {4: (1000.0, 200.0 * k, 0.0), j: (1100.0, 200.0 * k, float(HALF_PI_F))}))
    assert np.asarray(s.scores).tolist() == [3, 3] and int(s.remaining_cycles) == 0 and bool(s.done)
    assert np.asarray(s.rules.catch_ms).tolist() == [300, 300]
    assert int(bare.winner(s)) == -1  # same catches in the same time: a tie


def test_parking__hunting_team_helpers_are_put_back(bare, run):
    """The hunting side's fish 1-3 moved into the pool are back at their spots after one cycle, at rest."""
    s0 = bare.init(jax.random.key(0))
    s = _move(s0, {1: (0.0, 1200.0, 1.0), 2: (-900.0, 1000.0, 2.0)})
    s = s.replace(fish=s.fish.replace(v=s.fish.v.at[1].set(100.0), omega=s.fish.omega.at[2].set(0.3)))
    s = run(s)
    np.testing.assert_array_equal(np.asarray(s.fish.pos[1:4]), [[-2115, 1591], [-1715, 1591], [-1315, 1591]])
    assert np.asarray(s.fish.theta[1:4]).tolist() == [0, 0, 0]
    assert np.asarray(s.fish.v[1:4]).tolist() == [0, 0, 0] and np.asarray(s.fish.omega[1:4]).tolist() == [0, 0, 0]


def test_decisions__fish_1_to_3_capped_at_v8(bare, run):
    """SetDecisionsToFishes of 生存挑战: fish 0 clamped to 0..15, fish 1-3 VCode capped at 8."""
    dec = np.array([[[15, 7], [15, 20], [9, -2], [3, 7]], [[-5, 16], [14, 7], [8, 7], [100, 3]]], np.int32)
    s = run(bare.init(jax.random.key(0)), 1, dec)
    assert np.asarray(s.fish.target_vcode).tolist() == [15, 8, 8, 3, 0, 8, 8, 8]
    assert np.asarray(s.fish.target_tcode).tolist() == [7, 15, 0, 7, 15, 7, 7, 3]


def test_survival__variables_round_trip(bare, run):
    """public_info == info_from_variables(mission_variables): Red = slot 0, Yellow = slot 1."""
    s0 = bare.init(jax.random.key(0))
    s = run(_move(s0, {0: (1000.0, 300.0, 0.0), 7: (1100.0, 300.0, float(HALF_PI_F))}))
    ht = bare.mission_variables(s)
    assert ht["IsYellowFish4Caught"] == "1" and set(ht.values()) == {"0", "1"} and len(ht) == 6
    np.testing.assert_array_equal(np.asarray(bare.info_from_variables(ht)), np.asarray(bare.public_info(s)))


def test_survival__conformance(bare):
    """survival passes the conformance checker."""
    check_mission(bare)


# ------------------------------------------------------------------------------------------- strategies
def test_demo__twin_and_policy_play_the_same_match(bare):
    """The official sample (the bare template: every fish V0/T0): IStrategy twin and JAX policy agree, on both
    sides of the exchange."""
    from urwpg_jax.commands import compat

    assert strategies.demo_for("survival") == "demo_survival"
    assert strategies.istrategy("demo_survival")().GetTeamName() == "生存挑战 Test Team"
    report = compat.check("demo_survival", mission=bare, seeds=(0,), cycles=305)
    assert report.identical, str(report)


def test_match__plays_from_a_given_placement(bare):
    """reference.Match(mission, [survival_hunter, demo_survival], initial=...) starts from the placement: the
    hunter's head on yellow fish 2's side is a catch in the first cycle (measure: catches)."""
    s0 = bare.init(jax.random.key(0))
    fish = np.concatenate([np.asarray(s0.fish.pos), np.asarray(s0.fish.theta)[:, None]], 1)
    fish[0], fish[6] = (1000.0, 300.0, 0.0), (1100.0, 300.0, float(HALF_PI_F))
    result, _ = placed_match(bare, ["survival_hunter", "demo_survival"], fish.tolist(), [])
    assert result.cycles == 3 and result.scores == (1, 0) and result.measure[0] > 1 and result.measure[1] == 0


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 生存挑战 survival_hunter demo_survival --seconds 1`` plays both 5-cycle halves
    and prints the result with the mission's measure."""
    out = play_cli(capsys, "生存挑战", ["survival_hunter", "demo_survival"])
    assert "survival: " in out and "catches: " in out and "after 10 cycles" in out


@pytest.mark.slow
def test_parametric__hunter_catches_fish(mission):
    """survival_hunter with its default gains catches fish in its 30-s half against the same strategy
    defending (noise off); with every speed gain 0 (doing nothing) nobody catches anything."""
    from strategies import survival_hunter

    assert strategies.parametric_for("survival") == "survival_hunter"
    pol = strategies.get("survival_hunter", mission=mission)
    g, idle = pol.default_params, survival_hunter.idle_gains()
    key = jax.random.key(0)
    act = R.play(mission, (pol, pol), (g, g), key, 300)
    still = R.play(mission, (pol, pol), (idle, idle), key, 300)
    assert int(act.scores[-1, 0]) >= 1 and np.asarray(still.scores[-1]).tolist() == [0, 0]
