"""The simulator <-> strategy host protocol (version 1): frames, and the Mission view as bytes.

Frames, over the host's stdin/stdout: ``[u32 length][u8 type][payload]``, little-endian, ``length`` = 1 +
payload bytes. Strings are ``i32 byte length`` (-1 for null) + UTF-8; floats are IEEE float32 (bit-exact:
a view's float32 values cross unchanged); bools one byte; vectors three float32 (X, Y, Z); lists an ``i32``
count then the items.

==============  =====================================================================================
simulator ->    payload
==============  =====================================================================================
HELLO (1)       u32 magic "URWP", u32 version, str path of the compiled strategy assembly
DECIDE (2)      i32 cycle, i32 teamId, MISSION
ECHO (3)        MISSION (tests: the host answers DUMP, every member it decoded)
BYE (4)         (none): the host exits
==============  =====================================================================================

==============  =====================================================================================
host ->         payload
==============  =====================================================================================
READY (0x81)    u32 version, u8 GetTeamName succeeded, str the name (or the exception's text)
DECISIONS       i32 n (-1: GetDecision returned null), n x (i32 VCode, i32 TCode), i32 microseconds
(0x82)          spent in GetDecision, i32 the cycle echoed
EXCEPTION       str exception type, str message, str full text (with the C# stack trace)
(0x83)
DUMP (0x84)     str "path<TAB>value" lines
ERROR (0x8F)    str message (load failure or protocol error); the host exits
==============  =====================================================================================

MISSION is the Mission view member for member, in the order of :data:`SCHEMA` (the C# reader,
``cs/Host.cs`` ``MissionReader``, reads the same order). Every value is taken from the Python view object
(``getattr(obj, member, default)``): a member the view does not have yet is sent as the original clone's
default, so the Python model can grow without a protocol change. The host computes only what the view has
no member for: ``Field``'s pixel sizes, from the millimetre sizes sent (as on a 1920 x 1080 screen).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

VERSION = 1
MAGIC = 0x50575255  # "URWP" little-endian
HELLO, DECIDE, ECHO, BYE = 1, 2, 3, 4
READY, DECISIONS, EXCEPTION, DUMP, ERROR = 0x81, 0x82, 0x83, 0x84, 0x8F
_ZERO3 = (0.0, 0.0, 0.0)

# Member kinds: i32, f32, bool, str, v3 (Vector3), v3list, f32list, i32list, dec (Decision), map (Hashtable of
# strings), and ("obj", CLASS) / ("list", CLASS) for nested objects.
Kind = Any
# (member, kind, default used when the view object lacks the member)
SCHEMA: dict[str, tuple[tuple[str, Kind, Any], ...]] = {
    "MissionCommonPara": (
        ("Name", "str", ""),
        ("TeamCount", "i32", 2),
        ("FishCntPerTeam", "i32", 1),
        ("TotalSeconds", "i32", 600),
        ("MsPerCycle", "i32", 100),
        ("RemainingCycles", "i32", 0),
        ("IsRunning", "bool", False),
        ("IsPaused", "bool", False),
        ("IsShowDlgNeeded", "bool", False),
        ("Message", "str", None),
        ("DisplayingCycles", "i32", 0),
        ("IsPauseNeeded", "bool", False),
        ("IsExchangedHalfCourt", "bool", False),
        ("IsGoalBlockNeeded", "bool", False),
        ("IsFieldInnerLinesNeeded", "i32", 0),
    ),
    "TeamCommonPara": (
        ("FishCount", "i32", 0),
        ("MyHalfCourt", "i32", 0),
        ("Score", "i32", 0),
        ("Name", "str", None),
        ("IsReady", "bool", False),
    ),
    "RoboFish": (
        ("HtFishVariables", "map", {}),
        ("HeadLength", "i32", 30),
        ("BodyLength", "i32", 160),
        ("BodyWidth", "i32", 45),
        ("TailJointLength1", "i32", 88),
        ("TailJointLength2", "i32", 66),
        ("TailJointLength3", "i32", 55),
        ("TailToBodyAngle1", "f32", 0.0),
        ("TailToBodyAngle2", "f32", 0.0),
        ("TailToBodyAngle3", "f32", 0.0),
        ("InitPhase", "f32", 0.0),
        ("PositionMm", "v3", _ZERO3),
        ("PrePositionMm", "v3", _ZERO3),
        ("BodyDirectionRad", "f32", 0.0),
        ("PreBodyDirectionRad", "f32", 0.0),
        ("VelocityMmPs", "f32", 0.0),
        ("PreVelocityMmPs", "f32", 0.0),
        ("VelocityDirectionRad", "f32", 0.0),
        ("PreVelocityDirectionRad", "f32", 0.0),
        ("AngularVelocityRadPs", "f32", 0.0),
        ("PreAngularVelocityRadPs", "f32", 0.0),
        ("Tactic", "dec", (0, 7)),
        ("PreTactic", "dec", (0, 7)),
        ("TargetTactic", "dec", (0, 7)),
        ("CollisionModelCenterPositionMm", "v3", _ZERO3),
        ("CollisionModelRadiusMm", "i32", 184),
        ("PolygonVertices", "v3list", [_ZERO3] * 7),
        ("CollisionModelBodyCenterPositionMm", "v3", _ZERO3),
        ("CollisionModelBodyRadiusMm", "i32", 80),
        ("CollisionModelTailCenterPositionMm", "v3", _ZERO3),
        ("CollisionModelTailRadiusMm", "i32", 104),
        ("LeftPectoralPolygonVertices", "v3list", [_ZERO3] * 4),
        ("RightPectoralPolygonVertices", "v3list", [_ZERO3] * 4),
        ("BodyPolygonVertices", "v3list", [_ZERO3] * 5),
        ("Tail1PolygonVertices", "v3list", [_ZERO3] * 4),
        ("Tail2PolygonVertices", "v3list", [_ZERO3] * 4),
        ("Tail3PolygonVertices", "v3list", [_ZERO3] * 4),
        ("LeftCaudalFinVertices", "v3list", [_ZERO3] * 3),
        ("RightCaudalFinVertices", "v3list", [_ZERO3] * 3),
        ("TransactionVectorThreshold", "f32list", [0.0] * 4),
        ("PrePolygonVertices", "v3list", [_ZERO3] * 7),
        ("Collision", "i32list", []),
        ("CountDrawing", "i32", 0),
        ("FishBodyRadiusMm", "i32", 83),
    ),
    "Field": (
        ("FieldLengthXMm", "i32", 3000),
        ("FieldLengthZMm", "i32", 2000),
        ("FieldLengthXOriMm", "i32", 3000),
        ("FieldLengthZOriMm", "i32", 2000),
        ("GoalWidthMm", "i32", 400),
        ("GoalDepthMm", "i32", 150),
        ("ForbiddenZoneLengthZMm", "i32", 1000),
        ("ForbiddenZoneLengthXMm", "i32", 400),
        ("CenterCircleRadiusMm", "i32", 500),
        ("OffsetHeightMm", "i32", 1200),
        ("OffsetWidthMm", "i32", 1900),
        ("MovingCircleRadiusMm", "i32", 80),
        ("LeftMm", "i32", -1500),
        ("TopMm", "i32", -1000),
        ("RightMm", "i32", 1500),
        ("BottomMm", "i32", 1000),
        ("BorderLeftTopVertices", "v3list", [_ZERO3] * 4),
        ("BorderLeftBottomVertices", "v3list", [_ZERO3] * 4),
        ("BorderRightTopVertices", "v3list", [_ZERO3] * 4),
        ("BorderRightBottomVertices", "v3list", [_ZERO3] * 4),
        ("IsGoalBlockRegular", "bool", True),
    ),
    "Ball": (
        ("RadiusMm", "i32", 58),
        ("BorderWidthPix", "i32", 0),
        ("PositionMm", "v3", _ZERO3),
        ("PrePositionMm", "v3", _ZERO3),
        ("VelocityMmPs", "f32", 0.0),
        ("PreVelocityMmPs", "f32", 0.0),
        ("VelocityDirectionRad", "f32", 0.0),
        ("PreVelocityDirectionRad", "f32", 0.0),
        ("AngularVelocityRadPs", "f32", 0.0),
        ("PreAngularVelocityRadPs", "f32", 0.0),
        ("Collision", "i32", 0),
        ("PreCollision", "i32", 0),
    ),
    "RoundedObstacle": (
        ("Name", "str", None),
        ("IsDeletionAllowed", "bool", False),
        ("RadiusMm", "i32", 58),
        ("BorderWidthPix", "i32", 0),
        ("PositionMm", "v3", _ZERO3),
    ),
    "RectangularObstacle": (
        ("Name", "str", None),
        ("IsDeletionAllowed", "bool", False),
        ("LengthMm", "i32", 100),
        ("WidthMm", "i32", 100),
        ("DirectionRad", "f32", 0.0),
        ("BorderWidthPix", "i32", 0),
        ("PositionMm", "v3", _ZERO3),
        ("LengthDirectionRad", "f32", 0.0),
        ("CircumcircleRadiusMm", "i32", 0),
        ("PolygonVertices", "v3list", [_ZERO3] * 4),
    ),
    "RectangularDynamic": (
        ("Name", "str", None),
        ("IsDeletionAllowed", "bool", False),
        ("LengthMm", "i32", 100),
        ("WidthMm", "i32", 100),
        ("DirectionRad", "f32", 0.0),
        ("BorderWidthPix", "i32", 0),
        ("PositionMm", "v3", _ZERO3),
        ("PrePositionMm", "v3", _ZERO3),
        ("LengthDirectionRad", "f32", 0.0),
        ("PreLengthDirectionRad", "f32", 0.0),
        ("VelocityMmPs", "f32", 0.0),
        ("PreVelocityMmPs", "f32", 0.0),
        ("VelocityDirectionRad", "f32", 0.0),
        ("PreVelocityDirectionRad", "f32", 0.0),
        ("AngularVelocityRadPs", "f32", 0.0),
        ("PreAngularVelocityRadPs", "f32", 0.0),
        ("CircleTimes", "i32", 0),
        ("TimesCouter", "i32", 0),
        ("Collision", "i32", 0),
        ("PreCollision", "i32", 0),
        ("CircumcircleRadiusMm", "i32", 0),
        ("PolygonVertices", "v3list", [_ZERO3] * 4),
    ),
    "Channel": (
        ("Name", "str", None),
        ("LengthMm", "i32", 100),
        ("WidthMm", "i32", 100),
        ("DirectionRad", "f32", 0.0),
        ("BorderWidthPix", "i32", 0),
        ("PositionMm", "v3", _ZERO3),
        ("LengthDirectionRad", "f32", 0.0),
        ("CircumcircleRadiusMm", "i32", 0),
        ("PolygonVertices", "v3list", [_ZERO3] * 4),
    ),
    "Team": (("Para", ("obj", "TeamCommonPara"), None), ("Fishes", ("list", "RoboFish"), [])),
    "SimEnvironment": (
        ("FieldInfo", ("obj", "Field"), None),
        ("Balls", ("list", "Ball"), []),
        ("ObstaclesRound", ("list", "RoundedObstacle"), []),
        ("ObstaclesRect", ("list", "RectangularObstacle"), []),
        ("DynamicRect", ("list", "RectangularDynamic"), []),
        ("Channels", ("list", "Channel"), []),
        ("HtEnvVariables", "map", {}),
    ),
    "Mission": (
        ("CommonPara", ("obj", "MissionCommonPara"), None),
        ("TeamsRef", ("list", "Team"), []),
        ("EnvRef", ("obj", "SimEnvironment"), None),
        ("HtMissionVariables", "map", {}),
    ),
}


class ProtocolError(RuntimeError):
    """The host sent something that is not a valid reply (a host bug or a corrupted stream)."""


_SCALAR = {"i32": "i", "f32": "f", "bool": "?"}


def _str_part(v: Any) -> tuple[str, tuple[Any, ...]]:
    if v is None:
        return "i", (-1,)
    b = str(v).encode("utf-8")
    return f"i{len(b)}s", (len(b), b)


def _gen_encoder(
    cls: str, encoders: dict[str, Callable[[Any, list[str], list[Any]], None]]
) -> Callable[..., None]:
    """Generate ``enc(obj, fmt, vals)`` for class ``cls`` of :data:`SCHEMA`: appends struct format pieces and
    values, member by member (runs of scalars in one piece). Generated once: a view has ~1000 values."""
    lines = ["def enc(o, F, V):", "    g = getattr"]
    consts: dict[str, Any] = {}
    run_fmt, run_vals = [], []

    def flush() -> None:
        if run_fmt:
            lines.append(f"    F.append({''.join(run_fmt)!r})")
            lines.append(f"    V.extend(({', '.join(run_vals)},))")
            run_fmt.clear()
            run_vals.clear()

    for k, (name, kind, default) in enumerate(SCHEMA[cls]):
        d = f"D{k}"
        consts[d] = default
        get = f"g(o, {name!r}, {d})"
        if isinstance(kind, str) and kind in _SCALAR:
            run_fmt.append(_SCALAR[kind])
            run_vals.append(f"bool({get})" if kind == "bool" else get)
            continue
        if kind == "v3":
            run_fmt.append("fff")
            lines.append(f"    p{k} = {get}")
            lines.append(f"    x{k} = p{k} if p{k}.__class__ is tuple else (p{k}.X, p{k}.Y, p{k}.Z)")
            run_vals.append(f"*x{k}")
            continue
        if kind == "dec":
            run_fmt.append("ii")
            lines.append(f"    p{k} = {get}")
            lines.append(f"    x{k} = p{k} if p{k}.__class__ is tuple else (p{k}.VCode, p{k}.TCode)")
            run_vals.append(f"*x{k}")
            continue
        flush()
        lines.append(f"    v = {get}")
        if kind == "str":
            lines.append("    f, x = STR(v)")
            lines.append("    F.append(f)")
            lines.append("    V.extend(x)")
        elif kind == "v3list":
            lines.append("    F.append('i' + 'fff' * len(v))")
            lines.append("    V.append(len(v))")
            lines.append("    for p in v:")
            lines.append("        V.extend(p if p.__class__ is tuple else (p.X, p.Y, p.Z))")
        elif kind in ("f32list", "i32list"):
            c = "f" if kind == "f32list" else "i"
            lines.append(f"    F.append('i' + {c!r} * len(v))")
            lines.append("    V.append(len(v))")
            lines.append("    V.extend(v)")
        elif kind == "map":
            lines.append("    MAP(v, F, V)")
        elif kind[0] == "obj":
            lines.append(
                f"    if v is None: raise ValueError('mission view: {cls}.{name} is None; the C# "
                f"Mission needs a {kind[1]}')"
            )
            lines.append(f"    ENC[{kind[1]!r}](v, F, V)")
        else:  # ("list", CLASS)
            lines.append("    F.append('i')")
            lines.append("    V.append(len(v))")
            lines.append(f"    e = ENC[{kind[1]!r}]")
            lines.append("    for x in v:")
            lines.append("        e(x, F, V)")
    flush()
    scope: dict[str, Any] = {"STR": _str_part, "MAP": _map, "ENC": encoders, **consts}
    exec("\n".join(lines), scope)  # noqa: S102  (code generated from SCHEMA above, no outside input)
    return scope["enc"]


def _map(m: Mapping[Any, Any] | None, fmt: list[str], vals: list[Any]) -> None:
    items = list((m or {}).items())
    fmt.append("i")
    vals.append(len(items))
    for k, v in items:
        for x in (k, v):
            f, xs = _str_part(None if x is None else str(x))
            fmt.append(f)
            vals.extend(xs)


_ENCODERS: dict[str, Callable[[Any, list[str], list[Any]], None]] = {}
for _cls in SCHEMA:
    _ENCODERS[_cls] = _gen_encoder(_cls, _ENCODERS)


def encode_mission(mission: Any) -> bytes:
    """The MISSION payload of a Mission view (``urwpg_jax.reference.model.Mission`` or anything with the same
    members): every member of :data:`SCHEMA`, taken from the view, float32 values bit for bit."""
    fmt: list[str] = ["<"]
    vals: list[Any] = []
    _ENCODERS["Mission"](mission, fmt, vals)
    return struct.pack("".join(fmt), *vals)


def frame(kind: int, payload: bytes = b"") -> bytes:
    """One frame: length, type, payload."""
    return struct.pack("<IB", len(payload) + 1, kind) + payload


def hello(path: str) -> bytes:
    b = path.encode("utf-8")
    return frame(HELLO, struct.pack(f"<IIi{len(b)}s", MAGIC, VERSION, len(b), b))


def decide(cycle: int, team_id: int, mission: Any) -> bytes:
    return frame(DECIDE, struct.pack("<ii", int(cycle), int(team_id)) + encode_mission(mission))


def echo(mission: Any) -> bytes:
    return frame(ECHO, encode_mission(mission))


class Reader:
    """Parses a reply payload."""

    __slots__ = ("buf", "pos")

    def __init__(self, buf: bytes) -> None:
        self.buf, self.pos = buf, 0

    def i32(self) -> int:
        if self.pos + 4 > len(self.buf):
            raise ProtocolError("reply too short")
        (v,) = struct.unpack_from("<i", self.buf, self.pos)
        self.pos += 4
        return int(v)

    def u8(self) -> int:
        if self.pos >= len(self.buf):
            raise ProtocolError("reply too short")
        v = self.buf[self.pos]
        self.pos += 1
        return int(v)

    def str(self) -> str | None:
        n = self.i32()
        if n < 0:
            return None
        if self.pos + n > len(self.buf):
            raise ProtocolError("reply string runs past the frame")
        s = self.buf[self.pos : self.pos + n].decode("utf-8", errors="replace")
        self.pos += n
        return s

    def codes(self) -> tuple[np.ndarray | None, int, int]:
        """DECISIONS: ((n, 2) int32 codes or None for null, microseconds, cycle)."""
        n = self.i32()
        arr = None
        if n >= 0:
            if self.pos + 8 * n > len(self.buf):
                raise ProtocolError("DECISIONS reply shorter than its count")
            arr = np.frombuffer(self.buf, "<i4", 2 * n, self.pos).reshape(n, 2).astype(np.int32)
            self.pos += 8 * n
        return arr, self.i32(), self.i32()


def expected_dump(mission: Any) -> dict[str, str]:
    """What the host's DUMP should report for ``mission``: ``{path: value}`` of every member the protocol
    carries, in the host's notation (floats as their float32 bits), for field-for-field tests."""
    import base64

    out: dict[str, str] = {}

    def f32(x: Any) -> str:
        return "f" + format(struct.unpack("<I", struct.pack("<f", float(x)))[0], "08x")

    def s(x: Any) -> str:
        return "null" if x is None else "s" + base64.b64encode(str(x).encode("utf-8")).decode()

    def v3(path: str, v: Any) -> None:
        x = v if isinstance(v, tuple) else (v.X, v.Y, v.Z)
        for c, val in zip("XYZ", x, strict=True):
            out[f"{path}.{c}"] = f32(val)

    emit: dict[str, Callable[[str, Any], None]] = {
        "i32": lambda p, v: out.__setitem__(p, f"i{int(v)}"),
        "f32": lambda p, v: out.__setitem__(p, f32(v)),
        "bool": lambda p, v: out.__setitem__(p, "b1" if v else "b0"),
        "str": lambda p, v: out.__setitem__(p, s(v)),
        "v3": v3,
    }

    def walk(path: str, cls: str, obj: Any) -> None:
        for name, kind, default in SCHEMA[cls]:
            v = getattr(obj, name, default)
            p = f"{path}.{name}"
            if isinstance(kind, str) and kind in emit:
                emit[kind](p, v)
            elif kind == "dec":
                vc, tc = v if isinstance(v, tuple) else (v.VCode, v.TCode)
                out[f"{p}.VCode"], out[f"{p}.TCode"] = f"i{int(vc)}", f"i{int(tc)}"
            elif kind == "map":
                m = dict(v or {})
                out[f"{p}.Count"] = f"i{len(m)}"
                for k, val in m.items():
                    key = base64.b64encode(str(k).encode("utf-8")).decode()
                    out[f"{p}[{key}]"] = s(None if val is None else str(val))
            elif kind in ("v3list", "f32list", "i32list"):
                out[f"{p}.Count"] = f"i{len(v)}"
                for i, x in enumerate(v):
                    if kind == "v3list":
                        v3(f"{p}[{i}]", x)
                    elif kind == "f32list":
                        out[f"{p}[{i}]"] = f32(x)
                    else:
                        out[f"{p}[{i}]"] = f"i{int(x)}"
            elif kind[0] == "obj":
                walk(p, kind[1], v)
            else:
                out[f"{p}.Count"] = f"i{len(v)}"
                for i, x in enumerate(v):
                    walk(f"{p}[{i}]", kind[1], x)

    walk("mission", "Mission", mission)
    return out


def parse_dump(text: str) -> dict[str, str]:
    """The host's DUMP text as ``{path: value}``."""
    out = {}
    for line in text.splitlines():
        if "\t" in line:
            k, v = line.split("\t", 1)
            out[k] = v
    return out
