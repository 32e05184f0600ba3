"""A competitive parametric strategy built on PoseToPose and Dribble: striker, supporters and a defender.

Roles by fish index (static; they depend only on the team size F):

* **striker** (fish 0): steers (``dribble`` from its centre) to the waypoint ``approach_dis_mm`` behind the
  ball on the ball -> opponent-goal line, then, once lined up close behind the ball and facing the goal, pushes
  it with ``dribble`` from the head, aiming ``push_lead_mm`` beyond the ball. A striker on the goal side of the
  ball first steers to a point ``detour_mm`` beside the ball so it does not push it backwards.
* **defender** (the last fish; fish 1 in 5v5): holds, with ``pose_to_pose``, the point ``guard_radius_mm``
  from the centre of its own goal towards the ball, facing the ball, kept out of its goal mouth and goal
  blocks; it clears the ball towards the opponent when the ball comes within ``clear_mm`` of its head on its
  front side.
* **supporters** (the others): hold, with ``pose_to_pose``, points ``support_back_mm`` behind the ball and
  ``support_side_mm`` to alternate sides of the attack line, and push the ball themselves when they find
  themselves lined up behind it.

In 5v5 the FOUL3 zones are respected (fish 1-2 stay at x <= +CenterCircleRadius, fish 3-4 at x >= -radius,
in the team's own view; targets are clamped 150 mm inside and a fish outside its zone never pushes).

Side of the field: everything is computed in world coordinates from ``obs.is_left`` (``MyHalfCourt``), so the
strategy attacks the right goal on the LEFT half and the left goal on the RIGHT half, and it flips at the
half-court exchange. Field geometry comes **by closure** (the factory's ``field`` argument, a static mission
constant, default the 3000x2000 pool); the policy parameters are only the gains (:class:`StrikerGains`), the
CMA-ES search space, with bounds from :func:`bounds`. The policy state is the (F,) int32 PoseToPose ``times``
counters, reset whenever a fish stops using PoseToPose or its temporary point moves ``reset_mm`` away
(the original never resets it itself, and a stale counter locks PoseToPose in its phase 2).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from urwpg_jax.helpers import PoseToPoseGains, dribble, get_angle_degree, pose_to_pose, to_radians
from urwpg_jax.observe import Observation
from urwpg_jax.params import FieldGeometry
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

NAME = "striker"

STRIKER, SUPPORT, DEFENDER = 0, 1, 2
MODE_POSE, MODE_PUSH, MODE_STEER = 0, 1, 2
ZONE_MARGIN_MM = 150.0  # targets stay this far inside a FOUL3 zone limit
WALL_MARGIN_MM = 100.0  # targets stay this far from the walls and the goal-block faces

# name: (default, lower, upper). Angles in degrees, distances in mm, codes are rounded to integers.
_GAINS: dict[str, tuple[float, float, float]] = {
    "approach_dis_mm": (200.0, 80.0, 500.0),  # the striker's waypoint this far behind the ball
    "pose_ang_deg": (30.0, 10.0, 90.0),  # PoseToPose angThreshold (sharp turn above it)
    "pose_reach": (0.5, 0.1, 1.0),  # PoseToPose tmp_ratio: phase 2 within this fraction of disThreshold
    "reset_mm": (400.0, 100.0, 1500.0),  # reset `times` when the temporary point is this far from the fish
    "engage_mm": (250.0, 120.0, 600.0),  # head-to-ball distance under which a lined-up fish pushes
    "align_deg": (35.0, 5.0, 90.0),  # heading error to the ball->goal direction allowed for pushing
    "align_lateral_mm": (80.0, 20.0, 200.0),  # offset from the ball->goal line allowed for pushing
    "push_lead_mm": (150.0, 0.0, 400.0),  # the push aims this far beyond the ball towards the goal
    "dribble_theta1_deg": (10.0, 1.0, 45.0),  # Dribble angleTheta1
    "dribble_theta2_deg": (60.0, 20.0, 150.0),  # Dribble angleTheta2
    "dribble_dis_mm": (300.0, 50.0, 1500.0),  # Dribble disThreshold
    "dribble_vcode1": (14.0, 1.0, 14.0),  # Dribble VCode1 (far)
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

    Attributes: approach_dis_mm, pose_ang_deg, pose_reach, reset_mm, engage_mm, align_deg, align_lateral_mm,
    push_lead_mm, dribble_theta1_deg, dribble_theta2_deg, dribble_dis_mm, dribble_vcode1, dribble_vcode2,
    dribble_cycles, detour_mm, guard_radius_mm, guard_dis_mm, clear_mm, support_back_mm, support_side_mm, support_dis_mm.
    """

    approach_dis_mm: jax.Array
    pose_ang_deg: jax.Array
    pose_reach: jax.Array
    reset_mm: jax.Array
    engage_mm: jax.Array
    align_deg: jax.Array
    align_lateral_mm: jax.Array
    push_lead_mm: jax.Array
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

    Attributes: mode (F,) int32 MODE_POSE (PoseToPose), MODE_PUSH (Dribble from the head at the
    ball) or MODE_STEER (Dribble from the centre to a waypoint); pose_dest (F, 2) [mm], pose_dir (F,) [rad],
    pose_dis (F,) [mm] the PoseToPose arguments; steer_dest (F, 2) [mm] the Dribble destination and
    steer_dir (F,) [rad]; steer_head (F,) bool Dribble measured from the head (pushes) or the centre (waypoints).
    """

    mode: jax.Array
    pose_dest: jax.Array
    pose_dir: jax.Array
    pose_dis: jax.Array
    steer_dest: jax.Array
    steer_dir: jax.Array
    steer_head: jax.Array


def _unit(v: jax.Array) -> jax.Array:
    n = jnp.sqrt(jnp.sum(v * v, axis=-1, keepdims=True))
    return v / jnp.where(n > 0, n, F32(1))


def _angle(v: jax.Array) -> jax.Array:
    """(...) float32 [rad] direction of v the way strategies compute it (GetAngleDegree + ToRadians)."""
    return to_radians(get_angle_degree(v))


def _wrap(a: jax.Array) -> jax.Array:
    return jnp.arctan2(jnp.sin(a), jnp.cos(a))


def plan(g: StrikerGains, obs: Observation, field: FieldGeometry) -> Plan:
    """Each fish's mode and helper arguments for this cycle (see the module docstring)."""
    f = obs.own.pos.shape[0]
    role = jnp.asarray(roles(f))
    zlo, zhi = (jnp.asarray(z) for z in zones(f, field))
    pos, theta, head = obs.own.pos, obs.own.theta, obs.own.head
    side = jnp.where(obs.is_left, F32(1), F32(-1))  # +1: we attack +x
    lx, lz = F32(field.length_x / 2), F32(field.length_z / 2)
    ball = obs.ball_pos[0]
    opp_goal = jnp.stack([side * lx, F32(0)])
    own_goal = -opp_goal
    u = _unit(opp_goal - ball)  # ball -> opponent goal
    n = jnp.stack([-u[1], u[0]])
    dir_bg = _angle(opp_goal - ball)

    def own_x(p: jax.Array) -> jax.Array:
        return p[..., 0] * side

    def clamp(p: jax.Array) -> jax.Array:
        """Keep targets inside the pool, off the goal blocks, and inside each fish's own-view x zone."""
        xmax = lx - F32(field.goal_depth + WALL_MARGIN_MM)
        xo = jnp.clip(own_x(p), jnp.maximum(-xmax, zlo), jnp.minimum(xmax, zhi))
        zo = jnp.clip(p[..., 1], -lz + F32(WALL_MARGIN_MM), lz - F32(WALL_MARGIN_MM))
        return jnp.stack([xo * side, zo], -1)

    # Lined up behind the ball, close, facing the goal: push.
    rel = ball[None] - pos
    along, lateral = rel @ u, rel @ n
    head_d = jnp.sqrt(jnp.sum((ball[None] - head) ** 2, -1))
    heading_err = jnp.abs(_wrap(theta - dir_bg))
    in_zone = (own_x(pos) >= zlo) & (own_x(pos) <= zhi)
    lined_up = ((along > 0) & (jnp.abs(lateral) < g.align_lateral_mm)
                & (heading_err < g.align_deg * F32(np.pi / 180)) & (head_d < g.engage_mm))
    push_dest = ball + g.push_lead_mm * u
    # Striker not lined up: steer to the point behind the ball, or first beside it when on its goal side.
    detour = (along < 0) & (jnp.abs(lateral) < g.detour_mm)
    side_of_line = jnp.where(lateral <= 0, F32(1), F32(-1))  # the side of the attack line the fish is on
    detour_dest = ball[None] + (side_of_line * g.detour_mm)[:, None] * n[None]
    behind = jnp.broadcast_to(ball - g.approach_dis_mm * u, (f, 2))
    steer_dest = clamp(jnp.where(detour[:, None], detour_dest, behind))

    # Defender: between the ball and its own goal, facing the ball.
    to_ball = ball - own_goal
    guard = clamp(jnp.broadcast_to(own_goal + g.guard_radius_mm * _unit(to_ball), (f, 2)))
    dir_gb = _angle(to_ball)
    clear = (head_d < g.clear_mm) & (own_x(pos) < own_x(ball[None]))

    # Supporters: behind the ball, alternating sides of the attack line.
    k = jnp.cumsum((role == SUPPORT).astype(I32)) - 1
    alt = jnp.where(k % 2 == 0, F32(1), F32(-1))
    support = clamp(ball[None] - g.support_back_mm * u[None] + (alt * g.support_side_mm)[:, None] * n[None])

    is_s, is_d = role == STRIKER, role == DEFENDER
    push = jnp.where(is_d, clear, lined_up) & in_zone
    mode = jnp.where(push, MODE_PUSH, jnp.where(is_s, MODE_STEER, MODE_POSE)).astype(I32)
    pose_dest = jnp.where(is_d[:, None], guard, support)
    pose_dir = jnp.where(is_d, dir_gb, dir_bg)
    pose_dis = jnp.where(is_d, g.guard_dis_mm, g.support_dis_mm)
    steer_dest = jnp.where((mode == MODE_PUSH)[:, None], push_dest[None], steer_dest)
    return Plan(mode=mode, pose_dest=pose_dest, pose_dir=jnp.broadcast_to(pose_dir, (f,)).astype(F32),
                pose_dis=jnp.broadcast_to(pose_dis, (f,)).astype(F32), steer_dest=steer_dest,
                steer_dir=jnp.broadcast_to(dir_bg, (f,)).astype(F32), steer_head=mode == MODE_PUSH)


def make_policy(field: FieldGeometry | None = None) -> Policy:
    """The striker/defender policy for a pool (default: the 3000x2000 pool of 1v1 and 3v3)."""
    fg = FieldGeometry() if field is None else field
    return _make(fg)


@functools.cache
def _make(field: FieldGeometry) -> Policy:
    def decide(g: StrikerGains, obs: Observation, key: jax.Array, times: jax.Array) -> tuple[jax.Array, Any]:
        """(F, 2) int32 decisions and the (F,) int32 PoseToPose counters."""
        p = plan(g, obs, field)
        p2p_gains = dataclasses.replace(PoseToPoseGains(), tmp_ratio=g.pose_reach.astype(jnp.float64))
        tmp = p.pose_dest - p.pose_dis[:, None] * jnp.stack([jnp.cos(p.pose_dir), jnp.sin(p.pose_dir)], -1)
        far = jnp.sqrt(jnp.sum((tmp - obs.own.pos) ** 2, -1)) > g.reset_mm
        times_in = jnp.where((p.mode != MODE_POSE) | far, I32(0), times)
        pv, pt, times_out = jax.vmap(
            lambda fish, d, a, s, t: pose_to_pose(fish, d, a, g.pose_ang_deg, s, t, gains=p2p_gains)
        )(obs.own, p.pose_dest, p.pose_dir, p.pose_dis, times_in)
        dv, dt = jax.vmap(
            lambda fish, d, a, h: dribble(fish, d, a, g.dribble_theta1_deg, g.dribble_theta2_deg,
                                          g.dribble_dis_mm, g.dribble_vcode1, g.dribble_vcode2,
                                          g.dribble_cycles, flag=~h)
        )(obs.own, p.steer_dest, p.steer_dir, p.steer_head)
        use_pose = p.mode == MODE_POSE
        dec = jnp.stack([jnp.where(use_pose, pv, dv), jnp.where(use_pose, pt, dt)], -1).astype(I32)
        return dec, jnp.where(use_pose, times_out, I32(0))

    return Policy(name=NAME if field == FieldGeometry() else f"{NAME}_{field.length_x}x{field.length_z}",
                  decide=decide, default_params=default_gains())
