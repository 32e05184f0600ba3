"""急速救援 (``Match/QuickRescue.cs``, ``MatchRescue``, 2018): 2 teams x 2 fish, 2 balls, 5 walls, 4500 x 3000.

One team rescues per half: the team on the LEFT half (``TeamsRef[0]``: slot 0 in the first half, slot 1 after
the exchange) starts with both fish at (1350, +-700) facing pi and must bring the two balls, which start at
(-1350, +-1050) behind three walls, into the rescue zone x in [1850, 2250], |z| <= 500 by the right wall. The
other team has one fish, at (-1350, 0) facing 0; its fish 1 is parked off the pool at (-2115, 1591)::

    x=-2250     -1350        -550    0    550                 1850   2250
      +----------------------+---+---+---+--------------------+------+  z=-1500
      |   o ball 1           |   |       |   |                |      |
      |                      |obs5       |obs4   (1350,-700)  |      |  walls 100 x 1100:
      |                      |   | +---+ |   |     <fish      |      |  obs1 at (0, 0),
      |  fish> (-1350, 0)      ^   |obs1|   ^                 | zone |  obs2..5 at (+-550, +-950)
      |                      gate  |   | gate                 |      |
      |                      |   | +---+ |   |     <fish      |      |
      |                      |obs3       |obs2   (1350, 700)  |      |
      |   o ball 0           |   |       |   |                |      |
      +----------------------+---+---+---+--------------------+------+  z=+1500

Rules (``ProcessControlRules``; HtMissionVariables: none, the original's keys are commented out):

- Touch and rescue (``GoalHandler``), for ball j = 0, 1: each fish i = 0, 1 of the rescuing team (``Teams[0]``
  in the first half, ``Teams[1]`` after the exchange) runs ``DetectCollisionBetweenFishAndBall`` again, on
  the polygons it holds after the collision pass: on a hit the corrections move the fish and the ball again
  (fish += MTV/2, ball -= MTV/2 or 1.5 MTV/2 for the fins, the polygons rebuilt) and FISH_BALL is flagged.
  The team's first touch notes its time (``ltime[0]`` / ``rtime[0]``) with a message box. Then if ball j lies
  in the zone (inclusive) and was not rescued by that team, the team scores, notes the time in
  ``ltime[score]`` / ``rtime[score]`` and a message box is shown. Times are in ms: TotalSeconds*1000 -
  RemainingCycles*MsPerCycle in the first half, TotalSeconds*1000/2 - RemainingCycles*MsPerCycle after.
- A score of 2 ends the half: the first-half team sets RemainingCycles to the half-way mark (so the exchange
  follows in the same cycle), the second-half team to 0 (game over in the same cycle).
- Game over at RemainingCycles <= 0: the match always ends (a message box). Different scores decide;
  otherwise the times decide, from ``[2]`` down to ``[0]``: the smaller of ``ltime[k]`` (``Teams[0]``) and
  ``rtime[k]`` wins at the first k where they differ (0 for a time never noted, as the original, so a team
  that never touched wins a 0 : 0 against one that did); all equal is a draw.
- Half-court exchange at RemainingCycles == TotalSeconds*10/2: ``TeamsRef`` reversed, fish re-placed, every
  fish and ball at rest, balls back at (-1350, +-1050), a message box. The rescue records are not swapped.
- Every cycle, last: the fish 1 of the team on the RIGHT half is parked at (-2115, 1591), heading 0, V and
  omega 0 (its VDir, gears and tail are left alone).
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec, detect_fish_ball
from ..match_state import MatchState
from ..params import FIELD_4500_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import PI_F, box_contains, left_slot, message_box, reset_locomotion, select
from ..state import F32, I32
from .ball_race import place_halves
from .base import Mission

RESCUER = np.array([[1350.0, 700.0], [1350.0, -700.0]], np.float32)  # TeamsRef[0], facing pi
BLOCKER = np.array([[-1350.0, 0.0], [-2115.0, 1591.0]], np.float32)  # TeamsRef[1], facing 0
PARKED = (-2115.0, 1591.0)
BALLS = np.array([[-1350.0, 1050.0], [-1350.0, -1050.0]], np.float32)
ZONE = (1850.0, 2250.0, -500.0, 500.0)  # x_min, x_max, z_min, z_max (inclusive)
WALLS = (RectSpec("obs1", 0.0, 0.0, 100, 1100, color="#008000"),
         RectSpec("obs2", 550.0, 950.0, 100, 1100, color="#008000"),
         RectSpec("obs3", -550.0, 950.0, 100, 1100, color="#008000"),
         RectSpec("obs4", 550.0, -950.0, 100, 1100, color="#008000"),
         RectSpec("obs5", -550.0, -950.0, 100, 1100, color="#008000"))
WINNING_SCORE = 2


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RescueRules:
    """``MatchRescue``'s private fields, by team (``Teams[0]`` = slot 0 rescues in the first half).

    Attributes:
      rescued: (2, 2) int32 ``gool`` (row 0, slot 0) and ``goor`` (row 1, slot 1): 1 once that team brought
        ball j into the zone.
      touched: (2,) bool ``touchL``, ``touchR``: the team's fish touched a ball in its half.
      times: (2, 3) int32 [ms] ``ltime`` (row 0) and ``rtime`` (row 1): first touch, first and second rescue.
    """

    rescued: jax.Array
    touched: jax.Array
    times: jax.Array

    def replace(self, **changes: Any) -> RescueRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> RescueRules:
        return RescueRules(rescued=jnp.zeros((2, 2), I32), touched=jnp.zeros((2,), bool),
                           times=jnp.zeros((2, 3), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class Rescue(Mission):
    """急速救援. HtMissionVariables: ``{}``; the score is the number of balls rescued."""

    class_name: ClassVar[str] = "MatchRescue"
    menu_name: ClassVar[str] = "急速救援"
    default_field: ClassVar[FieldGeometry] = FIELD_4500_NO_GOALS

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(WALLS)

    def layout(self, state: MatchState) -> MatchState:
        """``ResetTeamsAndFishes`` by half: the rescuers (left team) at (1350, +-700) facing pi, the other team
        at (-1350, 0) and (-2115, 1591) facing 0."""
        return place_halves(state, RESCUER, BLOCKER, left_theta=PI_F, right_theta=0.0)

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: the layout, balls at (-1350, +-1050), everything at rest, scores 0."""
        del key  # nothing is random
        pos = np.concatenate([RESCUER, BLOCKER])
        theta = np.array([PI_F, PI_F, 0, 0], np.float32)
        return self.initial_state(pos, theta, RescueRules.zeros(), ball_pos=BALLS)

    def _elapsed_ms(self, state: MatchState) -> jax.Array:
        """() int32 the original's ``Shootouttime`` [ms] of this half."""
        total = state.total_seconds * 1000
        start = jnp.where(state.exchanged, total // 2, total)
        return (start - state.remaining_cycles * self.params.ms_per_cycle).astype(I32)

    def _touch_and_rescue(self, state: MatchState) -> MatchState:
        """``GoalHandler``: the rescuers' detections, first touch and rescues, ball by ball."""
        params = self.params
        team = left_slot(state)  # Teams[0] before the exchange, Teams[1] after: the team on the left
        f = self.fish_per_team
        t_ms = self._elapsed_ms(state)
        fish, balls, c = state.fish, state.balls, state.contacts
        pos, bpos = fish.pos, balls.pos
        gpos, gth = c.polygon_pos, c.polygon_theta
        f_ball, b_fish = c.fish_ball, c.ball_fish
        rb = int(params.ball_radius)

        def body(n: jax.Array, carry: tuple) -> tuple:
            """Rescuer i against ball j (n = j F + i, the original's nested loops), then, after the last
            rescuer, ball j's rescue test. A loop, not unrolled: one copy of the detection to compile."""
            pos, bpos, gpos, gth, f_ball, b_fish, r, scores, pause = carry
            j, i = n // f, n % f
            k = team * f + i
            p, b, hit, gp, gt = detect_fish_ball(params, pos[k], fish.theta[k], c.polygon_tail[k], bpos[j],
                                                gpos[k], gth[k], rb)
            pos, bpos = pos.at[k].set(p), bpos.at[j].set(b)
            gpos, gth = gpos.at[k].set(gp), gth.at[k].set(gt)
            f_ball, b_fish = f_ball.at[k].set(f_ball[k] | hit.hit), b_fish.at[j].set(b_fish[j] | hit.hit)
            first = hit.hit & ~r.touched[team]
            r = r.replace(touched=r.touched.at[team].set(r.touched[team] | hit.hit),
                          times=r.times.at[team, 0].set(jnp.where(first, t_ms, r.times[team, 0])))
            pause = pause | first
            home = ((i == f - 1) & box_contains(bpos[j], *ZONE[:2], *ZONE[2:])
                    & (r.rescued[team, j] == 0))
            new_score = scores[team] + 1
            scores = scores.at[team].set(jnp.where(home, new_score, scores[team]))
            slot = jnp.clip(new_score, 0, 2)  # ltime[Score]: at most 2 rescues per half
            r = r.replace(rescued=r.rescued.at[team, j].set(jnp.where(home, 1, r.rescued[team, j])),
                          times=r.times.at[team, slot].set(jnp.where(home, t_ms, r.times[team, slot])))
            return pos, bpos, gpos, gth, f_ball, b_fish, r, scores, pause | home

        carry = (pos, bpos, gpos, gth, f_ball, b_fish, state.rules, state.scores, state.pause_needed)
        pos, bpos, gpos, gth, f_ball, b_fish, r, scores, pause = jax.lax.fori_loop(
            0, self.num_balls * f, body, carry)
        c = c.replace(polygon_pos=gpos, polygon_theta=gth, fish_ball=f_ball, ball_fish=b_fish)
        state = state.replace(fish=fish.replace(pos=pos), balls=balls.replace(pos=bpos), contacts=c, rules=r,
                              scores=scores.astype(I32), pause_needed=pause)
        # two rescues end the half: the first half jumps to the exchange, the second to the whistle
        half = state.total_seconds * 1000 // params.ms_per_cycle // 2
        done_half = scores[team] == WINNING_SCORE
        rem = jnp.where(state.exchanged, 0, half).astype(I32)
        return state.replace(remaining_cycles=jnp.where(done_half, rem, state.remaining_cycles).astype(I32))

    def apply_rules(self, state: MatchState) -> MatchState:
        """Touch and rescue, game over, exchange, then park the idle fish (``ProcessControlRules``)."""
        params = self.params
        state = self._touch_and_rescue(state)
        over = state.remaining_cycles <= 0
        state = select(over, message_box(state.replace(done=jnp.asarray(True))), state)
        half = state.total_seconds * 1000 // params.ms_per_cycle // 2
        fire = state.remaining_cycles == half
        after = reset_locomotion(self.layout(message_box(state.replace(exchanged=~state.exchanged))))
        after = after.replace(balls=after.balls.replace(pos=jnp.asarray(BALLS)))
        state = select(fire, after, state)
        # the right team's fish 1 is held off the pool: position, heading, speed and turn rate only
        parked = (1 - left_slot(state)) * self.fish_per_team + 1
        fish = state.fish
        fish = fish.replace(pos=fish.pos.at[parked].set(jnp.asarray(PARKED, F32)),
                            theta=fish.theta.at[parked].set(F32(0)), v=fish.v.at[parked].set(F32(0)),
                            omega=fish.omega.at[parked].set(F32(0)))
        return state.replace(fish=fish)

    def progress(self, state: MatchState) -> jax.Array:
        """(2,) float32 in [-1, 1] per slot (:mod:`urwpg_jax.rules.shaping`): for the team rescuing in this
        half, 0.8 x the balls' closeness to the rescue zone's centre (a rescued ball counts 1) + 0.2 x its
        fish's approach to the balls not yet rescued; the blocking team gets the negative."""
        scale = shaping.diagonal(self.field)
        team = left_slot(state)
        x0, x1, z0, z1 = ZONE
        done = state.rules.rescued[team] > 0
        c = jnp.where(done, F32(1), shaping.closeness(state.balls.pos, jnp.asarray([(x0 + x1) / 2, (z0 + z1) / 2],
                                                                                   F32), scale))
        fish = state.fish.pos.reshape(2, self.fish_per_team, 2)[team]
        value = shaping.blend(jnp.mean(c), shaping.approach(fish, state.balls.pos, ~done, scale))
        return jnp.where(jnp.arange(2) == team, value, -value).astype(F32)

    def winner(self, state: MatchState) -> jax.Array:
        """() int32 the slot ahead (the winner once ``done``), -1 when level: the scores, then the original's
        time comparison from the second rescue down to the first touch."""
        s, t = state.scores, state.rules.times
        w = jnp.asarray(-1, I32)
        for k in (0, 1, 2):  # the last decisive k of 2, 1, 0 wins: loop in reverse precedence
            w = jnp.where(t[0, k] < t[1, k], 0, jnp.where(t[0, k] > t[1, k], 1, w))
        w = jnp.where(s[0] > s[1], 0, jnp.where(s[1] > s[0], 1, w))
        return w.astype(I32)

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        x0, x1, z0, z1 = ZONE
        s["zones"] = [{"kind": "polygon", "label": "rescue zone", "color": "#9fc5e8",
                       "vertices": [[x0, z0], [x1, z0], [x1, z1], [x0, z1]]}]
        s["balls"] = [{"radius": int(self.params.ball_radius), "color": "#ffc0cb"} for _ in range(self.num_balls)]
        return s

