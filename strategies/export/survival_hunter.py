"""The C# export of the parametric 生存挑战 strategy (``strategies/survival_hunter.py``):
``survival_hunter.cs.in`` with the gains, the pool's half sizes, the parking line and the gaps past the
squares filled in as float32 constants. It mirrors the policy operation by operation (float32, the trig of
:mod:`urwpg_jax.portable_math`), so its decisions are the policy's bit for bit; the caught flags come from the
mission's ``HtMissionVariables`` (``Is{Red,Yellow}Fish{2,3,4}Caught``) as in the policy's ``obs.info``."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from urwpg_jax.csharp.export import CSharpExport, float_array, float_literal

from .. import survival_hunter as H
from . import fill, template


def check_mission(mission: Any) -> None:
    """Raise ValueError unless ``mission`` is 生存挑战 (the strategy reads its caught flags)."""
    if mission.name != "survival":
        raise ValueError(f"survival_hunter exports for survival only, not {mission.name}")


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    check_mission(mission)
    g = H.default_gains() if params is None else params
    values = {f.name: np.float32(np.asarray(getattr(g, f.name))) for f in dataclasses.fields(H.HunterGains)}
    field = mission.params.field
    team = "urwpg-jax survival_hunter" if origin is None else "urwpg-jax survival_hunter (tuned)"
    source = fill(template("survival_hunter.cs.in"),
                  GAINS="\n".join(f"        const float {k} = {float_literal(v)};" for k, v in values.items()),
                  HALF_X=float_literal(np.float32(field.length_x / 2)),
                  HALF_Z=float_literal(np.float32(field.length_z / 2)),
                  PARKED_Z=float_literal(H.PARKED_Z), GAPS_Z=float_array(H.GAPS_Z), TEAM=team)
    return CSharpExport(source=source, strategy=name,
                        params=tuple(f"{k} = {float_literal(v)}" for k, v in values.items()), origin=origin)
