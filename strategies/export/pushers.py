"""The C# exports of the other missions' parametric baselines (``obstacle_racer``,
``relay_runner``, ``pocketer``, ``dribbler``, ``hole_pusher``, ``channel_pusher``, ``synchro_formation``,
``pocket_pusher``, ``rescuer``).

Each is ``pusher.cs.in`` (the class, the strategy's gains as float32 constants, and one C# implementation of
each shared routine: strategies/pushing.py's ``push_plan`` and ``codes``, strategies/striker.py's
``steer_codes`` and ``hull_pose``, the float helpers) with the strategy's body (``<name>.cs.in``: its
constants, its policy memory, ``GetDecision``). The strategies built on :func:`strategies.pushing.strike`
(those whose gains include :data:`strategies.pushing.PUSH_GAINS`) also get ``push_strike.cs.in`` (strike,
steer, goto, route_point) and the helpers of ``helpers.cs.in`` (Dribble).

Bit for bit: every policy here takes its trigonometry from :mod:`urwpg_jax.portable_math` (float64, rounded
to float32), which the C# file computes as ``(float)Math.Sin((double)x)`` etc., and every other float32
operation is mirrored in the same order, so the decisions are the policy's on Mono with glibc
(``tests/test_export.py`` plays whole matches; docs/export.md says what holds elsewhere).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from urwpg_jax.csharp.export import CSharpExport, float_array, float_literal

from . import fill, template
from .striker import tables_block

# strategy -> the mission it exports for (the one it plays), or the missions
MISSIONS: dict[str, str | tuple[str, ...]] = {
    "obstacle_racer": "obstacle_race", "relay_runner": "relay", "pocketer": "snooker",
    "dribbler": "obstacle_dribble", "hole_pusher": "ball_moving", "channel_pusher": "channel_push",
    "synchro_formation": "synchronised_swimming", "pocket_pusher": ("ball_race", "rainbow_ball_race"),
    "rescuer": "rescue"}


def check_mission(mission: Any, name: str | None = None) -> None:
    """Raise ValueError when pusher strategy ``name`` does not export for ``mission`` (it reads that mission's
    ``HtMissionVariables`` and geometry)."""
    if name in MISSIONS:
        allowed = MISSIONS[name]
        allowed = (allowed,) if isinstance(allowed, str) else allowed
        if mission.name not in allowed:
            raise ValueError(f"{name} exports for {' and '.join(allowed)} only, not {mission.name}")


def _gains(params: Any, cls: type) -> dict[str, np.float32]:
    g = (cls.defaults() if hasattr(cls, "defaults") else cls.from_values({})) if params is None else params
    return {f.name: np.float32(np.asarray(getattr(g, f.name))) for f in dataclasses.fields(cls)}


def _body(name: str, params: Any, mission: Any) -> tuple[dict[str, np.float32], str, str]:
    """(gains, the strategy's C# body, its summary) of pusher strategy ``name`` for ``mission``."""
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
    if name == "pocketer":
        from .. import pocketer as P

        body = fill(template("pocketer.cs.in"), PX=float_array(P.POCKETS[:, 0]),
                    PZ=float_array(P.POCKETS[:, 1]), TEAM=team)
        return (_gains(params, P.PocketGains), body,
                "The parametric pocketer of urwpg-jax (strategies/pocketer.py) for 水球斯诺克: a red, then a "
                "colour, each pushed into its nearest pocket.")
    if name == "dribbler":
        from .. import dribbler as D

        body = fill(template("dribbler.cs.in"), RX=float_array(D.BALL_ROUTE[:, 0]),
                    RZ=float_array(D.BALL_ROUTE[:, 1]), RAD_TO_DEG=float_literal(np.float32(180 / np.pi)), TEAM=team)
        return (_gains(params, D.DribblerGains), body,
                "The parametric dribbler of urwpg-jax (strategies/dribbler.py) for 带球避障: from contact to "
                "contact along the walls, then the ball pushed home along its route.")
    if name == "hole_pusher":
        from urwpg_jax.missions.ball_moving import hole_positions

        from .. import hole_pusher as H

        holes, park = hole_positions(), np.asarray(H.PARK, np.float32)
        body = fill(template("hole_pusher.cs.in"), HX=float_array(holes[:, 0]), HZ=float_array(holes[:, 1]),
                    PARKX=float_array(park[:, 0]), PARKZ=float_array(park[:, 1]),
                    SNAP=float_literal(np.float32(H.BALL_SNAP_MM)), TEAM=team)
        return (_gains(params, H.PusherGains), body,
                "The parametric hole_pusher of urwpg-jax (strategies/hole_pusher.py) for 水中搬运: each fish "
                "pushes balls, one at a time, over their holes.")
    if name == "channel_pusher":
        from .. import channel_pusher as C

        body = fill(template("channel_pusher.cs.in"), WALLX=float_array(C.WALL_X),
                    GAPSIGN=float_array(C.GAP_SIGN),
                    GOALX=float_literal(np.float32(C.GOAL[0])), GOALZ=float_literal(np.float32(C.GOAL[1])),
                    FIELDX=float_literal(np.float32(1500)), FIELDZ=float_literal(np.float32(1000)), TEAM=team)
        return (_gains(params, C.ChannelGains), body,
                "The parametric channel_pusher of urwpg-jax (strategies/channel_pusher.py) for 协作过孔: the "
                "ball led through the three gaps into the goal, both fish touching it in every stage.")
    if name == "synchro_formation":
        from .. import synchro_formation as S

        body = fill(template("synchro_formation.cs.in"), SLOT_STEP=float_literal(np.float32(2 * np.pi / 9)),
                    TEAM=team)
        return (_gains(params, S.FormationGains), body,
                "The parametric synchro_formation of urwpg-jax (strategies/synchro_formation.py) for 花样游泳: "
                "fish 1-9 hold the slots of a rotating ring.")
    if name == "pocket_pusher":
        from urwpg_jax.missions import ball_race, rainbow_ball_race

        from .. import pocket_pusher as P

        rainbow = mission.name == "rainbow_ball_race"
        values = rainbow_ball_race.BALL_VALUES if rainbow else ball_race.BALL_RACE_WEIGHTS

        def lit(v: float) -> str:
            return float_literal(np.float32(v))

        body = fill(template("pocket_pusher.cs.in"),
                    RADII=float_array(np.asarray(mission.ball_radii, np.float32)),
                    VALUES=float_array(np.asarray(values, np.float32)), RAINBOW=str(rainbow).lower(),
                    WALL_X=lit(P.WALL_X), WALL_HALF_Z=lit(P.WALL_HALF_Z), BLOCK_TOP=lit(P.BLOCK_TOP),
                    POCKET_U0=lit(P.POCKET_U[0]), POCKET_U1=lit(P.POCKET_U[1]), POCKET_W=lit(P.POCKET_W),
                    FIELD_HALF_X=lit(P.FIELD_HALF_X), FIELD_HALF_Z=lit(P.FIELD_HALF_Z), OUT_U=lit(P.OUT_U),
                    FISH_REACH=lit(P.FISH_REACH_MM), SLOT_U=lit(P.WALL_X + 15), TOP_LANE_U=lit(P.WALL_X - 150),
                    LANE_FLOOR=lit(P.BLOCK_TOP + 5), STUCK_W=lit(P.BLOCK_TOP + 40),
                    WALL_REACH_Z=lit(P.WALL_HALF_Z + 30.0), TEAM=team)  # round_walls' margin
        return (_gains(params, P.PocketGains), body,
                f"The parametric pocket_pusher of urwpg-jax (strategies/pocket_pusher.py) for "
                f"{mission.name}: each fish carries a ball along its route (out, lane, descent, in) into the "
                "own pocket.")
    if name == "rescuer":
        from .. import rescuer as R

        x0, x1, z0, z1 = (float_literal(np.float32(v)) for v in R.ZONE)
        body = fill(template("rescuer.cs.in"), GATESX=float_array(np.asarray(R.GATES_X, np.float32)),
                    ZONE_X0=x0, ZONE_X1=x1, ZONE_Z0=z0, ZONE_Z1=z1,
                    FACE_MM=float_literal(np.float32(R.FACE_MM)),
                    MID_END_MM=float_literal(np.float32(R.MID_END_MM)), TEAM=team)
        return (_gains(params, R.RescueGains), body,
                "The parametric rescuer of urwpg-jax (strategies/rescuer.py) for 急速救援: on the left half "
                "fish j pushes ball j through the wall gates into the zone; on the right half the team holds "
                "still.")
    raise ValueError(f"no pusher export for {name!r}")


def export(name: str, mission: Any, params: Any = None, origin: str | None = None) -> CSharpExport:
    check_mission(mission, name)
    if name == "synchro_formation" and mission.fish_per_team != 10:
        raise ValueError(f"synchro_formation exports for 10 fish (its slots are 2 pi / 9 apart), not "
                         f"{mission.fish_per_team}")
    values, body, summary = _body(name, params, mission)
    from ..pushing import PUSH_GAINS

    strike = set(PUSH_GAINS) <= set(values)  # built on pushing.strike / goto: those routines and Dribble
    source = fill(template("pusher.cs.in"), SUMMARY=summary,
                  GAINS="\n".join(f"        const float {k} = {float_literal(v)};" for k, v in values.items()),
                  MS="100", BODY=body,  # the helpers' default cycle, as the JAX policy calls them
                  STRIKE=template("push_strike.cs.in") if strike else "",
                  HELPERS=fill(template("helpers.cs.in"), TABLES=tables_block()) if strike else "")
    return CSharpExport(source=source, strategy=name,
                        params=tuple(f"{k} = {float_literal(v)}" for k, v in values.items()), origin=origin)
