"""Referee rules of the water-polo missions (``Match1V1``/``Match3V3``/``Match5V5.ProcessControlRules``, spec 6).

Written once for one match and shared by every water-polo mission; a :class:`RuleConfig` (static) switches the
per-mission differences. The order inside one cycle is the original's:
dead ball -> foul 1 -> foul 2 -> [foul 3, 5v5] -> goal -> game over -> half-court exchange.
Fish are addressed by flat index ``slot * F + j``; ``Teams[i]`` of the original is strategy slot ``i``.

What each rule does (thresholds for the 100 ms cycle; ``Cycles* = ms_total // MsPerCycle``):

- Dead ball: ball 0 inside a corner box (x <= Left+GoalDepth+R+50 and z <= Top+R+50, and the mirrors). A team
  "touches" when one of its fish has ``|P - ball| <= 120`` mm (float32 length) or a FISH_BALL contact this
  cycle. The touch counters accumulate while the ball stays in a corner; once both are >= 1 the duration counter
  rises **once per remaining fish iteration** (slot order), and a dead ball is called when it reaches 100 (the
  original's early return is reproduced: the counters stop at that fish). The ball goes to the nearest of
  (Left/2, Top/2), (Left/2, Bottom/2), (Right/2, Top/2), (Right/2, Bottom/2) (C# int division; ties keep the
  earlier point) with V = VDir = 0; fish are re-placed (speeds kept). Outside the corners all three counters are 0.
- Foul 1 (3v3, 5v5): while ball 0 is in a forbidden zone (x <= Left+GoalDepth+FZx-R, |z| <= FZz/2-R), each fish
  of the team defending it counts cycles with P inside its zone (x <= Left+GoalDepth+FZx, |z| <= FZz/2), else 0.
  When >= 3 of them have a count > 50, one fish is fouled: meant to be the last one in, but the original compares
  every candidate against the *first* candidate's count without updating the minimum, so the chosen fish is the
  last candidate whose count is below the first one's, else the first (reproduced).
- Foul 2: same zone test for the ball; a defending fish with P in its own goal mouth (x <= Left+GoalDepth,
  |z| <= GoalWidth/2) for > 50 cycles is fouled; all such fish at once.
- While the ball is in neither forbidden zone, the zone/goal/fouled counters of un-fouled fish are cleared (each
  foul handler does this; 1v1 has no forbidden-zone counter to clear but it is always 0 there).
- Penalty (every foul type): a fouled fish is re-placed every cycle for ``cycles_fouled - 1`` cycles (100 in
  3v3/5v5, 80 in 1v1; the counter is incremented before the test) and then released where it is.
  3v3/1v1: x = flag*k*2*BW (flag -1 for the LEFT team; k = 1-based rank among that team's fish with the same foul
  type, counted in fish order, including one being released), z = Top - BL/2, heading pi/2.
  5v5: k counts all foul types of the team in the cycle (foul 1, then 2, then 3 processing), x =
  (0.25 + 0.5(k-0.5)(-1)^k)*2*BW, i.e. 0, +90, -90, +180, ... (recorded in match5v5_chase_600); the LEFT team at z = Top-BL/2 heading pi/2,
  the RIGHT team at z = -(Top-BL/2) heading -pi/2.
- Foul 3 (5v5): from each team's own side, fish 1-2 may not pass x > +500 (toward the opponent) and fish 3-4 may
  not pass x < -500 (the centre-circle radius), mirrored for the right team.
- Goal: ball 0 with x <= Left+GoalDepth-R and |z| <= GoalWidth/2-R (and the mirror). The team on the other half
  scores. In clutch-shot (3) or penalty (2) time the match ends; otherwise kick-off reset
  (``ResetTeamsAndFishes`` + ``ResetBalls`` + ``ResetSomeLocomotionPara``). 5v5 always resets after a goal:
  the kick-off layout after a left-goal, the "goal" layout (the other team kicks off) after a right-goal, or
  the shoot-out layout (clock back to 180 s) after a right-goal in shoot-out time.
- Game over at RemainingCycles <= 0: different scores end the match. A tie in normal time goes to clutch-shot
  time (TotalSeconds = 300, reset). A tie in clutch time ends the match (3v3, 1v1) or, in 5v5, goes to
  shoot-out time (period 4, 180 s, shoot-out layout); a tie in shoot-out time starts another shoot-out (the
  original never ends a tied 5v5; a fixed-length rollout just stops).
- Half-court exchange when RemainingCycles == TotalSeconds*1000/MsPerCycle/2 (also in clutch time): toggle
  ``exchanged`` (TeamsRef reversed) and reset.
- Every message box of the original sets ``pause_needed`` (the tails straighten for one frame).

Resets leave ``prev_pos``/``prev_theta`` alone, set V, omega and VDir to 0 (VDir 0 even for fish facing pi)
and the gears to V0/T7, as ``RoboFish.ResetSomeLocomotionPara`` does.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..match_state import MatchState
from ..ops import where
from ..params import Params
from ..state import F32, I32
from .common import (CLUTCH_SHOT_TIME, EXTRA_TIME, HALF_PI_F, NORMAL_TIME, PENALTY_KICK_TIME, PI_F,
                     SHOOTOUT_TIME, fish_is_left, fish_j, left_slot, reset_locomotion, select, set_clock,
                     set_fish, team_of)

__all__ = ["CLUTCH_SHOT_TIME", "EXTRA_TIME", "FOUL1", "FOUL2", "FOUL3", "FOUL_NONE", "HALF_PI_F", "NORMAL_TIME",
           "PENALTY_KICK_TIME", "PI_F", "SHOOTOUT_TIME", "Layouts", "RuleConfig", "RulesState",
           "apply_water_polo_rules", "ball_in_forbidden_zone", "ball_in_goal", "dead_ball", "fish_in_forbidden_zone",
           "fish_in_goal", "foul1_detect", "foul2_detect", "foul3_detect", "game_over", "goal",
           "half_court_exchange", "reset_kickoff", "serve_penalties"]

FOUL_NONE, FOUL1, FOUL2, FOUL3 = 0, 1, 2, 3


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RulesState:
    """The water-polo referee's counters (``Fish3V3`` fields and ``Match3V3`` private fields). N = 2F fish.

    Attributes:
      foul_flag: (N,) int32 ``FoulFlag`` (0 none, 1, 2, 3 = foul type being served).
      forbidden_count: (N,) int32 ``CountInOwnForbiddenZone`` [cycles].
      goal_area_count: (N,) int32 ``CountInOwnGoalArea`` [cycles].
      fouled_cycles: (N,) int32 ``CountCyclesFouled`` [cycles served].
      dead_ball_duration: () int32 ``DurationTimeDeadBall``.
      dead_ball_touch: (2,) int32 ``DeadBallTeamACount``/``DeadBallTeamBCount`` (by slot).
      fouls: (2,) int32 fouls called against each slot so far (a statistic; not in the original).
      dead_balls: () int32 dead balls called so far (a statistic).
    """

    foul_flag: jax.Array
    forbidden_count: jax.Array
    goal_area_count: jax.Array
    fouled_cycles: jax.Array
    dead_ball_duration: jax.Array
    dead_ball_touch: jax.Array
    fouls: jax.Array
    dead_balls: jax.Array

    def replace(self, **changes: jax.Array) -> RulesState:
        return dataclasses.replace(self, **changes)

    @staticmethod
    def zeros(num_fish: int) -> RulesState:
        z = jnp.zeros((num_fish,), I32)
        return RulesState(foul_flag=z, forbidden_count=z, goal_area_count=z, fouled_cycles=z,
                          dead_ball_duration=jnp.zeros((), I32), dead_ball_touch=jnp.zeros((2,), I32),
                          fouls=jnp.zeros((2,), I32), dead_balls=jnp.zeros((), I32))


@dataclasses.dataclass(frozen=True)
class RuleConfig:
    """Static per-mission rule switches (see the module docstring).

    Attributes:
      foul1, foul3: enable foul 1 (3v3, 5v5) and foul 3 (5v5). Foul 2 is in every water-polo mission.
      foul1_min_fish: fish over the limit needed for a foul 1 (3 in the shipped 3v3 and 5v5).
      fouled_ms: ``TimesFouled`` (10000 in 3v3/5v5, 8000 in 1v1).
      zone_ms: ``TimesInForbiddenzoneWhileFouled`` / ``TimesInGoalWhileFouled`` (5000).
      dead_ball_ms: dead-ball duration limit (10 s -> 100 counts).
      dead_ball_touch_mm: touch distance (120).
      style: "3v3" (also 1v1) or "5v5" (penalty spots, dead-ball placement, goal resets, shoot-out).
      clutch_seconds: clutch-shot time length (300). shootout_seconds: 5v5 shoot-out length (180).
    """

    foul1: bool = True
    foul3: bool = False
    foul1_min_fish: int = 3
    fouled_ms: int = 10000
    zone_ms: int = 5000
    dead_ball_ms: int = 10000
    dead_ball_touch_mm: float = 120.0
    style: str = "3v3"
    clutch_seconds: int = 300
    shootout_seconds: int = 180


# ----------------------------------------------------------------------------------------------------------
# zones


def _ball_in_box(params: Params, ball: jax.Array, depth_minus: int, half_width: int, left: bool) -> jax.Array:
    """Ball centre inside ``x <= Left + depth_minus`` (or the mirror) and ``|z| <= half_width``."""
    fd = params.field
    x, z = ball[0], ball[1]
    inx = x <= F32(fd.left + depth_minus) if left else x >= F32(fd.right - depth_minus)
    return inx & (z >= F32(-half_width)) & (z <= F32(half_width))


def ball_in_forbidden_zone(params: Params, ball: jax.Array, left: bool) -> jax.Array:
    """``IsBallInForbiddenZone``: () bool, ball (2,) [mm]."""
    fd, r = params.field, params.ball_radius
    return _ball_in_box(params, ball, fd.goal_depth + fd.forbidden_zone_x - r, fd.forbidden_zone_z // 2 - r, left)


def ball_in_goal(params: Params, ball: jax.Array, left: bool) -> jax.Array:
    """``IsBallInGoal``: () bool, ball (2,) [mm]."""
    fd, r = params.field, params.ball_radius
    return _ball_in_box(params, ball, fd.goal_depth - r, fd.goal_width // 2 - r, left)


def fish_in_forbidden_zone(params: Params, pos: jax.Array, left: bool) -> jax.Array:
    """``IsRoboFishInForbiddenZone``: (N,) bool for P (N, 2)."""
    fd = params.field
    d, hw = fd.goal_depth + fd.forbidden_zone_x, fd.forbidden_zone_z // 2
    x, z = pos[:, 0], pos[:, 1]
    inx = x <= F32(fd.left + d) if left else x >= F32(fd.right - d)
    return inx & (z >= F32(-hw)) & (z <= F32(hw))


def fish_in_goal(params: Params, pos: jax.Array, left: bool) -> jax.Array:
    """``IsRoboFishInGoal``: (N,) bool for P (N, 2)."""
    fd = params.field
    hw = fd.goal_width // 2
    x, z = pos[:, 0], pos[:, 1]
    inx = x <= F32(fd.left + fd.goal_depth) if left else x >= F32(fd.right - fd.goal_depth)
    return inx & (z >= F32(-hw)) & (z <= F32(hw))


def reset_kickoff(state: MatchState, left_layout: np.ndarray, right_layout: np.ndarray,
                  clear_rules: bool = True) -> MatchState:
    """``ResetTeamsAndFishes`` + ``ResetBalls`` + ``ResetSomeLocomotionPara``.

    Args:
      left_layout, right_layout: (F, 2) float32 [mm] positions of ``TeamsRef[0]`` (left) and ``TeamsRef[1]``.
    The left team faces 0, the right team pi. Balls go to (0, 0) at rest. Foul flags and counters are cleared.
    """
    fish = state.fish
    n = fish.pos.shape[0]
    f = n // 2
    is_left = fish_is_left(state, f)
    j = fish_j(n, f)
    pos = where(is_left[:, None], jnp.asarray(left_layout, F32)[j], jnp.asarray(right_layout, F32)[j])
    theta = where(is_left, F32(0), PI_F)
    state = reset_locomotion(state.replace(fish=fish.replace(pos=pos, theta=theta)))
    balls = state.balls.replace(pos=jnp.zeros_like(state.balls.pos))
    rules = state.rules
    if clear_rules:
        z = jnp.zeros((n,), I32)
        rules = rules.replace(foul_flag=z, forbidden_count=z, goal_area_count=z, fouled_cycles=z)
    return state.replace(balls=balls, rules=rules)


# ----------------------------------------------------------------------------------------------------------
# individual rules; each returns the new state and whether a message box was shown (pause)


def dead_ball(params: Params, cfg: RuleConfig, state: MatchState) -> MatchState:
    """``DeadBallHandler`` (see the module docstring)."""
    fd, r = params.field, params.ball_radius
    n = state.fish.pos.shape[0]
    f = n // 2
    rules = state.rules
    b = state.balls.pos[0]
    bx, bz = b[0], b[1]
    xl = F32(fd.goal_depth + fd.left + r + 50)
    xr = F32(fd.right - fd.goal_depth - r - 50)
    zt = F32(fd.top + r + 50)
    zb = F32(fd.bottom - r - 50)
    in_corner = ((bx <= xl) & (bz <= zt)) | ((bx <= xl) & (bz >= zb)) | ((bx >= xr) & (bz <= zt)) | (
        (bx >= xr) & (bz >= zb))

    d = state.fish.pos - b[None, :]
    dist = jnp.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    touch = (dist <= F32(cfg.dead_ball_touch_mm)) | state.fish_ball_contact
    team = team_of(n, f)
    cum_a = rules.dead_ball_touch[0] + jnp.cumsum((touch & (team == 0)).astype(I32))
    cum_b = rules.dead_ball_touch[1] + jnp.cumsum((touch & (team == 1)).astype(I32))
    both = (cum_a >= 1) & (cum_b >= 1)
    dur = rules.dead_ball_duration + jnp.cumsum(both.astype(I32))
    limit = cfg.dead_ball_ms // params.ms_per_cycle
    hit = both & (dur >= limit)
    is_dead = in_corner & jnp.any(hit)
    stop = where(jnp.any(hit), jnp.argmax(hit), n - 1)  # the original returns at the first hit
    new_touch = jnp.stack([cum_a[stop], cum_b[stop]])
    new_dur = dur[stop]
    zero2 = jnp.zeros((2,), I32)
    rules = rules.replace(
        dead_ball_touch=where(in_corner, new_touch, zero2).astype(I32),
        dead_ball_duration=where(in_corner, new_dur, 0).astype(I32),
        dead_balls=rules.dead_balls + is_dead.astype(I32),
    )
    state = state.replace(rules=rules)

    # free-kick point: nearest of LT, LB, RT, RB (int division truncates toward 0 as in C#)
    def half(v: int) -> int:
        return int(v / 2)

    pts = np.array([[half(fd.left), half(fd.top)], [half(fd.left), half(fd.bottom)],
                    [half(fd.right), half(fd.top)], [half(fd.right), half(fd.bottom)]], np.float32)
    dp = jnp.asarray(pts) - b[None, :]
    d2 = dp[:, 0] * dp[:, 0] + dp[:, 1] * dp[:, 1]
    k = jnp.argmin(d2)  # first minimum = the original's strict-< scan
    p = jnp.asarray(pts)[k]
    balls = state.balls
    placed_balls = balls.replace(pos=balls.pos.at[0].set(p), v=balls.v.at[0].set(0), vdir=balls.vdir.at[0].set(0))

    bl, bw = params.fish.body_length, params.fish.body_width
    j = fish_j(n, f).astype(F32)
    is_left = fish_is_left(state, f)
    x_left = p[0] - F32(bl + r)
    x_right = p[0] + F32(bl + r)
    z_line = p[1] + F32(3 * bw) * (j - F32(1))
    placed = state.replace(balls=placed_balls)
    if cfg.style == "5v5":
        # only fish in the ball's half (beyond the centre circle) are moved; the "other" team's fish 0 goes
        # one row above, the rest use rows (j - 3)
        cc = F32(fd.center_circle_radius)
        z_alt = where(j == 0, p[1] - F32(3 * bw), p[1] + F32(3 * bw) * (j - F32(3)))
        x = state.fish.pos[:, 0]
        ball_left = p[0] < 0
        move = where(ball_left, x < -cc, x > cc)
        own_row = where(ball_left, is_left, ~is_left)  # the team whose half it is uses rows j - 1
        z_new = where(own_row, z_line, z_alt)
        placed = set_fish(placed, move, x=where(is_left, x_left, x_right), z=z_new,
                           theta=where(is_left, F32(0), PI_F))
    else:
        every = jnp.ones((n,), bool)
        placed = set_fish(placed, every, x=where(is_left, x_left, x_right), z=z_line,
                           theta=where(is_left, F32(0), PI_F))
    placed = placed.replace(pause_needed=jnp.asarray(True))
    return select(is_dead, placed, state)


def _penalty_spot(params: Params, cfg: RuleConfig, state: MatchState, k: jax.Array
                  ) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(x, z, theta) (N,) of a fouled fish of rank k (N,) int32 (1-based within its team)."""
    fd = params.field
    bl, bw = params.fish.body_length, params.fish.body_width
    n = state.fish.pos.shape[0]
    is_left = fish_is_left(state, n // 2)
    z_top = F32(fd.top - bl // 2)
    if cfg.style == "5v5":
        kf = k.astype(F32)
        half = F32(0.5) * (kf - F32(0.5))
        a = F32(0.25) + where(k % 2 == 0, half, -half)  # 0.25 + 0.5(k-0.5)(-1)^k: the sign is on the 2nd term
        x = a * F32(2 * bw)
        z = where(is_left, z_top, -z_top)
        th = where(is_left, HALF_PI_F, -HALF_PI_F)
    else:
        flag = where(is_left, -1, 1)
        x = (flag * k * (2 * bw)).astype(F32)
        z = jnp.full((n,), z_top, F32)
        th = jnp.full((n,), HALF_PI_F, F32)
    return x, z, th


def serve_penalties(params: Params, cfg: RuleConfig, state: MatchState, foul_type: int,
                    rank_offset: jax.Array) -> tuple[MatchState, jax.Array]:
    """The "foul processing" loop for one foul type: re-place fouled fish, release those that have served.

    Args: rank_offset: (2,) int32 fouled fish already counted this cycle per team (5v5 shares the count).
    Returns: (state, new rank_offset).
    """
    n = state.fish.pos.shape[0]
    f = n // 2
    rules = state.rules
    cycles_fouled = cfg.fouled_ms // params.ms_per_cycle
    serving = rules.foul_flag == foul_type
    per_team = serving.reshape(2, f).astype(I32)
    rank = (jnp.cumsum(per_team, axis=1) + rank_offset[:, None]).reshape(n)
    served = rules.fouled_cycles + serving.astype(I32)
    place = serving & (served < cycles_fouled)
    release = serving & ~place
    x, z, th = _penalty_spot(params, cfg, state, rank)
    state = set_fish(state, place, x=x, z=z, theta=th)
    zero = jnp.zeros((n,), I32)
    rules = rules.replace(
        fouled_cycles=where(release, 0, served).astype(I32),
        foul_flag=where(release, FOUL_NONE, rules.foul_flag).astype(I32),
        forbidden_count=where(release & (foul_type == FOUL1), zero, rules.forbidden_count),
        goal_area_count=where(release & (foul_type != FOUL1), zero, rules.goal_area_count),
    )
    return state.replace(rules=rules), rank_offset + per_team.sum(axis=1)


def _zone_defender_mask(params: Params, state: MatchState) -> tuple[jax.Array, jax.Array, jax.Array]:
    """(ball in left FZ, ball in right FZ (and not left), defending-team mask (N,))."""
    n = state.fish.pos.shape[0]
    b = state.balls.pos[0]
    in_l = ball_in_forbidden_zone(params, b, True)
    in_r = ~in_l & ball_in_forbidden_zone(params, b, False)
    is_left = fish_is_left(state, n // 2)
    defending = (in_l & is_left) | (in_r & ~is_left)
    return in_l, in_r, defending


def _clear_when_ball_out(state: MatchState, in_zone: jax.Array) -> MatchState:
    """Ball in neither forbidden zone: clear the zone, goal-area and fouled counters of un-fouled fish."""
    rules = state.rules
    clear = ~in_zone & (rules.foul_flag == FOUL_NONE)
    rules = rules.replace(forbidden_count=where(clear, 0, rules.forbidden_count).astype(I32),
                          fouled_cycles=where(clear, 0, rules.fouled_cycles).astype(I32),
                          goal_area_count=where(clear, 0, rules.goal_area_count).astype(I32))
    return state.replace(rules=rules)


def _count_foul(state: MatchState, fouled: jax.Array) -> MatchState:
    n = fouled.shape[0]
    per_slot = fouled.reshape(2, n // 2).sum(axis=1).astype(I32)
    rules = state.rules.replace(fouls=state.rules.fouls + per_slot)
    return state.replace(rules=rules, pause_needed=state.pause_needed | jnp.any(fouled))


def foul1_detect(params: Params, cfg: RuleConfig, state: MatchState) -> MatchState:
    """``FoulType1Handler`` detection part (see the module docstring for the minimum bug)."""
    n = state.fish.pos.shape[0]
    rules = state.rules
    in_l, in_r, defending = _zone_defender_mask(params, state)
    pos = state.fish.pos
    in_zone = where(in_l, fish_in_forbidden_zone(params, pos, True), fish_in_forbidden_zone(params, pos, False))
    count = where(defending, where(in_zone, rules.forbidden_count + 1, 0), rules.forbidden_count)
    limit = cfg.zone_ms // params.ms_per_cycle
    cand = defending & (count > limit)
    idx = jnp.arange(n)
    first = jnp.argmax(cand)
    later = cand & (idx > first) & (count < count[first])
    last_later = n - 1 - jnp.argmax(later[::-1])
    chosen = where(jnp.any(later), last_later, first)
    fire = jnp.sum(cand) >= cfg.foul1_min_fish
    fouled = fire & (idx == chosen)
    rules = rules.replace(
        forbidden_count=where(fouled, 0, count).astype(I32),
        foul_flag=where(fouled, FOUL1, rules.foul_flag).astype(I32),
        fouled_cycles=where(fouled, 0, rules.fouled_cycles).astype(I32),
    )
    state = _count_foul(state.replace(rules=rules), fouled)
    return _clear_when_ball_out(state, in_l | in_r)


def foul2_detect(params: Params, cfg: RuleConfig, state: MatchState) -> MatchState:
    """``FoulType2Handler`` detection part: defenders in their own goal mouth for > 50 cycles."""
    rules = state.rules
    in_l, in_r, defending = _zone_defender_mask(params, state)
    pos = state.fish.pos
    in_goal = where(in_l, fish_in_goal(params, pos, True), fish_in_goal(params, pos, False))
    count = where(defending, where(in_goal, rules.goal_area_count + 1, 0), rules.goal_area_count)
    fouled = defending & (count > cfg.zone_ms // params.ms_per_cycle)
    rules = rules.replace(
        goal_area_count=where(fouled, 0, count).astype(I32),
        foul_flag=where(fouled, FOUL2, rules.foul_flag).astype(I32),
        fouled_cycles=where(fouled, 0, rules.fouled_cycles).astype(I32),
    )
    state = _count_foul(state.replace(rules=rules), fouled)
    return _clear_when_ball_out(state, in_l | in_r)


def foul3_detect(params: Params, cfg: RuleConfig, state: MatchState) -> MatchState:
    """``FoulType3Handler`` detection (5v5): defenders 1-2 past +500, forwards 3-4 past -500 (own view)."""
    n = state.fish.pos.shape[0]
    f = n // 2
    j = fish_j(n, f)
    is_left = fish_is_left(state, f)
    cc = F32(params.field.center_circle_radius)
    x = state.fish.pos[:, 0]
    fwd = where(is_left, x > cc, x < -cc)  # went toward the opponent
    back = where(is_left, x < -cc, x > cc)  # went toward its own goal
    fouled = (((j == 1) | (j == 2)) & fwd) | (((j == 3) | (j == 4)) & back)
    rules = state.rules
    rules = rules.replace(
        foul_flag=where(fouled, FOUL3, rules.foul_flag).astype(I32),
        fouled_cycles=where(fouled, 0, rules.fouled_cycles).astype(I32),
        goal_area_count=where(fouled, 0, rules.goal_area_count).astype(I32),
    )
    return _count_foul(state.replace(rules=rules), fouled)


@dataclasses.dataclass(frozen=True)
class Layouts:
    """Kick-off placements, each a pair ((F, 2) left team, (F, 2) right team) of float32 [mm] positions.

    Attributes:
      kickoff: ``ResetTeamsAndFishes``. after_right_goal: 5v5 ``ResetGoalHandler`` (None elsewhere).
      shootout: 5v5 ``ResetShootout`` (None elsewhere).
    """

    kickoff: tuple[np.ndarray, np.ndarray]
    after_right_goal: tuple[np.ndarray, np.ndarray] | None = None
    shootout: tuple[np.ndarray, np.ndarray] | None = None


def _clear_team_fouls(state: MatchState, team_mask: jax.Array) -> MatchState:
    r = state.rules
    z = jnp.zeros_like(r.foul_flag)
    return state.replace(rules=r.replace(
        foul_flag=where(team_mask, z, r.foul_flag), fouled_cycles=where(team_mask, z, r.fouled_cycles),
        goal_area_count=where(team_mask, z, r.goal_area_count),
        forbidden_count=where(team_mask, z, r.forbidden_count)))


def goal(params: Params, cfg: RuleConfig, layouts: Layouts, state: MatchState) -> MatchState:
    """``GoalHandler``: score for the team on the other half, then end (clutch time) or reset."""
    n = state.fish.pos.shape[0]
    f = n // 2
    b = state.balls.pos[0]
    in_l = ball_in_goal(params, b, True)
    in_r = ~in_l & ball_in_goal(params, b, False)
    scored = in_l | in_r
    ls = left_slot(state)
    scorer = where(in_l, 1 - ls, ls)  # a left-goal counts for the team on the right half
    team = team_of(n, f)
    after = _clear_team_fouls(state, team == scorer)
    after = after.replace(scores=after.scores.at[scorer].add(1), pause_needed=jnp.asarray(True))
    ends = (state.period == CLUTCH_SHOT_TIME) | (state.period == PENALTY_KICK_TIME)
    after = after.replace(done=after.done | ends)
    kick = reset_kickoff(after, *layouts.kickoff)
    if cfg.style == "5v5":
        # a goal always resets; which layout depends on the goal and the period
        right = reset_kickoff(after, *layouts.after_right_goal)
        shoot = set_clock(reset_kickoff(after, *layouts.shootout), cfg.shootout_seconds, params.ms_per_cycle)
        right = select(state.period == SHOOTOUT_TIME, shoot, right)
        after = select(in_l, kick, right)
    else:
        after = select(ends, after, kick)
    return select(scored, after, state)


def game_over(params: Params, cfg: RuleConfig, layouts: Layouts, state: MatchState) -> MatchState:
    """``GameOverHandler`` at RemainingCycles <= 0: a winner ends it; a tie goes to clutch / shoot-out time."""
    over = state.remaining_cycles <= 0
    s = state.scores
    decided = s[0] != s[1]
    r = state.rules
    z = jnp.zeros_like(r.foul_flag)
    cleared = state.replace(rules=r.replace(foul_flag=z, fouled_cycles=z, goal_area_count=z))
    clutch = set_clock(reset_kickoff(cleared, *layouts.kickoff), cfg.clutch_seconds, params.ms_per_cycle)
    clutch = clutch.replace(period=jnp.asarray(CLUTCH_SHOT_TIME, I32))
    in_normal = state.period == NORMAL_TIME
    if cfg.style == "5v5":
        shoot = set_clock(reset_kickoff(cleared, *layouts.shootout), cfg.shootout_seconds, params.ms_per_cycle)
        shoot = shoot.replace(period=jnp.asarray(SHOOTOUT_TIME, I32))
        tied = select(in_normal, clutch, shoot)
    else:
        tied = select(in_normal, clutch, state.replace(done=jnp.asarray(True)))
    after = select(decided, state.replace(done=jnp.asarray(True)), tied)
    after = after.replace(pause_needed=jnp.asarray(True))
    return select(over, after, state)


def half_court_exchange(params: Params, layouts: Layouts, state: MatchState) -> MatchState:
    """``HalfCourtExchangeHandler``: at half time toggle ``exchanged`` (TeamsRef reversed) and reset."""
    half = state.total_seconds * 1000 // params.ms_per_cycle // 2
    fire = state.remaining_cycles == half
    after = state.replace(exchanged=~state.exchanged, pause_needed=jnp.asarray(True))
    after = reset_kickoff(after, *layouts.kickoff)
    return select(fire, after, state)


def apply_water_polo_rules(params: Params, cfg: RuleConfig, layouts: Layouts, state: MatchState) -> MatchState:
    """``ProcessControlRules`` of the water-polo missions, in the original's order."""
    state = dead_ball(params, cfg, state)
    offset = jnp.zeros((2,), I32)
    shared = cfg.style == "5v5"  # 5v5 ranks fouled fish across foul types
    if cfg.foul1:
        state = foul1_detect(params, cfg, state)
        state, o = serve_penalties(params, cfg, state, FOUL1, offset)
        offset = o if shared else offset
    state = foul2_detect(params, cfg, state)
    state, o = serve_penalties(params, cfg, state, FOUL2, offset)
    offset = o if shared else offset
    if cfg.foul3:
        state = foul3_detect(params, cfg, state)
        state, _ = serve_penalties(params, cfg, state, FOUL3, offset)
    state = goal(params, cfg, layouts, state)
    state = game_over(params, cfg, layouts, state)
    return half_court_exchange(params, layouts, state)
