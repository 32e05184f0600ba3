"""The C# export of the parametric striker (``strategies/striker.py``): ``striker.cs.in`` with the gains, the
mission's team size, roles, FOUL3 zones and target limits, and the gear tables filled in as float32
constants. The file carries its own PoseToPose and Dribble (``helpers.cs.in``): the striker tunes
PoseToPose's phase-2 radius ratio and passes Dribble fractional VCodes and cycles, which the original's
``Helpers.PoseToPose(ref Decision, RoboFish, Vector3, float, float, float, int, ref int)`` and
``Helpers.Dribble(..., int VCode1, int VCode2, int cycles, int msPerCycle, bool flag)`` do not take."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from urwpg_jax.csharp.export import CSharpExport, float_array, float_literal
from urwpg_jax.params import Tables

from .. import striker as S
from . import fill, template


def gains_values(params: Any) -> dict[str, np.float32]:
    """name -> float32 value of every striker gain, in the order of ``StrikerGains``."""
    g = S.default_gains() if params is None else params
    return {f.name: np.float32(np.asarray(getattr(g, f.name))) for f in dataclasses.fields(S.StrikerGains)}


def tables_block() -> str:
    t = Tables.default()
    ind = " " * 12
    return (f"        static readonly float[] VTable = {{\n{ind}{float_array(t.v_table, 8, ind)} }};\n"
            f"        static readonly float[] TTable = {{\n{ind}{float_array(t.t_table, 8, ind)} }};")


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    field = mission.params.field
    f = mission.fish_per_team
    values = gains_values(params)
    gains = "\n".join(f"        const float {k} = {float_literal(v)};" for k, v in values.items())
    lo, hi = S.zones(f, field)
    lx, lz = np.float32(field.length_x / 2), np.float32(field.length_z / 2)
    xmax = lx - np.float32(field.goal_depth + S.WALL_MARGIN_MM)
    mission_block = "\n".join([
        f"        const int FishPerTeam = {f};",
        f"        static readonly int[] Roles = {{ {', '.join(str(int(r)) for r in S.roles(f))} }};   "
        "// 0 striker, 1 supporter, 2 defender",
        f"        static readonly float[] ZoneLo = {{ {float_array(lo, 8)} }};",
        f"        static readonly float[] ZoneHi = {{ {float_array(hi, 8)} }};",
        f"        const float HalfX = {float_literal(lx)};   // the opponent goal line, |x| [mm]",
        f"        const float ClampXMax = {float_literal(xmax)};   // targets: |x| up to the goal blocks' faces",
        f"        const float ClampZMin = {float_literal(-lz + np.float32(S.WALL_MARGIN_MM))};",
        f"        const float ClampZMax = {float_literal(lz - np.float32(S.WALL_MARGIN_MM))};",
    ])
    team = "urwpg-jax striker" if origin is None else "urwpg-jax striker (tuned)"
    source = fill(template("striker.cs.in"), GAINS=gains, MISSION=mission_block, TEAM=team,
                  HELPERS=fill(template("helpers.cs.in"), TABLES=tables_block()))
    return CSharpExport(source=source, strategy="striker",
                        params=tuple(f"{k} = {float_literal(v)}" for k, v in values.items()), origin=origin)
