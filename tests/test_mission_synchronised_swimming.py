"""花样游泳 (``synchronised_swimming``, MatchSynchronisedSwimming): recorded runs of the original replayed bit for
bit (fish 0's server-drawn codes taken from its recorded TargetTactic, ``server_drive=False``), the server's
drive of fish 0 from the key, the placement, the conformance checker, and its strategies.

Pool 4500 x 3000, no balls, no goals; 10 fish placed at random in x [-1916, 1916), z [-1316, 1316); fish 0
is driven at random while inside the box 400 mm from the walls::

    +---------------------------------------------+ z=-1500
    |   +-------------------------------------+   | z=-1100
    |   |  fish 0: V 0..9, T 0..6 (count<200)|   |
    |   |          or T 8..14                 |   |
    |   +-------------------------------------+   | z=+1100
    |  outside the box: V4/T1                     |
    +---------------------------------------------+ z=+1500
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
from urwpg_jax.missions.synchronised_swimming import (
    COUNT_START,
    DEG_TO_RAD_F,
    MatchSynchronisedSwimming,
    SynchroRules,
    server_codes,
)
from urwpg_jax.testing import check_mission

RECORDINGS = ("synchronised_swimming_scripted_600", "synchronised_swimming_clamp_600")


@pytest.fixture(scope="module")
def mission() -> MatchSynchronisedSwimming:
    return urwpg_jax.make("synchronised_swimming", noise=False, total_seconds=60, server_drive=False)


@pytest.fixture(scope="module")
def replays(mission):
    recs = [R.load(n) for n in RECORDINGS]
    gs = [R.arrays(r) for r in recs]
    decs = []
    for g, r in zip(gs, recs, strict=True):
        d = np.array(g["dec"][: len(r["trace"]) - 1])
        d[:, 0, 0, 0], d[:, 0, 0, 1] = g["tV"][1:, 0], g["tT"][1:, 0]  # the server's draws, as recorded
        decs.append(d)
    return recs, gs, [R.replay(mission, g, d) for g, d in zip(gs, decs, strict=True)]


def test_synchro__names_and_placement():
    """make() by its three names; every fish at an integer position inside the bounds and a whole-degree
    heading, from the key (same key, same placement); InitPhase 5 j; score -1."""
    for name in ("synchronised_swimming", "MatchSynchronisedSwimming", "花样游泳"):
        assert urwpg_jax.make(name).name == "synchronised_swimming"
    m = urwpg_jax.make("synchronised_swimming")
    assert m.placement_bounds() == (-1916, 1916, -1316, 1316)
    init = jax.jit(jax.vmap(m.init))
    s = init(jax.random.split(jax.random.key(0), 64))
    pos, th = np.asarray(s.fish.pos), np.asarray(s.fish.theta)
    assert np.all(pos == np.round(pos)) and pos[..., 0].min() >= -1916 and pos[..., 0].max() <= 1915
    assert pos[..., 1].min() >= -1316 and pos[..., 1].max() <= 1315
    deg = np.round(th / DEG_TO_RAD_F)
    assert np.all(np.float32(deg) * DEG_TO_RAD_F == th) and deg.min() >= 0 and deg.max() <= 359
    assert len(np.unique(pos[..., 0])) > 500
    one = m.init(jax.random.key(5))
    np.testing.assert_array_equal(np.asarray(one.fish.pos), np.asarray(m.init(jax.random.key(5)).fish.pos))
    np.testing.assert_array_equal(np.asarray(one.fish.init_phase), 5 * np.arange(10))
    assert np.asarray(one.scores).tolist() == [-1] and int(one.rules.count) == COUNT_START
    assert m.mission_variables(one) == {}


@pytest.mark.parametrize("i", range(len(RECORDINGS)))
def test_synchro__recorded_run_replays_bit_exact(mission, replays, i):
    """Every cycle: fish (clamped codes included), collision bits, tails, score -1, clock and Mission.count."""
    recs, gs, trajs = replays
    bad = R.compare(mission, trajs[i], gs[i], private=lambda st: [int(st.rules.count)])
    assert not bad, bad[:6]


def test_synchro__recorded_server_draws_follow_the_rule(replays):
    """The original's fish-0 codes: V4/T1 outside the box; inside V 0..9 and T 0..6 while count < 200, else 8..14
    (count after the cycle: 399 ... 0, then 400 at cycle 401 (it was -1), 399 at 402)."""
    recs, gs, trajs = replays
    g, traj = gs[0], trajs[0]
    counts = np.asarray(traj.rules.count)
    assert counts[[1, 200, 201, 400, 401, 402]].tolist() == [399, 200, 199, 0, 400, 399]
    x, z = g["X"][:-1, 0], g["Z"][:-1, 0]  # fish 0 before each cycle
    inside = (x >= -1850) & (x <= 1850) & (z >= -1100) & (z <= 1100)
    v, t = g["tV"][1:, 0], g["tT"][1:, 0]
    used = counts[1:] - 0  # the decremented value: count after the cycle, except -1 shows as 400
    used = np.where(used == COUNT_START, -1, used)
    assert np.all((v[~inside] == 4) & (t[~inside] == 1)) and (~inside).sum() > 50
    low = inside & (used < 200)
    high = inside & ~low
    assert np.all(v[inside] <= 9) and np.all(t[low] <= 6) and np.all((t[high] >= 8) & (t[high] <= 14))
    assert low.sum() > 50 and high.sum() > 50


def test_synchro__game_over_straightens_the_tails(mission, replays):
    """At RemainingCycles 0 the message box straightens the tails and the match runs on (as recorded); the server
    plays one more cycle, at -1 (the box again, tails kept straight), and stops."""
    _, gs, trajs = replays
    t = trajs[0]
    assert not np.any(t.done) and int(t.remaining_cycles[-1]) == 0 and np.all(t.fish.tail[-1] == 0)
    last = R.replay(mission, gs[0], dec=gs[0]["dec"][-1:], start=R.row(t, -1), cycles=1)
    assert (int(last.remaining_cycles[-1]), bool(last.done[-1])) == (-1, True)
    assert np.all(last.fish.tail[-1] == 0) and int(last.rules.cycles[-1]) == int(t.rules.cycles[-1]) + 1


# ------------------------------------------------------------------------------------ the server's drive
def test_server_drive__codes_from_the_key():
    """Inside the box: V uniform on 0..9, T on 0..6 (count < 200) or 8..14; outside V4/T1; keyed draws."""
    m = urwpg_jax.make("synchronised_swimming")
    keys = jax.random.split(jax.random.key(1), 2000)
    draw = jax.jit(jax.vmap(lambda k, c, p: server_codes(k, p, c, m.field), in_axes=(0, None, None)))
    lo = np.asarray(draw(keys, jnp.int32(199), jnp.zeros(2, jnp.float32)))
    hi = np.asarray(draw(keys, jnp.int32(200), jnp.array([1850.0, -1100.0], jnp.float32)))
    out = np.asarray(draw(keys, jnp.int32(5), jnp.array([1850.5, 0.0], jnp.float32)))
    assert set(lo[:, 0]) == set(range(10)) and set(lo[:, 1]) == set(range(7))
    assert set(hi[:, 0]) == set(range(10)) and set(hi[:, 1]) == set(range(8, 15))
    assert np.all(out == [4, 1])
    np.testing.assert_array_equal(lo, np.asarray(draw(keys, jnp.int32(199), jnp.zeros(2, jnp.float32))))


def test_server_drive__overrides_fish_0_only():
    """set_decisions: fish 0's decision is replaced (server_drive) or kept (False); others clamped to 0..15."""
    on = urwpg_jax.make("synchronised_swimming")
    off = urwpg_jax.make("synchronised_swimming", server_drive=False)
    s = on.init(jax.random.key(0))
    s = s.replace(fish=s.fish.replace(pos=s.fish.pos.at[0].set(jnp.array([2000.0, 0.0], jnp.float32))))
    dec = jnp.array([[14, 14]] + [[20, -3]] * 9, jnp.int32)
    a, b = on.set_decisions(s, dec, jax.random.key(0)), off.set_decisions(s, dec, jax.random.key(0))
    assert (int(a.target_vcode[0]), int(a.target_tcode[0])) == (4, 1)
    assert (int(b.target_vcode[0]), int(b.target_tcode[0])) == (14, 14)
    assert np.asarray(a.target_vcode[1:]).tolist() == [15] * 9 and np.asarray(a.target_tcode[1:]).tolist() == [0] * 9
    with pytest.raises(ValueError, match="server_drive"):
        urwpg_jax.make("synchronised_swimming", server_drive=1)


def test_synchro__clean_swimming_measure():
    """Fish 1-9 swimming (>= 50 mm/s) without fish or wall contacts count; the measure is their fraction."""
    m = urwpg_jax.make("synchronised_swimming", collide=no_collisions, noise=False)
    s = m.init(jax.random.key(0))
    v = jnp.array([0.0] + [60.0] * 6 + [10.0] * 3, jnp.float32)
    ct = s.contacts.replace(fish_fish=s.contacts.fish_fish.at[2].set(True))
    st = jax.jit(m.apply_rules)(s.replace(fish=s.fish.replace(v=v), contacts=ct))
    assert int(st.rules.clean_swim) == 5 and int(st.rules.cycles) == 1
    np.testing.assert_allclose(np.asarray(m.measure(st)), [5 / 9])
    assert isinstance(st.rules, SynchroRules)


def test_synchro__conformance():
    """synchronised_swimming passes the conformance checker (server drive on)."""
    check_mission(urwpg_jax.make("synchronised_swimming", collide=no_collisions))


# ------------------------------------------------------------------------------------------- strategies
def test_demo__twin_and_policy_play_the_same_match():
    """The official sample (the bare template: every fish V0/T0): IStrategy twin and JAX policy agree."""
    from urwpg_jax.commands import compat

    assert strategies.demo_for("synchronised_swimming") == "demo_synchronised_swimming"
    name = strategies.istrategy("demo_synchronised_swimming")().GetTeamName()
    assert name == "StrategySynchronisedSwimming Test Team"
    m = urwpg_jax.make("synchronised_swimming", collide=no_collisions)
    report = compat.check("demo_synchronised_swimming", mission=m, seeds=(0,), cycles=30)
    assert report.identical, str(report)


def test_match__plays_from_a_given_placement():
    """reference.Match(mission, synchro_formation, initial=...) starts from the placement (ten fish 400 mm
    apart, no contacts) and plays."""
    bare = urwpg_jax.make("synchronised_swimming", noise=False, collide=no_collisions)
    fish = [[-1800.0 + 400.0 * k, 300.0 * (k % 2), 0.1 * k] for k in range(10)]
    result, _ = placed_match(bare, ["synchro_formation"], fish, [])
    assert result.cycles == 3 and len(result.measure) == 1 and 0 <= result.measure[0] <= 1


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 花样游泳 synchro_formation --seconds 1`` plays the 10 cycles and prints the
    result with the mission's measure."""
    out = play_cli(capsys, "花样游泳", ["synchro_formation"])
    assert "synchronised_swimming: " in out and "clean swimming: " in out and "after 10 cycles" in out


@pytest.mark.slow
def test_parametric__swims_cleaner_than_doing_nothing(mission):
    """synchro_formation with its default gains keeps most fish swimming without contacts (noise off, fish 0
    as recorded does not move: server_drive off, V0/T7); with its speed gains 0 the measure is 0."""
    from strategies import synchro_formation

    assert strategies.parametric_for("synchronised_swimming") == "synchro_formation"
    pol = strategies.get("synchro_formation", mission=mission)
    key = jax.random.key(0)
    act = R.play(mission, (pol,), (pol.default_params,), key, 600)
    idle = R.play(mission, (pol,), (synchro_formation.idle_gains(),), key, 600)
    got = [float(mission.measure(jax.tree_util.tree_map(lambda a: a[-1], t))[0]) for t in (act, idle)]
    assert got[1] == 0 and got[0] > 0.5, got
