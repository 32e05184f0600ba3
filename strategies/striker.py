"""A competitive parametric strategy built on PoseToPose and Dribble: striker, supporters and a defender.

Roles by fish index (static; they depend only on the team size F):

* **aim**: of 7 points across the opponent goal mouth (z = -1..+1 x ``aim_spread_mm`` on the goal line) the
  striker aims at the one whose line from the ball is clearest of every other fish (hull vertices and centres;
  score = min(clearance, ``aim_cap_mm``) - ``aim_centre_w`` x |z|, :func:`choose_aim`), so it threads the gap
  a parked defence leaves instead of pushing the ball into a fish in front of the goal centre.
* **striker** (fish 0): steers to the waypoint ``approach_dis_mm`` behind the
  ball on the ball -> aim line (with :func:`steer_codes`, or ``dribble`` from its centre when
  ``approach_steer`` <= 0.5); once within ``reach_mm`` of that waypoint, or once the ball lies
  within ``line_deg`` of the ball -> aim direction as seen from the fish (``keep_deg`` once its head is within
  ``keep_mm`` of the ball), it pushes: it steers its head at the point ``push_lead_mm`` beyond the ball on the
  ball -> aim line, over-correcting by ``push_gain`` (heading = aim direction + push_gain x
  (head -> that point - aim direction) + ``push_bias_deg``), so a ball sliding off one side of the nose is
  followed to that side and the fish gets back behind it; it swims at ``push_vcode`` (:func:`steer_codes`;
  slow, because the pose noise turns a fish by up to v^2/500000 rad a cycle, spec 2.5), or at
  ``dribble_vcode1`` while its head is farther than ``charge_mm`` from the ball (steering from the heading
  it will have ``turn_lead_cycles`` ahead, as the gear ramp delays every turn). Every fresh fish-ball contact
  stops the ball dead (spec 5.3), so the ball only travels while a fish keeps pushing it. A ball that drifts
  off the nose beyond ``keep_deg`` ends the push and the striker re-approaches; a striker on the goal side of
  the ball first steers to a point ``detour_mm`` beside the ball so it does not push it backwards.
* **defender** (the last fish; fish 1 in 5v5): holds, with ``pose_to_pose``, the point ``guard_radius_mm``
  from the centre of its own goal towards the ball, facing the ball, kept out of its goal mouth and goal
  blocks; it clears the ball (the striker's push) when the ball comes
  within ``clear_mm`` of its head on its front side.
* **supporters** (the others): when an opponent fish lies within ``block_mm`` of the ball -> aim segment
  (ahead of the ball), ram it (the blocker nearest the supporter) at ``ram_vcode``, steering at the point
  ``ram_side_mm`` beyond its centre on its side of the attack line: fish-fish contacts move both fish by
  position and never change a fish's speed (spec 5.4), so a swimming fish shoves a parked one out of the goal
  mouth. Otherwise they hold, with ``pose_to_pose``, points ``support_back_mm`` behind the ball and
  ``support_side_mm`` to alternate sides of the attack line, and push the ball at the goal themselves when
  they find themselves close behind it (head within ``engage_mm``), facing the aim (``align_deg``,
  ``align_lateral_mm``).

What the strategy sees: the own and opponent fish poses come from their hulls (:func:`hull_pose`), which the
platform hands out without the observation noise; the ball position is smoothed in the policy state
(estimate += ``ball_filter`` x (observed - estimate), reset when the ball jumps ``BALL_SNAP_MM``).

In 5v5 the FOUL3 zones are respected (fish 1-2 stay at x <= +CenterCircleRadius, fish 3-4 at x >= -radius,
in the team's own view; targets are clamped 150 mm inside and a fish outside its zone never pushes or rams).

Side of the field: everything is computed in world coordinates from ``obs.is_left`` (``MyHalfCourt``), so the
strategy attacks the right goal on the LEFT half and the left goal on the RIGHT half, and it flips at the
half-court exchange. Field geometry comes **by closure** (the factory's ``field`` argument, a static mission
constant, default the 3000x2000 pool); the policy parameters are only the gains (:class:`StrikerGains`), the
CMA-ES search space, with bounds from :func:`bounds`. The policy state (:func:`init_state`) is the (F,) int32
PoseToPose ``times`` counters, reset whenever a fish stops using PoseToPose or its temporary point moves
``reset_mm`` away (the original never resets it itself, and a stale counter locks PoseToPose in its phase 2),
and the ball estimate.

Arithmetic: float32, with ``sin``/``cos``/``arctan2`` from :mod:`urwpg_jax.portable_math` (float64, rounded), so
the C# export (``urwpg export striker``, ``strategies/export/striker.cs.in``) takes the same decisions.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax import portable_math as pm
from urwpg_jax.helpers import PoseToPoseGains, dribble, get_angle_degree, pose_to_pose, to_radians
from urwpg_jax.observe import Observation
from urwpg_jax.params import FieldGeometry
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

NAME = "striker"

STRIKER, SUPPORT, DEFENDER = 0, 1, 2
MODE_POSE, MODE_PUSH, MODE_STEER, MODE_RAM = 0, 1, 2, 3
ZONE_MARGIN_MM = 150.0  # targets stay this far inside a FOUL3 zone limit
WALL_MARGIN_MM = 100.0  # targets stay this far from the walls and the goal-block faces
MS_PER_CYCLE = 100  # the matches' cycle (omega is in rad/s)
BALL_SNAP_MM = 200.0  # an observed ball this far from the estimate resets it (kick-off, goal, dead ball)

# name: (default, lower, upper). Angles in degrees, distances in mm, codes are rounded to integers.
# The defaults of the push, aim and ram gains (and line_deg, ball_filter, turn_scale,
# charge_mm) come from a short CMA-ES search against demo_3v3 with noise (urwpg tune --shaping 0.3,
# 12 generations x 16), rounded; turn_lead_cycles from a sweep; the other defaults are hand-set.
_GAINS: dict[str, tuple[float, float, float]] = {
    "approach_dis_mm": (200.0, 80.0, 500.0),  # the striker's waypoint this far behind the ball
    "pose_ang_deg": (30.0, 10.0, 90.0),  # PoseToPose angThreshold (sharp turn above it)
    "pose_reach": (0.5, 0.1, 1.0),  # PoseToPose tmp_ratio: phase 2 within this fraction of disThreshold
    "reset_mm": (400.0, 100.0, 1500.0),  # reset `times` when the temporary point is this far from the fish
    "reach_mm": (90.0, 20.0, 300.0),  # the striker pushes once its centre is this close to its waypoint ...
    "line_deg": (7.2, 5.0, 60.0),  # ... or the fish->ball direction is this close to the ball->goal one
    "keep_deg": (45.0, 20.0, 80.0),  # a striker close to the ball keeps pushing within this angle off the line
    "keep_mm": (300.0, 120.0, 600.0),  # ... while its head is this close to the ball
    "push_vcode": (9.0, 3.0, 14.0),  # VCode of the push (the heading noise grows with v^2: slow is straight)
    "push_lead_mm": (15.0, 0.0, 800.0),  # the push steers the head at the point this far beyond the ball ...
    "push_gain": (3.0, 0.5, 6.0),  # ... heading = aim direction + this x (head->that point - aim direction)
    "push_bias_deg": (-10.0, -20.0, 20.0),  # ... plus this (contacts only ever turn a fish to +theta, 5.3)
    "charge_mm": (380.0, 0.0, 1000.0),  # a pusher with its head farther from the ball: dribble_vcode1
    "aim_spread_mm": (230.0, 0.0, 400.0),  # the 7 aim points span z = +-this on the goal line
    "aim_centre_w": (0.01, 0.0, 3.0),  # aim score = min(clearance, aim_cap_mm) - this x |aim z|
    "aim_cap_mm": (160.0, 60.0, 600.0),  # a ball->aim line this far from every fish counts as fully open
    "block_mm": (325.0, 50.0, 600.0),  # a fish this close to the ball->aim segment blocks it (rammed)
    "ram_side_mm": (350.0, -300.0, 500.0),  # rams aim this far beyond the blocker, away from the line
    "ram_vcode": (11.0, 3.0, 14.0),  # VCode of a supporter's ram
    "ball_filter": (0.37, 0.05, 1.0),  # ball estimate += this x (observed - estimate) (1: no filter)
    "push_slow_deg": (40.0, 10.0, 90.0),  # the push slows to V1 (turns nearly in place) above this heading error
    "turn_lead_cycles": (5.0, 0.0, 20.0),  # steer from the heading the fish will have after this many cycles
    "turn_scale": (0.41, 0.4, 4.0),  # scales the steer turn-code thresholds (0.05/0.15/0.4/0.8 rad)
    "approach_steer": (1.0, 0.0, 1.0),  # > 0.5: the striker approaches with the steer of the push, else Dribble
    "approach_slow_deg": (69.0, 20.0, 120.0),  # the steered approach slows to V1 above this heading error
    "engage_mm": (250.0, 120.0, 600.0),  # head-to-ball distance under which a lined-up supporter pushes
    "align_deg": (35.0, 5.0, 90.0),  # supporter heading error to the ball->goal direction allowed for pushing
    "align_lateral_mm": (80.0, 20.0, 200.0),  # supporter offset from the ball->goal line allowed for pushing
    "dribble_theta1_deg": (10.0, 1.0, 45.0),  # Dribble angleTheta1
    "dribble_theta2_deg": (60.0, 20.0, 150.0),  # Dribble angleTheta2
    "dribble_dis_mm": (300.0, 50.0, 1500.0),  # Dribble disThreshold
    "dribble_vcode1": (10.0, 1.0, 14.0),  # Dribble VCode1 (far)
    "dribble_vcode2": (10.0, 1.0, 14.0),  # Dribble VCode2 (near)
    "dribble_cycles": (10.0, 3.0, 20.0),  # Dribble cycles (overshoot guard horizon)
    "detour_mm": (300.0, 100.0, 600.0),  # a striker in front of the ball goes this far beside it first
    "guard_radius_mm": (400.0, 250.0, 900.0),  # defender's distance from its goal centre towards the ball
    "guard_dis_mm": (150.0, 50.0, 400.0),  # defender's PoseToPose disThreshold
    "clear_mm": (250.0, 100.0, 600.0),  # defender clears the ball within this head distance
    "support_back_mm": (600.0, 200.0, 1200.0),  # supporters' distance behind the ball
    "support_side_mm": (400.0, 0.0, 800.0),  # supporters' offset to the side of the attack line
    "support_dis_mm": (150.0, 50.0, 400.0),  # supporters' PoseToPose disThreshold
}


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class StrikerGains:
    """The tunable gains (all () float32 arrays; see ``_GAINS`` in the source for meaning and bounds).

    Attributes: approach_dis_mm, pose_ang_deg, pose_reach, reset_mm, reach_mm, line_deg, keep_deg,
    keep_mm, push_vcode, push_lead_mm, push_gain, push_bias_deg, charge_mm, aim_spread_mm, aim_centre_w,
    aim_cap_mm, block_mm, ram_side_mm, ram_vcode, ball_filter, push_slow_deg, turn_lead_cycles,
    turn_scale, approach_steer, approach_slow_deg, engage_mm, align_deg, align_lateral_mm,
    dribble_theta1_deg, dribble_theta2_deg, dribble_dis_mm, dribble_vcode1, dribble_vcode2,
    dribble_cycles, detour_mm, guard_radius_mm, guard_dis_mm, clear_mm, support_back_mm, support_side_mm,
    support_dis_mm.
    """

    approach_dis_mm: jax.Array
    pose_ang_deg: jax.Array
    pose_reach: jax.Array
    reset_mm: jax.Array
    reach_mm: jax.Array
    line_deg: jax.Array
    keep_deg: jax.Array
    keep_mm: jax.Array
    push_vcode: jax.Array
    push_lead_mm: jax.Array
    push_gain: jax.Array
    push_bias_deg: jax.Array
    charge_mm: jax.Array
    aim_spread_mm: jax.Array
    aim_centre_w: jax.Array
    aim_cap_mm: jax.Array
    block_mm: jax.Array
    ram_side_mm: jax.Array
    ram_vcode: jax.Array
    ball_filter: jax.Array
    push_slow_deg: jax.Array
    turn_lead_cycles: jax.Array
    turn_scale: jax.Array
    approach_steer: jax.Array
    approach_slow_deg: jax.Array
    engage_mm: jax.Array
    align_deg: jax.Array
    align_lateral_mm: jax.Array
    dribble_theta1_deg: jax.Array
    dribble_theta2_deg: jax.Array
    dribble_dis_mm: jax.Array
    dribble_vcode1: jax.Array
    dribble_vcode2: jax.Array
    dribble_cycles: jax.Array
    detour_mm: jax.Array
    guard_radius_mm: jax.Array
    guard_dis_mm: jax.Array
    clear_mm: jax.Array
    support_back_mm: jax.Array
    support_side_mm: jax.Array
    support_dis_mm: jax.Array

    @staticmethod
    def from_values(values: dict[str, float]) -> StrikerGains:
        """Gains from a name -> value dict (missing names keep their defaults; unknown names are refused)."""
        unknown = set(values) - set(_GAINS)
        if unknown:
            raise ValueError(f"unknown striker gains {sorted(unknown)}; known: {sorted(_GAINS)}")
        return StrikerGains(**{k: jnp.asarray(values.get(k, d), F32) for k, (d, _, _) in _GAINS.items()})


def default_gains() -> StrikerGains:
    """The hand-set defaults (a sensible starting point for the search)."""
    return StrikerGains.from_values({})


def bounds() -> tuple[StrikerGains, StrikerGains]:
    """(lower, upper) gains: the box of the CMA-ES search space (same pytree structure as the gains)."""
    lo = StrikerGains(**{k: jnp.asarray(v[1], F32) for k, v in _GAINS.items()})
    hi = StrikerGains(**{k: jnp.asarray(v[2], F32) for k, v in _GAINS.items()})
    return lo, hi


def roles(f: int) -> np.ndarray:
    """(f,) int role of each fish: striker first, the defender last (fish 1 in 5v5, for FOUL3), supporters."""
    if f == 1:
        return np.array([STRIKER])
    r = np.full((f,), SUPPORT)
    r[0] = STRIKER
    r[1 if f == 5 else f - 1] = DEFENDER
    return r


def zones(f: int, field: FieldGeometry) -> tuple[np.ndarray, np.ndarray]:
    """((f,), (f,)) float32 [mm] own-view x limits of each fish's targets (+-inf where the rules set none).

    Own view: x as seen by a team attacking +x. In 5v5 (FOUL3) fish 1-2 stay at x <= +r and fish 3-4 at
    x >= -r, r = CenterCircleRadiusMm, with ``ZONE_MARGIN_MM`` to spare.
    """
    lo, hi = np.full((f,), -np.inf, np.float32), np.full((f,), np.inf, np.float32)
    if f == 5:
        r = np.float32(field.center_circle_radius - ZONE_MARGIN_MM)
        hi[1:3], lo[3:5] = r, -r
    return lo, hi


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Plan:
    """What each fish is doing this cycle (all arrays over the F fish).

    Attributes: mode (F,) int32 MODE_POSE (PoseToPose), MODE_PUSH (steer through the ball towards the aim
    point, :func:`steer_codes`), MODE_STEER (to a waypoint: steer or Dribble, see ``approach_steer``) or
    MODE_RAM (steer at a ram point); pose_dest (F, 2) [mm], pose_dir (F,) [rad], pose_dis (F,) [mm] the
    PoseToPose arguments; steer_dest (F, 2) [mm] the destination of the fish centre (waypoint, ram point, or
    for a push a point 1000 mm along the push heading) and steer_dir (F,) [rad] the Dribble destDirRad;
    steer_v (F,) float32 the steer's VCode (``push_vcode``, ``ram_vcode`` or ``dribble_vcode1``); aim (2,)
    [mm] the chosen aim point in the opponent goal mouth.
    """

    mode: jax.Array
    pose_dest: jax.Array
    pose_dir: jax.Array
    pose_dis: jax.Array
    steer_dest: jax.Array
    steer_dir: jax.Array
    steer_v: jax.Array
    aim: jax.Array


def _len(v: jax.Array) -> jax.Array:
    """(...) length of (..., 2) vectors, summed as x*x + z*z (a sum over the size-2 axis is slow under vmap)."""
    return jnp.sqrt(v[..., 0] * v[..., 0] + v[..., 1] * v[..., 1])


def _unit(v: jax.Array) -> jax.Array:
    n = _len(v)[..., None]
    return v / jnp.where(n > 0, n, F32(1))


def _angle(v: jax.Array) -> jax.Array:
    """(...) float32 [rad] direction of v the way strategies compute it (GetAngleDegree + ToRadians)."""
    return to_radians(get_angle_degree(v))


def _wrap(a: jax.Array) -> jax.Array:
    return pm.arctan2(pm.sin(a), pm.cos(a))


def hull_pose(view: Any) -> tuple[jax.Array, jax.Array]:
    """((F, 2) [mm], (F,) [rad]) each fish's centre and heading from its hull, which the platform hands out
    without observation noise (spec 2.6: only ``PositionMm`` and the heading are perturbed): the head point
    ``hull[:, 0]`` lies 30 mm ahead of the midpoint of the head-base vertices ``hull[:, 1]``, ``hull[:, 6]``,
    and the centre 80 mm behind that midpoint."""
    mid = 0.5 * (view.hull[:, 1] + view.hull[:, 6])
    d = _unit(view.hull[:, 0] - mid)
    return mid - F32(80) * d, pm.arctan2(d[:, 1], d[:, 0])


AIM_FRACTIONS = (-1.0, -2 / 3, -1 / 3, 0.0, 1 / 3, 2 / 3, 1.0)  # aim z / aim_spread_mm across the mouth


def _segment_dist(a: jax.Array, b: jax.Array, q: jax.Array) -> jax.Array:
    """(..., K) float32 [mm] distance of points q (K, 2) from segments a -> b ((..., 2) each); inf for points
    not strictly ahead of a (their projection falls before a), which do not block what a is pushed along.

    Written on x and z separately: reductions over a size-2 axis, batched under vmap, run ~10x slower on CPU.
    """
    ax, az, bx, bz = a[..., 0:1], a[..., 1:2], b[..., 0:1], b[..., 1:2]  # (..., 1) against (K,)
    qx, qz = q[:, 0], q[:, 1]
    dx, dz = bx - ax, bz - az
    l2 = jnp.maximum(dx * dx + dz * dz, F32(1))
    t = ((qx - ax) * dx + (qz - az) * dz) / l2
    tc = jnp.clip(t, 0, 1)
    ex, ez = qx - (ax + tc * dx), qz - (az + tc * dz)
    return jnp.where(t > 0, jnp.sqrt(ex * ex + ez * ez), F32(jnp.inf))


def choose_aim(g: StrikerGains, ball: jax.Array, goal_x: jax.Array, obstacles: jax.Array) -> jax.Array:
    """(2,) [mm] the aim point: of the 7 points (goal_x, f x aim_spread_mm), f in ``AIM_FRACTIONS``, the one
    whose segment from the ball is clearest of the obstacle points (K, 2): score = min(clearance, aim_cap_mm)
    - aim_centre_w x |z| (ties go to the first, the one on the -z side)."""
    z = jnp.asarray(AIM_FRACTIONS, F32) * g.aim_spread_mm
    aims = jnp.stack([jnp.broadcast_to(goal_x, z.shape), z], -1)
    clear = jnp.min(_segment_dist(jnp.broadcast_to(ball, aims.shape), aims, obstacles), -1)
    score = jnp.minimum(clear, g.aim_cap_mm) - g.aim_centre_w * jnp.abs(z)
    return aims[jnp.argmax(score)]


def plan(g: StrikerGains, obs: Observation, field: FieldGeometry, ball: jax.Array | None = None) -> Plan:
    """Each fish's mode and helper arguments for this cycle (see the module docstring).

    ``ball`` (2,) [mm]: the ball estimate to use (default the observed ``obs.ball_pos[0]``); the own fish
    poses come from their hulls (:func:`hull_pose`).
    """
    f = obs.own.pos.shape[0]
    role = jnp.asarray(roles(f))
    zlo, zhi = (jnp.asarray(z) for z in zones(f, field))
    (pos, theta), head = hull_pose(obs.own), obs.own.head
    side = jnp.where(obs.is_left, F32(1), F32(-1))  # +1: we attack +x
    lx, lz = F32(field.length_x / 2), F32(field.length_z / 2)
    ball = obs.ball_pos[0] if ball is None else ball
    opp_goal = jnp.stack([side * lx, F32(0)])
    own_goal = -opp_goal
    is_s, is_d = role == STRIKER, role == DEFENDER

    # Aim: the goal-mouth point whose line from the ball is clearest of every fish but the striker (opponents'
    # and team mates' hull vertices and centres).
    def points(view: Any) -> jax.Array:
        return jnp.concatenate([view.hull, hull_pose(view)[0][:, None]], 1)  # (F, 8, 2)

    own_pts = jnp.where(is_s[:, None, None], F32(jnp.inf), points(obs.own)).reshape(-1, 2)
    opp_pts = points(obs.opp)
    aim = choose_aim(g, ball, side * lx, jnp.concatenate([own_pts, opp_pts.reshape(-1, 2)], 0))
    u = _unit(aim - ball)  # ball -> aim
    n = jnp.stack([-u[1], u[0]])
    dir_bg = _angle(aim - ball)

    def own_x(p: jax.Array) -> jax.Array:
        return p[..., 0] * side

    def clamp(p: jax.Array) -> jax.Array:
        """Keep targets inside the pool, off the goal blocks, and inside each fish's own-view x zone."""
        xmax = lx - F32(field.goal_depth + WALL_MARGIN_MM)
        xo = jnp.clip(own_x(p), jnp.maximum(-xmax, zlo), jnp.minimum(xmax, zhi))
        zo = jnp.clip(p[..., 1], -lz + F32(WALL_MARGIN_MM), lz - F32(WALL_MARGIN_MM))
        return jnp.stack([xo * side, zo], -1)

    # Striker: push once at its waypoint behind the ball or once the ball lies in front of it on the
    # ball->aim line; every fresh contact stops the ball dead (spec 5.3): only a sustained push moves it far.
    rel = ball[None] - pos
    along = rel[:, 0] * u[0] + rel[:, 1] * u[1]  # written out: tiny batched dots/sums are slow on CPU
    lateral = rel[:, 0] * n[0] + rel[:, 1] * n[1]
    head_d = _len(ball[None] - head)
    heading_err = jnp.abs(_wrap(theta - dir_bg))
    in_zone = (own_x(pos) >= zlo) & (own_x(pos) <= zhi)
    behind = jnp.broadcast_to(ball - g.approach_dis_mm * u, (f, 2))
    at_wp = _len(behind - pos) < g.reach_mm
    dir_fb = _angle(rel)
    off = _wrap(dir_fb - dir_bg)  # fish->ball direction relative to the ball->aim one
    on_line = jnp.abs(off) < g.line_deg * F32(np.pi / 180)
    # Close to the ball a wider cone keeps the push going while the fish turns in behind it (stateless
    # hysteresis: otherwise it leaves the waypoint circle while turning and goes round again). A ball that
    # drifts off the nose beyond it ends the push, and the striker re-approaches.
    keep = (head_d < g.keep_mm) & (jnp.abs(off) < g.keep_deg * F32(np.pi / 180))
    striker_push = at_wp | on_line | keep
    # Supporters: push only when close behind the ball and already facing the goal.
    support_push = ((along > 0) & (jnp.abs(lateral) < g.align_lateral_mm)
                    & (heading_err < g.align_deg * F32(np.pi / 180)) & (head_d < g.engage_mm))
    lined_up = jnp.where(is_s, striker_push, support_push)
    # Striker not lined up: steer to the point behind the ball, or first beside it when on its goal side.
    detour = (along < 0) & (jnp.abs(lateral) < g.detour_mm)
    side_of_line = jnp.where(lateral <= 0, F32(1), F32(-1))  # the side of the attack line the fish is on
    detour_dest = ball[None] + (side_of_line * g.detour_mm)[:, None] * n[None]
    steer_dest = clamp(jnp.where(detour[:, None], detour_dest, behind))

    # Defender: between the ball and its own goal, facing the ball.
    to_ball = ball - own_goal
    guard = clamp(jnp.broadcast_to(own_goal + g.guard_radius_mm * _unit(to_ball), (f, 2)))
    dir_gb = _angle(to_ball)
    clear = (head_d < g.clear_mm) & (own_x(pos) < own_x(ball[None]))

    # Supporters: ram the opponent fish that blocks the ball->aim segment (the one nearest the supporter), at
    # the point ram_side_mm beyond its centre on its side of the line, so it is shoved out of the way;
    # with no blocker, hold a point behind the ball, alternating sides of the attack line.
    opp_block = jnp.min(_segment_dist(ball, aim, opp_pts.reshape(-1, 2)).reshape(-1, 8), -1)  # (F,)
    blocking = opp_block < g.block_mm
    opp_pos = hull_pose(obs.opp)[0]
    d_so = _len(pos[:, None] - opp_pos[None])  # (F own, F opp)
    target = jnp.argmin(jnp.where(blocking[None], d_so, F32(jnp.inf)), -1)  # (F,)
    any_block = jnp.any(blocking)
    blocker = opp_pos[target]  # (F, 2)
    b_off = blocker - ball[None]
    b_side = jnp.where(b_off[:, 0] * n[0] + b_off[:, 1] * n[1] >= 0, F32(1), F32(-1))
    ram_dest = clamp(blocker + (b_side * g.ram_side_mm)[:, None] * n[None])
    k = jnp.cumsum((role == SUPPORT).astype(I32)) - 1
    alt = jnp.where(k % 2 == 0, F32(1), F32(-1))
    support = clamp(ball[None] - g.support_back_mm * u[None] + (alt * g.support_side_mm)[:, None] * n[None])
    ram = (role == SUPPORT) & any_block & in_zone

    push = jnp.where(is_d, clear, lined_up) & in_zone
    mode = jnp.where(push, MODE_PUSH,
                     jnp.where(ram, MODE_RAM, jnp.where(is_s, MODE_STEER, MODE_POSE))).astype(I32)
    pose_dest = jnp.where(is_d[:, None], guard, support)
    pose_dir = jnp.where(is_d, dir_gb, dir_bg)
    pose_dis = jnp.where(is_d, g.guard_dis_mm, g.support_dis_mm)
    # The push heading over-corrects: a ball drifting to one side of the aim line is followed further to that
    # side (push_gain > 1), so the fish gets back behind it instead of sliding past it.
    lead = ball[None] + g.push_lead_mm * u[None]
    dev = jnp.clip(g.push_gain * _wrap(_angle(lead - head) - dir_bg), F32(-np.pi / 2), F32(np.pi / 2))
    push_h = dir_bg + dev + g.push_bias_deg * F32(np.pi / 180)
    push_dest = pos + F32(1000) * jnp.stack([pm.cos(push_h), pm.sin(push_h)], -1)
    steer_dest = jnp.where((mode == MODE_PUSH)[:, None], push_dest,
                           jnp.where((mode == MODE_RAM)[:, None], ram_dest, steer_dest))
    charge = head_d > g.charge_mm
    steer_v = jnp.where(mode == MODE_PUSH, jnp.where(charge, g.dribble_vcode1, g.push_vcode),
                        jnp.where(mode == MODE_RAM, g.ram_vcode, g.dribble_vcode1))
    return Plan(mode=mode, pose_dest=pose_dest, pose_dir=jnp.broadcast_to(pose_dir, (f,)).astype(F32),
                pose_dis=jnp.broadcast_to(pose_dis, (f,)).astype(F32), steer_dest=steer_dest,
                steer_dir=jnp.broadcast_to(dir_bg, (f,)).astype(F32), steer_v=steer_v.astype(F32), aim=aim)


_TURN_STEPS_RAD = (0.05, 0.15, 0.4, 0.8)  # heading errors above which the push turns at |TCode - 7| = 1, 3, 5, 7
_TURN_MAGS = (1, 3, 5, 7)


def steer_codes(pos: jax.Array, theta: jax.Array, dest: jax.Array, vcode: jax.Array, slow_deg: jax.Array,
                turn_scale: jax.Array) -> tuple[jax.Array, jax.Array]:
    """((F,) int32 VCode, (F,) int32 TCode): steer each fish centre straight at ``dest`` (bang-bang).

    Used for the striker's pushes (and its approach unless ``approach_steer`` <= 0.5). Dribble's overshoot
    guard flips to a sharp opposite turn (TCode 12/2) whenever the observed (noisy) turn rate exceeds the tiny
    heading error of a fish already on course, so a long straight push wanders off the ball; this steer (the
    harness controller that scored in the original) does not. VCode: ``vcode``, or 1 above ``slow_deg`` of
    heading error. TCode: 7 -+ 0/1/3/5/7 above the heading errors 0.05/0.15/0.4/0.8 rad x ``turn_scale``
    (TCode > 7 turns towards larger angles); turn_scale > 1 keeps the 5 deg heading noise from jittering it.
    Args: pos (F, 2) [mm], theta (F,) [rad], dest (F, 2) [mm]; vcode, slow_deg [deg] (F,) or (); turn_scale ().
    """
    err = _wrap(pm.arctan2(dest[:, 1] - pos[:, 1], dest[:, 0] - pos[:, 0]) - theta)
    a = jnp.abs(err)
    mag = jnp.zeros_like(err, dtype=I32)
    for step, m in zip(_TURN_STEPS_RAD, _TURN_MAGS, strict=True):
        mag = jnp.where(a > F32(step) * turn_scale, I32(m), mag)
    tc = jnp.where(err < 0, I32(7) - mag, I32(7) + mag)
    vc = jnp.where(a > slow_deg * F32(np.pi / 180), I32(1), jnp.round(vcode).astype(I32))
    return jnp.clip(vc, 0, 14), tc


def make_policy(field: FieldGeometry | None = None) -> Policy:
    """The striker/defender policy for a pool (default: the 3000x2000 pool of 1v1 and 3v3)."""
    fg = FieldGeometry() if field is None else field
    return _make(fg)


@functools.cache
def _make(field: FieldGeometry) -> Policy:
    def decide(g: StrikerGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        """(F, 2) int32 decisions and the next state (PoseToPose counters, ball estimate, set flag)."""
        times, est, seen = state
        raw = obs.ball_pos[0]
        snap = ~seen | (_len(raw - est) > F32(BALL_SNAP_MM))
        ball = jnp.where(snap, raw, est + g.ball_filter * (raw - est))
        hp, ht = hull_pose(obs.own)
        obs = dataclasses.replace(obs, own=dataclasses.replace(obs.own, pos=hp, theta=ht))
        p = plan(g, obs, field, ball)
        p2p_gains = dataclasses.replace(PoseToPoseGains(), tmp_ratio=g.pose_reach.astype(jnp.float64))
        tmp = p.pose_dest - p.pose_dis[:, None] * jnp.stack([pm.cos(p.pose_dir), pm.sin(p.pose_dir)], -1)
        far = _len(tmp - obs.own.pos) > g.reset_mm
        times_in = jnp.where((p.mode != MODE_POSE) | far, I32(0), times)
        pv, pt, times_out = jax.vmap(
            lambda fish, d, a, s, t: pose_to_pose(fish, d, a, g.pose_ang_deg, s, t, gains=p2p_gains)
        )(obs.own, p.pose_dest, p.pose_dir, p.pose_dis, times_in)
        dv, dt = jax.vmap(
            lambda fish, d, a: dribble(fish, d, a, g.dribble_theta1_deg, g.dribble_theta2_deg,
                                       g.dribble_dis_mm, g.dribble_vcode1, g.dribble_vcode2, g.dribble_cycles)
        )(obs.own, p.steer_dest, p.steer_dir)
        use_pose, pushing = p.mode == MODE_POSE, p.mode == MODE_PUSH
        ahead = obs.own.theta + obs.own.omega * g.turn_lead_cycles * F32(MS_PER_CYCLE / 1000)
        sv, st = steer_codes(obs.own.pos, ahead, p.steer_dest, p.steer_v,
                             jnp.where(pushing, g.push_slow_deg, g.approach_slow_deg), g.turn_scale)
        use_steer = pushing | (p.mode == MODE_RAM) | (g.approach_steer > F32(0.5))
        dec = jnp.stack([jnp.where(use_pose, pv, jnp.where(use_steer, sv, dv)),
                         jnp.where(use_pose, pt, jnp.where(use_steer, st, dt))], -1).astype(I32)
        return dec, (jnp.where(use_pose, times_out, I32(0)), ball, jnp.asarray(True))

    return Policy(name=NAME if field == FieldGeometry() else f"{NAME}_{field.length_x}x{field.length_z}",
                  decide=decide, init_state=init_state, default_params=default_gains())


def init_state(fish_per_team: int) -> tuple[jax.Array, jax.Array, jax.Array]:
    """The kick-off policy state: (F,) int32 PoseToPose counters (zeros), the (2,) float32 [mm] ball
    estimate and a () bool saying whether it is set (False: the first observation sets it)."""
    return jnp.zeros((fish_per_team,), I32), jnp.zeros((2,), F32), jnp.asarray(False)
