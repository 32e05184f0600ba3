"""The C# export of the parametric 生存挑战 strategy (``strategies/survival_hunter.py``):
``pusher.cs.in`` (the shared steering routines) with the body ``survival_hunter.cs.in``, the gains, the pool's half sizes, the parking line and the gaps past the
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


SUMMARY = ("The parametric survival_hunter of urwpg-jax (strategies/survival_hunter.py) for 生存挑战: attacking, "
           "fish 0 hunts the nearest prey not yet caught (through the gaps past the squares on x = 0); defending, "
           "fish 0 blocks between the hunter and the most threatened fish, fish 1-3 flee once the hunter is near.")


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
    body = fill(template("survival_hunter.cs.in"), HALF_X=float_literal(np.float32(field.length_x / 2)),
                HALF_Z=float_literal(np.float32(field.length_z / 2)), PARKED_Z=float_literal(H.PARKED_Z),
                GAPS_Z=float_array(H.GAPS_Z), TEAM=team)
    source = fill(template("pusher.cs.in"), SUMMARY=SUMMARY, MS="100", BODY=body, STRIKE="", HELPERS="",
                  GAINS="\n".join(f"        const float {k} = {float_literal(v)};" for k, v in values.items()))
    return CSharpExport(source=source, strategy=name,
                        params=tuple(f"{k} = {float_literal(v)}" for k, v in values.items()), origin=origin)
