"""C# strategy support where Mono is missing, and the protocol's Python side (no Mono needed for either)."""

from __future__ import annotations

import struct

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.csharp import protocol as P  # noqa: N812
from urwpg_jax.csharp import toolchain as T  # noqa: N812


def test_without_mono__loading_a_cs_strategy_says_how_to_install_it(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """No mono/mcs on PATH: a clear MonoNotFoundError (a StrategyLoadError) naming the packages, and the
    urwpg commands print it as a user error (exit 2), not a traceback."""
    from urwpg_jax import cli
    from urwpg_jax.reference.loader import StrategyLoadError, load_strategy

    monkeypatch.setattr(T.shutil, "which", lambda name: None)
    T.toolchain.cache_clear()
    try:
        with pytest.raises(T.MonoNotFoundError, match="apt-get install mono-runtime mono-mcs") as err:
            load_strategy("strategies/csharp/demo_1v1.cs")
        assert isinstance(err.value, StrategyLoadError) and "mono and mcs are not on PATH" in str(err.value)
        assert T.unavailable_reason() is not None
        assert cli.main(["play", "--mission", "match1v1", "strategies/csharp/demo_1v1.cs", "demo_1v1"]) == 2
        assert "urwpg play: error: C# strategies need Mono" in capsys.readouterr().err
    finally:
        T.toolchain.cache_clear()


def test_protocol__mission_bytes_follow_the_schema() -> None:
    """The MISSION payload is the schema's members in order, little-endian, float32 values bit for bit:
    read back by hand here (the host's reader is tested against it in test_csharp.py)."""
    from urwpg_jax.reference.model import (
        Ball,
        Mission,
        MissionCommonPara,
        RoboFish,
        SimEnvironment,
        Team,
        Vector3,
    )

    x = np.float32(0.1)  # not representable in binary: must cross as its float32 bits
    fish = RoboFish(PositionMm=Vector3(x, 0, -x))
    m = Mission(
        CommonPara=MissionCommonPara(Name="水球", TeamCount=1, FishCntPerTeam=1, RemainingCycles=7),
        TeamsRef=[Team(Fishes=[fish])],
        EnvRef=SimEnvironment(Balls=[Ball(RadiusMm=100)]),
        HtMissionVariables={"CompetitionPeriod": "1"},
    )
    b = P.encode_mission(m)
    name = "水球".encode()
    assert struct.unpack_from("<i", b, 0)[0] == len(name) and b[4 : 4 + len(name)] == name
    at = 4 + len(name)
    assert struct.unpack_from("<iiiii", b, at) == (1, 1, 600, 100, 7)  # TeamCount .. RemainingCycles
    at += 20 + 3 + 4 + 4 + 3 + 4  # 3 bools, null Message, DisplayingCycles, 3 bools, IsFieldInnerLinesNeeded
    assert struct.unpack_from("<i", b, at)[0] == 1  # one team
    at += 4 + 4 * 3 + 4 + 1  # FishCount, MyHalfCourt, Score, null Name, IsReady
    assert struct.unpack_from("<i", b, at)[0] == 1  # one fish
    at += 4 + 4 + 6 * 4 + 4 * 4  # HtFishVariables (empty), six int sizes, four floats
    assert struct.unpack_from("<fff", b, at) == (float(x), 0.0, float(-x))
    assert b.endswith(struct.pack("<ii", 1, 17) + b"CompetitionPeriod" + struct.pack("<i", 1) + b"1")
    assert P.frame(P.BYE) == b"\x01\x00\x00\x00\x04"
    assert P.hello("/x.dll") == struct.pack("<IBIIi", 19, P.HELLO, P.MAGIC, P.VERSION, 6) + b"/x.dll"
    assert P.parse_dump("a\tb\nc\td\n") == {"a": "b", "c": "d"}
