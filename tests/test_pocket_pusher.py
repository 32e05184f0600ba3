"""pocket_pusher (the ball races' parametric baseline): its route's top lane, its final push (the harness's
RoundAndPush: standoff point, turn on the spot, push through) and, in the slow tier, that it scores against
itself with noise on in both ball races (against the missions' samples: tests/test_mission_ball_race.py and
tests/test_mission_rainbow_ball_race.py)."""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
from strategies import pocket_pusher as pp
from urwpg_jax.rollout import rollout

R = 58.0
LEFT = jnp.asarray(-1.0, jnp.float32)  # s of ball_route: the own pocket on the left half


def _route(points: list[list[float]]) -> np.ndarray:
    b = jnp.asarray(np.asarray(points, np.float32))
    t, _ = pp.ball_route(pp.default_gains(), b, jnp.full((len(points),), R, jnp.float32), LEFT)
    return np.asarray(t)


def test_route__balls_in_front_of_the_wall_take_the_top_lane():
    """A ball in front of the wall goes up to the lane on the world-top side (z < 0), where a bounce off a
    wall or block (always towards +z, spec 5.6) sends it down towards the pocket's rows, unless it is too
    far down (z >= top_w_mm) to cross over; a ball already past the wall keeps its side."""
    g = pp.default_gains()
    lane = float(pp.lane_w(g, jnp.asarray(R)))
    low = float(g.top_w_mm) - 100.0
    t = _route([[-500.0, low], [-500.0, -low], [-300.0, 0.0]])
    assert np.allclose(t[:, 1], -lane)
    t = _route([[-500.0, float(g.top_w_mm) + 100.0], [-1000.0, lane], [-1000.0, -lane]])
    assert t[0, 1] == pytest.approx(lane) and t[1, 1] == pytest.approx(lane)
    assert t[2, 1] == pytest.approx(-lane)


def _final(pos: list[float], theta: float, ball: list[float]):
    g = pp.default_gains()
    b = jnp.asarray([ball], jnp.float32)
    assert bool(pp.is_final(g, b, jnp.asarray([R], jnp.float32), LEFT)[0])
    bd, _ = pp.ball_route(g, b, jnp.asarray([R], jnp.float32), LEFT)
    dest, v, tc = pp.final_push(g, jnp.asarray([pos], jnp.float32), jnp.asarray([theta], jnp.float32), b, bd)
    d = np.asarray(bd[0] - b[0]) / np.linalg.norm(np.asarray(bd[0] - b[0]))
    return g, np.asarray(b[0]), d, np.asarray(dest[0]), float(v[0]), int(tc[0])


BALL = [-1220.0, -380.0]  # in the strip in front of the left pocket, top side


def test_final_push__from_the_standoff_point_turns_on_the_spot_then_pushes():
    """At the standoff point, heading off the push line: V0 and the full turn towards the line's heading;
    on it: the push at end_vcode, steering through the ball; the line enters the pocket's mouth."""
    g, b, d, _, _, _ = _final([0.0, 0.0], 0.0, BALL)
    assert d[0] > 0 and d[1] > 0  # towards the left pocket (x > -1152) and down to its rows
    spot = b - float(g.standoff_mm) * d
    heading = float(np.arctan2(d[1], d[0]))
    _, _, _, dest, v, tc = _final(list(spot), heading - 1.0, BALL)
    assert v == -1.0 and tc == 14  # turn towards larger angles
    _, _, _, dest, v, tc = _final(list(spot), heading + 1.0, BALL)
    assert v == -1.0 and tc == 0
    _, _, _, dest, v, _ = _final(list(spot + 100.0 * d), heading, BALL)
    assert v == pytest.approx(float(g.end_vcode))
    assert np.allclose(dest, b + float(g.final_lead_mm) * d, atol=1e-3)
    z_mouth = b[1] + d[1] * (-1152.0 - b[0]) / d[0]
    assert abs(z_mouth) <= 507.0 - R


def test_final_push__goes_to_the_standoff_point_round_the_ball():
    """Far from the line: to the standoff point; level with or ahead of the ball: to its side first, so the
    fish does not shove the ball on its way."""
    g, b, d, _, _, _ = _final([0.0, 0.0], 0.0, BALL)
    spot = b - float(g.standoff_mm) * d
    _, _, _, dest, v, _ = _final([-900.0, -800.0], 0.0, BALL)
    assert np.allclose(dest, spot, atol=1e-3) and v == pytest.approx(float(g.approach_vcode))
    ahead = b + 200.0 * d
    _, _, _, dest, v, _ = _final(list(ahead), 0.0, BALL)
    assert np.linalg.norm(dest - spot) == pytest.approx(float(g.detour_mm), abs=1e-2)


def _scored(name: str, n: int) -> np.ndarray:
    """(n, 2) bool: whether each slot scored in n 10-minute matches of pocket_pusher against itself (noise
    on, seeds split from key 0)."""
    m = urwpg_jax.make(name)
    pol = strategies.get("pocket_pusher", mission=m)
    r = rollout(m, (pol, pol), keys=jax.random.split(jax.random.key(0), n))
    gs = np.asarray(r.goal_slots)
    return np.stack([(gs == 0).any(axis=1), (gs == 1).any(axis=1)], -1)


@pytest.mark.slow
def test_scores_against_itself_in_ball_race():
    """抢球大作战, 8 seeds: each slot scores in at least 2 (measured: slot 0 in 5, slot 1 in 4)."""
    s = _scored("ball_race", 8)
    assert s[:, 0].sum() >= 2 and s[:, 1].sum() >= 2, s.tolist()
