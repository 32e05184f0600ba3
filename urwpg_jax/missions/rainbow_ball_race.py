"""抢球博弈 (``Match/TheNewMatch2V2.cs``, ``TheNewMatch2V2BallRace``, "彩虹抢球", 2015).

The pocket field of 抢球大作战 (:mod:`urwpg_jax.missions.ball_race`: 2 x 2 fish, the same six obstacles, the
same kick-off and half-court exchange) with nine balls of three sizes and values::

    ball  0  1  2     3    4    5    6     7    8
    R    38 38 38    78   78   78   78    58   58      (Ball(38), Ball(78), Ball())
    pts   3  3  3     1    1    1    1     2    2      (bs = {3,3,3,1,1,1,1,2,2})
    at  (0, -120/0/+120)  (-1420,-920) (1420,-920) (1420,920) (-1420,920)  (0,-920) (0,920)

Rules (``ProcessControlRules``: score, game over, exchange; spec 6.2):

- Score: a ball whose circle enters the LEFT pocket scores its value for the LEFT team (``TeamsRef[0]``) the
  first time only (``ballleft[k]`` latches; ``IsBallInSpecialGoal`` with the ball's own radius), likewise the
  RIGHT pocket for the RIGHT team (``ballright``). So each ball scores at most once per pocket; a ball that
  leaves and re-enters scores nothing more, and scores are never taken back. When the LEFT team scores from
  0, ``countl = 100 - RemainingCycles`` is noted (``countr`` for the right): the first-goal clock of the
  tie-break below.
- Game over at RemainingCycles <= 0 (there is no clutch-shot time: the original's call is commented out):
  different scores end the match; equal non-zero scores end it with slot 0 (``Teams[0]``) the winner iff
  ``countl > countr``, else slot 1 (note: compared by half, not by team, as the original); 0 : 0 is a draw.
  A message box each time.
- Half-court exchange at RemainingCycles == TotalSeconds * 10 / 2: as 抢球大作战 (balls mirrored through the
  origin), and ``ballleft``/``ballright`` and ``countl``/``countr`` swap, so each team keeps its own record.
- HtMissionVariables: ``"CompetitionPeriod"`` ("0"), and ``"Ball_{k}_Left_Status"``, ``"Ball_{k}_Right_Status"``
  for k = 0..8: "1" once ball k has scored in that pocket (for the team now on that half), else "0".

The original keeps these records in static fields (cleared by ``SetMission``, except ``countl``/``countr``,
which a fresh process starts at 0); here they live in the match state.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp

from ..match_state import MatchState
from ..rules.common import message_box, select
from ..state import I32
from .ball_race import PocketMission, by_half

BALL_VALUES = (3, 3, 3, 1, 1, 1, 1, 2, 2)  # bs
BALL_RADII = (38, 38, 38, 78, 78, 78, 78, 58, 58)
NUM_BALLS = 9


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RainbowRules:
    """The original's static records, by half (index = ball).

    Attributes:
      ball_left, ball_right: (9,) int32 ``ballleft``/``ballright``: 1 once the ball scored in that pocket for
        the team now on that half.
      count_left, count_right: () int32 ``countl``/``countr``: ``100 - RemainingCycles`` when that half's team
        first scored (the tie-break clock; swapped at the exchange).
    """

    ball_left: jax.Array
    ball_right: jax.Array
    count_left: jax.Array
    count_right: jax.Array

    def replace(self, **changes: Any) -> RainbowRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> RainbowRules:
        z = jnp.zeros((NUM_BALLS,), I32)
        return RainbowRules(ball_left=z, ball_right=z, count_left=jnp.zeros((), I32),
                            count_right=jnp.zeros((), I32))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RainbowInfo:
    """What HtMissionVariables tell a strategy (``obs.info``): left, right (9,) int32 ``Ball_k_Left_Status`` /
    ``Ball_k_Right_Status`` (by pocket, as the keys: the LEFT pocket is ``TeamsRef[0]``'s)."""

    left: jax.Array
    right: jax.Array


@dataclasses.dataclass(frozen=True, eq=False)
class RainbowBallRace(PocketMission):
    """抢球博弈. HtMissionVariables: "CompetitionPeriod" and the 18 "Ball_{k}_{Left,Right}_Status" keys."""

    class_name: ClassVar[str] = "TheNewMatch2V2BallRace"
    menu_name: ClassVar[str] = "抢球博弈"
    ball_positions: ClassVar[tuple[tuple[float, float], ...]] = (
        (0.0, -120.0), (0.0, 0.0), (0.0, 120.0), (-1420.0, -920.0), (1420.0, -920.0), (1420.0, 920.0),
        (-1420.0, 920.0), (0.0, -920.0), (0.0, 920.0))
    ball_colors: ClassVar[tuple[str, ...]] = ("#00ffff",) * 3 + ("#800080",) * 4 + ("#ff0000",) * 2

    @property
    def ball_radii(self) -> tuple[int, ...]:
        return BALL_RADII

    def ball_values(self) -> tuple[int, ...]:
        return BALL_VALUES

    def scored(self, state: MatchState) -> tuple[jax.Array, jax.Array]:
        """``ballleft``/``ballright``: each ball scores once per pocket."""
        return state.rules.ball_left > 0, state.rules.ball_right > 0

    def initial_rules(self) -> RainbowRules:
        return RainbowRules.zeros()

    def apply_rules(self, state: MatchState) -> MatchState:
        """Score, game over, exchange (``ProcessControlRules``)."""
        r: RainbowRules = state.rules
        in_l, in_r = self.in_pockets(state)
        new_l = in_l & (r.ball_left == 0)
        new_r = ~new_l & in_r & (r.ball_right == 0)
        value = jnp.asarray(BALL_VALUES, I32)
        score_l = jnp.sum(jnp.where(new_l, value, 0)).astype(I32)
        score_r = jnp.sum(jnp.where(new_r, value, 0)).astype(I32)
        ls = state.exchanged.astype(I32)  # the slot on the LEFT half
        clock = (100 - state.remaining_cycles).astype(I32)
        count_l = jnp.where(jnp.any(new_l) & (state.scores[ls] == 0), clock, r.count_left)
        count_r = jnp.where(jnp.any(new_r) & (state.scores[1 - ls] == 0), clock, r.count_right)
        r = r.replace(ball_left=jnp.where(new_l, 1, r.ball_left).astype(I32),
                      ball_right=jnp.where(new_r, 1, r.ball_right).astype(I32),
                      count_left=count_l.astype(I32), count_right=count_r.astype(I32))
        scores = state.scores + by_half(state, score_l, score_r)
        state = state.replace(scores=scores.astype(I32), rules=r)
        # game over at the whistle: whatever the scores, the match ends (a message box)
        over = state.remaining_cycles <= 0
        state = select(over, message_box(state.replace(done=jnp.asarray(True))), state)
        # half-court exchange: each team keeps its records
        fire = self._half_time(state)
        swapped = r.replace(ball_left=r.ball_right, ball_right=r.ball_left, count_left=r.count_right,
                            count_right=r.count_left)
        state = self.exchange(state)
        return state.replace(rules=select(fire, swapped, state.rules))

    def _half_time(self, state: MatchState) -> jax.Array:
        return state.remaining_cycles == state.total_seconds * 1000 // self.params.ms_per_cycle // 2

    def winner(self, state: MatchState) -> jax.Array:
        """() int32 the slot ahead (the winner once ``done``), -1 when level at 0:0.

        Different scores decide; equal non-zero scores go to slot 0 iff ``countl > countr`` (the original's
        first-goal tie-break, compared as it does, by half), else slot 1.
        """
        s, r = state.scores, state.rules
        tie_break = jnp.where(r.count_left > r.count_right, 0, 1)
        w = jnp.where(s[0] > s[1], 0, jnp.where(s[1] > s[0], 1, jnp.where(s[0] != 0, tie_break, -1)))
        return w.astype(I32)

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        r = state.rules
        out = {"CompetitionPeriod": str(int(state.period))}
        for k in range(NUM_BALLS):
            out[f"Ball_{k}_Left_Status"] = str(int(r.ball_left[k]))
            out[f"Ball_{k}_Right_Status"] = str(int(r.ball_right[k]))
        return out

    def public_info(self, state: MatchState) -> RainbowInfo:
        return RainbowInfo(left=state.rules.ball_left, right=state.rules.ball_right)

    def info_from_variables(self, variables: dict[str, str]) -> RainbowInfo:
        def get(side: str) -> jax.Array:
            return jnp.asarray([int(variables[f"Ball_{k}_{side}_Status"]) for k in range(NUM_BALLS)], I32)
        return RainbowInfo(left=get("Left"), right=get("Right"))
