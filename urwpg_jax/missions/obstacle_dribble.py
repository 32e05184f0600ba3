"""带球避障 (``Match/SingleFishPushBallAvoidObstacles.cs``, ``SingleFishPushBallAvoidObstacles``): 1 team x 1
fish, one ball, 10 rectangular obstacles on the 3000 x 2000 pool (no goals,
:data:`~urwpg_jax.params.FIELD_3000_NO_GOALS`).

Pool (+Z down)::

    x=-1500        -480                  480                 1500
      +-------------+---------------------+-------------------+ z=-1000
      |             |                     | obs6 x=480        |
      |     left    |  obs5 z=-510        |   z -1000..-300   |
      |   passage   |======  (x -555..-405)   obs7/obs8 ==    |
      |  z < -510   | obs4 x=-480         |   (x 475..625)    |
      |  F (-1180,0)|   z -510..190       | obs9 x=480        |   o ball (1030, 0)
      |       == obs3/obs2 (x -625..-475) |   z -190..510     |
      |             | obs1 x=-480         |======  obs10 z=510 (x 405..555)
      |             |   z 300..1000       |     right passage |
      |             |                     |     z > 510       |
      +-------------+---------------------+-------------------+ z=+1000
                 black line x = -500

The task: swim through the left passage (z < -510) and the right passage (z > 510) to the ball, and push
it back the same way over the black line (the game ends when ``ball.x + R <= -500``). ``ProcessControlRules``
in the original's order:

- one-way trips (``DataProcessingOnPushingBall``), at most one per cycle: 0 -> 1 when the fish passes
  x > obs1.x + BL = -320, 1 -> 2 at x > obs10.x + BL = 640, 2 -> 3 at x < 480 - BL = 320 with the ball at
  x < 480 - 2R = 364, 3 -> 4 at x < -640 with the ball at x < -596; each records ``TotalSeconds -
  RemainingCycles / MsPerCycle`` (the original's unit slip) in ``finshedTimeOneWay``.
- fouls (``JudgeFoulingOnPushingBall``): it reads ``TeamsRef[0].Fishes[0].Collision[0]``, which **throws**
  (ArgumentOutOfRangeException) whenever the fish touched nothing this cycle: the server then skips the rest
  of the cycle (the later rules, ``Draw``, the strategy call): ``contacts.aborted``. With a collision and no
  foul in the last second: a first flag FISH_OBSTACLE is a fish foul, else the ball's ``Collision ==
  BALL_OBSTACLE`` (set by the pass's *last* ball-obstacle detection: the ball against obs10,
  ``contacts.ball_obstacle``) a ball foul. Within a foul's second the flag clears once RemainingCycles <=
  (RemainingCycles at the foul) - 10.
- a fish foul costs 5 s (RemainingCycles -= 50) and moves the fish (position, heading, VDir 0; speed kept)
  to the start of its current one-way trip: count 0 (-860, -468) heading 0, 1 (-170, -462) heading 0,
  2 (790, 558) heading pi, 3 (-790, -462) heading pi; a ball foul costs 3 s and puts the ball at rest at
  (1030, 0) (count 0-2) or (0, 0) (count 3).
- game over when the ball is over the black line or RemainingCycles <= 0 (``IsRunning = false``). A cycle that
  threw skips both tests, so time can run out: the server's loop then stops at RemainingCycles < 0.
The foul and game-over dialogs are plain ``MessageBox.Show`` calls: no ``IsPauseNeeded``. No score, no
HtMissionVariables. :meth:`measure` counts the one-way trips, +1 and the fraction of time left once the ball
is over the line.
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
from ..rules.common import PI_F, select
from ..state import F32, I32
from .base import Mission

BLUE = "#0000ff"
RECTS = tuple(RectSpec(f"obs{i + 1}", x, z, ln, wd, color=BLUE) for i, (x, z, ln, wd) in enumerate((
    (-480.0, 650.0, 10, 700), (-550.0, 270.0, 150, 60), (-550.0, 180.0, 150, 60), (-480.0, -160.0, 10, 700),
    (-480.0, -510.0, 150, 3), (480.0, -650.0, 10, 700), (550.0, -270.0, 150, 60), (550.0, -180.0, 150, 60),
    (480.0, 160.0, 10, 700), (480.0, 510.0, 150, 3))))
BLACK_LINE_X = -500  # blackLineX
BALL_START = (1030.0, 0.0)
ESCAPE_SECONDS = 1  # escapeCollisionTime
FISH_FOUL_MS, BALL_FOUL_MS = 5000, 3000


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class DribbleRules:
    """The referee's private fields (names as the original's).

    Attributes:
      count: () int32 ``finishedCountOneWay`` (0-4). times: (4,) int32 ``finshedTimeOneWay``.
      present: () int32 ``presentCollisionCycle`` (RemainingCycles after the last foul).
      flag: () bool ``collisionFlag`` (a foul within the last second). fish_foul, ball_foul: () bool
        ``collisionFishAndObstacles`` / ``collisionBallAndObstacles`` (always false between cycles).
      over_line: () bool the ball went over the black line (a statistic; the match ends then).
      fouls: (1,) int32 fouls so far (a statistic).
    """

    count: jax.Array
    times: jax.Array
    present: jax.Array
    flag: jax.Array
    fish_foul: jax.Array
    ball_foul: jax.Array
    over_line: jax.Array
    fouls: jax.Array

    def replace(self, **changes: jax.Array) -> DribbleRules:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros() -> DribbleRules:
        f = jnp.zeros((), bool)
        return DribbleRules(count=jnp.zeros((), I32), times=jnp.zeros((4,), I32), present=jnp.zeros((), I32),
                            flag=f, fish_foul=f, ball_foul=f, over_line=f, fouls=jnp.zeros((1,), I32))


def rules_from_private(pv: dict[str, Any]) -> DribbleRules:
    """:class:`DribbleRules` from the original's private fields by name (a recorded row's ``pv``)."""
    return DribbleRules(count=jnp.asarray(pv["finishedCountOneWay"], I32),
                        times=jnp.asarray(pv["finshedTimeOneWay"], I32),
                        present=jnp.asarray(pv["presentCollisionCycle"], I32),
                        flag=jnp.asarray(pv["collisionFlag"]),
                        fish_foul=jnp.asarray(pv["collisionFishAndObstacles"]),
                        ball_foul=jnp.asarray(pv["collisionBallAndObstacles"]), over_line=jnp.zeros((), bool),
                        fouls=jnp.zeros((1,), I32))


@dataclasses.dataclass(frozen=True, eq=False)
class ObstacleDribble(Mission):
    """带球避障. HtMissionVariables: none."""

    class_name: ClassVar[str] = "SingleFishPushBallAvoidObstacles"
    menu_name: ClassVar[str] = "带球避障"
    default_field: ClassVar[FieldGeometry] = FIELD_3000_NO_GOALS
    measure_name: ClassVar[str] = "one-way trips (0-4; +1 and the fraction of time left once over the line)"
    can_abort: ClassVar[bool] = True  # JudgeFoulingOnPushingBall throws when the fish touched nothing

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(RECTS)

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: the fish at (Left + 2 BL, 0) = (-1180, 0) facing 0, the ball at (1030, 0)."""
        del key
        fd, bl = self.params.field, self.params.fish.body_length
        return self.initial_state(np.float32([[fd.left + 2 * bl, 0]]), np.float32([0]), DribbleRules.zeros(),
                                  ball_pos=np.float32([BALL_START]))

    def apply_rules(self, state: MatchState) -> MatchState:
        """``ProcessControlRules``: trips, fouls (which throw without a fish collision), black line, time."""
        p = self.params
        fg, ms = p.fish, p.ms_per_cycle
        r = state.rules
        fx = state.fish.pos[0, 0]
        ball = state.balls.pos[0]
        rad = self.ball_radii[0]
        x0, x9 = F32(RECTS[0].x), F32(RECTS[9].x)
        bl = F32(fg.body_length)
        # DataProcessingOnPushingBall (an if / else-if chain: one trip per cycle at most)
        c = r.count
        t1 = (fx > x0 + bl) & (c == 0)
        t2 = ~t1 & (fx > x9 + bl) & (c == 1)
        t3 = ~t1 & ~t2 & (fx < x9 - bl) & (c == 2) & (ball[0] < x9 - F32(2 * rad))
        t4 = ~t1 & ~t2 & ~t3 & (fx < x0 - bl) & (c == 3) & (ball[0] < x0 - F32(2 * rad))
        trip = t1 | t2 | t3 | t4
        # the original divides cycles by ms (C# int division truncates toward zero)
        elapsed = state.total_seconds - jax.lax.div(state.remaining_cycles, jnp.asarray(ms, I32))
        times = jnp.where(trip & (jnp.arange(4) == c), elapsed, r.times).astype(I32)
        count = jnp.where(trip, c + 1, c).astype(I32)
        s = state.replace(rules=r.replace(count=count, times=times))
        # JudgeFoulingOnPushingBall: Collision[0] of the fish (flags in the order the pass adds them)
        con = s.contacts
        touched = con.fish_obstacle[0] | con.fish_fish[0] | con.fish_ball[0] | con.fish_pool[0]
        first_obstacle = con.fish_obstacle[0]
        rl = s.rules
        fresh = ~rl.flag
        fish_foul = fresh & first_obstacle
        ball_foul = fresh & ~first_obstacle & con.ball_obstacle[0]
        cleared = rl.flag & (s.remaining_cycles <= rl.present - ESCAPE_SECONDS * 1000 // ms)
        flag = (rl.flag & ~cleared) | fish_foul | ball_foul
        # HandleWhileFoul
        rem = s.remaining_cycles
        rem = jnp.where(fish_foul, rem - FISH_FOUL_MS // ms, rem)
        spots = self._fish_foul_spots()
        spot = jnp.asarray(spots, F32)[jnp.clip(count, 0, 4)]
        move = fish_foul & (count < 4)
        fish = s.fish
        pos = fish.pos.at[0].set(jnp.where(move, spot[:2], fish.pos[0]))
        theta = fish.theta.at[0].set(jnp.where(move, spot[2], fish.theta[0]))
        vdir = fish.vdir.at[0].set(jnp.where(move, F32(0), fish.vdir[0]))
        present = jnp.where(fish_foul, rem, rl.present)
        rem = jnp.where(ball_foul, rem - BALL_FOUL_MS // ms, rem)
        ball_spot = jnp.where(count == 3, jnp.zeros((2,), F32), jnp.asarray(BALL_START, F32))
        moveb = ball_foul & (count < 4)
        balls = s.balls
        balls = balls.replace(pos=balls.pos.at[0].set(jnp.where(moveb, ball_spot, balls.pos[0])),
                              v=balls.v.at[0].set(jnp.where(moveb, F32(0), balls.v[0])),
                              vdir=balls.vdir.at[0].set(jnp.where(moveb, F32(0), balls.vdir[0])))
        present = jnp.where(ball_foul, rem, present).astype(I32)
        fouls = rl.fouls + (fish_foul.astype(I32) + ball_foul.astype(I32))
        s = s.replace(fish=fish.replace(pos=pos, theta=theta, vdir=vdir), balls=balls,
                      remaining_cycles=rem.astype(I32),
                      rules=rl.replace(present=present, flag=flag, fouls=fouls))
        # HandleWhileBallGoOverBlackLine, GameOverHandler
        over_line = balls.pos[0, 0] + F32(rad) <= F32(BLACK_LINE_X)
        done = s.done | over_line | (s.remaining_cycles <= 0)
        s = s.replace(done=done, rules=s.rules.replace(over_line=s.rules.over_line | over_line))
        # The throw: no collision flag at all -> only the trips above count this cycle.
        thrown = state.replace(rules=state.rules.replace(count=count, times=times),
                               contacts=state.contacts.replace(aborted=jnp.ones((), bool)))
        return select(touched, s, thrown)

    def _fish_foul_spots(self) -> np.ndarray:
        """(5, 3) float32 [x, z, heading] where a fish foul puts the fish, by one-way count (4: not moved)."""
        fg = self.params.fish
        o1, o4, o9 = RECTS[1], RECTS[4], RECTS[9]
        f = np.float32
        bl, bw = f(fg.body_length), f(fg.body_width)
        return np.array([
            [f(o1.x) - f(o1.length) - bl, f(o4.z) - f(o4.width) + bw, 0],
            [f(o4.x) + f(o4.length) + bl, f(o4.z) + f(o4.width) + bw, 0],
            [f(o9.x) + f(o9.length) + bl, f(o9.z) + f(o9.width) + bw, PI_F],
            [f(o4.x) - f(o4.length) - bl, f(o4.z) + f(o4.width) + bw, PI_F],
            [0, 0, 0],
        ], np.float32)

    def measure(self, state: MatchState) -> jax.Array:
        r = state.rules
        left = state.remaining_cycles.astype(F32) / F32(self.total_cycles)
        bonus = jnp.where(r.over_line, F32(1) + jnp.maximum(left, F32(0)), F32(0))
        return (r.count.astype(F32) + bonus)[None]

    def waypoints(self) -> np.ndarray:
        """(5, 2) float32 [mm] the shaping targets by one-way count: the fish past the left passage (z < -510
        at x = -480), then past the right one (z > 510 at x = 480); then the ball back through the right
        passage, through the left one and over the black line."""
        bl = self.params.fish.body_length
        r = self.ball_radii[0]
        x0, x9 = RECTS[0].x, RECTS[9].x
        fd = self.field
        up, low = (RECTS[4].z + fd.top) / 2, (RECTS[9].z + fd.bottom) / 2  # mid-passage z
        return np.array([[x0 + bl + 20, up], [x9 + bl + 20, low], [x9 - 2 * r - 20, low],
                         [x0 - 2 * r - 20, up], [BLACK_LINE_X - r - 20, up]], np.float32)

    def progress(self, state: MatchState) -> jax.Array:
        """(1,) float32 in [0, 1] (:mod:`urwpg_jax.rules.shaping`): (one-way trips + over the line + the current
        leg's closeness) / 5: the fish's to its waypoint on the way out (:meth:`waypoints`), then 0.8 x the
        ball's to its waypoint + 0.2 x the fish's approach to the ball on the way back."""
        scale = shaping.diagonal(self.field)
        r = state.rules
        done = r.count + r.over_line.astype(I32)
        target = jnp.asarray(self.waypoints())[jnp.clip(r.count, 0, 4)]
        fish, ball = state.fish.pos[0], state.balls.pos[0]
        back = shaping.blend(shaping.closeness(ball, target, scale), shaping.closeness(fish, ball, scale))
        within = jnp.where(r.count < 2, shaping.closeness(fish, target, scale), back)
        return shaping.staged(done, within, 5)[None]

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        fd = self.field
        s["balls"] = [{"radius": r, "color": "#000000", "border": "#ffc0cb"} for r in self.ball_radii]
        half = 5.0  # the scene format has circles and polygons: the black line as a 10-mm strip
        s["zones"] = [{"kind": "polygon", "label": "black line", "color": "#000000",
                       "vertices": [[BLACK_LINE_X - half, fd.top], [BLACK_LINE_X + half, fd.top],
                                    [BLACK_LINE_X + half, fd.bottom], [BLACK_LINE_X - half, fd.bottom]]}]
        s["teams"] = [{"color": "#ff0000", "name": "Team1"}]
        return s
