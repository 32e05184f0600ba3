"""The original's object model, with its member names, so that a C# strategy ports line by line.

``GetDecision(Mission mission, int teamId)`` in URWPGSim2D receives a clone of the server's ``Mission``
(developer guide Table 4-1; spec 8). These classes carry the same members, spelt as in the C# source
(``CommonPara.MsPerCycle``, ``TeamsRef[t].Fishes[i].PositionMm.X``, ...), so a port reads like the original:

    t = mission.TeamsRef[teamId]
    b = mission.EnvRef.Balls[0]
    flag = 1 if t.Para.MyHalfCourt == HalfCourt.LEFT else -1

Float members are NumPy float32 scalars, as C# ``float``: arithmetic between them stays in float32, as in
the original, while ``math`` functions compute in double, as ``Math.Cos`` does. Integer members are ``int``.

Differences from C#, by necessity:
  * ``Vector3`` and ``Decision`` are C# *structs* (copied on assignment); here they are objects, so
    ``p = fish.PositionMm; p.X += 1`` also moves ``fish.PositionMm``. Copy with ``p = fish.PositionMm.copy()``
    (or ``Vector3(fish.PositionMm)``) where the C# code relies on the copy. Each strategy receives a fresh
    clone every cycle, so such writes never reach the simulation.
  * ``ref`` arguments of the helpers become return values (see :mod:`urwpg_jax.reference.helpers`).
  * ``HtMissionVariables`` is a ``dict`` of strings (``Convert.ToInt32(h["CompetitionPeriod"])`` becomes
    ``int(h["CompetitionPeriod"])``).
The guide's older names ``MsPerPeriod`` and ``RemainingPeriods`` are aliases of ``MsPerCycle`` and
``RemainingCycles``.
"""
# The member names below are the C# names of the original on purpose (line-by-line ports).
# ruff: noqa: N801, N802, N803, N806, N815

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Iterable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

F32 = np.float32


def _f32(x: Any) -> np.float32:
    return np.float32(x)


class Vector3:
    """``Microsoft.Xna.Framework.Vector3``: a point or vector in mm, [X, Y, Z] float32; the field uses X and Z
    (Y is always 0). ``+Z`` points down the screen.

    Supports ``+``, ``-``, unary ``-``, ``* scalar``, ``/ scalar``, ``==`` and the XNA methods ``Length()``,
    ``LengthSquared()``, ``Normalize()`` (in place, on an instance; or ``Vector3.Normalize(v)`` returns a
    copy), ``Vector3.Distance(a, b)``, ``Vector3.DistanceSquared(a, b)``, ``Vector3.Dot(a, b)``.
    """

    __slots__ = ("X", "Y", "Z")

    def __init__(self, X: Any = 0.0, Y: Any = 0.0, Z: Any = 0.0) -> None:
        if isinstance(X, Vector3):  # copy constructor
            X, Y, Z = X.X, X.Y, X.Z
        object.__setattr__(self, "X", F32(X))
        object.__setattr__(self, "Y", F32(Y))
        object.__setattr__(self, "Z", F32(Z))

    def __setattr__(self, name: str, value: Any) -> None:  # keep components float32, as XNA's floats
        object.__setattr__(self, name, F32(value))

    def copy(self) -> Vector3:
        """A copy (what C# struct assignment does)."""
        return Vector3(self.X, self.Y, self.Z)

    def __repr__(self) -> str:
        return f"Vector3({float(self.X)!r}, {float(self.Y)!r}, {float(self.Z)!r})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Vector3):
            return NotImplemented
        return bool(self.X == other.X and self.Y == other.Y and self.Z == other.Z)

    def __hash__(self) -> int:
        return hash((float(self.X), float(self.Y), float(self.Z)))

    def __add__(self, o: Vector3) -> Vector3:
        return Vector3(self.X + o.X, self.Y + o.Y, self.Z + o.Z)

    def __sub__(self, o: Vector3) -> Vector3:
        return Vector3(self.X - o.X, self.Y - o.Y, self.Z - o.Z)

    def __neg__(self) -> Vector3:
        return Vector3(-self.X, -self.Y, -self.Z)

    def __mul__(self, k: Any) -> Vector3:
        if isinstance(k, Vector3):  # XNA's component-wise Vector3 * Vector3
            return Vector3(self.X * k.X, self.Y * k.Y, self.Z * k.Z)
        k = F32(k)
        return Vector3(self.X * k, self.Y * k, self.Z * k)

    __rmul__ = __mul__

    def __truediv__(self, k: Any) -> Vector3:
        # XNA's Vector3 / float multiplies by the reciprocal (1f / k).
        r = F32(1) / F32(k)
        return Vector3(self.X * r, self.Y * r, self.Z * r)

    def Length(self) -> np.float32:
        """``(float)Math.Sqrt(X*X + Y*Y + Z*Z)``."""
        return F32(math.sqrt(float(self.X * self.X + self.Y * self.Y + self.Z * self.Z)))

    def LengthSquared(self) -> np.float32:
        return F32(self.X * self.X + self.Y * self.Y + self.Z * self.Z)

    def _normalize_in_place(self) -> None:
        n = self.Length()
        r = F32(1) / n
        self.X, self.Y, self.Z = self.X * r, self.Y * r, self.Z * r

    @staticmethod
    def Distance(a: Vector3, b: Vector3) -> np.float32:
        return (a - b).Length()

    @staticmethod
    def DistanceSquared(a: Vector3, b: Vector3) -> np.float32:
        return (a - b).LengthSquared()

    @staticmethod
    def Dot(a: Vector3, b: Vector3) -> np.float32:
        return F32(a.X * b.X + a.Y * b.Y + a.Z * b.Z)

    @property
    def xz(self) -> tuple[float, float]:
        """(X, Z) as Python floats (a convenience, not in XNA)."""
        return float(self.X), float(self.Z)


class _Normalize:
    """``v.Normalize()`` normalises v in place; ``Vector3.Normalize(v)`` returns a normalised copy (XNA)."""

    def __get__(self, obj: Vector3 | None, owner: type) -> Any:
        if obj is None:
            def normalized(v: Vector3) -> Vector3:
                c = v.copy()
                c._normalize_in_place()
                return c
            return normalized
        return obj._normalize_in_place


Vector3.Normalize = _Normalize()  # type: ignore[attr-defined]


class MathHelper:
    """``Microsoft.Xna.Framework.MathHelper`` (float32, as XNA)."""

    Pi = F32(math.pi)
    TwoPi = F32(2 * math.pi)
    PiOver2 = F32(math.pi / 2)
    PiOver4 = F32(math.pi / 4)

    @staticmethod
    def ToRadians(degrees: Any) -> np.float32:
        """``degrees * 0.0174532924f``: XNA multiplies in float32 (its shipped IL), not in double."""
        return F32(F32(degrees) * F32(0.0174532924))

    @staticmethod
    def ToDegrees(radians: Any) -> np.float32:
        """``radians * 57.2957764f``: XNA multiplies in float32 (its shipped IL)."""
        return F32(F32(radians) * F32(57.2957764))

    @staticmethod
    def WrapAngle(angle: Any) -> np.float32:
        """The angle in (-pi, pi]: ``Math.IEEERemainder(angle, 2pi)`` then a +-2pi fix-up, in float32."""
        a = float(F32(angle))
        two_pi = 6.2831854820251465
        q = a / two_pi
        r = F32(a - two_pi * _round_half_even(q))
        if r <= F32(-3.14159274):
            r = F32(r + F32(6.28318548))
        elif r > F32(3.14159274):
            r = F32(r - F32(6.28318548))
        return r

    @staticmethod
    def Clamp(value: Any, lo: Any, hi: Any) -> Any:
        return hi if value > hi else lo if value < lo else value

    @staticmethod
    def Min(a: Any, b: Any) -> Any:
        return a if a < b else b

    @staticmethod
    def Max(a: Any, b: Any) -> Any:
        return a if a > b else b

    @staticmethod
    def Distance(a: Any, b: Any) -> np.float32:
        return F32(abs(F32(a) - F32(b)))

    @staticmethod
    def Lerp(a: Any, b: Any, amount: Any) -> np.float32:
        return F32(F32(a) + (F32(b) - F32(a)) * F32(amount))


def _round_half_even(x: float) -> float:
    return float(np.round(x))  # NumPy rounds half to even, as Math.IEEERemainder's quotient


class xna:
    """``using xna = Microsoft.Xna.Framework;``: write ``xna.Vector3(...)``, ``xna.MathHelper.ToRadians``."""

    Vector3 = Vector3
    MathHelper = MathHelper


@dataclasses.dataclass
class Decision:
    """``URWPGSim2D.Common.Decision``: one fish's gears. ``VCode`` 0..15 (0 stops, 15 fastest), ``TCode``
    0..15 (0 sharpest left, 7 straight, 15 sharpest right). The default is the C# struct default, V0/T0."""

    VCode: int = 0
    TCode: int = 0

    def copy(self) -> Decision:
        return Decision(self.VCode, self.TCode)


class HalfCourt(enum.IntEnum):
    """``URWPGSim2D.Common.HalfCourt``."""

    LEFT = 0
    RIGHT = 1


class CollisionType(enum.IntEnum):
    """``URWPGSim2D.Common.CollisionType`` (the clone handed to strategies has empty collision lists)."""

    NONE = 0
    FISH_FISH = 1
    FISH_BALL = 2
    FISH_POOL = 3
    FISH_OBSTACLE = 4
    FISH_CHANNEL = 5
    BALL_POOL = 6
    BALL_OBSTACLE = 7
    BALL_CHANNEL = 8


def _vlist(n: int) -> list[Vector3]:
    return [Vector3() for _ in range(n)]


@dataclasses.dataclass(eq=False)
class RoboFish:
    """``URWPGSim2D.Common.RoboFish`` as cloned for a strategy (``RoboFish.Clone``).

    Pose and motion (mm, rad, mm/s, rad/s; float32): ``PositionMm`` (centre of the body rectangle),
    ``BodyDirectionRad`` in (-pi, pi], ``VelocityMmPs``, ``VelocityDirectionRad``, ``AngularVelocityRadPs``.
    Geometry (int mm, from config.xml): ``BodyLength`` 160, ``BodyWidth`` 45, ``HeadLength`` 30,
    ``TailJointLength1..3`` 88/66/55, ``CollisionModelRadiusMm`` 184, ``CollisionModelBodyRadiusMm`` 80,
    ``CollisionModelTailRadiusMm`` 104, ``FishBodyRadiusMm`` 83. Polygons (lists of Vector3):
    ``PolygonVertices`` (7; ``[0]`` is the head tip), ``BodyPolygonVertices`` (5),
    ``Left/RightPectoralPolygonVertices``
    (4), ``Tail1/2/3PolygonVertices`` (4), ``Left/RightCaudalFinVertices`` (3), and the bounding-circle
    centres ``CollisionModel{,Body,Tail}CenterPositionMm``. ``TailToBodyAngle1..3`` [rad].

    As in the original clone, ``Tactic``/``PreTactic``/``TargetTactic`` are the defaults (V0/T7), not the
    fish's gears, ``Collision`` is empty and the ``Pre*`` members are zero.
    """

    PositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    BodyDirectionRad: np.float32 = F32(0)
    VelocityMmPs: np.float32 = F32(0)
    VelocityDirectionRad: np.float32 = F32(0)
    AngularVelocityRadPs: np.float32 = F32(0)
    BodyLength: int = 160
    BodyWidth: int = 45
    HeadLength: int = 30
    TailJointLength1: int = 88
    TailJointLength2: int = 66
    TailJointLength3: int = 55
    TailToBodyAngle1: np.float32 = F32(0)
    TailToBodyAngle2: np.float32 = F32(0)
    TailToBodyAngle3: np.float32 = F32(0)
    InitPhase: np.float32 = F32(0)
    CollisionModelRadiusMm: int = 184
    CollisionModelBodyRadiusMm: int = 80
    CollisionModelTailRadiusMm: int = 104
    FishBodyRadiusMm: int = 83
    CollisionModelCenterPositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    CollisionModelBodyCenterPositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    CollisionModelTailCenterPositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    PolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(7))
    BodyPolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(5))
    LeftPectoralPolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    RightPectoralPolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    Tail1PolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    Tail2PolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    Tail3PolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    LeftCaudalFinVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(3))
    RightCaudalFinVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(3))
    PrePositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    PreBodyDirectionRad: np.float32 = F32(0)
    PreVelocityMmPs: np.float32 = F32(0)
    PreVelocityDirectionRad: np.float32 = F32(0)
    PreAngularVelocityRadPs: np.float32 = F32(0)
    Tactic: Decision = dataclasses.field(default_factory=lambda: Decision(0, 7))
    PreTactic: Decision = dataclasses.field(default_factory=lambda: Decision(0, 7))
    TargetTactic: Decision = dataclasses.field(default_factory=lambda: Decision(0, 7))
    Collision: list[CollisionType] = dataclasses.field(default_factory=list)
    HtFishVariables: dict[str, str] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class TeamCommonPara:
    """``TeamCommonPara``: ``FishCount``, ``MyHalfCourt`` (HalfCourt.LEFT/RIGHT), ``Score``, ``Name``."""

    FishCount: int = 0
    MyHalfCourt: HalfCourt = HalfCourt.LEFT
    Score: int = 0
    Name: str = ""
    IsReady: bool = False  # the clone's default: TeamCommonPara.CopyTo does not copy it


@dataclasses.dataclass(eq=False)
class Team:
    """``Team<RoboFish>``: ``Para`` and ``Fishes`` (in fish order)."""

    Para: TeamCommonPara = dataclasses.field(default_factory=TeamCommonPara)
    Fishes: list[RoboFish] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class MissionCommonPara:
    """``MissionCommonPara``: ``Name``, ``TeamCount``, ``FishCntPerTeam``, ``TotalSeconds``, ``MsPerCycle``,
    ``RemainingCycles``, ``IsExchangedHalfCourt`` and the run flags. ``MsPerPeriod`` / ``RemainingPeriods``
    are the developer guide's names for ``MsPerCycle`` / ``RemainingCycles``."""

    Name: str = ""
    TeamCount: int = 2
    FishCntPerTeam: int = 1
    TotalSeconds: int = 600
    MsPerCycle: int = 100
    RemainingCycles: int = 0
    IsRunning: bool = True
    IsPaused: bool = False
    IsPauseNeeded: bool = False
    IsExchangedHalfCourt: bool = False
    IsGoalBlockNeeded: bool = False  # the clone's default: MissionCommonPara.Clone does not copy it

    @property
    def MsPerPeriod(self) -> int:
        return self.MsPerCycle

    @property
    def RemainingPeriods(self) -> int:
        return self.RemainingCycles


@dataclasses.dataclass
class Field:
    """``Field`` (``EnvRef.FieldInfo``), int mm: ``FieldLengthXMm``, ``FieldLengthZMm``, ``GoalDepthMm``,
    ``GoalWidthMm``, ``ForbiddenZoneLengthXMm``, ``ForbiddenZoneLengthZMm``, ``CenterCircleRadiusMm``,
    ``MovingCircleRadiusMm``, ``LeftMm``, ``RightMm``, ``TopMm``, ``BottomMm``; the goal-block vertices
    ``Border{Left,Right}{Top,Bottom}Vertices`` (4 Vector3 each)."""

    FieldLengthXMm: int = 3000
    FieldLengthZMm: int = 2000
    GoalDepthMm: int = 150
    GoalWidthMm: int = 400
    ForbiddenZoneLengthXMm: int = 400
    ForbiddenZoneLengthZMm: int = 1000
    CenterCircleRadiusMm: int = 500
    MovingCircleRadiusMm: int = 80
    LeftMm: int = -1500
    RightMm: int = 1500
    TopMm: int = -1000
    BottomMm: int = 1000
    BorderLeftTopVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    BorderLeftBottomVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    BorderRightTopVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    BorderRightBottomVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))


@dataclasses.dataclass(eq=False)
class Ball:
    """``Ball`` (``EnvRef.Balls[i]``): ``PositionMm``, ``RadiusMm`` (int, 58), ``VelocityMmPs``,
    ``VelocityDirectionRad``, ``AngularVelocityRadPs`` (never used by the original)."""

    PositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    RadiusMm: int = 58
    VelocityMmPs: np.float32 = F32(0)
    VelocityDirectionRad: np.float32 = F32(0)
    AngularVelocityRadPs: np.float32 = F32(0)
    PrePositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    PreVelocityMmPs: np.float32 = F32(0)
    PreVelocityDirectionRad: np.float32 = F32(0)
    Collision: CollisionType = CollisionType.NONE


@dataclasses.dataclass(eq=False)
class RectangularObstacle:
    """``RectangularObstacle`` (``EnvRef.ObstaclesRect[i]``): ``PositionMm`` (centre), ``LengthMm``,
    ``WidthMm``, ``DirectionRad`` (length direction), ``PolygonVertices`` (4), ``CircumcircleRadiusMm``."""

    PositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    LengthMm: int = 0
    WidthMm: int = 0
    DirectionRad: np.float32 = F32(0)
    PolygonVertices: list[Vector3] = dataclasses.field(default_factory=lambda: _vlist(4))
    CircumcircleRadiusMm: int = 0
    Name: str = ""


@dataclasses.dataclass(eq=False)
class RoundedObstacle:
    """``RoundedObstacle`` (``EnvRef.ObstaclesRound[i]``): ``PositionMm`` (centre), ``RadiusMm``."""

    PositionMm: Vector3 = dataclasses.field(default_factory=Vector3)
    RadiusMm: int = 0
    Name: str = ""


@dataclasses.dataclass(eq=False)
class SimEnvironment:
    """``SimEnvironment`` (``mission.EnvRef``): ``FieldInfo``, ``Balls``, ``ObstaclesRect``,
    ``ObstaclesRound``, ``Channels`` (always empty here)."""

    FieldInfo: Field = dataclasses.field(default_factory=Field)
    Balls: list[Ball] = dataclasses.field(default_factory=list)
    ObstaclesRect: list[RectangularObstacle] = dataclasses.field(default_factory=list)
    ObstaclesRound: list[RoundedObstacle] = dataclasses.field(default_factory=list)
    Channels: list[Any] = dataclasses.field(default_factory=list)
    HtEnvVariables: dict[str, str] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(eq=False)
class Mission:
    """``URWPGSim2D.Common.Mission`` as handed to ``GetDecision``: ``CommonPara``, ``TeamsRef`` (teams in
    TeamsRef order: index 0 is the LEFT team after the half-court exchange too), ``EnvRef``,
    ``HtMissionVariables``."""

    CommonPara: MissionCommonPara = dataclasses.field(default_factory=MissionCommonPara)
    TeamsRef: list[Team] = dataclasses.field(default_factory=list)
    EnvRef: SimEnvironment = dataclasses.field(default_factory=SimEnvironment)
    HtMissionVariables: dict[str, str] = dataclasses.field(default_factory=dict)

    def Clone(self) -> Mission:
        """A deep copy (``Mission.Clone``)."""
        import copy

        return copy.deepcopy(self)


@runtime_checkable
class IStrategy(Protocol):
    """``URWPGSim2D.StrategyLoader.IStrategy``: what a strategy class implements.

    ``GetDecision(mission, teamId)`` returns one :class:`Decision` per fish (``FishCntPerTeam`` of them, in
    fish order) for ``mission.TeamsRef[teamId]``. It is called once per cycle; the decisions take effect in
    the next cycle. The object lives for the whole match, so it may keep state in its attributes.
    """

    def GetTeamName(self) -> str: ...

    def GetDecision(self, mission: Mission, teamId: int) -> Sequence[Decision]: ...


def decisions_array(decisions: Iterable[Any]) -> np.ndarray:
    """A strategy's returned decisions as an (F, 2) array [VCode, TCode], without validating the values.

    Accepts :class:`Decision` objects (or anything with ``VCode``/``TCode``), ``(VCode, TCode)`` pairs, or an
    (F, 2) array. Raises ``TypeError`` for anything else.
    """
    if isinstance(decisions, np.ndarray):
        return decisions
    rows = []
    for i, d in enumerate(decisions):
        if hasattr(d, "VCode") and hasattr(d, "TCode"):
            rows.append((d.VCode, d.TCode))
        elif isinstance(d, Sequence) and not isinstance(d, str) and len(d) == 2:
            rows.append((d[0], d[1]))
        else:
            raise TypeError(f"decision [{i}] is a {type(d).__name__}; return Decision objects (VCode, TCode)")
    if not rows:
        return np.zeros((0, 2), np.int64)
    try:
        return np.asarray(rows)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"decisions are not numbers: {rows!r}") from exc
