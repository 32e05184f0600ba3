"""障碍越野 (``Match/ObstacleRacing.cs``, ``MatchObstacleRacing``): 1 team x 1 fish, 2 balls, 3 round
obstacles (r80) and 4 rectangles 200 x 100 on the 4500 x 3000 pool (no goals: the goal blocks are drawn off
the pool, :data:`~urwpg_jax.params.FIELD_4500_NO_GOALS`).

Pool (+Z down; the fish starts at (1600, 0) facing pi)::

    x=-2250                          0                               2250
      +-------------------------------+--------------------------------+ z=-1500
      |   o ball 0 (-1600,-1200)    [obs5]  (0,-1350)           * (1900,-1200)
      |                             [obs6]  (0,-1050)                  |
      |                                                                |
      |          (obs2)              (obs1)              (obs3)    <-F |  round r80 at x = -1000, 0, +1000
      |                                                                |
      |                             [obs7]  (0,1050)                   |
      |   o ball 1 (-1600, 1200)    [obs4]  (0,1350)            * (1900, 1200)
      +-------------------------------+--------------------------------+ z=+1500

The course, in four stages in this order (``GoalHandler``; one stage is tested per cycle):
1. touch ball 0: ``DetectCollisionBetweenFishAndBall(fish, ball 0)`` hits. The rule calls the detector itself,
   after the collision pass, so it also moves the fish and the ball by its corrections and adds FISH_BALL
   to the fish's flags, as the original's call does;
2. ball 0 within 22 mm of (1900, -1200) (``dx*dx + dz*dz <= 484`` in float32);
3. touch ball 1 (as 1); 4. ball 1 within 22 mm of (1900, 1200): RemainingCycles = 0, so the game-over
   handler ends the match at once. Each stage reached shows a message box (the tails straighten once).
Game over when RemainingCycles <= 0 (``IsRunning = false``, a message box). No score, no half-court exchange,
no HtMissionVariables. The stage flags are private (``touch``, ``goal``); :meth:`measure` counts the stages
(+ the fraction of the time left when the course was completed).

The round obstacles use the original's polygon / round-obstacle routine, which throws for most contacts
(:func:`urwpg_jax.collisions.poly_round_obstacle`): the server then skips the rest of the cycle (rules,
``Draw``, strategy calls), so this mission sets ``can_abort``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from .. import collisions
from ..collisions import Obstacles, RectSpec, RoundSpec
from ..match_state import MatchState
from ..params import FIELD_4500_NO_GOALS, FieldGeometry
from ..rules import shaping
from ..rules.common import PI_F, message_box, select
from ..state import F32, I32
from .base import Mission

START = (1600.0, 0.0)  # the fish's start, facing pi (MathHelper.Pi)
BALLS = ((-1600.0, -1200.0), (-1600.0, 1200.0))  # ResetBalls
TARGETS = ((1900.0, -1200.0), (1900.0, 1200.0))  # where each ball must be brought
TARGET_R2 = 484.0  # (22 mm)^2
# Env.ObstaclesRect in list order (names as the original's), then ObstaclesRound.
GREEN = "#008000"
RECTS = tuple(RectSpec(n, 0.0, z, 200, 100, color=GREEN)
              for n, z in (("obs4", 1350.0), ("obs7", 1050.0), ("obs5", -1350.0), ("obs6", -1050.0)))
ROUNDS = tuple(RoundSpec(n, x, 0.0, 80, color=GREEN)
               for n, x in (("obs1", 0.0), ("obs2", -1000.0), ("obs3", 1000.0)))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RaceRules:
    """The referee's private fields.

    Attributes:
      touch: (2,) int32 ``touch[k]``: ball k was touched (stage 1 / 3). goal: (2,) int32 ``goal[k]``: ball k
        reached its target (stage 2 / 4).
      finished_cycle: () int32 the cycle (1-based) in which stage 4 was reached, 0 before (a statistic).
    """

    touch: jax.Array
    goal: jax.Array
    finished_cycle: jax.Array

    def replace(self, **changes: jax.Array) -> RaceRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> RaceRules:
        z = jnp.zeros((2,), I32)
        return RaceRules(touch=z, goal=z, finished_cycle=jnp.zeros((), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class ObstacleRace(Mission):
    """障碍越野. HtMissionVariables: none."""

    class_name: ClassVar[str] = "MatchObstacleRacing"
    menu_name: ClassVar[str] = "障碍越野"
    default_field: ClassVar[FieldGeometry] = FIELD_4500_NO_GOALS
    measure_name: ClassVar[str] = "stages of the course done (0-4; + the fraction of time left once done)"
    can_abort: ClassVar[bool] = True

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(RECTS, ROUNDS)

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: the fish at (1600, 0) facing pi, the balls at (-1600, -+1200), all at rest."""
        del key
        return self.initial_state(np.float32([START]), np.float32([PI_F]), RaceRules.zeros(),
                                  ball_pos=np.float32(BALLS))

    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules``: GoalHandler, GameOverHandler."""
        p = self.params
        r = state.rules
        fish, balls, con = state.fish, state.balls, state.contacts

        def touched(k: jax.Array) -> tuple[jax.Array, Any]:
            """The rule's own DetectCollisionBetweenFishAndBall(fish 0, ball k), with its side effects."""
            radii = self.ball_radii
            radius = radii[0] if len(set(radii)) == 1 else jnp.asarray(radii, I32)[k]
            pos, bpos, res, gp, gt = collisions.detect_fish_ball(p, fish.pos[0], fish.theta[0], fish.tail[0],
                                                                 balls.pos[k], con.polygon_pos[0],
                                                                 con.polygon_theta[0], radius)
            c2 = con.replace(fish_ball=con.fish_ball.at[0].set(con.fish_ball[0] | res.hit),
                             ball_fish=con.ball_fish.at[k].set(con.ball_fish[k] | res.hit),
                             ball_obstacle=con.ball_obstacle.at[k].set(con.ball_obstacle[k] & ~res.hit),
                             polygon_pos=con.polygon_pos.at[0].set(gp),
                             polygon_theta=con.polygon_theta.at[0].set(gt))
            moved = state.replace(fish=fish.replace(pos=fish.pos.at[0].set(pos)),
                                  balls=balls.replace(pos=balls.pos.at[k].set(bpos)), contacts=c2)
            return res.hit, moved

        def at_target(k: int) -> jax.Array:
            dx = balls.pos[k, 0] - F32(TARGETS[k][0])
            dz = balls.pos[k, 1] - F32(TARGETS[k][1])
            return dx * dx + dz * dz <= F32(TARGET_R2)  # float32 sum, compared as double with 484.0

        stage = jnp.where(r.touch[0] == 0, 0, jnp.where((r.touch[0] == 1) & (r.goal[0] == 0), 1,
                          jnp.where((r.goal[0] == 1) & (r.touch[1] == 0), 2,
                                    jnp.where((r.touch[1] == 1) & (r.goal[1] == 0), 3, 4))))
        # Only the stage's own touch test runs (stage 0: ball 0, stage 2: ball 1): one detection to compile
        # and run instead of both.
        hit, s_hit = touched(jnp.where(stage == 2, 1, 0))
        s = select((stage == 0) | (stage == 2), s_hit, state)
        reached = jnp.where(stage == 0, hit, jnp.where(stage == 1, at_target(0),
                            jnp.where(stage == 2, hit, jnp.where(stage == 3, at_target(1), False))))
        touch = r.touch.at[0].set(jnp.where(reached & (stage == 0), 1, r.touch[0]))
        touch = touch.at[1].set(jnp.where(reached & (stage == 2), 1, touch[1]))
        goal = r.goal.at[0].set(jnp.where(reached & (stage == 1), 1, r.goal[0]))
        goal = goal.at[1].set(jnp.where(reached & (stage == 3), 1, goal[1]))
        finished = reached & (stage == 3)
        s = message_box(s, reached)
        cycle = s.cycle(p.ms_per_cycle)
        rules = r.replace(touch=touch, goal=goal,
                          finished_cycle=jnp.where(finished, cycle, r.finished_cycle).astype(I32))
        rem = jnp.where(goal[1] == 1, 0, s.remaining_cycles).astype(I32)
        s = s.replace(rules=rules, remaining_cycles=rem)
        # GameOverHandler
        over = s.remaining_cycles <= 0
        return message_box(s.replace(done=s.done | over), over)

    def measure(self, state: MatchState) -> jax.Array:
        r = state.rules
        stages = (r.touch.sum() + r.goal.sum()).astype(F32)
        left = F32(1) - r.finished_cycle.astype(F32) / F32(self.total_cycles)
        return (stages + jnp.where(r.goal[1] == 1, left, F32(0)))[None]

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1] (:mod:`urwpg_jax.rules.shaping`): (stages done + the current stage's
        closeness) / 4, the closeness being the fish's to the ball to touch (stages 1, 3) or the ball's to its
        target (stages 2, 4)."""
        scale = shaping.diagonal(self.field)
        r = state.rules
        done = r.touch.sum() + r.goal.sum()
        k = jnp.clip(done // 2, 0, 1)  # the ball of the current stage
        ball = state.balls.pos[k]
        within = jnp.where(done % 2 == 0, shaping.closeness(state.fish.pos[0], ball, scale),
                           shaping.closeness(ball, jnp.asarray(TARGETS, F32)[k], scale))
        return shaping.staged(done, within, 4)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        s["balls"] = [{"radius": r, "color": "#000000", "border": "#ffc0cb"} for r in self.ball_radii]
        s["zones"] = [{"kind": "circle", "label": f"target {k}", "color": "#9fc5e8", "center": list(t),
                       "radius": 22.0} for k, t in enumerate(TARGETS)]
        s["teams"] = [{"color": "#00ffff", "name": "Team1"}]
        return s
