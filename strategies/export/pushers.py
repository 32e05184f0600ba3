"""The C# exports of the one-team pushing baselines built on ``strategies/pushing.py`` (``obstacle_racer``,
``relay_runner``):
``pusher.cs.in`` (strike, steer, goto, route_point) with the strategy's body (``<name>.cs.in``), its gains and
constants, and the helpers of ``helpers.cs.in``.

Not guaranteed bit for bit: these policies call XLA's float32 ``sin``/``cos``/``arctan2``/``tan`` (the C
library's ``sinf``/``cosf``/``atan2f``, ``tan`` as ``sinf/cosf``), which differ from the rounded double
functions the C# file uses in the last bit for about 1 % of arguments; a decision changes only when such a
difference crosses a threshold. ``tests/test_export.py`` checks whole matches; moving the policies to
:mod:`urwpg_jax.portable_math` would make them exact."""

from __future__ import annotations

from typing import Any

import numpy as np

from urwpg_jax.csharp.export import CSharpExport, float_array, float_literal

from . import fill, template
from .striker import tables_block


def _gains(params: Any, cls: type) -> dict[str, np.float32]:
    import dataclasses

    g = cls.defaults() if params is None else params
    return {f.name: np.float32(np.asarray(getattr(g, f.name))) for f in dataclasses.fields(cls)}


def _body(name: str, params: Any) -> tuple[dict[str, np.float32], str, str]:
    """(gains, the strategy's C# body, its summary) of pusher strategy ``name``."""
    team = f"urwpg-jax {name}"
    if name == "obstacle_racer":
        from .. import obstacle_racer as R

        body = fill(template("obstacle_racer.cs.in"), TX=float_array([t[0] for t in R.TARGETS]),
                    TZ=float_array([t[1] for t in R.TARGETS]), TEAM=team)
        return (_gains(params, R.RacerGains), body,
                "The parametric obstacle_racer of urwpg-jax (strategies/obstacle_racer.py): ball 0, then ball 1, "
                "each routed round the obstacles and pushed at its target.")
    if name == "relay_runner":
        from .. import relay_runner as R

        routes = np.asarray(R.BALL_ROUTES, np.float32)
        body = fill(template("relay_runner.cs.in"), RX0=float_array(routes[0, :, 0]), RX1=float_array(routes[1, :, 0]),
                    RZ0=float_array(routes[0, :, 1]), RZ1=float_array(routes[1, :, 1]),
                    WX0=float_array(R.WAIT[0, :, 0]), WZ0=float_array(R.WAIT[0, :, 1]),
                    WX1=float_array(R.WAIT[1, :, 0]), WZ1=float_array(R.WAIT[1, :, 1]), TEAM=team)
        return (_gains(params, R.RelayGains), body,
                "The parametric relay_runner of urwpg-jax (strategies/relay_runner.py): the fish of the trip's "
                "parity kicks the ball out of the block's corner and pushes it along its channel route, the "
                "other waits at its point.")
    raise ValueError(f"no pusher export for {name!r}")


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    values, body, summary = _body(name, params)
    source = fill(template("pusher.cs.in"), SUMMARY=summary,
                  GAINS="\n".join(f"        const float {k} = {float_literal(v)};" for k, v in values.items()),
                  MS="100", BODY=body,  # the helpers' default cycle, as the JAX policy calls them
                  HELPERS=fill(template("helpers.cs.in"), TABLES=tables_block()))
    return CSharpExport(source=source, strategy=name,
                        params=tuple(f"{k} = {float_literal(v)}" for k, v in values.items()), origin=origin,
                        notes=("Not guaranteed bit for bit: the JAX policy's float32 sin/cos/atan2/tan are the "
                               "C library's, this file's the rounded double ones (docs/export.md).",))
