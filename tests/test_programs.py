"""Rollouts from separately compiled programs (urwpg_jax/programs.py): the same results as the one-program
scan, and one physics program per mission and shard size, whatever the strategies and the match length.

The default tier uses a stand-in collision pass (cheap to compile) that still scores goals, with noise on, so
keys, goal tables, the done mask, padding, batched and mixed policies are all exercised; the real collision
pass is compared in the slow tier."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax
from search.evaluate import multi_policy, play
from search.loading import Contestant
from urwpg_jax import programs
from urwpg_jax import rollout as ro
from urwpg_jax.policy import Policy, constant_policy
from urwpg_jax.state import Contacts


def _teleporter():  # noqa: ANN202
    """A fake collision pass: the ball jumps into the right goal while slot 0's fish 0 is on the left half
    (a new function each call: a mission of its own for the program caches, so tests do not share them)."""
    def teleport(params, fish, balls, order, obstacles=None, ball_radii=None):  # noqa: ANN001, ANN202
        go = fish.pos[0, 0] < -300
        pos = jnp.where(go, jnp.array([[1420.0, 0.0]], jnp.float32), balls.pos)
        return fish, balls.replace(pos=pos), Contacts.none(fish, 1)

    return teleport


def _gear_decide(params, obs, key, state):  # noqa: ANN001, ANN202
    # the gear depends on the noisy observation, so the keys and the observation path matter
    turn = jnp.where(obs.own.pos[:, 1] > obs.ball_pos[0, 1], 3, 11).astype(jnp.int32)
    return jnp.stack([jnp.full_like(turn, params["gear"]), turn], axis=-1), state + 1


GEAR = Policy(name="gear", decide=_gear_decide, init_state=lambda f: jnp.zeros((f,), jnp.int32),
              default_params={"gear": jnp.int32(9)})
CRUISE = constant_policy(12, 5, name="cruise")


def _mission(seconds: int = 6, collide: object = None) -> urwpg_jax.missions.base.Mission:
    return urwpg_jax.make("match1v1", total_seconds=seconds, collide=collide or _teleporter())


def _both(monkeypatch: pytest.MonkeyPatch, *args: object, **kw: object) -> tuple[object, object]:
    monkeypatch.setattr(ro, "SPLIT_PROGRAMS", True)
    new = ro.rollout(*args, **kw)
    monkeypatch.setattr(ro, "SPLIT_PROGRAMS", False)
    old = ro.rollout(*args, **kw)
    return new, old


def _assert_equal(new: ro.RolloutResult, old: ro.RolloutResult) -> None:
    assert new.trajectory is None and old.trajectory is None
    fields = ("scores", "winner", "goal_cycles", "goal_slots", "fouls", "done", "measure", "progress")
    for f in fields:
        a, b = getattr(new, f), getattr(old, f)
        assert (a is None) == (b is None), f
        if a is not None:
            assert np.array_equal(np.asarray(a), np.asarray(b)), f
    for a, b in zip(jax.tree.leaves(new.final), jax.tree.leaves(old.final), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_programs__same_results_as_the_one_program_scan(monkeypatch: pytest.MonkeyPatch) -> None:
    """Batched params in one slot, a mixed (multi-policy) slot, padding (B=3 in a shard of 4), goals and the
    final whistle within T, the progress mean, and the first decisions from the initial state: every output
    equals the scan's."""
    m = _mission()
    keys = jax.random.split(jax.random.key(7), 3)
    gears = {"gear": jnp.array([4, 9, 14], jnp.int32)}
    new, old = _both(monkeypatch, m, (GEAR, CRUISE), (gears, ()), keys, 70,
                     policy_params_batched=(True, False), progress=True)
    _assert_equal(new, old)
    assert np.asarray(new.scores)[:, 0].max() > 0 and np.asarray(new.done).all()  # goals, then the whistle
    assert (np.asarray(new.goal_cycles) > 0).sum() > 3
    mp = multi_policy((GEAR, CRUISE))
    idx = np.array([1, 0, 1], np.int32)
    pp = (idx, ({"gear": np.array([5, 6, 7], np.int32)}, ()))
    new, old = _both(monkeypatch, m, (mp, mp), (pp, pp), keys, 40, policy_params_batched=(True, True),
                     initial_decisions="observe")
    _assert_equal(new, old)


def test_programs__cycles_that_threw_keep_decisions_and_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    """A one-team mission whose step can throw (障碍越野): in a cycle that threw, no strategy is called, so the
    decisions and the policy state stay; the programs agree with the scan on every output."""
    def throwing(params, fish, balls, order, obstacles=None, ball_radii=None):  # noqa: ANN001, ANN202
        c = Contacts.none(fish, balls.pos.shape[-2])
        return fish, balls, c.replace(aborted=(fish.pos[0, 0].astype(jnp.int32) % 3) == 0)

    m = urwpg_jax.make("obstacle_race", total_seconds=60, collide=throwing)
    keys = jax.random.split(jax.random.key(2), 3)
    new, old = _both(monkeypatch, m, (GEAR,), ({"gear": jnp.array([6, 10, 14], jnp.int32)},), keys, 50,
                     policy_params_batched=(True,), progress=True)
    _assert_equal(new, old)


def test_programs__shards_sort_mixed_slots_and_drop_padding(monkeypatch: pytest.MonkeyPatch) -> None:
    """Above the largest shard the batch is cut into shards, matches sorted by who plays each slot and put
    back in order; a shard runs only the policies its matches play."""
    monkeypatch.setattr(programs, "LADDER", (2,))  # one rung of 2: 5 matches in shards of 2, 2 and 2
    m = _mission()
    keys = jax.random.split(jax.random.key(3), 5)
    mp = multi_policy((GEAR, CRUISE))
    idx = np.array([1, 0, 1, 1, 0], np.int32)
    pp = (idx, ({"gear": np.array([5, 6, 7, 8, 9], np.int32)}, ()))
    n0 = len(programs.COMPILE_LOG)
    new, old = _both(monkeypatch, m, (mp, CRUISE), (pp, ()), keys, 30, policy_params_batched=(True, False))
    _assert_equal(new, old)
    assert programs.plan_shards(5, 1) == [2, 2, 2]
    assert {r["shard"] for r in programs.compile_log(n0) if r["program"] != "rollout"} == {2}


def test_programs__one_physics_program_for_every_pair_and_length() -> None:
    """A 3-entrant round robin compiles one physics program and one program per distinct policy; another
    pair, another match length (a new mission object: only its init and finish) and smaller batches (padded
    into the shard already built) compile nothing new."""
    m = _mission(4)
    field = [Contestant(label="g3", base="gear", policy=GEAR, params={"gear": jnp.int32(3)}, spec="g3"),
             Contestant(label="g12", base="gear", policy=GEAR, params={"gear": jnp.int32(12)}, spec="g12"),
             Contestant(label="cruise", base="cruise", policy=CRUISE, params=(), spec="cruise")]
    a, b = np.array([0, 1, 0, 2, 1, 2]), np.array([1, 0, 2, 0, 2, 1])  # every pair, both sides
    keys = np.asarray(jax.random.split(jax.random.PRNGKey(0), 6))
    n0 = len(programs.COMPILE_LOG)
    first = play(m, field, a, b, keys, m.total_cycles)
    built = [r["program"] for r in programs.compile_log(n0)]
    assert built.count("physics") == 1, built
    assert sorted(built) == ["finish", "init", "physics", "policy:cruise", "policy:gear"], built
    n1 = len(programs.COMPILE_LOG)
    longer = _mission(8, m.collide)  # another match length (a new mission): only its init and finish are new
    play(longer, field, a, b, keys, longer.total_cycles)
    assert sorted(r["program"] for r in programs.compile_log(n1)) == ["finish", "init"]
    n2 = len(programs.COMPILE_LOG)
    again = play(m, field, a[:5], b[:5], keys[:5], m.total_cycles)  # fewer pairs, B=5: the same shards
    short = play(m, field, a[2:4], b[2:4], keys[2:4], 7)  # g3 v cruise only, 7 cycles, B=2: padded
    assert np.array_equal(again, first[:5])
    assert programs.compile_log(n2) == []
    alone = ro.rollout(m, (GEAR, CRUISE), ({"gear": jnp.int32(3)}, ()), jnp.asarray(keys[2:4]), 7)
    assert np.array_equal(short[0], np.asarray(alone.scores)[0])  # g3 in slot 0 against cruise


def _three(monkeypatch: pytest.MonkeyPatch, *args: object, **kw: object) -> tuple[object, object, object]:
    """The fused loop's, the host loop's and the one-program scan's results of one rollout."""
    monkeypatch.setattr(programs, "FUSED", True)
    fused = ro.rollout(*args, **kw)
    monkeypatch.setattr(programs, "FUSED", False)
    split, scan = _both(monkeypatch, *args, **kw)
    return fused, split, scan


def test_programs__fused_loop_equals_the_host_loop_and_the_scan(monkeypatch: pytest.MonkeyPatch) -> None:
    """The cycles as one fused loop program: batched params, a mixed slot, padding, several shards, the
    progress mean and the first decisions from the initial state give the host loop's and the scan's
    outputs, bit for bit."""
    m = _mission()
    keys = jax.random.split(jax.random.key(7), 3)
    gears = {"gear": jnp.array([4, 9, 14], jnp.int32)}
    n0 = len(programs.COMPILE_LOG)
    fused, split, scan = _three(monkeypatch, m, (GEAR, CRUISE), (gears, ()), keys, 70,
                                policy_params_batched=(True, False), progress=True)
    _assert_equal(fused, split)
    _assert_equal(fused, scan)
    assert np.asarray(fused.scores)[:, 0].max() > 0 and np.asarray(fused.done).all()
    names = [r["program"] for r in programs.compile_log(n0)]
    assert "loop:gear+cruise" in names and "physics" in names and "rollout" in names, names
    scan_rec = [r for r in programs.compile_log(n0) if r["program"] == "rollout"]
    assert [(r["mission"], r["shard"], r["devices"]) for r in scan_rec] == [("match1v1", 3, 1)]
    monkeypatch.setattr(programs, "LADDER", (1, 2))  # 5 matches: shards of 2 (and 1)
    keys = jax.random.split(jax.random.key(3), 5)
    mp = multi_policy((GEAR, CRUISE))
    pp = (np.array([1, 0, 1, 1, 0], np.int32), ({"gear": np.array([5, 6, 7, 8, 9], np.int32)}, ()))
    fused, split, scan = _three(monkeypatch, m, (mp, mp), (pp, pp), keys, 40,
                                policy_params_batched=(True, True), initial_decisions="observe")
    _assert_equal(fused, split)
    _assert_equal(fused, scan)


def test_programs__one_trip_loops_change_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    """The physics and policy programs with and without their one-trip while loop: the same outputs (and the
    scan's), and the two are separate programs."""
    m = _mission()
    keys = jax.random.split(jax.random.key(9), 3)
    gears = {"gear": jnp.array([5, 9, 13], jnp.int32)}
    args = (m, (GEAR, CRUISE), (gears, ()), keys, 60)
    kw = dict(policy_params_batched=(True, False), progress=True)
    looped, scan = _both(monkeypatch, *args, **kw)
    monkeypatch.setattr(programs, "ONE_TRIP", False)
    monkeypatch.setattr(programs, "ONE_TRIP_POLICY", False)
    monkeypatch.setattr(ro, "SPLIT_PROGRAMS", True)
    n0 = len(programs.COMPILE_LOG)
    plain = ro.rollout(*args, **kw)
    built = sorted(r["program"] for r in programs.compile_log(n0))
    assert built == ["physics", "policy:cruise", "policy:gear"], built
    _assert_equal(looped, plain)
    _assert_equal(plain, scan)
    assert np.asarray(plain.scores).sum() > 0


def test_programs__fused_loop_compiles_once_per_strategies_and_shard(monkeypatch: pytest.MonkeyPatch) -> None:
    """The match length is the loop's argument: another length runs the same loop program; another strategy
    pair compiles a loop of its own (and nothing of the host loop's)."""
    monkeypatch.setattr(programs, "FUSED", True)
    m = _mission(5)
    keys = jax.random.split(jax.random.key(1), 4)
    n0 = len(programs.COMPILE_LOG)
    ro.rollout(m, (GEAR, CRUISE), None, keys, 10)
    assert sorted(r["program"] for r in programs.compile_log(n0)) == ["finish", "init", "loop:gear+cruise"]
    n1 = len(programs.COMPILE_LOG)
    a = ro.rollout(m, (GEAR, CRUISE), None, keys, 33)
    assert programs.compile_log(n1) == []
    ro.rollout(m, (CRUISE, GEAR), None, keys, 10)
    assert [r["program"] for r in programs.compile_log(n1)] == ["loop:cruise+gear"]
    monkeypatch.setattr(programs, "FUSED", False)
    b = ro.rollout(m, (GEAR, CRUISE), None, keys, 33)
    _assert_equal(a, b)


def test_programs__shard_plan() -> None:
    """Per device the next power of two, at most MAX_SHARD_PER_DEVICE, then several shards."""
    cap = programs.MAX_SHARD_PER_DEVICE
    assert programs.shard_plan(1, 1) == (1, 1) and programs.shard_plan(3, 1) == (4, 1)
    assert programs.shard_plan(1000, 2) == (1024, 1) and programs.shard_plan(1024, 2) == (1024, 1)
    assert programs.shard_plan(2 * cap + 1, 2) == (2 * cap, 2)
    assert programs.shard_plan(4096, 2) == (4096, 1)
    # a shard size already compiled serves a batch it pads to at most twice the fresh size's padding
    assert programs.choose_shard(192, 1, [128]) == (128, 2)
    assert programs.choose_shard(1500, 2, [1024]) == (1024, 2)
    assert programs.choose_shard(300, 2, [1024]) == (1024, 1)
    assert programs.choose_shard(4, 1, [2048]) == (4, 1)  # too small for that shard: a new one
    assert programs.choose_shard(4, 1, [2048], cycles=50) == (2048, 1)  # unless the padding plays quickly
    assert programs.choose_shard(12, 2, [128, 4096], cycles=600) == (128, 1)
    assert programs.choose_shard(3000, 2, [64, 1024]) == (1024, 3)


def _as_result(out: tuple) -> ro.RolloutResult:
    s, w, gc, gs, fouls, done, final, _, measure, prog = out
    return ro.RolloutResult(scores=s, winner=w, goal_cycles=gc, goal_slots=gs, fouls=fouls, done=done,
                            final=final, trajectory=None, measure=measure, progress=prog)


def test_programs__every_shard_layout_gives_the_same_results(monkeypatch: pytest.MonkeyPatch) -> None:
    """The same 7 matches (a mixed slot, batched params, goals, the progress mean) on one shard, on equal
    shards, on shards of mixed sizes in any order and with padding: every output equals the scan's, bit for
    bit; a layout that cannot hold the batch is refused with the rule."""
    m = _mission()
    keys = jax.random.split(jax.random.key(21), 7)
    mp = multi_policy((GEAR, CRUISE))
    pp = (np.array([1, 0, 1, 1, 0, 0, 1], np.int32), ({"gear": np.arange(3, 10, dtype=np.int32)}, ()))
    monkeypatch.setattr(ro, "SPLIT_PROGRAMS", False)
    scan = ro.rollout(m, (mp, CRUISE), (pp, ()), keys, 50, policy_params_batched=(True, False), progress=True)
    assert np.asarray(scan.scores).sum() > 0
    for layout in ([8], [4, 4], [2, 2, 2, 1], [1, 4, 2], [16]):
        out = programs.run(m, (mp, CRUISE), (pp, ()), (True, False), keys, 50, progress=True, layout=layout)
        _assert_equal(_as_result(out), scan)
    with pytest.raises(ValueError, match=r"layout \[4, 2\].*hold the batch of 7"):
        programs.run(m, (mp, CRUISE), (pp, ()), (True, False), keys, 5, layout=[4, 2])


def test_plan_shards__the_ladder_covers_every_batch() -> None:
    """Any batch plays on ladder sizes only, largest first, with less than one shard of padding."""
    for devices in (1, 2):
        rungs = {r * devices for r in programs.LADDER}
        for b in [*range(1, 300), 1000, 2047, 4096, 5000, 20_000]:
            for cycles in (0, 600):
                lay = programs.plan_shards(b, devices, cycles=cycles)
                assert set(lay) <= rungs and sum(lay) >= b and sum(lay) - b < max(lay), (b, lay)
                assert lay == sorted(lay, reverse=True)


def test_plan_shards__a_new_batch_plays_on_built_rungs() -> None:
    """Once a rung is built (in this process or stored), a new batch size plays on it where the extra play
    costs less than a compile (PAD_BUDGET match-cycles); a much larger batch compiles the rung it needs."""
    rung = 32 * 2  # 2 devices, 32 matches each
    for b in range(1, 400):
        lay = programs.plan_shards(b, 2, [rung], cycles=600)  # 60 s matches
        assert set(lay) == {rung}, (b, lay)
    assert programs.plan_shards(112, 2, cycles=600) == [rung, rung]  # the 8-entrant round robin, fresh
    assert programs.plan_shards(4096, 2, [rung], cycles=6000) == [4096]  # 10-minute matches: compile
    every = [r * 2 for r in programs.LADDER]
    for b in range(1, 3000, 7):  # every rung built: nothing new, whatever the batch
        assert set(programs.plan_shards(b, 2, every, cycles=6000)) <= set(every)
    # cycles unknown: built rungs where their play costs at most twice the best layout's
    assert programs.plan_shards(100, 2, [rung]) == [rung, rung]
    assert programs.plan_shards(4096, 2, [8]) == [4096]


@pytest.mark.slow
def test_programs__real_physics_on_mixed_shards_equals_one_shard() -> None:
    """match3v3's real collision pass, striker against the demo, 6 matches on one shard of 8 and on shards
    of 4 and 2 (a second and a third physics program): the same results bit for bit."""
    import strategies

    m = urwpg_jax.make("match3v3", total_seconds=60)
    s, d = strategies.get("striker", mission=m), strategies.get("demo_3v3", mission=m)
    keys = jax.random.split(jax.random.key(8), 6)
    args = (m, (s, d), (s.default_params, d.default_params), (False, False), keys, 80)
    one = _as_result(programs.run(*args, layout=[8]))
    mixed = _as_result(programs.run(*args, layout=[4, 2]))
    _assert_equal(one, mixed)


@pytest.mark.slow
def test_programs__real_physics_and_strategies_equal_the_scan(monkeypatch: pytest.MonkeyPatch) -> None:
    """match3v3 with the real collision pass, noise, striker against the demo and a mixed slot: bit-identical
    to the one-program scan."""
    import strategies

    m = urwpg_jax.make("match3v3", total_seconds=60)
    s, d = strategies.get("striker", mission=m), strategies.get("demo_3v3", mission=m)
    keys = jax.random.split(jax.random.key(5), 5)
    new, old = _both(monkeypatch, m, (s, d), None, keys, 120, progress=True)
    _assert_equal(new, old)
    mp = multi_policy((s, d))
    sub = jax.tree.map(lambda x: np.broadcast_to(np.asarray(x), (5, *np.shape(x))),
                       (s.default_params, d.default_params))
    pp = (np.array([0, 1, 1, 0, 1], np.int32), sub)
    new, old = _both(monkeypatch, m, (mp, mp), (pp, pp), keys, 120, policy_params_batched=(True, True))
    _assert_equal(new, old)


def test_tournament_compile_line__per_program_and_total() -> None:
    """`urwpg tournament` logs what its matches compiled: seconds per program, the total, the shard sizes."""
    from urwpg_jax.commands.tournament import compile_line

    recs = [{"program": "physics", "seconds": 12.04, "shard": 256},
            {"program": "policy:striker", "seconds": 3.0, "shard": 256},
            {"program": "policy:striker", "seconds": 1.0, "shard": 512},
            {"program": "init", "seconds": 0.45, "shard": 256}]
    line = compile_line(recs)
    assert line == ("compile: physics 12.0 s, policy:striker 4.0 s, init 0.5 s; total 16.5 s over 4 programs "
                    "(shard size 256)")
    assert "nothing new" in compile_line([])
    stored = [{"program": "physics", "seconds": 2.5, "cpu_seconds": 2.0, "shard": 512, "source": "exported",
               "xla_cache": "hit"},
              {"program": "policy:striker", "seconds": 6.0, "cpu_seconds": 5.5, "shard": 512,
               "source": "traced+stored", "xla_cache": "miss"}]
    assert compile_line(stored).endswith("; from: physics@512 exported + xla cache, policy:striker@512 "
                                         "traced+stored; 7.5 CPU-s")


_TWO_DEVICES = r"""
from urwpg_jax._xla_setup import set_host_device_count
set_host_device_count(2)
import jax, jax.numpy as jnp, numpy as np
import urwpg_jax
from search.evaluate import multi_policy
from urwpg_jax import programs, rollout as ro
from urwpg_jax.policy import constant_policy
from urwpg_jax.state import Contacts
import test_programs as tp
assert len(jax.local_devices()) == 2
m = tp._mission()
keys = jax.random.split(jax.random.key(11), 5)
mp = multi_policy((tp.GEAR, tp.CRUISE))
pp = (np.array([0, 1, 1, 0, 1], np.int32), ({"gear": np.array([4, 6, 8, 10, 12], np.int32)}, ()))
args = (m, (mp, tp.CRUISE), (pp, ()), keys, 60)
kw = dict(policy_params_batched=(True, False), progress=True)
two = ro.rollout(*args, **kw)                 # 5 matches on 2 devices: a shard of 8 (4 per device)
one = ro.rollout(*args, devices=1, **kw)
programs.FUSED = True
fused = ro.rollout(*args, **kw)              # the same on 2 devices as one fused loop
programs.FUSED = False
ro.SPLIT_PROGRAMS = False
old = ro.rollout(*args, devices=1, **kw)
assert {r["devices"] for r in programs.COMPILE_LOG if r["program"] == "physics"} == {1, 2}
assert np.asarray(two.scores).sum() > 0
assert [r["devices"] for r in programs.COMPILE_LOG if r["program"].startswith("loop:")] == [2]
leaves = [jax.tree.leaves(x) for x in (two, one, old, fused)]
for a, b, c, d in zip(*leaves, strict=True):
    assert np.array_equal(np.asarray(a), np.asarray(b)) and np.array_equal(np.asarray(b), np.asarray(c))
    assert np.array_equal(np.asarray(a), np.asarray(d))
print("ok")
"""


def test_programs__two_devices_change_nothing(tmp_path) -> None:  # noqa: ANN001
    """With two host devices each shard is split across them (shard_map): every output equals one device's
    and the scan's."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(here.parent), str(here),
                                                       os.environ.get("PYTHONPATH", "")]))
    env["XLA_FLAGS"] = " ".join(f for f in env.get("XLA_FLAGS", "").split() if "device_count" not in f)
    out = subprocess.run([sys.executable, "-c", _TWO_DEVICES], env=env, capture_output=True, text=True,
                         timeout=600, cwd=tmp_path)
    assert out.returncode == 0 and out.stdout.strip().endswith("ok"), out.stderr[-3000:]


_CACHED = r"""
import sys
from urwpg_jax import compile_cache
compile_cache.enable(sys.argv[1], min_compile_seconds=0)
import jax, jax.numpy as jnp
from urwpg_jax import programs, rollout as ro
import test_programs as tp
r = ro.rollout(tp._mission(), (tp.GEAR, tp.CRUISE), None, jax.random.split(jax.random.key(4), 3), 25)
print(sorted(x["program"] for x in programs.COMPILE_LOG), int(jnp.sum(r.scores)))
"""


def test_programs__served_by_the_persistent_cache_in_the_next_process(tmp_path) -> None:  # noqa: ANN001
    """The programs' ahead-of-time compiles go through JAX's persistent compilation cache
    (urwpg_jax.compile_cache): a second process writes no new entry (every executable is read back) and
    plays the same matches."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    here = Path(__file__).resolve().parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(here.parent), str(here),
                                                       os.environ.get("PYTHONPATH", "")]))
    cache = tmp_path / "xla"
    outs, entries = [], []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", _CACHED, str(cache)], env=env, capture_output=True,
                             text=True, timeout=600, cwd=tmp_path)
        assert out.returncode == 0, out.stderr[-2000:]
        outs.append(out.stdout.strip().splitlines()[-1])
        entries.append(sorted(p.name for p in cache.rglob("*") if p.is_file()))
    assert "physics" in outs[0] and "policy:gear" in outs[0], outs
    assert outs[0] == outs[1]
    assert len(entries[0]) >= 4 and entries[1] == entries[0], entries
