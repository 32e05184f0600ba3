"""``urwpg export``: strategy specs as one self-contained C# Strategy.cs that decides as its JAX policy.

The C# checks (skipped without Mono) export a strategy, compile it through the C# strategy bridge and play it
against its JAX policy with ``urwpg compat`` over whole 30-second matches (300 cycles, the half-court
exchange at cycle 150 included; 110 seconds in 急速救援), noise on and off: decisions and every state field
must agree every cycle.
Each match pairs two exports (slot 0 and slot 1 are both checked), so every exportable water-polo strategy
plays with and without noise on both halves; the other missions' parametric baselines play both settings
(pocket_pusher one in each ball race), 生存挑战's survival_hunter plays itself, and the learned
families play three other missions (two of them one-team, one with public info and noise, one with obstacles).
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.csharp import unavailable_reason
from urwpg_jax.csharp.export import ASSEMBLIES, export_strategy, float_literal, write_strategy
from urwpg_jax.reference.match import resolve_mission

REPO = Path(__file__).resolve().parents[1]
TUNED = REPO / "strategies" / "tuned" / "striker_v6.json"
REASON = unavailable_reason()
needs_mono = pytest.mark.skipif(REASON is not None, reason=f"C# strategies need Mono: {REASON}")
SECONDS = 30  # whole matches of 300 cycles
# 急速救援's rescuers reach their balls (behind three walls) after ~40 s: 55-second halves check the pushes
SECONDS_OF = {"rescue": 110}


@pytest.fixture(scope="module")
def policy_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Learned policy files with lively random weights (wide outputs: every mode, anchor and code occurs),
    relu and tanh, for 1v1 and 3v3 and three other missions."""
    from strategies import learned as L
    from urwpg_jax import nn

    out = tmp_path_factory.mktemp("policies")
    files = {}
    # water polo both families on 1v1 and 3v3; the other missions: 水中搬运 (one team, six balls, holes and
    # public info), 抢球博弈 (nine balls, two teams, public info), 障碍越野 (one team, obstacles)
    runs = [(fam, act, m) for fam, act in (("mlp", "relu"), ("mlp-pose", "tanh"))
            for m in ("match1v1", "match3v3")]
    runs += [("mlp", "tanh", "ball_moving"), ("mlp", "relu", "rainbow_ball_race"),
             ("mlp-pose", "tanh", "rainbow_ball_race"), ("mlp-pose", "relu", "obstacle_race")]
    for fam, act, m in runs:
        spec = L.learned(L.Architecture(family=fam, hidden=(16, 16), activation=act), resolve_mission(m))
        path = out / f"{fam}_{m}.npz"
        L.save_policy(str(path), spec, nn.init_mlp(spec.layout, 7, output_scale=3.0), {"note": "test"})
        files[f"{fam}:{m}"] = str(path)
    return files


# ------------------------------------------------------------------------------------------ without Mono
def test_float_literals_read_back_as_the_same_float32() -> None:
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.standard_normal(2000) * 10.0 ** rng.integers(-8, 8, 2000),
                             [0.0, -0.0, 1.0, 0.1, 1 / 3, 1e-45, 3.4e38, 2 / 3000]]).astype(np.float32)
    for v in values:
        lit = float_literal(v)
        assert lit.endswith("f")
        s = lit[:-1]
        assert np.float32(s) == v and np.float32(float(s)) == v, (v, lit)  # straight, and through double
        assert np.signbit(np.float32(s)) == np.signbit(v)
    assert float_literal(np.inf) == "float.PositiveInfinity"
    with pytest.raises(ValueError, match="NaN"):
        float_literal(np.nan)


def test_export_is_deterministic_and_says_what_it_was_exported_from() -> None:
    spec = f"striker@{TUNED}"
    a, b = export_strategy(spec, "match3v3"), export_strategy(spec, "match3v3")
    assert a == b
    head = a[: a.index("using System;")]
    assert f"spec:     {spec}" in head and "mission:  match3v3 (3 fish per team)" in head
    assert f"urwpg-jax {urwpg_jax.__version__}" in head
    import hashlib

    assert hashlib.sha256(TUNED.read_bytes()).hexdigest() in head
    assert "namespace URWPGSim2D.Strategy" in a and "class Strategy : MarshalByRefObject, IStrategy" in a
    # the gains are the tuned file's, as float32 constants
    gains = json.loads(TUNED.read_text())["gains"]
    consts = dict(re.findall(r"const float (\w+) = ([^;]+)f;", a))
    for k, v in gains.items():
        assert np.float32(consts[k]) == np.float32(v), k
    # only the original's assemblies: no Core, no reflection tricks
    used = set(re.findall(r"^using (?:\w+ = )?([\w.]+);", a, re.M))
    assert used <= {"System", "System.Collections.Generic", "URWPGSim2D.Common", "URWPGSim2D.StrategyLoader",
                    "URWPGSim2D.StrategyHelper", "Microsoft.Xna.Framework"}, used
    code = re.sub(r"//.*", "", a)
    assert "URWPGSim2D.Core" not in code and "DataBasedOnExperiment" not in code


def test_export_defaults_differ_from_a_tuned_file_and_5v5_has_its_zones() -> None:
    default = export_strategy("striker", "match3v3")
    assert "const float reach_mm = 90f;" in default
    five = export_strategy("striker", "match5v5")
    assert "const int FishPerTeam = 5;" in five and "static readonly int[] Roles = { 0, 2, 1, 1, 1 };" in five
    assert "ZoneHi = { float.PositiveInfinity, 350f, 350f, float.PositiveInfinity" in five


@pytest.mark.parametrize(("spec", "mission", "match"), [
    ("no_such_strategy", "match3v3", "cannot export strategy spec 'no_such_strategy' for mission match3v3"),
    ("demo_3v3", "match1v1", "does not play match1v1"),
    ("striker", "ball_race", "does not play ball_race"),
    ("pocketer", "ball_moving", "does not play ball_moving"),
    ("pocket_pusher", "rescue", "does not play rescue"),
    ("", "match3v3", "empty"),
    ("strategies/csharp/demo_3v3.cs", "match3v3", "already a C# strategy"),
])
def test_export_refuses_what_it_cannot_export(spec: str, mission: str, match: str) -> None:
    with pytest.raises(ValueError, match=re.escape(match)):
        export_strategy(spec, mission)


@pytest.mark.parametrize("name", ["pocketer", "dribbler", "hole_pusher", "channel_pusher",
                                  "synchro_formation", "obstacle_racer", "relay_runner", "pocket_pusher",
                                  "rescuer"])
def test_baseline_exports_take_a_tuned_gains_file(tmp_path: Path, name: str) -> None:
    """Every gain of a tuned file (moved inside its CMA-ES box) is a float32 constant of the file."""
    import dataclasses

    import strategies

    mod = getattr(__import__("strategies", fromlist=[name]), name)
    lo, hi = mod.bounds()
    gains = {f.name: float(np.float32(0.3) * np.asarray(getattr(lo, f.name)) + np.float32(0.7)
                           * np.asarray(getattr(hi, f.name))) for f in dataclasses.fields(lo)}
    path = tmp_path / "mean.json"
    path.write_text(json.dumps({"format": "urwpg-tuned-gains/1", "strategy": name, "gains": gains}))
    text = export_strategy(f"{name}@{path}", strategies.entry(name).missions[0])
    consts = dict(re.findall(r"const float (\w+) = ([^;]+)f;", text))
    for k, v in gains.items():
        assert np.float32(consts[k]) == np.float32(v), k


def test_export_refuses_a_strategy_without_an_exporter(monkeypatch: pytest.MonkeyPatch) -> None:
    from strategies import export as E

    monkeypatch.delitem(E._EXPORTERS, "pocketer")
    with pytest.raises(ValueError, match="strategy 'pocketer' has no C# export yet"):
        export_strategy("pocketer", "snooker")


def test_learned_export_refuses_features_it_cannot_compute() -> None:
    """Missions whose learned features the C# file could not compute are refused, naming why."""
    import jax.numpy as jnp

    from strategies.export.learned import check_mission, info_keys

    base = type(resolve_mission("ball_moving"))

    class OwnFeatures(base):  # type: ignore[misc, valid-type]
        def policy_features(self, obs):  # type: ignore[no-untyped-def]
            return super().policy_features(obs)

    class MovingTargets(base):  # type: ignore[misc, valid-type]
        def policy_targets(self, obs):  # type: ignore[no-untyped-def]
            return obs.ball_pos

    class SummedInfo(base):  # type: ignore[misc, valid-type]
        def info_from_variables(self, variables):  # type: ignore[no-untyped-def]
            return jnp.asarray([int(variables["Ball0InHole"]) + int(variables["Ball1InHole"])], jnp.int32)

    m = resolve_mission("ball_moving")
    for cls, match in ((OwnFeatures, "policy features are its own"),
                       (MovingTargets, "targets depend on the observation"),
                       (SummedInfo, "cannot read ball_moving's public info")):
        odd = cls.__new__(cls)
        odd.__dict__.update(m.__dict__)
        with pytest.raises(ValueError, match=re.escape(match)):
            check_mission(odd)
    # the real mission: its six hole flags, in leaf order
    assert info_keys(m) == [(f"Ball{k}InHole", "int") for k in range(6)]
    assert info_keys(resolve_mission("channel_push"))[-1] == ("ExecutingTaskNo", "int")
    assert info_keys(resolve_mission("channel_push"))[0] == ("IsCollidedBallAndFish0AtStage1", "bool")


def test_export_refuses_mismatched_files(tmp_path: Path, policy_files: dict[str, str]) -> None:
    with pytest.raises(ValueError, match="trained for mission 'match1v1', not 'match3v3'"):
        export_strategy(policy_files["mlp:match1v1"], "match3v3")
    with pytest.raises(ValueError, match="holds a 'mlp' policy, not 'mlp-pose'"):
        export_strategy(f"mlp-pose@{policy_files['mlp:match3v3']}", "match3v3")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "urwpg-tuned-gains/1", "strategy": "striker", "gains": {"nope": 1.0}}))
    with pytest.raises(ValueError, match="nope"):
        export_strategy(str(bad), "match3v3")
    with pytest.raises(FileNotFoundError):
        export_strategy("striker@missing/mean.json", "match3v3")


def test_cli_export_writes_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from urwpg_jax.cli import main

    out = tmp_path / "team" / "Strategy.cs"
    assert main(["export", "striker", "--mission", "match1v1", "-o", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == export_strategy("striker", "match1v1")
    assert "urwpg compat" in capsys.readouterr().err
    assert main(["export", "nonsense", "--mission", "match1v1"]) == 2
    assert "cannot export strategy spec 'nonsense'" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------- with Mono
@needs_mono
def test_exports_compile_as_csharp3_against_the_original_assemblies_only(tmp_path: Path,
                                                                        policy_files: dict[str, str]) -> None:
    """mcs -langversion:3, referencing the facade's Common, StrategyLoader, StrategyHelper and Xna only."""
    from urwpg_jax.csharp.toolchain import facade_dir

    fdir = facade_dir()
    refs = [f"-r:{fdir / (a + '.dll')}" for a in ASSEMBLIES]
    specs = [("striker", "match5v5"), (f"striker@{TUNED}", "match3v3"), ("demo_1v1", "match1v1"),
             (policy_files["mlp:match3v3"], "match3v3"), (policy_files["mlp-pose:match1v1"], "match1v1"),
             ("survival_hunter", "survival"), ("obstacle_racer", "obstacle_race"), ("relay_runner", "relay"),
             ("pocketer", "snooker"), ("dribbler", "obstacle_dribble"), ("hole_pusher", "ball_moving"),
             ("channel_pusher", "channel_push"), ("synchro_formation", "synchronised_swimming"),
             ("pocket_pusher", "rainbow_ball_race"), ("pocket_pusher", "ball_race"), ("rescuer", "rescue")]
    specs += [(policy_files[k], k.split(":")[1]) for k in ("mlp:ball_moving", "mlp-pose:rainbow_ball_race",
                                                           "mlp-pose:obstacle_race")]
    import strategies
    from strategies.export import TEMPLATE_DEMOS

    specs += [(name, strategies.entry(name).missions[0]) for name in TEMPLATE_DEMOS]
    for k, (spec, mission) in enumerate(specs):
        src = write_strategy(spec, mission, tmp_path / f"s{k}.cs")
        out = subprocess.run([shutil.which("mcs") or "mcs", "-langversion:3", "-target:library",
                              f"-out:{tmp_path / f's{k}.dll'}", *refs, src], capture_output=True, text=True)
        assert out.returncode == 0, (spec, out.stdout, out.stderr)


# (mission, slot-0 spec, slot-1 spec, noise): every export plays both noise settings; slot 1 is checked too.
PAIRS = [
    ("match3v3", "striker", "demo_3v3", True),
    ("match3v3", "demo_3v3", "tuned", False),
    ("match3v3", "tuned", "striker", True),
    ("match1v1", "striker", "demo_1v1", False),
    ("match1v1", "demo_1v1", "striker", True),
    ("match5v5", "striker", "demo_5v5", True),
    ("match5v5", "demo_5v5", "striker", False),
    ("match3v3", "mlp-pose:match3v3", "mlp:match3v3", True),
    ("match1v1", "mlp:match1v1", "mlp-pose:match1v1", False),
    # the other missions' baselines, noise off and on
    ("obstacle_race", "obstacle_racer", None, False),
    ("obstacle_race", "obstacle_racer", None, True),
    ("relay", "relay_runner", None, True),
    ("relay", "relay_runner", None, False),
    ("snooker", "pocketer", None, True),
    ("snooker", "pocketer", None, False),
    ("obstacle_dribble", "dribbler", None, False),
    ("obstacle_dribble", "dribbler", None, True),
    ("ball_moving", "hole_pusher", None, True),
    ("ball_moving", "hole_pusher", None, False),
    ("channel_push", "channel_pusher", None, False),
    ("channel_push", "channel_pusher", None, True),
    ("synchronised_swimming", "synchro_formation", None, True),
    ("synchronised_swimming", "synchro_formation", None, False),
    # the ball races' and 急速救援's two-team baselines: against themselves (both slots) or the bare sample
    ("rainbow_ball_race", "pocket_pusher", "pocket_pusher", True),
    ("ball_race", "pocket_pusher", "demo_ball_race", False),
    ("rescue", "rescuer", "rescuer", True),
    ("rescue", "rescuer", "rescuer", False),
    # the learned families outside water polo: one team with public info and noise, two teams with nine balls
    # and public info, one team among obstacles
    ("ball_moving", "mlp:ball_moving", None, True),
    ("rainbow_ball_race", "mlp-pose:rainbow_ball_race", "mlp:rainbow_ball_race", False),
    ("obstacle_race", "mlp-pose:obstacle_race", None, True),
    # 生存挑战: both slots the exported hunter (each attacks one half), bit for bit with noise
    ("survival", "survival_hunter", "survival_hunter", True),
    ("survival", "survival_hunter", "survival_hunter", False),
    # the bare-template samples (one C# file for all of them): 抢球博弈's, against itself
    ("rainbow_ball_race", "demo_rainbow_ball_race", "demo_rainbow_ball_race", False),
    ("ball_moving", "demo_ball_moving", None, True),
]


# The default run checks the first water-polo pair and the learned pair; the rest are the slow tier
# (`pytest -m slow`): each costs a whole-match compile of its own.
DEFAULT_PAIRS = (0, PAIRS.index(("match3v3", "mlp-pose:match3v3", "mlp:match3v3", True)))


@needs_mono
@pytest.mark.parametrize(("mission", "a", "b", "noise"), [
    pytest.param(*pair, id=f"{pair[0]}-{pair[1]}-{pair[2] or 'alone'}-{'noise' if pair[3] else 'exact'}",
                 marks=() if k in DEFAULT_PAIRS else pytest.mark.slow) for k, pair in enumerate(PAIRS)])
def test_exported_strategy_decides_as_its_jax_policy(tmp_path: Path, policy_files: dict[str, str], mission: str,
                                                     a: str, b: str | None, noise: bool) -> None:
    from urwpg_jax.commands.compat import check

    def spec(s: str) -> str:
        return f"striker@{TUNED}" if s == "tuned" else policy_files.get(s, s)

    seconds = SECONDS_OF.get(mission, SECONDS)
    sim = resolve_mission(mission, noise, "urwpg", total_seconds=seconds)
    ca = write_strategy(spec(a), sim, tmp_path / "a" / "Strategy.cs")
    cb = None if b is None else write_strategy(spec(b), sim, tmp_path / "b" / "Strategy.cs")
    report = check(ca, spec(a), mission=sim, opponent=cb, opponent_policy=None if b is None else spec(b),
                   seeds=(3,), cycles=seconds * 10, noise=noise)
    assert report.identical, str(report)
    assert report.cycles == (seconds * 10,)


_ROUTE_PROBE = """\
        MethodInfo route = t.GetMethod("BallRoute", hidden), walls = t.GetMethod("RoundWalls", hidden);
        foreach (string line in File.ReadAllLines(args[1]))
        {
            string[] p = line.Split(' ');
            object[] ra = { F(p[0]), F(p[1]), F(p[2]), F(p[3]), 0f, 0f };
            bool end = (bool)route.Invoke(null, ra);
            object[] wa = { F(p[4]), F(p[5]), ra[4], ra[5] };
            walls.Invoke(null, wa);
            Console.WriteLine(B(ra[4]) + " " + B(ra[5]) + " " + (end ? 1 : 0) + " " + B(wa[2]) + " "
                              + B(wa[3]));
        }
"""


@needs_mono
def test_pocket_pusher_route_and_wall_detour_are_bit_for_bit_in_csharp(tmp_path: Path) -> None:
    """pocket_pusher's ball_route (out, lane, descent, in) and round_walls, which the 30-second matches barely
    reach (their balls stay near the start), on 4000 scattered balls and fish: the exported C# BallRoute and
    RoundWalls (called by reflection) give the JAX policy's float32 bits and branch flags."""
    import _export_probe as export_probe
    import jax
    import jax.numpy as jnp
    from _export_probe import bits

    from strategies import pocket_pusher, pushing

    P = pocket_pusher  # noqa: N806
    g = P.default_gains()
    rng = np.random.default_rng(1)
    n = 4000
    radii = np.asarray(resolve_mission("rainbow_ball_race").ball_radii, np.float32)
    s = rng.choice([-1, 1], n).astype(np.float32)
    # most balls where the route bends (beyond the wall, around the block tops), the rest anywhere
    u = np.where(rng.random(n) < 0.6, rng.uniform(850, 1460, n), rng.uniform(-1500, 1500, n))
    w = np.where(rng.random(n) < 0.6, rng.uniform(250, 900, n), rng.uniform(0, 1000, n))
    w = w * rng.choice([-1, 1], n)
    ball = np.stack([s * u, w], -1).astype(np.float32)
    r = radii[rng.integers(0, len(radii), n)]
    fish = np.stack([rng.uniform(-1450, 1450, n), rng.uniform(-950, 950, n)], -1).astype(np.float32)
    route = jax.jit(jax.vmap(lambda b, rr, ss: P.ball_route(g, b[None], rr[None], ss)))
    dest, end = route(jnp.asarray(ball), jnp.asarray(r), jnp.asarray(s))
    dest, end = np.asarray(dest)[:, 0], np.asarray(end)[:, 0]
    walled = np.asarray(pushing.round_walls(jnp.asarray(fish), jnp.asarray(dest), (-P.WALL_X, P.WALL_X),
                                            P.WALL_HALF_Z, g.pass_z_mm))
    assert 0.2 < end.mean() < 0.8 and 0.2 < (walled != dest).any(-1).mean() < 0.8  # every branch occurs

    cols = (ball[:, 0], ball[:, 1], r, s, fish[:, 0], fish[:, 1])
    cs = export_probe.run(tmp_path, "pocket_pusher", "rainbow_ball_race", _ROUTE_PROBE,
                          np.stack([bits(c) for c in cols], -1))
    py = np.stack([bits(dest[:, 0]), bits(dest[:, 1]), end.astype(np.int32), bits(walled[:, 0]),
                   bits(walled[:, 1])], -1)
    bad = np.nonzero((cs != py).any(-1))[0]
    assert cs.shape == py.shape and bad.size == 0, (bad.size, ball[bad[:3]], fish[bad[:3]], cs[bad[:3]],
                                                    py[bad[:3]])
