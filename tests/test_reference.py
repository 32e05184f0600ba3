"""The reference adapter: object model, strategy loading, Helpers facade, the ported templates and Match.

The Match tests use the 3v3 mission with the collision pass switched off (``engine.no_collisions``): what is
tested here is the adapter (decision timing, teamId and half-court mapping, the views, faults), and the pass
only changes positions. Compiling the full collision pass takes minutes on this machine; the full-physics
golden comparison is ``test_match__template_demo_reproduces_golden_positions``, in the slow tier (``-m slow``).
"""

from __future__ import annotations

import math
import textwrap
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from tests._golden import load
from urwpg_jax.reference import (
    Decision,
    HalfCourt,
    Helpers,
    IStrategy,
    MathHelper,
    Mission,
    MissionCommonPara,
    RoboFish,
    StrategyLoadError,
    Team,
    TeamCommonPara,
    Vector3,
    load_file,
    load_strategy,
)

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "strategies" / "templates"
F32 = np.float32


# ----------------------------------------------------------------------------------------------- object model
def test_vector3__components_stay_float32() -> None:
    """Vector3 keeps X, Y, Z as float32 (XNA floats), also after arithmetic and assignment."""
    v = Vector3(0.1, 0, 0.2)
    w = v + Vector3(1, 0, 1) * 2
    assert isinstance(w.X, np.float32) and F32(F32(0.1) + F32(2)) == w.X
    v.X = 1.0 / 3.0
    assert isinstance(v.X, np.float32) and F32(1.0 / 3.0) == v.X
    assert (Vector3(3, 0, 4) - Vector3()).Length() == F32(5)


def test_vector3__normalize_instance_and_static() -> None:
    """``v.Normalize()`` works in place and ``Vector3.Normalize(v)`` returns a copy, as in XNA."""
    v = Vector3(3, 0, 4)
    u = Vector3.Normalize(v)
    assert v == Vector3(3, 0, 4) and abs(float(u.Length()) - 1) < 1e-6
    v.Normalize()
    assert v == u
    assert Vector3.Distance(Vector3(1, 0, 1), Vector3(4, 0, 5)) == F32(5)


def test_mathhelper__wrap_angle_is_xna() -> None:
    """WrapAngle maps into (-pi, pi]: -pi -> +pi (spec 2.4), 3pi/2 -> -pi/2."""
    pi = F32(math.pi)
    assert MathHelper.WrapAngle(-pi) == pi
    assert MathHelper.WrapAngle(pi) == pi
    assert abs(float(MathHelper.WrapAngle(1.5 * math.pi)) + math.pi / 2) < 1e-6
    assert MathHelper.ToRadians(180) == F32(math.pi)


def test_decision__defaults_are_the_originals() -> None:
    """A new Decision is the C# struct default V0/T0; a cloned RoboFish's Tactic is V0/T7 (spec 8)."""
    assert Decision() == Decision(0, 0)
    f = RoboFish()
    assert (f.Tactic.VCode, f.Tactic.TCode) == (0, 7)
    assert (f.BodyLength, f.BodyWidth, f.CollisionModelRadiusMm, f.CollisionModelBodyRadiusMm,
            f.CollisionModelTailRadiusMm, f.FishBodyRadiusMm) == (160, 45, 184, 80, 104, 83)


def test_mission_common_para__guide_names_alias_code_names() -> None:
    """The developer guide's MsPerPeriod/RemainingPeriods read MsPerCycle/RemainingCycles."""
    p = MissionCommonPara(MsPerCycle=100, RemainingCycles=42)
    assert (p.MsPerPeriod, p.RemainingPeriods) == (100, 42)


# ---------------------------------------------------------------------------------------------------- loader
def test_load_file__templates_are_istrategies() -> None:
    """The ported C# templates load from their files and implement IStrategy with the original team names."""
    names = {f: load_file(TEMPLATES / f).GetTeamName() for f in ("strategy1v1.py", "strategy3v3.py",
                                                                 "strategy5v5.py")}
    assert names == {"strategy1v1.py": "水球1VS1 Test Team", "strategy3v3.py": "水球3VS3 Test Team",
                     "strategy5v5.py": "水球5VS5 Test Team 1"}
    assert isinstance(load_file(TEMPLATES / "strategy3v3.py"), IStrategy)


def test_load_file__each_load_has_its_own_globals(tmp_path: Path) -> None:
    """Two loads of one file do not share module globals (two AppDomains in the original)."""
    p = tmp_path / "counter.py"
    p.write_text(textwrap.dedent("""
        CALLS = []
        class Strategy:
            def GetTeamName(self):
                CALLS.append(1)
                return str(len(CALLS))
            def GetDecision(self, mission, teamId):
                return None
    """))
    a, b = load_file(p), load_file(p)
    assert (a.GetTeamName(), a.GetTeamName(), b.GetTeamName()) == ("1", "2", "1")


def test_load_file__errors_say_what_to_do(tmp_path: Path) -> None:
    """Missing file, missing class Strategy and an import error each give a clear error."""
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_file(tmp_path / "nope.py")
    (tmp_path / "other.py").write_text("class Player:\n    pass\n")
    with pytest.raises(StrategyLoadError, match=r"no class Strategy \(found: \['Player'\]\)"):
        load_file(tmp_path / "other.py")
    (tmp_path / "broken.py").write_text("import does_not_exist_anywhere\n")
    with pytest.raises(StrategyLoadError, match="failed to import: ModuleNotFoundError"):
        load_file(tmp_path / "broken.py")
    (tmp_path / "half.py").write_text("class Strategy:\n    def GetTeamName(self):\n        return 'x'\n")
    with pytest.raises(StrategyLoadError, match=r"GetDecision\(mission, teamId\)"):
        load_file(tmp_path / "half.py")


def test_load_strategy__builtin_names() -> None:
    """A built-in name gives a new IStrategy twin; an unknown name lists the names that work."""
    a, b = load_strategy("demo_3v3"), load_strategy("demo_3v3")
    assert a is not b and a.GetTeamName() == "水球3VS3 Test Team"
    with pytest.raises(StrategyLoadError, match="demo_3v3"):
        load_strategy("no_such_strategy")


# --------------------------------------------------------------------------------------------------- helpers
def _golden_fish(rec: dict[str, Any]) -> RoboFish:
    f = RoboFish()
    f.PositionMm = Vector3(*rec["PositionMm"])
    f.BodyDirectionRad = F32(rec["BodyDirectionRad"])
    f.VelocityMmPs = F32(rec["VelocityMmPs"])
    f.VelocityDirectionRad = F32(rec["VelocityDirectionRad"])
    f.AngularVelocityRadPs = F32(rec["AngularVelocityRadPs"])
    f.PolygonVertices[0] = Vector3(*rec["head"])
    return f


def test_helpers__match_the_originals_calls() -> None:
    """Helpers.PoseToPose / Dribble / GetAngleDegree reproduce every call recorded from StrategyHelper.dll."""
    calls = load("strategy_helpers")["calls"]
    bad = []
    for k, c in enumerate(calls):
        i = c["inputs"]
        if c["fn"] == "PoseToPose":
            d = Decision(*i["decision"])
            out, times = Helpers.PoseToPose(d, _golden_fish(i["fish"]), Vector3(*i["destPtMm"]),
                                            i["destDirRad"], i["angThreshold"], i["disThreshold"],
                                            i["msPerCycle"], i["times"])
            got = [out.VCode, out.TCode, times]
            want = [*c["ref_after"]["decision"], c["ref_after"]["times"]]
            assert out is d  # the ref Decision is updated in place
        elif c["fn"] == "Dribble":
            d = Decision(*i["decision"])
            out = Helpers.Dribble(d, _golden_fish(i["fish"]), Vector3(*i["destPtMm"]), i["destDirRad"],
                                  i["angleTheta1"], i["angleTheta2"], i["disThreshold"], i["VCode1"],
                                  i["VCode2"], i["cycles"], i["msPerCycle"], i["flag"])
            got, want = [d.VCode, d.TCode], c["ref_after"]["decision"]
        else:
            got = [float(Helpers.GetAngleDegree(Vector3(*i["v"])))]
            want = [float(F32(c["result"]))]
        if got != want:
            bad.append((k, c["fn"], got, want))
    assert len(calls) == 107 and not bad


def test_helpers__strategy_helper_namespace_ports_as_is() -> None:
    """``StrategyHelper.Helpers.PoseToPose`` (the guide's call) is the same function, times returned."""
    from urwpg_jax.reference import StrategyHelper

    c = next(c for c in load("strategy_helpers")["calls"] if c["fn"] == "PoseToPose" and c["inputs"]["times"])
    i = c["inputs"]
    decisions = [Decision(*i["decision"])]
    _, times = StrategyHelper.Helpers.PoseToPose(decisions[0], _golden_fish(i["fish"]),
                                                 Vector3(*i["destPtMm"]), i["destDirRad"], i["angThreshold"],
                                                 i["disThreshold"], i["msPerCycle"], i["times"])
    want = [*c["ref_after"]["decision"], c["ref_after"]["times"]]
    assert [decisions[0].VCode, decisions[0].TCode, times] == want


# ------------------------------------------------------------------------------------------------- templates
def _mission(half: HalfCourt, f: int = 3) -> Mission:
    m = Mission(CommonPara=MissionCommonPara(FishCntPerTeam=f))
    m.TeamsRef = [Team(Para=TeamCommonPara(FishCount=f, MyHalfCourt=h), Fishes=[RoboFish() for _ in range(f)])
                  for h in (half, HalfCourt(1 - half))]
    from urwpg_jax.reference import Ball

    m.EnvRef.Balls = [Ball()]
    return m


def test_templates__decisions_are_the_csharp_templates() -> None:
    """3v3: fish 0 V12/T8 left, V3/T6 right, others V0/T7; 1v1: V1/T8; 5v5: V0/T0 (the struct default)."""
    t3 = load_file(TEMPLATES / "strategy3v3.py")
    left = [(d.VCode, d.TCode) for d in t3.GetDecision(_mission(HalfCourt.LEFT), 0)]
    right = [(d.VCode, d.TCode) for d in t3.GetDecision(_mission(HalfCourt.LEFT), 1)]
    assert left == [(12, 8), (0, 7), (0, 7)] and right == [(3, 6), (0, 7), (0, 7)]
    t1 = load_file(TEMPLATES / "strategy1v1.py")
    assert [(d.VCode, d.TCode) for d in t1.GetDecision(_mission(HalfCourt.LEFT, 1), 0)] == [(1, 8)]
    t5 = load_file(TEMPLATES / "strategy5v5.py")
    assert [(d.VCode, d.TCode) for d in t5.GetDecision(_mission(HalfCourt.LEFT, 5), 0)] == [(0, 0)] * 5


def test_templates__get_angle_degree_matches_the_original() -> None:
    """The 3v3 template's own GetAngleDegree gives the recorded StrategyHelper results."""
    from strategies.templates import path

    cls = type(load_file(path("template3v3")))
    for c in (c for c in load("strategy_helpers")["calls"] if c["fn"] == "GetAngleDegree"):
        assert cls.GetAngleDegree(Vector3(*c["inputs"]["v"])) == F32(c["result"])


# ----------------------------------------------------------------------------------------------------- Match
@pytest.fixture(scope="module")
def sim() -> Any:
    """3v3, 60 s, noise on, collision pass off (compiled once for the module)."""
    from urwpg_jax.engine import no_collisions
    from urwpg_jax.missions import make

    return make("match3v3", collide=no_collisions, total_seconds=60)


@pytest.fixture(scope="module")
def template_match(sim: Any) -> Any:
    """Template 3v3 against itself for the 600 cycles of the golden demo match."""
    from urwpg_jax.reference import Match

    m = Match(sim, [TEMPLATES / "strategy3v3.py", TEMPLATES / "strategy3v3.py"], seed=0)
    result, traj = m.run(600)
    return m, result, traj


def test_match__template_decisions_follow_the_golden_demo(template_match: Any) -> None:
    """Issued and applied decisions, clock, exchange and period follow the recorded demo match per cycle."""
    _, _, traj = template_match
    trace = load("match3v3_demo_600")["trace"]
    assert traj.issued.shape == (600, 2, 3, 2)
    st = traj.states
    for c in range(1, 601):
        row = trace[c]
        assert int(st.remaining_cycles[c]) == row["remaining"] and bool(st.exchanged[c]) == row["exchanged"]
        assert str(int(st.period[c])) == row["period"]
        for team in row["teams"]:
            s = {"Team1": 0, "Team2": 1}[team["name"]]
            for j, fish in enumerate(team["fish"]):
                assert traj.issued[c - 1, s, j].tolist() == fish["dec"], (c, s, j)
                assert [int(st.fish.target_vcode[c, s * 3 + j]), int(st.fish.target_tcode[c, s * 3 + j])] == \
                    [fish["tV"], fish["tT"]], (c, s, j)


def test_match__decisions_take_effect_next_cycle(template_match: Any) -> None:
    """Cycle 1 runs with V0/T7; the decisions in force in cycle c+1 are those issued after cycle c."""
    _, _, traj = template_match
    assert (traj.decisions[0] == np.array([0, 7])).all()
    assert (traj.decisions[1:] == traj.issued[:-1]).all()


def test_match__run_result(template_match: Any) -> None:
    """After 600 cycles of a tied 60 s match, clutch time has started and no one has won yet."""
    m, result, _ = template_match
    assert result.cycles == 600 and result.period == 3 and not result.done and result.winner is None
    assert result.scores == (0, 0) and result.goals == [] and result.errors == []
    assert "0 : 0" in result.summary()


class _Recorder:
    """Records what each call sees; swims V(cycle % 16) so decisions are traceable."""

    def __init__(self) -> None:
        self.seen: list[tuple[int, int, bool, str, str]] = []

    def GetTeamName(self) -> str:  # noqa: N802
        return "recorder"

    def GetDecision(self, mission: Mission, teamId: int) -> list[Decision]:  # noqa: N802, N803
        me = mission.TeamsRef[teamId]
        self.seen.append((mission.CommonPara.RemainingCycles, teamId, mission.CommonPara.IsExchangedHalfCourt,
                          me.Para.MyHalfCourt.name, mission.TeamsRef[0].Para.MyHalfCourt.name))
        return [Decision(mission.CommonPara.RemainingCycles % 16, 7)] * mission.CommonPara.FishCntPerTeam


def test_match__team_id_and_halves_after_the_exchange(sim: Any) -> None:
    """teamId is the TeamsRef index: slot 0 is called with 0 (LEFT), and with 1 (RIGHT) after the exchange."""
    from urwpg_jax.reference import Match

    a, b = _Recorder(), _Recorder()
    m = Match(sim, [a, b], seed=1)
    m.run(302)
    assert a.seen[0] == (599, 0, False, "LEFT", "LEFT") and b.seen[0] == (599, 1, False, "RIGHT", "LEFT")
    assert a.seen[300] == (299, 1, True, "RIGHT", "LEFT") and b.seen[300] == (299, 0, True, "LEFT", "LEFT")
    _, traj = m.record()
    assert traj.issued[300, 0, 0, 0] == 299 % 16  # issued by slot 0 whatever its teamId
    assert traj.decisions[301, 0, 0, 0] == 299 % 16


def test_match__mission_view_has_the_table_4_1_members(sim: Any) -> None:
    """The exact kick-off view: field, ball, fish geometry, pose, polygons, HtMissionVariables (spec 2.7)."""
    from urwpg_jax.reference import Match

    m = Match(sim, ["demo_3v3", "demo_3v3"], seed=0)
    mi = m.mission
    fi = mi.EnvRef.FieldInfo
    assert (fi.FieldLengthXMm, fi.LeftMm, fi.RightMm, fi.TopMm, fi.BottomMm, fi.GoalWidthMm) == \
        (3000, -1500, 1500, -1000, 1000, 400)
    assert fi.BorderLeftTopVertices[0] == Vector3(-1348, 0, -1000)  # the 1920-px goal block (spec 11)
    ball = mi.EnvRef.Balls[0]
    assert (ball.RadiusMm, ball.PositionMm, ball.VelocityMmPs) == (58, Vector3(0, 0, 0), 0)
    cp = mi.CommonPara
    got = (cp.FishCntPerTeam, cp.TeamCount, cp.TotalSeconds, cp.RemainingCycles, cp.MsPerCycle)
    assert got == (3, 2, 60, 600, 100)
    assert mi.HtMissionVariables == {"CompetitionPeriod": "0"}
    f0 = mi.TeamsRef[0].Fishes[0]
    assert f0.PositionMm == Vector3(-1020, 0, 0) and f0.PolygonVertices[0] == Vector3(-910, 0, 0)
    assert f0.BodyPolygonVertices[1] == Vector3(-910, 0, 0)
    assert f0.BodyPolygonVertices[3] == Vector3(-1100, 0, 22.5)
    assert f0.CollisionModelCenterPositionMm == Vector3(-1094, 0, 0)  # head - 184 * dir (spec 2.7)
    assert (f0.BodyLength, f0.CollisionModelRadiusMm, f0.Tactic.TCode, f0.Collision) == (160, 184, 7, [])
    assert mi.TeamsRef[1].Fishes[2].PositionMm == Vector3(1020, 0, -135)
    assert mi.TeamsRef[1].Fishes[0].BodyDirectionRad == F32(math.pi)
    assert mi.TeamsRef[1].Para.MyHalfCourt == HalfCourt.RIGHT
    assert mi.TeamsRef[1].Para.Name == "水球3VS3 Test Team"
    assert mi.Clone().TeamsRef[0].Fishes[0].BodyPolygonVertices[1] == Vector3(-910, 0, 0)


def test_match__strategies_see_noisy_clones(sim: Any) -> None:
    """Positions within 30 mm and headings within 5 degrees of the truth, polygons exact, a draw per team."""
    from urwpg_jax.reference import Match

    m = Match(sim, ["demo_3v3", "demo_3v3"], seed=2)
    m.run(5)
    exact, seen0, seen1 = m.mission, m.observed_mission(0), m.observed_mission(1)
    d0, d1 = [], []
    for t in range(2):
        for j in range(3):
            e = exact.TeamsRef[t].Fishes[j]
            for seen, d in ((seen0, d0), (seen1, d1)):
                s = seen.TeamsRef[t].Fishes[j]
                d.append((float(s.PositionMm.X - e.PositionMm.X), float(s.PositionMm.Z - e.PositionMm.Z)))
                assert abs(float(s.BodyDirectionRad - e.BodyDirectionRad)) <= math.radians(5) + 1e-6
                assert s.PolygonVertices == e.PolygonVertices
                assert s.VelocityMmPs == e.VelocityMmPs
    d0a, d1a = np.array(d0), np.array(d1)
    assert np.abs(d0a).max() <= 30 and np.abs(d1a).max() <= 30 and np.abs(d0a).max() > 0
    assert not np.array_equal(d0a, d1a)
    b = seen0.EnvRef.Balls[0].PositionMm - exact.EnvRef.Balls[0].PositionMm
    assert 0 < max(abs(float(b.X)), abs(float(b.Z))) <= 30


def test_match__same_seed_same_match(sim: Any) -> None:
    """The same seed replays the same noisy match; another seed does not."""
    from urwpg_jax.reference import Match

    runs = [Match(sim, ["demo_3v3", "demo_3v3"], seed=s).run(20)[1].states.fish.pos for s in (7, 7, 8)]
    assert np.array_equal(runs[0], runs[1]) and not np.array_equal(runs[0], runs[2])


class _Faulty:
    """A strategy that misbehaves from cycle ``at`` on (RemainingCycles <= 600 - at), in the way given."""

    def __init__(self, kind: str, at: int) -> None:
        self.kind, self.at = kind, at

    def GetTeamName(self) -> str:  # noqa: N802
        return f"faulty-{self.kind}"

    def GetDecision(self, mission: Mission, teamId: int) -> Any:  # noqa: N802, N803
        n = mission.CommonPara.FishCntPerTeam
        if mission.CommonPara.RemainingCycles > 600 - self.at:
            return [Decision(9, 9)] * n
        if self.kind == "raise":
            raise ZeroDivisionError("division by zero in my strategy")
        if self.kind == "range":
            return [Decision(20, -3)] * n
        if self.kind == "count":
            return [Decision(1, 7)] * (n - 1)
        if self.kind == "nan":
            return [Decision(float("nan"), 7)] * n
        return [Decision(2.5, 7)] * n


def test_match__raising_strategy_keeps_previous_decisions(sim: Any) -> None:
    """A raising GetDecision is recorded (team, cycle, message) and warned; its fish keep their decisions."""
    from urwpg_jax.reference import Match

    m = Match(sim, [_Faulty("raise", 4), "demo_3v3"], seed=0)
    with pytest.warns(RuntimeWarning, match="ZeroDivisionError"):
        result, traj = m.run(8)
    assert [e.cycle for e in result.errors] == [4, 5, 6, 7, 8]
    e = result.errors[0]
    assert (e.slot, e.team_id, e.team_name) == (0, 0, "faulty-raise") and "division by zero" in e.message
    assert (traj.decisions[1:, 0] == 9).all() and result.cycles == 8  # V9/T9 from cycle 2 on, kept


def test_match__out_of_range_codes_are_clamped(sim: Any) -> None:
    """VCode 20 and TCode -3 take effect as 15 and 0, as SetDecisionsToFishes clamps (spec 2.1)."""
    from urwpg_jax.reference import Match

    m = Match(sim, [_Faulty("range", 2), "demo_3v3"], seed=0)
    _, traj = m.run(4)
    assert traj.decisions[2:, 0].tolist() == [[[15, 0]] * 3] * 2
    assert traj.states.fish.target_vcode[3, 0] == 15 and traj.states.fish.target_tcode[3, 0] == 0


@pytest.mark.parametrize(("kind", "problem"), [("count", "expected 3 decisions"), ("nan", "is nan"),
                                               ("frac", "is not an integer")])
def test_match__unusable_decisions_raise_strategy_error(sim: Any, kind: str, problem: str) -> None:
    """A wrong count, NaN or fractional code raises StrategyError naming team and cycle; keeps the record."""
    from urwpg_jax.reference import Match, StrategyError

    m = Match(sim, ["demo_3v3", _Faulty(kind, 3)], seed=0)
    with pytest.raises(StrategyError, match=problem) as info:
        m.run(10)
    err = info.value
    assert isinstance(err, ValueError) and (err.fault.slot, err.fault.cycle) == (1, 3)
    assert "team 1 ('faulty-" in str(err) and "at cycle 3" in str(err)
    result, traj = err.record
    assert result.cycles == 3 and traj.states.fish.pos.shape[0] == 4
    with pytest.raises(StrategyError):  # the match goes on; the faulty team keeps its previous decisions
        m.step()
    assert m.cycle == 4 and (m.record()[1].decisions[3, 1] == 9).all()


@pytest.mark.slow  # compiles the full collision pass (minutes)
def test_match__template_demo_reproduces_golden_positions() -> None:
    """With the full physics and no noise, the template match reproduces the recorded poses for 600 cycles."""
    from urwpg_jax.reference import Match

    m = Match("match3v3", [TEMPLATES / "strategy3v3.py"] * 2, noise=False, total_seconds=60)
    _, traj = m.run(600)
    trace = load("match3v3_demo_600")["trace"]
    st = traj.states
    for c in range(601):
        for team in trace[c]["teams"]:
            s = {"Team1": 0, "Team2": 1}[team["name"]]
            for j, fish in enumerate(team["fish"]):
                i = s * 3 + j
                got = [st.fish.pos[c, i, 0], st.fish.pos[c, i, 1], st.fish.theta[c, i]]
                want = [F32(fish["X"]), F32(fish["Z"]), F32(fish["th"])]
                assert got == want, (c, s, j, got, want)


def test_match__good_strategies_raise_no_warnings(template_match: Any) -> None:
    """A match of well-behaved strategies records no strategy errors and issues no warnings."""
    m, result, _ = template_match
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m.step()
    assert result.errors == [] and m.errors == []
