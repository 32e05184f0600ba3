"""C# strategies (urwpg_jax.csharp): the facade, the protocol, the bridge's faults, and C# demos against their
Python twins, cycle by cycle. Skipped, with the reason, where Mono is not installed (.ci/run installs it).

The reference matches use missions without the collision pass (``engine.no_collisions``) so they compile in
seconds: both sides of every comparison run the same physics. tests/test_csharp_golden.py plays the full
physics against trajectories recorded inside the original.
"""

from __future__ import annotations

import gc
import math
import os
import struct
import subprocess
import sys
import textwrap
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.csharp import protocol as P  # noqa: N812  (short names in the tests)
from urwpg_jax.csharp import toolchain as T  # noqa: N812

REASON = T.unavailable_reason()
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"C# strategies need Mono: {REASON}")

ROOT = Path(__file__).resolve().parents[1]
CS = ROOT / "strategies" / "csharp"
F32 = np.float32

HEADER = """using System;
using URWPGSim2D.Common;
using URWPGSim2D.StrategyLoader;
using xna = Microsoft.Xna.Framework;
namespace URWPGSim2D.Strategy
{
    public class Strategy : MarshalByRefObject, IStrategy
    {
        public override object InitializeLifetimeService() { return null; }
        public string GetTeamName() { return "%s"; }
"""
FOOTER = """
    }
}
"""


def _cs(tmp_path: Path, name: str, body: str, team: str = "probe") -> Path:
    """A strategy file: HEADER (class Strategy, GetTeamName) + body (GetDecision and members)."""
    p = tmp_path / f"{name}.cs"
    p.write_text(HEADER % team + textwrap.indent(textwrap.dedent(body), " " * 8) + FOOTER, encoding="utf-8")
    return p


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by its parent) counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return True


# ----------------------------------------------------------------------------------------------- missions
@pytest.fixture(scope="module")
def sims() -> dict[str, Any]:
    """1v1, 3v3 and 5v5 without the collision pass, 4 s (half-court exchange at cycle 20, then clutch)."""
    import dataclasses

    from urwpg_jax.engine import no_collisions
    from urwpg_jax.missions import Match3V3, make

    out = {name: make(name, collide=no_collisions, total_seconds=4) for name in ("match1v1", "match5v5")}
    rules = dataclasses.replace(Match3V3.rule_config, clutch_seconds=10)
    out["match3v3"] = make("match3v3", collide=no_collisions, total_seconds=4, rule_config=rules)
    return out


@pytest.fixture(scope="module")
def view3(sims: dict[str, Any]) -> Any:
    """A noisy 3v3 Mission view after 23 cycles (past the half-court exchange)."""
    from urwpg_jax.reference import Match

    m = Match(sims["match3v3"], ["demo_3v3", "demo_3v3"], seed=4)
    m.run(23)
    return m.observed_mission(1)


# ----------------------------------------------------------------------------------------------- compiling
def test_compile__cached_by_content_in_the_relocated_cache(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The second compile of the same sources is a cache hit (no mcs run) in $URWPG_CSHARP_CACHE."""
    first = T.compile_strategy(CS / "demo_1v1.cs")
    assert Path(os.environ[T.CACHE_ENV]) in first.dll.parents and first.dll.is_file()
    monkeypatch.setattr(T, "_run_mcs", lambda *a, **k: pytest.fail("mcs ran for cached sources"))
    again = T.compile_strategy(str(CS / "demo_1v1.cs"))
    assert again.dll == first.dll and not again.own_helper
    changed = tmp_path / "demo_1v1.cs"
    changed.write_text((CS / "demo_1v1.cs").read_text() + "\n// edited\n", encoding="utf-8")
    with pytest.raises(pytest.fail.Exception, match="mcs ran"):  # new content: mcs must run
        T.compile_strategy(changed)


def test_compile__errors_name_file_and_line(tmp_path: Path) -> None:
    """A compile error is a StrategyLoadError at load time carrying mcs's file(line,col) and message."""
    from urwpg_jax.csharp import CSharpStrategy
    from urwpg_jax.reference.loader import StrategyLoadError

    bad = _cs(
        tmp_path,
        "broken",
        """
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            return undefinedThing;
        }
    """,
    )
    line = bad.read_text().splitlines().index("            return undefinedThing;") + 1
    with pytest.raises(StrategyLoadError) as err:
        CSharpStrategy(bad)
    msg = str(err.value)
    assert f"{bad}({line}," in msg and "error CS0103" in msg and "undefinedThing" in msg


def test_load__class_must_be_urwpgsim2d_strategy_strategy(tmp_path: Path) -> None:
    """The loader instantiates exactly URWPGSim2D.Strategy.Strategy, as the original; it names what it has."""
    from urwpg_jax.csharp import CSharpStrategy
    from urwpg_jax.reference.loader import StrategyLoadError

    other = tmp_path / "other.cs"
    other.write_text(
        (HEADER % "x").replace("class Strategy", "class MyTeam")
        + """
        public Decision[] GetDecision(Mission mission, int teamId) { return null; }"""
        + FOOTER
    )
    with pytest.raises(
        StrategyLoadError, match=r"no class URWPGSim2D\.Strategy\.Strategy .*URWPGSim2D\.Strategy\.MyTeam"
    ):
        CSharpStrategy(other)
    throws = _cs(
        tmp_path,
        "ctor",
        """
        public Strategy() { throw new InvalidOperationException("no config file"); }
        public Decision[] GetDecision(Mission mission, int teamId) { return null; }
    """,
    )
    with pytest.raises(
        StrategyLoadError, match="constructor .* raised System.InvalidOperationException: no config"
    ):
        CSharpStrategy(throws)


def test_project_folder__own_strategy_helper_and_build_folders(tmp_path: Path, view3: Any) -> None:
    """A team's project folder compiles with its own (modified) StrategyHelper.cs instead of the facade's,
    with Properties/AssemblyInfo.cs; bin/ and obj/ are skipped."""
    from urwpg_jax.csharp import CSharpStrategy

    proj = tmp_path / "TeamProject"
    (proj / "Properties").mkdir(parents=True)
    (proj / "obj" / "Debug").mkdir(parents=True)
    (proj / "obj" / "Debug" / "Generated.cs").write_text("this is not C#")
    (proj / "Properties" / "AssemblyInfo.cs").write_text(
        'using System.Reflection;\n[assembly: AssemblyTitle("TeamProject")]\n'
        '[assembly: AssemblyVersion("1.0.0.0")]\n'
    )
    (proj / "StrategyHelper.cs").write_text(
        textwrap.dedent("""
        using System;
        using URWPGSim2D.Common;
        using URWPGSim2D.Core;
        using xna = Microsoft.Xna.Framework;
        namespace URWPGSim2D.StrategyHelper
        {
            public static class Helpers
            {   // a team's modified copy: always the fastest table gear and a fixed turn
                public static void Dribble(ref Decision decision, RoboFish fish, xna.Vector3 destPtMm,
                    float destDirRad, float angleTheta1, float angleTheta2, float disThreshold, int VCode1,
                    int VCode2, int cycles, int msPerCycle, bool flag)
                {
                    decision.VCode = Array.IndexOf(DataBasedOnExperiment.VCodeAndVelocityTable, 317f);
                    decision.TCode = 3;
                }
            }
        }
    """)
    )
    body = """
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            Decision[] d = new Decision[mission.CommonPara.FishCntPerTeam];
            Helpers.Dribble(ref d[0], mission.TeamsRef[teamId].Fishes[0],
                            mission.EnvRef.Balls[0].PositionMm, 0f, 5, 10, 150, 6, 4, 15,
                            mission.CommonPara.MsPerCycle, true);
            return d;
        }
    """
    (proj / "Strategy.cs").write_text(
        (HEADER % "project").replace(
            "using URWPGSim2D.StrategyLoader;",
            "using URWPGSim2D.StrategyLoader;\nusing URWPGSim2D.StrategyHelper;",
        )
        + textwrap.indent(textwrap.dedent(body), " " * 8)
        + FOOTER
    )
    compiled = T.compile_strategy(proj)
    assert compiled.own_helper and len(compiled.sources) == 3
    with CSharpStrategy(compiled) as s:
        d = s.GetDecision(view3, 1)
    assert [(x.VCode, x.TCode) for x in d] == [(15, 3), (0, 0), (0, 0)]


def test_project_file__compiles_what_the_csproj_lists(tmp_path: Path) -> None:
    """A folder with one .csproj compiles the files its <Compile Include> items name (Windows paths), so a
    stale copy of the strategy beside them (a duplicate class) is left out, as in the team's own build."""
    proj = tmp_path / "Team"
    (proj / "Backup").mkdir(parents=True)
    (proj / "Src").mkdir()
    text = (CS / "demo_1v1.cs").read_text(encoding="utf-8")
    (proj / "Src" / "Strategy.cs").write_text(text, encoding="utf-8")
    (proj / "Backup" / "Strategy.cs").write_text(text, encoding="utf-8")  # would be a duplicate definition
    (proj / "Team.csproj").write_text(
        '<?xml version="1.0" encoding="utf-8"?>\n'
        '<Project ToolsVersion="3.5" xmlns="http://schemas.microsoft.com/developer/msbuild/2003">\n'
        '  <ItemGroup><Compile Include="Src\\Strategy.cs" /></ItemGroup>\n</Project>\n', encoding="utf-8")
    compiled = T.compile_strategy(proj)
    assert [p.relative_to(proj.resolve()).as_posix() for p in compiled.sources] == ["Src/Strategy.cs"]
    (proj / "Team.csproj").write_text((proj / "Team.csproj").read_text().replace("Src\\", "Gone\\"))
    with pytest.raises(FileNotFoundError, match=r"compiles 'Gone\\\\Strategy.cs', which is missing"):
        T.compile_strategy(proj)


def test_sources__gbk_files_compile_with_their_chinese_strings(tmp_path: Path) -> None:
    """A source saved as GB2312/GBK (not UTF-8) compiles with its Chinese string literals intact; compile
    errors in it name the team's file."""
    from urwpg_jax.csharp import CSharpStrategy
    from urwpg_jax.reference.loader import StrategyLoadError

    src = _cs(tmp_path, "gbk", "public Decision[] GetDecision(Mission mission, int teamId) { return null; }",
              team="水球3VS3 北京队")
    src.write_bytes(src.read_text(encoding="utf-8").encode("gbk"))
    with pytest.raises(UnicodeDecodeError):
        src.read_bytes().decode("utf-8")
    with CSharpStrategy(src) as s:
        assert s.GetTeamName() == "水球3VS3 北京队"
    src.write_bytes(src.read_bytes().replace(b"return null;", b"return nothing;"))
    with pytest.raises(StrategyLoadError, match=rf"{src}\(\d+,\d+\): error CS0103"):
        CSharpStrategy(src)


# ----------------------------------------------------------------------------------------------- protocol
def test_protocol__the_mission_view_crosses_field_for_field(view3: Any) -> None:
    """Every member the protocol carries arrives in the C# Mission with the view's value, float32 exact."""
    from urwpg_jax.csharp import CSharpStrategy

    want = P.expected_dump(view3)
    with CSharpStrategy(CS / "demo_3v3.cs") as s:
        got = s.echo(view3)
    assert len(want) > 1200
    bad = {k: (got.get(k), v) for k, v in want.items() if got.get(k) != v}
    assert not bad, list(bad.items())[:5]
    fish = view3.TeamsRef[1].Fishes[2]
    bits = "f" + format(struct.unpack("<I", struct.pack("<f", fish.PositionMm.X))[0], "08x")
    assert got["mission.TeamsRef[1].Fishes[2].PositionMm.X"] == bits
    assert got["mission.DecisionRef"] == "null"  # the clone a strategy gets carries no server decisions


def _other_mission() -> Any:
    """A Mission shaped like the non-water-polo missions: one team of two, two balls of different radii,
    obstacles, a channel, a dynamic obstacle, mission/env/fish variables with non-ASCII strings."""
    from urwpg_jax.reference.model import (
        Ball,
        Field,
        HalfCourt,
        Mission,
        MissionCommonPara,
        RectangularObstacle,
        RoboFish,
        RoundedObstacle,
        SimEnvironment,
        Team,
        TeamCommonPara,
        Vector3,
    )

    rng = np.random.default_rng(7)

    def v() -> Vector3:
        return Vector3(*rng.uniform(-2000, 2000, 3).astype(F32))

    fishes = []
    for j in range(2):
        f = RoboFish(
            PositionMm=v(),
            BodyDirectionRad=F32(rng.uniform(-3, 3)),
            VelocityMmPs=F32(123.25),
            PolygonVertices=[v() for _ in range(7)],
            Tail3PolygonVertices=[v() for _ in range(4)],
        )
        f.HtFishVariables = {"花样": f"第{j}号"}
        fishes.append(f)
    team = Team(
        Para=TeamCommonPara(FishCount=2, MyHalfCourt=HalfCourt.RIGHT, Score=3, Name="单队 A"), Fishes=fishes
    )
    channel = types.SimpleNamespace(
        Name="孔1",
        LengthMm=300,
        WidthMm=120,
        DirectionRad=F32(0.5),
        PositionMm=v(),
        PolygonVertices=[v() for _ in range(4)],
    )
    dynamic = types.SimpleNamespace(
        Name="dyn",
        LengthMm=174,
        WidthMm=58,
        VelocityMmPs=F32(80.0),
        VelocityDirectionRad=F32(-1.5707964),
        PositionMm=v(),
        CircleTimes=101,
    )
    env = SimEnvironment(
        FieldInfo=Field(
            FieldLengthXMm=4500,
            FieldLengthZMm=3000,
            LeftMm=-2250,
            RightMm=2250,
            TopMm=-1500,
            BottomMm=1500,
            BorderLeftTopVertices=[v() for _ in range(4)],
        ),
        Balls=[Ball(PositionMm=v(), RadiusMm=58), Ball(PositionMm=v(), RadiusMm=100, VelocityMmPs=F32(12.5))],
        ObstaclesRect=[
            RectangularObstacle(
                PositionMm=v(),
                LengthMm=400,
                WidthMm=60,
                DirectionRad=F32(0.25),
                PolygonVertices=[v() for _ in range(4)],
                Name="障碍1",
            )
        ],
        ObstaclesRound=[RoundedObstacle(PositionMm=v(), RadiusMm=90, Name="round")],
        Channels=[channel],
    )
    env.DynamicRect = [dynamic]
    env.HtEnvVariables = {"k": "v"}
    return Mission(
        CommonPara=MissionCommonPara(
            Name="协作过孔",
            TeamCount=1,
            FishCntPerTeam=2,
            TotalSeconds=300,
            RemainingCycles=2999,
            IsExchangedHalfCourt=False,
        ),
        TeamsRef=[team],
        EnvRef=env,
        HtMissionVariables={"CompetitionPeriod": "1", "得分": "零"},
    )


def test_protocol__other_missions_shapes_cross_too() -> None:
    """One team, several balls of different radii, obstacles, channels, dynamic obstacles and string tables
    cross field for field; members a view lacks arrive as the original clone's defaults."""
    from urwpg_jax.csharp import CSharpStrategy

    mission = _other_mission()
    want = P.expected_dump(mission)
    with CSharpStrategy(CS / "demo_3v3.cs") as s:
        got = s.echo(mission)
    bad = {k: (got.get(k), v) for k, v in want.items() if got.get(k) != v}
    assert not bad, list(bad.items())[:5]
    assert got["mission.TeamsRef.Count"] == "i1" and got["mission.EnvRef.Balls[1].RadiusMm"] == "i100"
    assert got["mission.EnvRef.DynamicRect[0].CircleTimes"] == "i101"
    assert got["mission.EnvRef.Channels[0].CircumcircleRadiusMm"] == "i0"  # a default: the view had none
    # Field's pixel sizes are the host's (the view has none): 4500 x 3000 mm at 6 mm/px on a 1920 px screen
    assert (
        got["mission.EnvRef.FieldInfo.ScaleMmToPix"] == "d6"
        and got["mission.EnvRef.FieldInfo.FieldLengthXPix"] == "i750"
    )


def test_facade__field_instance_is_the_config_field_of_the_strategy_process(
    tmp_path: Path, view3: Any
) -> None:
    """Field.Instance() in a strategy is its own process's field from config.xml (3000 x 2000 at 4 mm/px,
    zero goal-block vertices), not the mission's EnvRef.FieldInfo."""
    from urwpg_jax.csharp import CSharpStrategy

    s = _cs(
        tmp_path,
        "field",
        """
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            Field f = Field.Instance();
            Decision[] d = new Decision[3];
            d[0].VCode = f.RightMm / 100; d[0].TCode = (int)f.ScaleMmToPix;
            d[1].VCode = f.MovingCircleRadiusMm; d[1].TCode = f.CenterCircleRadiusMm / 100;
            d[2].VCode = (int)f.BorderRightTopVertices[0].X;
            d[2].TCode = object.ReferenceEquals(f, mission.EnvRef.FieldInfo) ? 1 : 0;
            return d;
        }
    """,
    )
    with CSharpStrategy(s) as strat:
        d = strat.GetDecision(view3, 0)
    assert [(x.VCode, x.TCode) for x in d] == [(15, 4), (80, 5), (0, 0)]


# ----------------------------------------------------------------------------------------------- XNA
def _bits(x: Any) -> str:
    return format(struct.unpack("<I", struct.pack("<f", float(x)))[0], "08x")


def _probe(lines: list[str]) -> list[str]:
    """Run tests/csharp/Probe.cs (compiled against the facade) on ``lines``."""
    tc, fd = T.toolchain(), T.facade_dir()
    exe = Path(os.environ[T.CACHE_ENV]) / "probe" / "probe.exe"
    if not exe.is_file():
        exe.parent.mkdir(parents=True, exist_ok=True)
        refs = [
            f"-r:{fd / n}.dll"
            for n in (
                "Microsoft.Xna.Framework",
                "URWPGSim2D.Common",
                "URWPGSim2D.StrategyHelper",
                "URWPGSim2D.Core",
            )
        ]
        out = subprocess.run(
            [tc.mcs, "-nologo", f"-out:{exe}", *refs, str(ROOT / "tests" / "csharp" / "Probe.cs")],
            capture_output=True,
            text=True,
        )
        assert out.returncode == 0, out.stdout + out.stderr
    res = subprocess.run(
        [tc.mono, str(exe)],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        env=dict(os.environ, MONO_PATH=str(fd)),
        timeout=120,
    )
    assert res.returncode == 0, res.stderr
    return res.stdout.splitlines()


def test_xna__float32_semantics_of_the_original() -> None:
    """Vector3 and MathHelper round as XNA 3.1 does (oracle README 2.1): Normalize by the reciprocal of the
    sqrt, v / k by the reciprocal, WrapAngle by IEEERemainder(a, 6.2831854820251465) then one 2pi step,
    ToRadians * 0.0174532924f, ToDegrees * 57.2957764f; world-to-local frames with float cos/sin."""
    rng = np.random.default_rng(3)
    cases: list[tuple[str, list[Any], str]] = []
    for _ in range(150):
        a = F32(rng.uniform(-40, 40))
        r = a.astype(np.float64) - 6.2831854820251465 * np.round(a.astype(np.float64) / 6.2831854820251465)
        w = F32(r)
        w = (
            F32(w + F32(6.28318548))
            if w <= F32(-3.14159274)
            else (F32(w - F32(6.28318548)) if w > F32(3.14159274) else w)
        )
        cases.append(("WrapAngle", [a], _bits(w)))
        deg = F32(rng.uniform(-720, 720))
        cases.append(("ToRadians", [deg], _bits(deg * F32(0.0174532924))))
        cases.append(("ToDegrees", [a], _bits(a * F32(57.2957764))))
        p, q = rng.uniform(-3000, 3000, 3).astype(F32), rng.uniform(-3000, 3000, 3).astype(F32)
        sq = F32(F32(p[0] * p[0]) + F32(p[1] * p[1])) + F32(p[2] * p[2])
        cases.append(("Length", list(p), _bits(F32(math.sqrt(float(sq))))))
        inv = F32(1) / F32(math.sqrt(float(sq)))
        cases.append(("Normalize", list(p), " ".join(_bits(c * inv) for c in p)))
        cases.append(("NormalizeInPlace", list(p), " ".join(_bits(c * inv) for c in p)))
        d = p - q
        dd = F32(F32(d[0] * d[0]) + F32(d[1] * d[1])) + F32(d[2] * d[2])
        cases.append(("Distance", [*p, *q], _bits(F32(math.sqrt(float(dd))))))
        cases.append(("Dot", [*p, *q], _bits(F32(F32(p[0] * q[0]) + F32(p[1] * q[1])) + F32(p[2] * q[2]))))
        k = F32(rng.uniform(0.1, 9))
        cases.append(("DivideScalar", [*p, k], " ".join(_bits(c * (F32(1) / k)) for c in p)))
        cases.append(("MultiplyScalar", [*p, k], " ".join(_bits(c * k) for c in p)))
        cases.append(
            ("Lerp", [*p, *q, k], " ".join(_bits(x + (y - x) * k) for x, y in zip(p, q, strict=True)))
        )
        th = F32(rng.uniform(-3.2, 3.2))
        c, s = F32(math.cos(float(th))), F32(math.sin(float(th)))
        xl = F32(F32(F32(q[0] * c) + F32(q[2] * s)) - F32(p[0] * c)) - F32(p[2] * s)
        zl = F32(F32(F32(-q[0] * s) + F32(q[2] * c)) + F32(p[0] * s)) - F32(p[2] * c)
        cases.append(("World2Local", [th, *p, *q], " ".join(_bits(x) for x in (xl, F32(0), zl))))
    got = _probe([f"{fn} " + " ".join(_bits(x) for x in args) for fn, args, _ in cases])
    bad = [(fn, g, w) for (fn, _, w), g in zip(cases, got, strict=True) if g != w]
    assert len(got) == len(cases) and not bad, bad[:5]


def test_helpers__match_the_shipped_strategy_helper_bit_for_bit() -> None:
    """The facade's Helpers.PoseToPose / Dribble / GetAngleDegree give the 107 recorded results of the shipped
    StrategyHelper.dll (tests/golden/strategy_helpers.json): gears, the ref times, float32 degrees."""
    from _golden import load

    def v(p: list[float]) -> str:
        return " ".join(_bits(c) for c in p)

    lines, want = [], []
    for call in load("strategy_helpers")["calls"]:
        i = call["inputs"]
        if call["fn"] == "GetAngleDegree":
            lines.append(f"GetAngleDegree {v(i['v'])}")
            want.append(_bits(call["result"]))
            continue
        f = i["fish"]
        fish = " ".join(
            [
                v(f["PositionMm"]),
                _bits(f["BodyDirectionRad"]),
                _bits(f["VelocityMmPs"]),
                _bits(f["VelocityDirectionRad"]),
                _bits(f["AngularVelocityRadPs"]),
                v(f["head"]),
            ]
        )
        d, after = i["decision"], call["ref_after"]
        if call["fn"] == "PoseToPose":
            lines.append(
                f"PoseToPose {d[0]} {d[1]} {fish} {v(i['destPtMm'])} {_bits(i['destDirRad'])} "
                f"{_bits(i['angThreshold'])} {_bits(i['disThreshold'])} {i['msPerCycle']} {i['times']}"
            )
            want.append(f"{after['decision'][0]} {after['decision'][1]} {after['times']}")
        else:
            lines.append(
                f"Dribble {d[0]} {d[1]} {fish} {v(i['destPtMm'])} {_bits(i['destDirRad'])} "
                f"{_bits(i['angleTheta1'])} {_bits(i['angleTheta2'])} {_bits(i['disThreshold'])} "
                f"{i['VCode1']} {i['VCode2']} {i['cycles']} {i['msPerCycle']} {int(i['flag'])}"
            )
            want.append(f"{after['decision'][0]} {after['decision'][1]}")
    got = _probe(lines)
    assert len(want) == 107 and len(got) == 107
    bad = [(k, g, w) for k, (g, w) in enumerate(zip(got, want, strict=True)) if g != w]
    assert not bad, bad[:5]


# ----------------------------------------------------------------------------------------------- semantics
def test_strategy__static_fields_are_per_team(tmp_path: Path, view3: Any) -> None:
    """Two teams loading the same file get separate processes, so separate static fields (one AppDomain per
    team in the original)."""
    from urwpg_jax.csharp import CSharpStrategy

    s = _cs(
        tmp_path,
        "counter",
        """
        static int calls = 0;
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            calls++;
            Decision[] d = new Decision[3];
            d[0].VCode = calls;
            return d;
        }
    """,
    )
    with CSharpStrategy(s) as a, CSharpStrategy(s) as b:
        got = [(a.GetDecision(view3, 0)[0].VCode, b.GetDecision(view3, 1)[0].VCode) for _ in range(3)]
    assert got == [(1, 1), (2, 2), (3, 3)]


def test_strategy__each_call_gets_a_private_copy(tmp_path: Path, view3: Any) -> None:
    """The strategy may write to the Mission it is handed; the next call gets a fresh copy again, and the view
    on the simulator's side is untouched. New Decision[n] entries start at V0/T0."""
    from urwpg_jax.csharp import CSharpStrategy

    s = _cs(
        tmp_path,
        "vandal",
        """
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            Decision[] d = new Decision[3];
            d[0].VCode = mission.EnvRef.Balls.Count;
            d[0].TCode = (int)mission.TeamsRef[teamId].Fishes[0].PositionMm.Z == 12345 ? 1 : 2;
            mission.EnvRef.Balls.Clear();
            xna.Vector3 p = mission.TeamsRef[teamId].Fishes[0].PositionMm;
            p.Z = 12345f;
            mission.TeamsRef[teamId].Fishes[0].PositionMm = p;
            return d;
        }
    """,
    )
    z = view3.TeamsRef[0].Fishes[0].PositionMm.Z
    with CSharpStrategy(s) as strat:
        first, second = strat.GetDecision(view3, 0), strat.GetDecision(view3, 0)
    assert [(x.VCode, x.TCode) for x in first] == [(1, 2), (0, 0), (0, 0)]
    assert [(x.VCode, x.TCode) for x in second] == [(1, 2), (0, 0), (0, 0)]
    assert z == view3.TeamsRef[0].Fishes[0].PositionMm.Z and len(view3.EnvRef.Balls) == 1


def test_strategy__console_output_never_reaches_the_protocol(tmp_path: Path, view3: Any) -> None:
    """Console.Write from a strategy goes to its stderr (kept as a tail for error messages), never into the
    protocol stream, however much it writes."""
    from urwpg_jax.csharp import CSharpStrategy

    s = _cs(
        tmp_path,
        "chatty",
        """
        int n = 0;
        public Decision[] GetDecision(Mission mission, int teamId)
        {
            n++;
            for (int i = 0; i < 2000; i++)
                Console.WriteLine("cycle " + n + " line " + i + " " + new string('x', 60));
            Console.Write("\\u0004\\u0000\\u0000\\u0000\\u0082");
            Decision[] d = new Decision[3];
            d[1].VCode = n;
            return d;
        }
    """,
    )
    with CSharpStrategy(s) as strat:
        got = [strat.GetDecision(view3, 0)[1].VCode for _ in range(4)]
        tail = strat.output()
    assert got == [1, 2, 3, 4] and "cycle" in tail


# ----------------------------------------------------------------------------------------------- twins
def _issued(sim: Any, strategies: list[Any], cycles: int, seed: int) -> tuple[Any, Any]:
    from urwpg_jax.reference import Match

    with Match(sim, strategies, seed=seed) as m:
        result, traj = m.run(cycles)
    return result, traj


@pytest.mark.parametrize(
    "mission, name", [("match1v1", "demo_1v1"), ("match3v3", "demo_3v3"), ("match5v5", "demo_5v5")]
)
def test_demos__decide_as_their_python_twins_cycle_by_cycle(
    sims: dict[str, Any], mission: str, name: str
) -> None:
    """The C# demos in strategies/csharp play a noisy match (through the half-court exchange) deciding exactly
    as their Python twins: the same issued decisions every cycle, hence the same states."""
    import strategies

    twin = strategies.istrategy(name)
    cs = str(CS / f"{name}.cs")
    r_cs, t_cs = _issued(sims[mission], [cs, twin], 45, seed=2)
    r_py, t_py = _issued(sims[mission], [twin, twin], 45, seed=2)
    assert r_cs.team_names == r_py.team_names and r_cs.errors == []
    assert t_cs.issued.shape[0] >= 40 and t_cs.issued.shape[1:] == (2, sims[mission].fish_per_team, 2)
    np.testing.assert_array_equal(t_cs.issued, t_py.issued)
    np.testing.assert_array_equal(np.asarray(t_cs.states.fish.pos), np.asarray(t_py.states.fish.pos))
    assert np.asarray(t_cs.states.exchanged).any()


def test_pushers__poses_and_dribbles_as_its_python_twin(sims: dict[str, Any]) -> None:
    """The C# PoseToPose/Dribble user (strategies/csharp/pushers.cs) decides as its Python twin
    (commands.bench.PushersStrategy, through reference.Helpers) in every cycle of a noisy 3v3 match."""
    from urwpg_jax.commands.bench import PushersStrategy

    cs = str(CS / "pushers.cs")
    r_cs, t_cs = _issued(sims["match3v3"], [cs, cs], 45, seed=5)
    r_py, t_py = _issued(sims["match3v3"], [PushersStrategy, PushersStrategy], 45, seed=5)
    assert (
        r_cs.errors == [] and len({tuple(x.ravel()) for x in t_cs.issued}) > 10
    )  # it steers, it is no constant
    np.testing.assert_array_equal(t_cs.issued, t_py.issued)


# ----------------------------------------------------------------------------------------------- faults
def _faulty(tmp_path: Path, name: str, fault: str, when: int = 3) -> Path:
    """Fish 0 swims V(call)/T7 until call ``when``, where ``fault`` runs."""
    return _cs(
        tmp_path,
        name,
        f"""
        int call = 0;
        public Decision[] GetDecision(Mission mission, int teamId)
        {{
            call++;
            if (call == {when})
            {{
                {fault}
            }}
            Decision[] d = new Decision[mission.CommonPara.FishCntPerTeam];
            d[0].VCode = call; d[0].TCode = 7;
            return d;
        }}
    """,
        team=name,
    )


def test_fault__exception_keeps_previous_decisions_and_reports_the_stack(
    sims: dict[str, Any], tmp_path: Path
) -> None:
    """An exception in GetDecision: the team's fish keep their previous decisions (as the original), and the
    fault names the team, the cycle, the C# exception with its stack trace, file and line."""
    from urwpg_jax.reference import Match

    src = _faulty(tmp_path, "thrower", "int[] a = new int[1]; a[call] = 5;")
    line = src.read_text().splitlines().index("                int[] a = new int[1]; a[call] = 5;") + 1
    with (
        pytest.warns(RuntimeWarning, match="strategy error"),
        Match(sims["match1v1"], [str(src), "demo_1v1"], seed=0) as m,
    ):
        result, traj = m.run(6)
    assert [e.cycle for e in result.errors] == [3]
    msg = str(result.errors[0])
    assert "team 0 ('thrower', teamId 0) at cycle 3" in msg and "System.IndexOutOfRangeException" in msg
    assert f"{src.name}:{line}" in msg and "URWPGSim2D.Strategy.Strategy.GetDecision" in msg
    assert traj.issued[:, 0, 0, 0].tolist() == [1, 2, 2, 4, 5, 6]  # cycle 3's call failed: V2 stays


def test_fault__hang_is_killed_and_the_record_kept(sims: dict[str, Any], tmp_path: Path) -> None:
    """A GetDecision that hangs past the cycle timeout: the process is killed and the Match raises
    StrategyError naming file, team and cycle, with the record of the cycles played."""
    from urwpg_jax.reference import Match, StrategyError

    src = _faulty(tmp_path, "sleeper", "while (true) { System.Threading.Thread.Sleep(10); }")
    m = Match(sims["match1v1"], [str(src), "demo_1v1"], seed=0, cycle_timeout=1.0)
    pid = m.strategies[0].pid
    with pytest.raises(StrategyError) as err:
        m.run(6)
    assert err.value.fault.cycle == 3 and err.value.fault.slot == 0
    assert "sleeper.cs" in str(err.value) and "did not answer within 1 s" in str(err.value)
    result, traj = err.value.record
    assert result.cycles == 3 and traj.issued.shape[0] == 3
    assert not _alive(pid)
    m.close()


def test_fault__crash_is_reported_with_the_exit_code(sims: dict[str, Any], tmp_path: Path) -> None:
    """A strategy that ends its process: StrategyError with the exit code, the record kept."""
    from urwpg_jax.reference import Match, StrategyError

    src = _faulty(tmp_path, "quitter", 'Console.WriteLine("giving up"); Environment.Exit(7);', when=2)
    with Match(sims["match1v1"], [str(src), "demo_1v1"], seed=0) as m, pytest.raises(StrategyError) as err:
        m.run(6)
    msg = str(err.value)
    assert (
        err.value.fault.cycle == 2 and "quitter.cs" in msg and "exited (code 7)" in msg and "giving up" in msg
    )
    assert err.value.record[0].cycles == 2


def test_fault__wrong_number_of_decisions(sims: dict[str, Any], tmp_path: Path) -> None:
    """An array that is not one Decision per fish: StrategyError naming the file and the counts."""
    from urwpg_jax.reference import Match, StrategyError

    src = _faulty(tmp_path, "miscount", "return new Decision[mission.CommonPara.FishCntPerTeam + 1];", when=2)
    with Match(sims["match1v1"], ["demo_1v1", str(src)], seed=0) as m, pytest.raises(StrategyError) as err:
        m.run(6)
    msg = str(err.value)
    assert err.value.fault.slot == 1 and err.value.fault.cycle == 2
    assert "miscount.cs" in msg and "returned 2 decisions for the 1 fish" in msg


def test_fault__null_keeps_previous_decisions_silently(sims: dict[str, Any], tmp_path: Path) -> None:
    """A null array (as the original: `if (decisions == null) return;`): previous decisions, no fault."""
    from urwpg_jax.reference import Match

    src = _faulty(tmp_path, "nothing", "return null;")
    with Match(sims["match1v1"], [str(src), "demo_1v1"], seed=0) as m:
        result, traj = m.run(5)
    assert result.errors == [] and traj.issued[:, 0, 0, 0].tolist() == [1, 2, 2, 4, 5]


def test_fault__get_team_name_exception_is_recorded(sims: dict[str, Any], tmp_path: Path) -> None:
    """GetTeamName throwing: the default name and a recorded fault (the Match's treatment)."""
    from urwpg_jax.reference import Match

    src = tmp_path / "noname.cs"
    src.write_text(
        (HEADER % "x").replace('return "x";', 'throw new Exception("nameless");')
        + """
        public Decision[] GetDecision(Mission mission, int teamId) { return null; }"""
        + FOOTER
    )
    with pytest.warns(RuntimeWarning, match="nameless"), Match(sims["match1v1"], [str(src), "demo_1v1"]) as m:
        assert m.team_names[0] == "Team1" and "GetTeamName threw" in str(m.errors[0])


# ----------------------------------------------------------------------------------------------- lifetime
def test_lifetime__no_process_outlives_its_strategy(sims: dict[str, Any], tmp_path: Path) -> None:
    """close(), Match.close(), a with block, garbage collection and interpreter exit all end the process."""
    from urwpg_jax.csharp import CSharpStrategy
    from urwpg_jax.reference import Match

    src = str(CS / "demo_1v1.cs")
    a = CSharpStrategy(src)
    pid = a.pid
    a.close()
    a.close()
    assert not _alive(pid)
    with Match(sims["match1v1"], [src, src]) as m:
        pids = [s.pid for s in m.strategies]
        m.run(2)
    assert not any(_alive(p) for p in pids)
    b = CSharpStrategy(src)
    pid = b.pid
    del b
    gc.collect()
    assert not _alive(pid)
    script = (
        f"import urwpg_jax\nfrom urwpg_jax.csharp import CSharpStrategy\ns = CSharpStrategy({src!r})\n"
        "print(s.pid, flush=True)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=300, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert not _alive(int(out.stdout.split()[-1]))
    from urwpg_jax.csharp import bridge

    bad = _cs(tmp_path, "bad", "public Decision[] GetDecision(Mission m, int t) { return x; }")
    with pytest.raises(Exception, match="does not compile"), Match(sims["match1v1"], [src, str(bad)]):
        pass
    gc.collect()
    assert not [s for s in bridge._LIVE if s.alive]  # the first team's process was closed too


def test_loader__cs_paths_everywhere_a_strategy_is_taken(tmp_path: Path) -> None:
    """load_strategy turns a .cs file or a folder of .cs files into a CSharpStrategy; the error for an unknown
    name mentions C# strategies."""
    from urwpg_jax.csharp import CSharpStrategy, is_csharp_spec
    from urwpg_jax.reference.loader import StrategyLoadError, load_strategy

    folder = tmp_path / "team"
    folder.mkdir()
    (folder / "Strategy.cs").write_text((CS / "demo_1v1.cs").read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "empty").mkdir()
    assert is_csharp_spec(folder) and is_csharp_spec("x.cs") and not is_csharp_spec(tmp_path / "empty")
    for spec in (str(CS / "demo_1v1.cs"), folder):
        s = load_strategy(spec, cycle_timeout=3)
        assert (
            isinstance(s, CSharpStrategy)
            and s.cycle_timeout == 3.0
            and s.GetTeamName() == "水球1VS1 Test Team"
        )
        s.close()
    with pytest.raises(StrategyLoadError, match="C# strategy"):
        load_strategy("no_such_strategy")
    with pytest.raises(ValueError, match="cycle_timeout=0 must be"):
        CSharpStrategy(CS / "demo_1v1.cs", cycle_timeout=0)


# ----------------------------------------------------------------------------------------------- commands
def test_play__a_csharp_team_plays_a_match(sims: dict[str, Any], capsys: pytest.CaptureFixture[str]) -> None:
    """urwpg play takes a .cs file for either side and prints the result."""
    import argparse

    from urwpg_jax.commands import play

    args = argparse.Namespace(
        mission=sims["match1v1"],
        strategies=[str(CS / "demo_1v1.cs"), "demo_1v1"],
        seconds=None,
        seed=0,
        no_noise=False,
        physics="urwpg",
        render=None,
        render_every=5,
        replay=None,
        cycle_timeout=5.0,
    )
    assert play.run(args) == 0
    out = capsys.readouterr().out
    assert (
        "水球1VS1 Test Team [slot 0] 0 : 0 水球1VS1 Test Team [slot 1]" in out and "strategy error" not in out
    )


def test_compat__a_csharp_strategy_against_a_jax_policy(sims: dict[str, Any]) -> None:
    """urwpg compat runs the C# strategy and a JAX policy on the same seeds: identical for the demo's policy,
    the first differing cycle and field for another policy; a .cs file alone names --policy."""
    from urwpg_jax.commands import compat

    cs = str(CS / "demo_3v3.cs")
    same = compat.check(cs, "strategies.demo_3v3:POLICY", mission=sims["match3v3"], seeds=(1,), cycles=45)
    assert same.identical, str(same)
    other = compat.check(cs, "strategies.demo_1v1:POLICY", mission=sims["match3v3"], seeds=(1,), cycles=45)
    assert not other.identical and other.difference.cycle == 2 and other.difference.field == "decisions"
    with pytest.raises(ValueError, match="C# strategy, which holds no JAX twin; give its twin with --policy"):
        compat.resolve_twin(cs, None, None)


def test_match__root_key_draws_the_rollouts_noise(sims: dict[str, Any]) -> None:
    """Match(key=...) with a raw tournament key plays the match a batched rollout plays from that key."""
    import jax

    import strategies
    from urwpg_jax.reference import Match
    from urwpg_jax.rollout import rollout

    sim = sims["match3v3"]
    key = jax.random.split(jax.random.fold_in(jax.random.PRNGKey(3), 7), 2)[1]  # raw uint32 (2,)
    pol = strategies.get("demo_3v3")
    res = rollout(sim, (pol, pol), keys=key[None], num_cycles=25, record=True)
    with Match(sim, ["demo_3v3", "demo_3v3"], key=key) as m:
        _, traj = m.run(25)
    np.testing.assert_array_equal(np.asarray(traj.states.fish.pos), np.asarray(res.trajectory.fish.pos)[0])
    with Match(sim, ["demo_3v3", "demo_3v3"], seed=99) as other:
        _, t2 = other.run(25)
    assert not np.array_equal(np.asarray(t2.states.fish.pos), np.asarray(traj.states.fish.pos))


def test_tournament__csharp_entrants_play_in_the_reference_match(
    sims: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A .cs entrant plays its matches one at a time in the reference Match (same match keys), JAX pairs stay
    batched, and all results join one cross table and ratings."""
    import search.tournament as tour
    from search.loading import load_strategy

    sim = sims["match3v3"]
    cs = str(CS / "pushers.cs")
    with pytest.raises(ValueError, match="one match at a time"):
        load_strategy(cs, sim.params.field, 3)
    field = [
        load_strategy(s, sim.params.field, 3, allow_istrategy=True) for s in ("demo_3v3", "demo_1v1", cs)
    ]
    assert field[2].policy is None and field[2].istrategy == cs and field[2].label == "pushers"
    seen: list[tuple[int, int]] = []
    real = tour.reference_play

    def spy(mission: Any, contestants: Any, a: Any, b: Any, *args: Any, **kw: Any) -> Any:
        seen.extend(zip(a.tolist(), b.tolist(), strict=True))
        return real(mission, contestants, a, b, *args, **kw)

    monkeypatch.setattr(tour, "reference_play", spy)
    play_fn = tour.simulator_play_fn(sim, field, 1, 20, seed=0, progress=False)
    result = tour.run_tournament([c.label for c in field], play_fn, 1, bootstrap=0)
    assert sorted(seen) == [(0, 2), (1, 2), (2, 0), (2, 1)]  # every match of the C# entrant, none other
    assert result.games.tolist() == [[0, 2, 2], [2, 0, 2], [2, 2, 0]] and result.scores.shape == (6, 2)
    assert "pushers" in result.report()


def test_bench__csharp_round_trip_record(sims: dict[str, Any]) -> None:
    """urwpg bench --csharp times a match of the shipped C# pushers in both slots and records the round trip
    per team per cycle; the option survives the re-executed child's command line."""
    from urwpg_jax import cli
    from urwpg_jax.commands import bench

    rec = bench.measure_csharp(sims["match3v3"], "pushers", cycles=4)
    assert rec is not None and rec["kind"] == "csharp" and rec["cycles"] == 4
    for k in ("csharp_roundtrip_ms", "csharp_in_strategy_ms", "csharp_encode_ms", "compile_seconds"):
        assert math.isfinite(rec[k]) and rec[k] >= 0, k
    assert rec["csharp_roundtrip_ms"] >= rec["csharp_in_strategy_ms"]
    a = cli.build_parser().parse_args(["bench", "--csharp", "--csharp-cycles", "50", "--quick"])
    assert a.csharp == "pushers" and vars(
        cli.build_parser().parse_args(["bench", *bench._argv_of(a)])
    ) == vars(a)
    with pytest.raises(ValueError, match="no such file"):
        bench.measure_csharp(sims["match3v3"], "no_such.cs", cycles=1)
