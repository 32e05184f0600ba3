"""带球接力 (``Match/SpeedRelayWithBallIn12Meter.cs``, ``SpeedRelayWithBallIn12Meter``): 1 team x 2 fish, one
ball, 3 rectangular obstacles on the 3000 x 2000 pool (no goals,
:data:`~urwpg_jax.params.FIELD_3000_NO_GOALS`).

Pool (+Z down)::

    x=-1500      -750     -200  0  200      750      1500
      +------------------------------------------------+ z=-1000
      |        upper channel (z < -658 is fish 1's foul)|
      |            +==========obs1==========+           | z=-600..-375
      | F0 (-1135,0)      +--obs2--+           F1 (1135,0)
      |     [ left zone ] |        | [ right zone ]     | zones: 0 < |x| < 692, |z| < 317
      |            +==========obs3==========+           | z=375..600
      |        lower channel (z > 658 is fish 0's foul) |
      +------------------------------------------------+ z=+1000
      ball at (-268, -317)

Four one-way trips (``HandleSingleTripTask``), each a ball position test: trips 1 and 3 end with the ball in
the right zone (0 < x < 692, |z| < 317), trips 2 and 4 in the left zone (-692 < x < 0); each trip is a point
(``Para.Score`` = trips) and records RemainingCycles. Fouls: fish 0 in the lower channel (|x| < 692,
z > 658) goes back to (-1180, 0) facing 0, fish 1 in the upper one (z < -658) to (1180, 0) facing pi (position
and heading only); in trips 2 and 4 the ball in the upper channel goes back to (268, -317), in trip 3 the ball
in the lower channel to (-268, -317) (position only; its speed is kept); each foul shows a message box.
Game over after the fourth trip (``IsRunning = false``). At time-up the original only shows a plain
``MessageBox`` (no ``IsRunning = false``): the server's loop stops after the cycle at RemainingCycles -1.
HtMissionVariables: ``{"FinishedSingleTripCount": "0".."4"}``. The constructor's TotalSeconds 300 is replaced
by the server's menu time (``SetMissionCommonPara``), so the default here is the menu's.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec
from ..match_state import MatchState
from ..params import FIELD_3000_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import PI_F, message_box
from ..state import F32, I32
from .base import Mission

GREEN = "#008000"


def _rects(fd: FieldGeometry) -> tuple[RectSpec, ...]:
    """``ResetObstacles``: two channel walls and the centre block (sizes from the field, Convert.ToInt32)."""
    d, w = fd.goal_depth, fd.goal_width
    wall = int(round(fd.length_x - d * 2 - w * 1.5 * 2))
    thick = int(round(d * 1.5))
    return (RectSpec("obs1", 0.0, float(np.float32(fd.top + w + d * 1.5 / 2)), wall, thick, color=GREEN),
            RectSpec("obs2", 0.0, 0.0, w, int(round(fd.length_z - d * 1.5 * 2 - w * 2)), color=GREEN),
            RectSpec("obs3", 0.0, float(np.float32(fd.bottom - w - d * 1.5 / 2)), wall, thick, color=GREEN))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RelayRules:
    """The referee's private fields.

    Attributes:
      trips: () int32 ``FinishedSingleTripCount`` (0-4).
      trip_remaining: (4,) int32 ``FinishedSingleTripTime``: RemainingCycles when each trip ended.
      fouls: (1,) int32 fouls so far (a statistic).
    """

    trips: jax.Array
    trip_remaining: jax.Array
    fouls: jax.Array

    def replace(self, **changes: jax.Array) -> RelayRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> RelayRules:
        return RelayRules(trips=jnp.zeros((), I32), trip_remaining=jnp.zeros((4,), I32),
                          fouls=jnp.zeros((1,), I32))


def rules_from_private(pv: dict[str, Any]) -> RelayRules:
    """:class:`RelayRules` from the original's private fields by name (a recorded row's ``pv``)."""
    return RelayRules(trips=jnp.asarray(pv["FinishedSingleTripCount"], I32),
                      trip_remaining=jnp.asarray(pv["FinishedSingleTripTime"], I32),
                      fouls=jnp.zeros((1,), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class Relay(Mission):
    """带球接力. HtMissionVariables: ``{"FinishedSingleTripCount": str(trips)}``."""

    class_name: ClassVar[str] = "SpeedRelayWithBallIn12Meter"
    menu_name: ClassVar[str] = "带球接力"
    default_field: ClassVar[FieldGeometry] = FIELD_3000_NO_GOALS
    measure_name: ClassVar[str] = "one-way trips (0-4; + the fraction of time left at the fourth)"
    plays_past_time_up: ClassVar[bool] = True  # time-up leaves IsRunning set (module docstring)

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(_rects(self.field))

    def zone_x(self) -> float:
        """692: ``Right - GoalDepth - 1.5 GoalWidth - R`` (C# double)."""
        fd = self.field
        return fd.right - fd.goal_depth - 1.5 * fd.goal_width - self.ball_radii[0]

    def zone_z(self) -> float:
        """317: ``|Bottom - GoalWidth - 1.5 GoalDepth - R|``."""
        fd = self.field
        return abs(fd.bottom - fd.goal_width - fd.goal_depth * 1.5 - self.ball_radii[0])

    def ball_home(self, sign: int) -> tuple[float, float]:
        """Where a ball foul puts the ball: (sign (GoalWidth/2 + R + 10), Top + GoalWidth + 1.5 GoalDepth
        + R)."""
        fd, r = self.field, self.ball_radii[0]
        return (float(sign * (fd.goal_width // 2 + r) + sign * np.float32(10.0)),
                float(np.float32(fd.top + fd.goal_width + fd.goal_depth * 1.5 + r)))

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: fish 0 at (Left + 2 BL + BW, 0) facing 0, fish 1 mirrored facing -pi, the ball at
        (-268, -317), all at rest (VDir 0)."""
        del key
        fd, g = self.field, self.params.fish
        x = fd.left + g.body_length * 2 + g.body_width
        return self.initial_state(np.float32([[x, 0], [-x, 0]]), np.float32([0, -PI_F]), RelayRules.zeros(),
                                  ball_pos=np.float32([self.ball_home(-1)]))

    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules``: trips, foul 1 (fish in the wrong channel), foul 2 (ball), game over."""
        fd, g = self.field, self.params.fish
        rad = self.ball_radii[0]
        zx, zz = F32(self.zone_x()), F32(self.zone_z())
        r = state.rules
        ball = state.balls.pos[0]
        in_right = (ball[0] > 0) & (ball[0] < zx) & (jnp.abs(ball[1]) < zz)
        in_left = (ball[0] < 0) & (ball[0] > -zx) & (jnp.abs(ball[1]) < zz)
        done_trip = jnp.where(r.trips % 2 == 0, in_right, in_left) & (r.trips < 4)
        trips = jnp.where(done_trip, r.trips + 1, r.trips).astype(I32)
        slot = jnp.arange(4) == r.trips
        trip_rem = jnp.where(done_trip & slot, state.remaining_cycles, r.trip_remaining).astype(I32)
        scores = jnp.where(done_trip, trips, state.scores[0])[None].astype(I32)
        s = state.replace(scores=scores)
        # FoulType1Handler: each fish in the other fish's channel goes back to its start
        pos, th = s.fish.pos, s.fish.theta
        low, up = F32(fd.bottom - fd.goal_width + rad), F32(fd.top + fd.goal_width - rad)
        foul0 = (jnp.abs(pos[0, 0]) < zx) & (pos[0, 1] > low)
        foul1 = (jnp.abs(pos[1, 0]) < zx) & (pos[1, 1] < up)
        back = F32(fd.left + g.body_length * 2)
        pos = pos.at[0].set(jnp.where(foul0, jnp.stack([back, F32(0)]), pos[0]))
        th = th.at[0].set(jnp.where(foul0, F32(0), th[0]))
        pos = pos.at[1].set(jnp.where(foul1, jnp.stack([-back, F32(0)]), pos[1]))
        th = th.at[1].set(jnp.where(foul1, PI_F, th[1]))
        s = message_box(s.replace(fish=s.fish.replace(pos=pos, theta=th)), foul0 | foul1)
        # FoulType2Handler: the ball in the channel it must not use in this trip
        bpos = s.balls.pos[0]
        odd = (trips == 1) | (trips == 3)
        ball_up = odd & (jnp.abs(bpos[0]) < zx) & (bpos[1] < up)
        ball_low = (trips == 2) & (jnp.abs(bpos[0]) < zx) & (bpos[1] > low)
        bpos = jnp.where(ball_up, jnp.asarray(self.ball_home(1), F32), bpos)
        bpos = jnp.where(ball_low, jnp.asarray(self.ball_home(-1), F32), bpos)
        s = message_box(s.replace(balls=s.balls.replace(pos=s.balls.pos.at[0].set(bpos))), ball_up | ball_low)
        fouls = r.fouls + (foul0.astype(I32) + foul1.astype(I32) + ball_up.astype(I32) + ball_low.astype(I32))
        # GameOverHandler: four trips end the match (time-up leaves IsRunning to the server's loop)
        return s.replace(done=s.done | (trips == 4),
                         rules=r.replace(trips=trips, trip_remaining=trip_rem, fouls=fouls))

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"FinishedSingleTripCount": str(int(state.rules.trips))}

    def public_info(self, state: MatchState) -> Any:
        """() int32 the trips finished (``FinishedSingleTripCount``)."""
        return state.rules.trips

    def info_from_variables(self, variables: dict[str, str]) -> Any:
        return jnp.asarray(int(variables["FinishedSingleTripCount"]), I32)

    def measure(self, state: MatchState) -> jax.Array:
        r = state.rules
        left = r.trip_remaining[3].astype(F32) / F32(self.total_cycles)
        return (r.trips.astype(F32) + jnp.where(r.trips == 4, left, F32(0)))[None]

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1] (:mod:`urwpg_jax.rules.shaping`): (trips + the current trip's progress) / 4,
        the trip's being 0.8 x the ball's closeness to the zone it must reach (the right one in trips 1 and 3,
        the left one in 2 and 4) + 0.2 x the nearer fish's approach to the ball."""
        scale = shaping.diagonal(self.field)
        trips = state.rules.trips
        zone = jnp.stack([jnp.where(trips % 2 == 0, F32(self.zone_x() / 2), F32(-self.zone_x() / 2)), F32(0)])
        ball = state.balls.pos[0]
        near = jnp.max(shaping.closeness(state.fish.pos, ball, scale))
        return shaping.staged(trips, shaping.blend(shaping.closeness(ball, zone, scale), near), 4)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        zx, zz = self.zone_x(), self.zone_z()
        s["balls"] = [{"radius": r, "color": "#ffc0cb"} for r in self.ball_radii]
        s["zones"] = [{"kind": "polygon", "label": label, "color": "#9fc5e8",
                       "vertices": [[x0, -zz], [x1, -zz], [x1, zz], [x0, zz]]}
                      for label, x0, x1 in (("left zone (trips 2, 4)", -zx, 0.0),
                                            ("right zone (trips 1, 3)", 0.0, zx))]
        s["teams"] = [{"color": "#ff0000", "name": "Team1"}]
        return s
