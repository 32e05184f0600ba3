"""A parametric baseline for 急速救援: fetch each ball through the wall gates and push it into the zone.

The team on the LEFT half rescues (both fish, fish j fetching ball j); on the RIGHT half the team has one
active fish, which holds still (V0/T7) so it never frees a ball for the rescuers. The pool is cut into four
bays by the walls: x < -550 | -550..0 | 0..550 | x > 550, with gates at x = -+550 (|z| < 400) and at
x = 0 (|z| > 550). A ball is pushed (:func:`strategies.pushing.push_codes`, the push that scores in
水中搬运, steered by :func:`strategies.striker.steer_codes`) to the gate of its bay towards the zone,
``gate_lead_mm`` past it, on its own side s_j (+ for ball 0, - for ball 1): (-550 + lead, s_j
``low_gate_z_mm``), (lead, s_j ``mid_gate_z_mm``), (550 + lead, s_j ``low_gate_z_mm``), then into the zone
at (``zone_x_mm``, s_j ``zone_z_mm``) (:func:`ball_goal`). A ball whose z is ``gate_tol_mm`` or more off
its gate's line goes straight at the gate's point ((-+550, s_j ``low_gate_z_mm``) or (0, s_j
``mid_gate_z_mm``)), on to ``gate_lead_mm`` past it, while that line clears the wall end where the ball
reaches the wall (|z| < ``line_clear_mm`` at the -+550 walls, |z| > 608 + ``mid_margin_mm`` at x = 0): no turn
and re-approach on the way; otherwise it is first pushed to ``gate_pre_mm`` before the gate on its line (the
straight way clips the wall end, where balls stuck). A ball within ``pin_gap_mm`` of the face of the wall
behind it (the bay's -x wall) leaves no room for a fish behind it: it is slid along the face, out to
``pin_out_mm`` off it, towards the wall's open end (``pin_past_mm`` past it); such balls stayed there for the
rest of the half. A fish in another bay than its ball swims through the gates first (to ``fish_gate_mm`` past
each one). A ball already in the zone is left alone (its fish waits at (1300, s_j 300)). Fish poses come from
the hulls (exact). The gains (:class:`RescueGains`, :func:`bounds`) are the ``urwpg tune`` search space; the
defaults are hand-set, the push gear measured (``push_vcode`` 12 -> 8: the noisy pushes lost the ball less).
Measured with noise on, in 10-minute matches (16 seeds, self-play, 2-core Intel Xeon VM, shared;
:mod:`tests.test_rescuer`): it rescues a ball in 27 of the 32 halves, both balls in 5 (32 balls in all), the
first 186-298 s into the half (10 before 250 s); before the straight lines, the pinned-ball slide and the
slower push it rescued in 7 halves (both in 1, 8 balls), 250-299 s in. Crossing the three gates still takes
most of a 5-minute half.
"""

from __future__ import annotations

import functools
from typing import Any

import jax
import jax.numpy as jnp

from urwpg_jax.observe import Observation
from urwpg_jax.policy import Policy
from urwpg_jax.state import F32, I32

from . import pushing
from .pushing import PUSH_PLAN_ALIASES, make_gains_class
from .striker import hull_pose, steer_codes

NAME = "rescuer"
MISSIONS = ("rescue",)
GATES_X = (-550.0, 0.0, 550.0)
ZONE = (1850.0, 2250.0, -500.0, 500.0)
MID_END_MM = 608.0  # a ball centre passing the x = 0 wall's end: its half-length 550 + radius 58
FACE_MM = 108.0  # a ball centre touching a wall face lies this far from the wall's x (half-width 50 + 58)

_GAINS: dict[str, tuple[float, float, float]] = {
    "behind_mm": (120.0, 80.0, 400.0),  # approach point this far behind the ball on its route
    "lead_mm": (40.0, 0.0, 300.0),  # a push steers at the point this far beyond the ball
    "cone": (0.8, 0.1, 1.5),  # push while the lateral offset < cone x distance behind + cone_mm
    "push_vcode": (8.0, 3.0, 14.0),  # slow: at 12 the noisy pushes lost the ball (12 -> 8: 5 -> 17 balls)
    "approach_vcode": (10.0, 3.0, 14.0),
    "near_vcode": (6.0, 1.0, 14.0),  # approach VCode within 200 mm of the approach point
    "gate_lead_mm": (200.0, 50.0, 500.0),  # the ball is pushed this far past each gate
    "gate_pre_mm": (200.0, 100.0, 500.0),  # a ball off its gate's line is first pushed to this far before it
    "gate_tol_mm": (200.0, 30.0, 300.0),  # ... until its z is within this of the gate's line
    "pin_gap_mm": (40.0, 0.0, 150.0),  # a ball this close to the face of the wall behind it is pinned ...
    "pin_out_mm": (100.0, 0.0, 300.0),  # ... and slid along it to this far off the face ...
    "pin_past_mm": (100.0, 0.0, 300.0),  # ... this far past the wall's open end (x = 0: |z| 550, -+550: 400)
    "line_clear_mm": (300.0, 0.0, 342.0),  # straight through a -+550 gate if its line's |z| at the wall <
    "mid_margin_mm": (50.0, 0.0, 400.0),  # ... through the x = 0 gate if that |z| is this far past its end
    "fish_gate_mm": (150.0, 50.0, 400.0),  # a fish changing bays aims this far past the gate
    "low_gate_z_mm": (150.0, 0.0, 300.0),  # |z| of the route through the x = -+550 gates
    "mid_gate_z_mm": (950.0, 700.0, 1300.0),  # |z| of the route through the x = 0 gate
    "zone_x_mm": (2050.0, 1900.0, 2150.0),  # the ball's goal in the zone ...
    "zone_z_mm": (150.0, 0.0, 400.0),
    "detour_mm": (260.0, 100.0, 600.0),  # push_plan: sideways detour when level with or ahead of the ball
    "cone_mm": (60.0, 0.0, 120.0),  # push_plan: push-cone slack at the ball
    "push_gain": (2.0, 0.5, 6.0),  # push_plan: heading over-correction of the push
    "slow_deg": (50.0, 15.0, 120.0),  # steer_codes: heading error above which a fish turns at V1
    "turn_scale": (0.6, 0.3, 3.0),  # steer_codes: scales the turn thresholds
}


RescueGains = make_gains_class("RescueGains", _GAINS, "rescuer", aliases=PUSH_PLAN_ALIASES)


def default_gains() -> Any:
    return RescueGains.defaults()


def bounds() -> tuple[Any, Any]:
    """(lower, upper) gains: the box of the search space."""
    return RescueGains.bounds()


def bay(x: jax.Array) -> jax.Array:
    """(...,) int32 bay index 0..3 of x [mm] (walls at -550, 0, 550)."""
    return (x >= F32(GATES_X[0])).astype(I32) + (x >= F32(GATES_X[1])).astype(I32) + (x >= F32(GATES_X[2]))


def gate_point(g: RescueGains, k: jax.Array, side: jax.Array, past: jax.Array) -> jax.Array:
    """(F, 2) the point ``past`` mm beyond (towards +x, or -x for past < 0) the gate between bays k, k + 1."""
    gx = jnp.asarray(GATES_X, F32)[jnp.clip(k, 0, 2)]
    gz = jnp.where(k == 1, g.mid_gate_z_mm, g.low_gate_z_mm)
    return jnp.stack([gx + past, side * gz], -1)


def in_zone(ball: jax.Array) -> jax.Array:
    x0, x1, z0, z1 = ZONE
    return (ball[:, 0] >= F32(x0)) & (ball[:, 0] <= F32(x1)) & (ball[:, 1] >= F32(z0)) & (ball[:, 1] <= F32(z1))


def ball_goal(g: RescueGains, ball: jax.Array, side: jax.Array) -> jax.Array:
    """(F, 2) [mm] where each fish pushes its ball next; ball (F, 2) [mm], side (F,) +-1 (the ball's side)."""
    bb = bay(ball[:, 0])
    # the ball's next point: past the gate of its bay, or into the zone (while its z is gate_tol_mm or more
    # off the gate's line, first to gate_pre_mm before the gate: the straight way clips a wall end ...)
    past = gate_point(g, bb, side, g.gate_lead_mm)
    pre = gate_point(g, bb, side, -g.gate_pre_mm)
    lined = jnp.abs(ball[:, 1] - past[:, 1]) < g.gate_tol_mm
    # ... unless the straight line from the ball through the gate's point clears the wall end where the
    # ball reaches the wall (-+550: |z| < 400 - 58, x = 0: |z| > 550 + 58): then on that line, gate_lead_mm
    # past the gate's point (no turn at the approach point)
    aim = gate_point(g, bb, side, F32(0))
    dx = aim[:, 0] - ball[:, 0]
    far = dx > F32(FACE_MM)
    z_wall = aim[:, 1] + (ball[:, 1] - aim[:, 1]) * F32(FACE_MM) / jnp.where(far, dx, F32(1))
    clear = jnp.where(bb == 1, side * z_wall > F32(MID_END_MM) + g.mid_margin_mm,
                      jnp.abs(z_wall) < g.line_clear_mm)
    straight = far & clear
    through = aim + pushing.unit(aim - ball) * g.gate_lead_mm
    ball_dest = jnp.where((bb == 3)[:, None],
                          jnp.stack([jnp.broadcast_to(g.zone_x_mm, side.shape), side * g.zone_z_mm], -1),
                          jnp.where(lined[:, None], past, jnp.where(straight[:, None], through, pre)))
    # a ball against the face of the wall behind it (on the bay's -x side) leaves no room behind it for a
    # fish pushing it on (balls stuck there for the rest of the half): slide it along the face, a little
    # outwards, towards the wall's open end
    face = jnp.asarray(GATES_X, F32)[jnp.clip(bb - 1, 0, 2)] + F32(FACE_MM)
    zs = jnp.where(ball[:, 1] >= 0, F32(1), F32(-1))
    span = jnp.where(bb == 2, jnp.abs(ball[:, 1]) < F32(550), jnp.abs(ball[:, 1]) > F32(400))
    pinned = (bb >= 1) & span & (ball[:, 0] - face < g.pin_gap_mm)
    slide = jnp.stack([face + g.pin_out_mm,
                       zs * jnp.where(bb == 2, F32(550) + g.pin_past_mm, F32(400) - g.pin_past_mm)], -1)
    return jnp.where(pinned[:, None], slide, ball_dest)


def make_policy(mission: Any = None) -> Policy:
    """The rescuer (the mission only picks the policy: 急速救援's layout is fixed)."""
    return _make()


@functools.cache
def _make() -> Policy:
    def decide(g: RescueGains, obs: Observation, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        """(F, 2) int32: the rescuers' decisions on the left half, V0/T7 on the right half."""
        pos, theta = hull_pose(obs.own)
        f = pos.shape[0]
        ball = obs.ball_pos[:f]  # fish j fetches ball j
        side = jnp.where(jnp.arange(f) == 0, F32(1), F32(-1))
        bf, bb = bay(pos[:, 0]), bay(ball[:, 0])
        ball_dest = ball_goal(g, ball, side)
        dest, _, pushing_now, near = pushing.push_codes(g, pos, theta, obs.own.head, ball, ball_dest)
        # a fish in another bay swims through the gates towards its ball first
        to_ball = jnp.where((bf < bb)[:, None], gate_point(g, bf, side, g.fish_gate_mm),
                            gate_point(g, bf - 1, side, -g.fish_gate_mm))
        dest = jnp.where((bf != bb)[:, None], to_ball, dest)
        done = in_zone(ball)
        dest = jnp.where(done[:, None], jnp.stack([jnp.full((f,), F32(1300)), side * F32(300)], -1), dest)
        v = jnp.where(pushing_now & (bf == bb), g.push_vcode, jnp.where(near, g.near_vcode, g.approach_vcode))
        vc, tc = steer_codes(pos, theta, dest, v, jnp.broadcast_to(g.slow_deg, (f,)), g.turn_scale)
        dec = jnp.stack([vc, tc], -1)
        still = jnp.broadcast_to(jnp.array([0, 7], I32), dec.shape)
        return jnp.where(obs.is_left, dec, still), state

    return Policy(name=NAME, decide=decide, default_params=default_gains())
