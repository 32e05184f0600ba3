"""水球斯诺克 (``Match/MatchSnooker.cs``, ``MatchSnooker``): 1 team x 1 fish, 10 balls (reds 0-5, colours 6
yellow, 7 green, 8 brown, 9 pink), 4 rectangles that leave six pockets on the 4500 x 3000 pool (no goals,
:data:`~urwpg_jax.params.FIELD_4500_NO_GOALS`).

Pool (+Z down; rectangles 2025 x 150 along the top and bottom walls)::

    x=-2250 -2100          -75  75            2100  2250
      |pocket|=====obs1=====|pock|=====obs2=====|pocket|  z=-1500..-1350
      |                                                |
      |   o8 (-1104,-368)                               |
      |  F (-1104,0) o7 (-736,0) o6 (-368,0)   reds: triangle at x 368..569
      |   o9 (-1104,368)                                |
      |pocket|=====obs3=====|pock|=====obs4=====|pocket|  z=1350..1500

A ball is in a pocket when z <= -1408 (top) or z >= 1408 (bottom) with x in (-2192, -2158), |x| <= 17 or
[2158, 2192] (``_*Holl*`` fields). One pocketed ball is handled per cycle, the first by id
(``SnookerHandler``). Validity (``IsGoaledNotDisallowed``): the first pot must be a red; while reds are left a
pot must alternate red / colour ((id - 5.5)(last - 5.5) < 0); with no red left the colours must go in order
6, 7, 8, 9. Every pot (valid or not) becomes the last one. A valid red scores 1 and is parked outside the pool
(x = -2158 + (5 + 2k) R, z = -+1587, k the count of reds in top / bottom pockets) and its bit of
``BallsInFieldFlag`` cleared; a valid colour scores id - 4 and is re-spotted while reds are left (its bit
kept), else parked at x = 2158 - (5 + 2k) R and its bit cleared. An invalid red goes to (2192, 0) (top
pocket) or (-2192, 0) (bottom); an invalid colour is re-spotted. Placements move the position only (the
ball's speed is kept). A parked ball is not removed: the next cycle's ball-border test puts it back at the
wall (z = -+1432) like any ball. Game over when every ball is down (``BallsInFieldFlag == 0``:
``IsRunning = false``); at time-up the original shows a message box each cycle at RemainingCycles <= 0 but
leaves ``IsRunning`` to the server's loop (one cycle at -1). Every game-over message box sets
``IsPauseNeeded``; the disallowed-ball dialog is a plain ``MessageBox`` (no pause).
HtMissionVariables: ``{"BallsInFieldFlag": str(flag)}`` (1023 at the start).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec
from ..match_state import MatchState
from ..params import FIELD_4500_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import message_box
from ..state import F32, I32
from .base import Mission

GREEN = "#008000"
ALL_IN_FIELD = 0x03FF
RED_BITS = 0x003F
BALL_COLORS = ("#ff0000",) * 6 + ("#ffff00", "#008000", "#a52a2a", "#ffc0cb")  # ColorBorder of each ball


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SnookerRules:
    """The referee's private fields (names as the original's).

    Attributes:
      flag: () int32 ``BallsInFieldFlag`` (bit i: ball i still counts as on the table).
      last: () int32 ``LastGoaledBallId`` (-1 before the first pot).
      remaining: () int32 ``RemainingCycles`` at the last valid pot.
      red_top, red_bottom, color_top, color_bottom: () int32 balls parked per side (``*GoaledTopHolls`` ...).
      fouls: (1,) int32 disallowed pots so far (a statistic).
    """

    flag: jax.Array
    last: jax.Array
    remaining: jax.Array
    red_top: jax.Array
    red_bottom: jax.Array
    color_top: jax.Array
    color_bottom: jax.Array
    fouls: jax.Array

    def replace(self, **changes: jax.Array) -> SnookerRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> SnookerRules:
        z = jnp.zeros((), I32)
        return SnookerRules(flag=jnp.asarray(ALL_IN_FIELD, I32), last=jnp.asarray(-1, I32), remaining=z,
                            red_top=z, red_bottom=z, color_top=z, color_bottom=z, fouls=jnp.zeros((1,), I32))


def rules_from_private(pv: dict[str, Any]) -> SnookerRules:
    """:class:`SnookerRules` from the original's private fields by name (a recorded row's ``pv``)."""
    i = lambda k: jnp.asarray(pv[k], I32)  # noqa: E731
    return SnookerRules(flag=i("BallsInFieldFlag"), last=i("LastGoaledBallId"),
                        remaining=i("RemainingCycles"), red_top=i("RedBallsGoaledTopHolls"),
                        red_bottom=i("RedBallsGoaledBottomHolls"), color_top=i("ColorBallsGoaledTopHolls"),
                        color_bottom=i("ColorBallsGoaledBottomHolls"), fouls=jnp.zeros((1,), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class Snooker(Mission):
    """水球斯诺克. HtMissionVariables: ``{"BallsInFieldFlag": str(flag)}``."""

    class_name: ClassVar[str] = "MatchSnooker"
    menu_name: ClassVar[str] = "水球斯诺克"
    default_field: ClassVar[FieldGeometry] = FIELD_4500_NO_GOALS
    measure_name: ClassVar[str] = "score (red 1, colours 2-5)"
    plays_past_time_up: ClassVar[bool] = True  # time-up leaves IsRunning set (module docstring)

    # ------------------------------------------------------------------------------------------ geometry
    @property
    def obstacles(self) -> Obstacles:
        """``ResetObstacles``: four (L - 3 GoalDepth) / 2 x GoalDepth rectangles along the top and bottom."""
        fd = self.field
        length = (fd.length_x - 3 * fd.goal_depth) / 2
        x = (length + fd.goal_depth) / 2
        zt, zb = fd.top + fd.goal_depth // 2, fd.bottom - fd.goal_depth // 2
        w = fd.goal_depth
        corners = ((-1, zt), (1, zt), (-1, zb), (1, zb))
        return Obstacles.from_specs(tuple(RectSpec(f"obs{i + 1}", sx * x, z, int(length), w, color=GREEN)
                                          for i, (sx, z) in enumerate(corners)))

    def holes(self) -> dict[str, int]:
        """``ResetCoordinates``: the pocket limits [mm] (int)."""
        fd, r = self.field, self.ball_radii[0]
        return {"top_z": fd.top + fd.goal_depth - r, "bottom_z": fd.bottom - fd.goal_depth + r,
                "left_xl": fd.left + r, "left_xr": fd.left + fd.goal_depth - r,
                "mid_xl": -fd.goal_depth // 2 + r, "mid_xr": fd.goal_depth // 2 - r,
                "right_xl": fd.right - fd.goal_depth + r, "right_xr": fd.right - r}

    def spots(self) -> np.ndarray:
        """(10, 2) float32 ``ResetBalls``: the reds' triangle and the colours' spots (multiples of the fish's
        ``CollisionModelRadiusMm`` = 184)."""
        c, r = self.params.fish.root_radius, self.ball_radii[0]
        f = np.float32
        s3 = f(np.sqrt(3.0))
        x1 = f(c * 2) + f(r) * s3
        x2 = f(c * 2) + f(r * 2) * s3
        return np.array([[c * 2, 0], [x1, r], [x1, -r], [x2, 2 * r], [x2, 0], [x2, -2 * r],
                         [-c * 2, 0], [-c * 4, 0], [-c * 6, -c * 2], [-c * 6, c * 2]], np.float32)

    # ------------------------------------------------------------------------------------------ the cycle
    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: the fish at (-6 x 184, 0) facing 0, the balls on their spots, flag 1023."""
        del key
        c = self.params.fish.root_radius
        return self.initial_state(np.float32([[-c * 6, 0]]), np.float32([0]), SnookerRules.zeros(),
                                  ball_pos=self.spots())

    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules``: SnookerHandler (at most one pocketed ball), GameOverHandler."""
        fd, r = self.field, self.ball_radii[0]
        h = self.holes()
        rl = state.rules
        pos = state.balls.pos
        x, z = pos[:, 0], pos[:, 1]
        in_x = (((x < F32(h["left_xr"])) & (x > F32(h["left_xl"]))) | (jnp.abs(x) <= F32(h["mid_xr"]))
                | ((x >= F32(h["right_xl"])) & (x <= F32(h["right_xr"]))))
        top = (z <= F32(h["top_z"])) & in_x
        pocketed = top | ((z >= F32(h["bottom_z"])) & in_x)
        any_pot = jnp.any(pocketed)
        k = jnp.argmax(pocketed).astype(I32)  # the first pocketed ball by id
        is_top = top[k]
        red = k <= 5
        reds_left = (rl.flag & RED_BITS) > 0
        # IsGoaledNotDisallowed
        alternate = (k.astype(F32) - F32(5.5)) * (rl.last.astype(F32) - F32(5.5)) < 0  # exact in float32
        order = jnp.where(rl.flag == 0x03C0, k == 6, jnp.where(rl.flag == 0x0380, k == 7,
                          jnp.where(rl.flag == 0x0300, k == 8, jnp.where(rl.flag == 0x0200, k == 9, False))))
        valid = jnp.where(rl.last == -1, red, jnp.where(reds_left, alternate, order))
        clear = valid & (red | ~reds_left)
        flag = jnp.where(clear, rl.flag & ~(jnp.asarray(1, I32) << k), rl.flag)
        gain = jnp.where(red, 1, k - 4)
        score = state.scores[0] + jnp.where(valid, gain, 0)
        # where the ball goes (GoaledHollHandler)
        reds_after = (flag & RED_BITS) > 0
        top_z, bot_z = F32(fd.top - int(1.5 * r)), F32(fd.bottom + int(1.5 * r))
        red_n = jnp.where(is_top, rl.red_top, rl.red_bottom)
        col_n = jnp.where(is_top, rl.color_top, rl.color_bottom)
        park_z = jnp.where(is_top, top_z, bot_z)
        red_park = jnp.stack([(h["left_xr"] + (5 + 2 * red_n) * r).astype(F32), park_z])
        col_park = jnp.stack([(h["right_xl"] - (5 + 2 * col_n) * r).astype(F32), park_z])
        spot = jnp.asarray(self.spots(), F32)[k]
        bad_red = jnp.where(is_top, jnp.asarray([fd.right - r, 0], F32), jnp.asarray([fd.left + r, 0], F32))
        to = jnp.where(valid, jnp.where(red, red_park, jnp.where(reds_after, spot, col_park)),
                       jnp.where(red, bad_red, spot))
        new_pos = jnp.where(any_pot & (jnp.arange(pos.shape[0]) == k)[:, None], to[None], pos)
        parked_red = any_pot & valid & red
        parked_col = any_pot & valid & ~red & ~reds_after
        rules = rl.replace(
            flag=jnp.where(any_pot, flag, rl.flag).astype(I32),
            last=jnp.where(any_pot, k, rl.last).astype(I32),
            remaining=jnp.where(any_pot & valid, state.remaining_cycles, rl.remaining).astype(I32),
            red_top=rl.red_top + (parked_red & is_top).astype(I32),
            red_bottom=rl.red_bottom + (parked_red & ~is_top).astype(I32),
            color_top=rl.color_top + (parked_col & is_top).astype(I32),
            color_bottom=rl.color_bottom + (parked_col & ~is_top).astype(I32),
            fouls=rl.fouls + (any_pot & ~valid).astype(I32))
        s = state.replace(balls=state.balls.replace(pos=new_pos), rules=rules,
                          scores=jnp.where(any_pot, score, state.scores[0])[None].astype(I32))
        # GameOverHandler: all balls down ends the match; time-up only shows the box
        cleared = rules.flag == 0
        s = message_box(s, cleared | (s.remaining_cycles <= 0))
        return s.replace(done=s.done | cleared)

    def pocket_centres(self) -> np.ndarray:
        """(6, 2) float32 [mm] the middle of each pocket's mouth (:meth:`holes`), for :meth:`progress`."""
        h = self.holes()
        xs = ((h["left_xl"] + h["left_xr"]) / 2, 0.0, (h["right_xl"] + h["right_xr"]) / 2)
        return np.array([[x, z] for z in (h["top_z"], h["bottom_z"]) for x in xs], np.float32)

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1] (:mod:`urwpg_jax.rules.shaping`): 0.8 x the closeness to its nearest pocket
        of the best-placed ball that may be potted next (a red first and after a colour, a colour after a red
        while reds are left, then the colours in order) + 0.2 x the fish's approach to those balls; 1 once
        the table is cleared."""
        scale = shaping.diagonal(self.field)
        rl = state.rules
        ids = jnp.arange(self.num_balls, dtype=I32)
        on_table = ((rl.flag >> ids) & 1) > 0
        red = ids <= 5
        reds_left = (rl.flag & RED_BITS) > 0
        colour_due = reds_left & (rl.last >= 0) & (rl.last <= 5)
        lowest = ids == jnp.argmax(on_table)
        nxt = on_table & jnp.where(reds_left, jnp.where(colour_due, ~red, red), lowest)
        pockets = jnp.asarray(self.pocket_centres())
        c = jnp.max(shaping.closeness(state.balls.pos[:, None, :], pockets[None], scale), axis=1)  # (10,)
        best = jnp.max(jnp.where(nxt, c, F32(0)))
        value = shaping.blend(best, shaping.approach(state.fish.pos, state.balls.pos, nxt, scale))
        return jnp.where(rl.flag == 0, F32(1), value)[None]

    # ------------------------------------------------------------------------------------ what others read
    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"BallsInFieldFlag": str(int(state.rules.flag))}

    def public_info(self, state: MatchState) -> Any:
        """() int32 ``BallsInFieldFlag``."""
        return state.rules.flag

    def info_from_variables(self, variables: dict[str, str]) -> Any:
        return jnp.asarray(int(variables["BallsInFieldFlag"]), I32)

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        h, fd = self.holes(), self.field
        s["balls"] = [{"radius": r, "color": "#000000", "border": c}
                      for r, c in zip(self.ball_radii, BALL_COLORS, strict=True)]
        s["zones"] = [{"kind": "polygon", "label": "pocket", "color": "#9fc5e8",
                       "vertices": [[x0, z0], [x1, z0], [x1, z1], [x0, z1]]}
                      for x0, x1 in ((h["left_xl"], h["left_xr"]), (-h["mid_xr"], h["mid_xr"]),
                                     (h["right_xl"], h["right_xr"]))
                      for z0, z1 in ((fd.top, h["top_z"]), (h["bottom_z"], fd.bottom))]
        s["teams"] = [{"color": "#ff0000", "name": "Team1"}]
        return s
