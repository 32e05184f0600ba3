"""水中搬运 (``Match/Match1V1Moving.cs``): one team of 2 fish carries 6 balls into 6 holes, 3000 x 2000 pool.

Field: the 3000 x 2000 pool without goal blocks (``IsGoalBlockNeeded`` false: the blocks are drawn off the
pool, :data:`~urwpg_jax.params.FIELD_3000_NO_GOALS`). No obstacles.

Placement (deterministic, ``ResetTeamsAndFishes`` / ``ResetBalls``): fish 0 at (Left + 3 BL, +3 BW) =
(-1020, 135), fish 1 at (-1020, -135), both facing 0; the balls (r 58) in a triangle, ball
``(i-1) i / 2 + j - 1`` (row i = 1..3, j = 1..i) at (160 (i + 3), -2 r (i - 1) + 4 r (j - 1)):

    ball 0 (640, 0); balls 1, 2 (800, -/+116); balls 3, 4, 5 (960, -232 / 0 / +232)

Holes (``CalHol``, ``MovingCircleRadius`` = 80 mm, a field of the mission, not the config's): hole ``l`` of
row i, j at (-(3 i - 3) 80, -2 (i - 1) 80 + 4 (j - 1) 80), the same triangle mirrored and spread:

    hole 0 (0, 0); holes 1, 2 (-240, -/+160); holes 3, 4, 5 (-480, -320 / 0 / +320)

Rules (``ProcessControlRules``: ``ScoreCalculationHandler``, ``GameOverHandler``, ``UpdateHtMissionVariables``):

- Ball k scores once, the first cycle its centre is within 22 mm of hole k: ``(dx*dx + dz*dz) < 484`` in
  float32 (``!(dist >= 484.00)``; only ball k counts for hole k). Its ``scores[k]`` becomes 1 and
  ``ustime[k]``/``lasttime`` the ``RemainingCycles`` of that cycle; a message box is shown. The balls stay where
  they are (a ball pushed on through its hole still counts).
- ``Para.Score`` = the number of balls scored.
- Game over: ``RemainingCycles == 0`` shows the "Time Over" box; a score of 6 shows the "Congratulations" box
  and sets ``RemainingCycles = 0``. The original never sets ``IsRunning`` false here. At time-up its server's
  loop plays one more cycle, at ``RemainingCycles`` -1 (balls can still go in), and stops; the engine does the
  same (:func:`urwpg_jax.engine.after_collisions`), as in 带球接力 and 水球斯诺克. After the sixth ball the
  original loops for ever (the box resets the clock to 0 every cycle); we end the match (``done``) in that
  cycle. The box's ``IsPauseNeeded`` makes ``Draw`` straighten the tails (recorded in mission_moving_600, at
  RemainingCycles 0), and the cycle that ends the match keeps them straight.

HtMissionVariables: ``"Ball0InHole"`` .. ``"Ball5InHole"``, C# ints boxed in the Hashtable, so a strategy sees
"0" / "1". :meth:`Match1V1Moving.public_info` gives them as a (6,) int32 array.

Exceptions: none of the original's step throws in this mission (no ``can_abort``; no exception in the
recorded runs).

Measure: balls in holes (0..6), plus a tie-break in [0, 1): the fraction of the match left when the last ball
went in (``lasttime``, the original's "Last Goal time"), so a faster team ranks higher at the same count.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..match_state import MatchState
from ..ops import where
from ..params import FIELD_3000_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import message_box
from ..state import F32, I32
from .base import Mission

NUM_BALLS = 6
MOVING_CIRCLE_RADIUS = 80  # Match1V1Moving.MovingCircleRadius (its own field; the config's value is also 80)
HOLE_RADIUS_SQ = 484.0  # IsBallInHole: dist >= 484.00 is "not in" (22 mm)


def hole_positions(radius: int = MOVING_CIRCLE_RADIUS) -> np.ndarray:
    """(6, 2) float32 [mm] the holes of ``CalHol`` (row i = 1..3, j = 1..i, index i(i-1)/2 + j - 1)."""
    out = np.zeros((NUM_BALLS, 2), np.float32)
    for i in range(1, 4):
        for j in range(1, i + 1):
            out[i * (i - 1) // 2 + j - 1] = (-(i * 3 - 3) * radius,
                                             -(i - 1) * 2 * radius + 4 * (j - 1) * radius)
    return out


def ball_start_positions(ball_radius: int) -> np.ndarray:
    """(6, 2) float32 [mm] the balls of ``ResetBalls`` (160 f (i + 3), -r (i - 1) 2 + (j - 1) r 4)."""
    out = np.zeros((NUM_BALLS, 2), np.float32)
    r = ball_radius
    for i in range(1, 4):
        for j in range(1, i + 1):
            out[(i - 1) * i // 2 + j - 1] = (np.float32(160) * np.float32(i + 3),
                                             -r * (i - 1) * 2 + (j - 1) * r * 4)
    return out


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class MovingRules:
    """The mission's counters (``Match1V1Moving`` private fields).

    Attributes:
      in_hole: (6,) int32 ``scores[k]``: 1 once ball k has been in hole k.
      in_hole_remaining: (6,) int32 ``ustime[k]``: ``RemainingCycles`` when ball k went in (0 before).
      last_remaining: () int32 ``lasttime``: ``RemainingCycles`` when the last ball went in (0 before).
    """

    in_hole: jax.Array
    in_hole_remaining: jax.Array
    last_remaining: jax.Array

    def replace(self, **changes: jax.Array) -> MovingRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> MovingRules:
        z = jnp.zeros((NUM_BALLS,), I32)
        return MovingRules(in_hole=z, in_hole_remaining=z, last_remaining=jnp.zeros((), I32))


def straighten_tails(state: MatchState, when: jax.Array) -> MatchState:
    """Tails straight where ``when``: what the original's ``Draw`` does on a message-box cycle while the match
    still runs (the engine keeps the rules' tails on the cycle that ends the match)."""
    fish = state.fish
    return state.replace(fish=fish.replace(tail=where(when, jnp.zeros_like(fish.tail), fish.tail)))


@dataclasses.dataclass(frozen=True, eq=False)
class Match1V1Moving(Mission):
    """水中搬运 (see the module docstring). One team (``num_teams=1``) of 2 fish, 6 balls."""

    class_name: ClassVar[str] = "Match1V1Moving"
    menu_name: ClassVar[str] = "水中搬运"
    default_field: ClassVar[FieldGeometry] = FIELD_3000_NO_GOALS
    measure_name: ClassVar[str] = "balls in holes"
    plays_past_time_up: ClassVar[bool] = True  # time-up leaves IsRunning set (module docstring)

    num_teams: int = 1

    @property
    def holes(self) -> np.ndarray:
        """(6, 2) float32 [mm] hole k of ball k."""
        return hole_positions()

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: fish at (Left + 3 BL, +-3 BW) facing 0, the ball triangle, counters 0."""
        del key  # deterministic placement
        fd, g = self.field, self.params.fish
        x0 = fd.left + 3 * g.body_length
        pos = np.array([[x0, 3 * g.body_width], [x0, -3 * g.body_width]], np.float32)
        return self.initial_state(pos, np.zeros(2, np.float32), MovingRules.zeros(),
                                  ball_start_positions(self.params.ball_radius))

    def apply_rules(self, state: MatchState) -> MatchState:
        """``ScoreCalculationHandler`` then ``GameOverHandler`` (see the module docstring)."""
        r = state.rules
        d = state.balls.pos - jnp.asarray(self.holes)  # ball k against hole k only
        inside = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] < F32(HOLE_RADIUS_SQ)
        new = inside & (r.in_hole == 0)
        rem = state.remaining_cycles
        in_hole = where(new, 1, r.in_hole).astype(I32)
        r = r.replace(in_hole=in_hole, in_hole_remaining=where(new, rem, r.in_hole_remaining).astype(I32),
                      last_remaining=where(jnp.any(new), rem, r.last_remaining).astype(I32))
        score = jnp.sum(in_hole).astype(I32)
        state = message_box(state.replace(rules=r, scores=score[None]), jnp.any(new))
        # GameOverHandler: the time-over box at 0, the 6-ball box (and the clock to 0) at a full score.
        all_in = score == NUM_BALLS
        state = message_box(state, (state.remaining_cycles == 0) | all_in)
        rem = where(all_in, 0, state.remaining_cycles).astype(I32)
        # Time-up leaves IsRunning set: the engine plays the server's one cycle at RemainingCycles -1. A full
        # score would loop for ever in the original (the clock reset to 0 every cycle): we end the match there.
        state = state.replace(remaining_cycles=rem, done=state.done | all_in)
        return straighten_tails(state, all_in)

    # ---------------------------------------------------------------------------------- what others read
    def mission_variables(self, state: MatchState) -> dict[str, str]:
        h = np.asarray(state.rules.in_hole)
        return {f"Ball{k}InHole": str(int(h[k])) for k in range(NUM_BALLS)}

    def public_info(self, state: MatchState) -> jax.Array:
        """(6,) int32 ``Ball{k}InHole``."""
        return state.rules.in_hole

    def info_from_variables(self, variables: dict[str, str]) -> jax.Array:
        return jnp.asarray([int(variables[f"Ball{k}InHole"]) for k in range(NUM_BALLS)], I32)

    def measure(self, state: MatchState) -> jax.Array:
        """(1,) float32 balls in holes + the fraction of the match left when the last one went in (0 for a ball
        in the cycle after time-up, at RemainingCycles -1)."""
        n = jnp.sum(state.rules.in_hole).astype(F32)
        frac = jnp.maximum(state.rules.last_remaining, 0).astype(F32) / F32(self.total_cycles + 1)
        return (n + where(n > 0, frac, F32(0)))[None]

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1], a dense signal for shaped search losses (:mod:`urwpg_jax.rules.shaping`):
        0.8 x how close the balls are to their own holes (the mean closeness) + 0.2 x how close each fish is to
        its nearest ball not yet in a hole (so a learner that has not touched a ball yet still has a slope)."""
        scale = shaping.diagonal(self.params.field)
        balls = jnp.mean(shaping.closeness(state.balls.pos, jnp.asarray(self.holes), scale))
        near = shaping.approach(state.fish.pos, state.balls.pos, state.rules.in_hole == 0, scale)
        return shaping.blend(balls, near)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        s["balls"] = [{"radius": r, "color": "#ffc0cb", "label": f"ball {k}"}
                      for k, r in enumerate(self.ball_radii)]
        s["zones"] = [{"kind": "circle", "center": [float(x), float(z)], "radius": 22.0, "label": f"hole {k}",
                       "color": "#9fc5e8"} for k, (x, z) in enumerate(self.holes)]
        return s
