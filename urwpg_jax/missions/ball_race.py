"""抢球大作战 (``Match/NewMatch2V2.cs``, ``NewMatch2V2BallRace``) and the pocket field it shares with 抢球博弈.

2 teams x 2 fish on the 3000 x 2000 pool without goal blocks; 9 balls and 6 rectangular obstacles. Each half
has a *pocket*: the slot between the blocks obs1/obs2 (left) or obs3/obs4 (right), closed on the centre side
by the wall obs5/obs6 and open towards the side wall. ``TeamsRef[0]`` (the team on the LEFT half) scores the
balls in the LEFT pocket::

    x=-1500          -1152   -978 -964                          0                      +964 +978  +1152   +1500
      +----------------+------+---+---------------------------------------------------+---+------+-------+ z=-1000
      |                |      |   |                                                   |   |      |       |
      |                +obs2--+ | |  z=-507..-557                                     | | +obs4--+       |
      |   open side   | pocket |o|                     ooo                            |o| pocket |       |
      |   (entry)     |  left  |b|                     ooo  9 balls                   |b| right  |       |
      |               |        |s|                     ooo                            |s|        |       |
      |                +obs1--+ |5   z=+507..+557                                     6 | +obs3--+       |
      +----------------+------+---+---------------------------------------------------+---+------+-------+ z=+1000

Rules (``ProcessControlRules``: score, game over, exchange; spec 6.2):

- Score, every cycle from scratch: the LEFT team's score is the number of balls whose circle lies inside the
  left pocket (``IsBallInSpecialGoal``: x - R >= obs1.x - L/2, x + R <= obs1.x + L/2, z + R <= obs1.z - W/2,
  z - R >= obs2.z + W/2, all in float32 with C# int halves), the RIGHT team's likewise; ball 4 (the dark orange
  one) counts 3. A ball that leaves a pocket stops counting.
- In clutch-shot time, different scores end the match at once (a plain ``MessageBox.Show``: no pause).
- Game over at RemainingCycles <= 0: different scores end it; a tie in normal time starts clutch-shot time
  (period 3, TotalSeconds 300, fish re-placed, every fish and ball at rest; the balls stay where they are); a
  tie in clutch time ends it as a draw. A message box each time.
- Half-court exchange at RemainingCycles == TotalSeconds * 10 / 2 (also in clutch time): ``TeamsRef``
  reversed, fish re-placed, everything at rest, and every ball mirrored through the origin (x, z -> -x, -z),
  so the balls in a pocket follow their team to the other half.
- HtMissionVariables: ``{"CompetitionPeriod": "0" | "3"}``.

Kick-off (``ResetTeamsAndFishes``): the LEFT team at (Left + 6 BL, +3 BW) and (Left + 6 BL, -3 BW) =
(-540, +-135) facing 0, the RIGHT team mirrored facing pi. Balls (``ResetBalls``): a 3 x 3 grid, ball
i + j at (40 (i - 3), 120 (j - 1)) for i in 0, 3, 6 and j in 0..2.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np

from ..collisions import Obstacles, RectSpec
from ..match_state import MatchState
from ..ops import where
from ..params import FIELD_3000_NO_GOALS, FieldGeometry, Params
from ..rules import shaping
from ..rules.common import (CLUTCH_SHOT_TIME, NORMAL_TIME, PI_F, fish_is_left, fish_j, is_half_time, left_slot,
                            message_box, reset_locomotion, select, set_clock)
from ..state import F32, I32
from .base import TEAM_COLORS, Mission

BALL_RADIUS_MM = 58  # Env.Balls[0].RadiusMm, from which the obstacles are sized
CLUTCH_SECONDS = 300


# ------------------------------------------------------------------------------------------ the pocket field
def pocket_obstacles(field: FieldGeometry, r: int = BALL_RADIUS_MM) -> tuple[RectSpec, ...]:
    """The six obstacles as ``ResetObstacles`` leaves them (C# int arithmetic; r = a ball's RadiusMm).

    obs1..obs4: 3r x GoalDepth/3 blocks at (Left + 15r/2, +-(4r + 2 GoalDepth)) and the mirror (Right - 15r/2,
    ...); obs5, obs6: r/2 x 153r/8 walls at x = Left + 37r/4 and Right - 37r/4, z = 0. For r = 58 on the 3000
    pool: blocks 174 x 50 at (-+1065, +-532), walls 29 x 1109 at x = -+964.
    """
    left, right, depth = field.left, field.right, field.goal_depth
    bx, bz = 15 * r // 2, 4 * r + 2 * depth
    block = dict(length=3 * r, width=depth // 3)
    wall = dict(length=r // 2, width=153 * r // 8)
    red, yellow = TEAM_COLORS
    return (
        RectSpec("obs1", float(left + bx), float(bz), color=red, **block),
        RectSpec("obs2", float(left + bx), float(-bz), color=red, **block),
        RectSpec("obs3", float(right - bx), float(bz), color=yellow, **block),
        RectSpec("obs4", float(right - bx), float(-bz), color=yellow, **block),
        RectSpec("obs5", float(left + 37 * r // 4), 0.0, color=red, **wall),
        RectSpec("obs6", float(right - 37 * r // 4), 0.0, color=yellow, **wall),
    )


@dataclasses.dataclass(frozen=True)
class Pocket:
    """One pocket's ``IsBallInSpecialGoal`` bounds for the ball centre before the radius is applied [mm]:
    x - R >= x_min, x + R <= x_max, z + R <= z_max, z - R >= z_min (float32 sums, as the original)."""

    x_min: float
    x_max: float
    z_min: float
    z_max: float

    def contains(self, pos: jax.Array, radii: jax.Array) -> jax.Array:
        """(M,) bool: ball circles fully inside. pos (M, 2) [mm] float32; radii (M,) float32 [mm]."""
        x, z = pos[..., 0], pos[..., 1]
        return ((x + radii <= F32(self.x_max)) & (x - radii >= F32(self.x_min))
                & (z + radii <= F32(self.z_max)) & (z - radii >= F32(self.z_min)))


def pockets(specs: tuple[RectSpec, ...]) -> tuple[Pocket, Pocket]:
    """(left pocket, right pocket) from the obstacles: obs1/obs2 bound the left one, obs3/obs4 the right one.

    ``PositionMm.X +- LengthMm / 2`` (int half, then a float32 sum) and ``PositionMm.Z -+ WidthMm / 2``, with the
    first block of each pair (z > 0) giving the z_max bound and the second the z_min bound.
    """
    f32 = np.float32

    def one(a: RectSpec, b: RectSpec) -> Pocket:
        return Pocket(x_min=float(f32(a.x) - f32(a.length // 2)), x_max=float(f32(a.x) + f32(a.length // 2)),
                      z_min=float(f32(b.z) + f32(b.width // 2)), z_max=float(f32(a.z) - f32(a.width // 2)))

    return one(specs[0], specs[1]), one(specs[2], specs[3])


def kickoff_layout(params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(left team (2, 2), right team (2, 2)) [mm]: (Left + 6 BL, +3 BW), (Left + 6 BL, -3 BW) and the mirror."""
    fd, g = params.field, params.fish
    x = 6 * g.body_length
    zs = [3 * g.body_width, -3 * g.body_width]
    return (np.array([[fd.left + x, z] for z in zs], np.float32),
            np.array([[fd.right - x, z] for z in zs], np.float32))


def place_halves(state: MatchState, left: np.ndarray, right: np.ndarray, left_theta: float | np.ndarray = 0.0,
                 right_theta: float | np.ndarray = PI_F) -> MatchState:
    """``ResetTeamsAndFishes`` by half: the fish of ``TeamsRef[0]`` (left) go to ``left`` (F, 2), those of
    ``TeamsRef[1]`` to ``right``, with headings ``left_theta`` / ``right_theta`` (scalars or (F,)).

    Only ``PositionMm`` and ``BodyDirectionRad`` change.
    """
    fish = state.fish
    n = fish.pos.shape[0]
    f = n // 2
    is_left = fish_is_left(state, f)
    j = fish_j(n, f)
    lt = jnp.broadcast_to(jnp.asarray(left_theta, F32), (f,))[j]
    rt = jnp.broadcast_to(jnp.asarray(right_theta, F32), (f,))[j]
    pos = where(is_left[:, None], jnp.asarray(left, F32)[j], jnp.asarray(right, F32)[j])
    return state.replace(fish=fish.replace(pos=pos, theta=where(is_left, lt, rt)))


def by_half(state: MatchState, left_value: jax.Array, right_value: jax.Array) -> jax.Array:
    """(2,) values by strategy slot from values by half (``TeamsRef[0]`` = left, ``TeamsRef[1]`` = right)."""
    ls = left_slot(state)
    return jnp.where(jnp.arange(2) == ls, left_value, right_value)


@dataclasses.dataclass(frozen=True, eq=False)
class PocketMission(Mission):
    """What 抢球大作战 and 抢球博弈 share: the pool, the obstacles, the kick-off and the exchange."""

    default_field: ClassVar[FieldGeometry] = FIELD_3000_NO_GOALS
    ball_positions: ClassVar[tuple[tuple[float, float], ...]] = ()
    ball_colors: ClassVar[tuple[str, ...]] = ()

    @property
    def obstacle_specs(self) -> tuple[RectSpec, ...]:
        return pocket_obstacles(self.field)

    @property
    def obstacles(self) -> Obstacles:
        return Obstacles.from_specs(self.obstacle_specs)

    @property
    def pockets(self) -> tuple[Pocket, Pocket]:
        """(left pocket, right pocket)."""
        return pockets(self.obstacle_specs)

    def in_pockets(self, state: MatchState) -> tuple[jax.Array, jax.Array]:
        """((M,) bool in the left pocket, (M,) bool in the right pocket and not the left one)."""
        radii = jnp.asarray(np.asarray(self.ball_radii, np.float32))
        lp, rp = self.pockets
        in_l = lp.contains(state.balls.pos, radii)
        return in_l, ~in_l & rp.contains(state.balls.pos, radii)

    def ball_values(self) -> tuple[int, ...]:
        """(M,) what each ball is worth in a pocket (the weights of :meth:`progress`)."""
        return (1,) * self.num_balls

    def scored(self, state: MatchState) -> tuple[jax.Array, jax.Array]:
        """((M,) bool, (M,) bool): balls that can no longer score for the left / right pocket's team because
        they already did (a latching rule); default none: a ball counts while it lies in a pocket."""
        none = jnp.zeros((self.num_balls,), bool)
        return none, none

    def progress(self, state: MatchState) -> jax.Array:
        """(2,) float32 in [-1, 1] per slot, the dense signal of :mod:`urwpg_jax.rules.shaping`: each half's
        0.8 x value-weighted closeness of the balls to its pocket (a ball that already scored there counts 1)
        + 0.2 x its fish's approach to the balls still open to it; a slot gets its half's signal minus the
        other half's (the halves swap with the teams at the exchange)."""
        scale = shaping.diagonal(self.field)
        w = jnp.asarray(self.ball_values(), F32)
        done = self.scored(state)
        f = self.fish_per_team
        fish = state.fish.pos.reshape(2, f, 2)
        ls = left_slot(state)
        value = []
        for side, (pocket, fish_side) in enumerate(zip(self.pockets, (fish[ls], fish[1 - ls]), strict=True)):
            centre = jnp.asarray([(pocket.x_min + pocket.x_max) / 2, (pocket.z_min + pocket.z_max) / 2], F32)
            c = jnp.where(done[side], F32(1), shaping.closeness(state.balls.pos, centre, scale))
            balls = jnp.sum(w * c) / jnp.sum(w)
            value.append(shaping.blend(balls, shaping.approach(fish_side, state.balls.pos, ~done[side], scale)))
        return by_half(state, value[0] - value[1], value[1] - value[0]).astype(F32)

    def kickoff(self, state: MatchState) -> MatchState:
        """``ResetTeamsAndFishes`` (by half) then ``ResetSomeLocomotionPara`` (every fish and ball at rest)."""
        left, right = kickoff_layout(self.params)
        return reset_locomotion(place_halves(state, left, right))

    def init(self, key: jax.Array) -> MatchState:
        """``SetMission``: kick-off layout, the balls of ``ResetBalls``, everything at rest, scores 0."""
        del key  # nothing is random
        left, right = kickoff_layout(self.params)
        pos = np.concatenate([left, right])
        theta = np.array([0, 0, PI_F, PI_F], np.float32)
        return self.initial_state(pos, theta, self.initial_rules(),
                                  ball_pos=np.asarray(self.ball_positions, np.float32))

    def initial_rules(self) -> Any:
        return ()

    def exchange(self, state: MatchState) -> MatchState:
        """``HalfCourtExchangeHandler`` (without the mission's own bookkeeping): at half time toggle the halves,
        show the message box, re-place the fish, put everything at rest and mirror every ball through the
        origin."""
        fire = is_half_time(state, self.params.ms_per_cycle)
        after = message_box(state.replace(exchanged=~state.exchanged))
        after = self.kickoff(after)
        after = after.replace(balls=after.balls.replace(pos=-after.balls.pos))
        return select(fire, after, state)

    def game_over_tie(self, state: MatchState) -> MatchState:
        """Start clutch-shot time: period 3, 300 s, fish re-placed, everything at rest (balls stay put)."""
        s = set_clock(state, CLUTCH_SECONDS, self.params.ms_per_cycle)
        return self.kickoff(s).replace(period=jnp.asarray(CLUTCH_SHOT_TIME, I32))

    def scene(self) -> dict[str, Any]:
        s = super().scene()
        s["balls"] = [{"radius": r, "color": c} for r, c in zip(self.ball_radii, self.ball_colors, strict=True)]
        for rect, spec in zip(s["rect_obstacles"], self.obstacle_specs, strict=True):
            rect.update(name=spec.name, color="#2e8b57", border=spec.color)
        s["zones"] = [
            {"kind": "polygon", "label": label, "color": TEAM_COLORS[t],
             "vertices": [[p.x_min, p.z_min], [p.x_max, p.z_min], [p.x_max, p.z_max], [p.x_min, p.z_max]]}
            for t, (label, p) in enumerate(zip(("left pocket (TeamsRef[0])", "right pocket (TeamsRef[1])"),
                                               self.pockets, strict=True))
        ]
        return s


# ------------------------------------------------------------------------------------------ 抢球大作战
BALL_RACE_WEIGHTS = (1, 1, 1, 1, 3, 1, 1, 1, 1)  # ball 4 (dark orange) counts 3


@dataclasses.dataclass(frozen=True, eq=False)
class BallRace(PocketMission):
    """抢球大作战. HtMissionVariables: ``{"CompetitionPeriod": "0" | "3"}``; no rule counters of its own."""

    class_name: ClassVar[str] = "NewMatch2V2BallRace"
    menu_name: ClassVar[str] = "抢球大作战"
    ball_positions: ClassVar[tuple[tuple[float, float], ...]] = tuple(
        (40.0 * (i - 3), 120.0 * (j - 1)) for i in (0, 3, 6) for j in range(3))
    ball_colors: ClassVar[tuple[str, ...]] = ("#ffc0cb",) * 4 + ("#ff8c00",) + ("#ffc0cb",) * 4

    def ball_values(self) -> tuple[int, ...]:
        return BALL_RACE_WEIGHTS

    def apply_rules(self, state: MatchState) -> MatchState:
        """Score, game over, exchange (``ProcessControlRules``)."""
        w = jnp.asarray(BALL_RACE_WEIGHTS, I32)
        in_l, in_r = self.in_pockets(state)
        count_l = jnp.sum(jnp.where(in_l, w, 0)).astype(I32)
        count_r = jnp.sum(jnp.where(in_r, w, 0)).astype(I32)
        state = state.replace(scores=by_half(state, count_l, count_r).astype(I32))
        # clutch-shot time: a score difference ends the match at once (MessageBox.Show: no pause)
        decided = state.scores[0] != state.scores[1]
        state = state.replace(done=state.done | ((state.period == CLUTCH_SHOT_TIME) & decided))
        # game over at the whistle
        over = state.remaining_cycles <= 0
        tied = select(state.period == NORMAL_TIME, self.game_over_tie(state), state.replace(done=jnp.asarray(True)))
        after = message_box(select(decided, state.replace(done=jnp.asarray(True)), tied))
        state = select(over, after, state)
        return self.exchange(state)

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"CompetitionPeriod": str(int(state.period))}
