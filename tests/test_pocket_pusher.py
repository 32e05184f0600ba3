"""pocket_pusher (the ball races' parametric baseline): its route's top lane, its final push (the harness's
RoundAndPush: standoff point, turn on the spot, push through) and, in the slow tier, that it scores against
itself with noise on in both ball races (against the missions' samples: tests/test_mission_ball_race.py and
tests/test_mission_rainbow_ball_race.py)."""

from __future__ import annotations

import shutil
from pathlib import Path

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import _export_probe as export_probe
import strategies
from _export_probe import bits
from strategies import pocket_pusher as pp
from strategies.pushing import unit as pushing_unit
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
    """At the standoff point, heading off the push line: v = -1 (the turn on the spot) and the full turn
    towards the line's heading; on it: the push at end_vcode, steering through the ball; the line enters the
    pocket's mouth."""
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
    """抢球大作战, 8 seeds: each slot scores in at least 3, 10 (seed, slot) goals in all (measured: slot 0
    in 4, slot 1 in 7; before the turn on the spot kept a crawl: 5 and 4)."""
    s = _scored("ball_race", 8)
    assert s[:, 0].sum() >= 3 and s[:, 1].sum() >= 3 and s.sum() >= 10, s.tolist()


@pytest.mark.slow
def test_scores_against_itself_in_rainbow_ball_race():
    """抢球博弈, 8 seeds: 4 (seed, slot) goals in all (measured: slot 0 in 1, slot 1 in 4; before the turn on
    the spot kept a crawl: 2 and 1; the weaker race, its balls 3/2/1 by size and the big corner balls
    stuck, the two teams contesting the three small balls at the centre)."""
    s = _scored("rainbow_ball_race", 8)
    assert s.sum() >= 4, s.tolist()


_FINAL_PROBE = """\
        MethodInfo route = t.GetMethod("BallRoute", hidden), fin = t.GetMethod("FinalPush", hidden);
        MethodInfo isFin = t.GetMethod("IsFinal", hidden);
        foreach (string line in File.ReadAllLines(args[1]))
        {
            string[] p = line.Split(' ');
            object[] ra = { F(p[0]), F(p[1]), F(p[2]), F(p[3]), 0f, 0f };
            route.Invoke(null, ra);
            bool f = (bool)isFin.Invoke(null, new object[] { F(p[0]), F(p[1]), F(p[2]), F(p[3]) });
            object[] fa = { F(p[4]), F(p[5]), F(p[6]), F(p[0]), F(p[1]), ra[4], ra[5], 0f, 0f, 0f, 0 };
            fin.Invoke(null, fa);
            Console.WriteLine((f ? 1 : 0) + " " + B(fa[7]) + " " + B(fa[8]) + " " + B(fa[9]) + " " + (int)fa[10]);
        }
"""


@pytest.mark.skipif(shutil.which("mcs") is None or shutil.which("mono") is None, reason="needs Mono (mcs, mono)")
def test_final_push_is_bit_for_bit_in_csharp(tmp_path: Path) -> None:
    """is_final and final_push (which the export's 30-second compat matches do not reach: their balls stay
    near the start) on 3000 balls in and around the strip and fish around them: the exported C# IsFinal and
    FinalPush (called by reflection) give the JAX policy's float32 bits, flags and turn codes."""
    from urwpg_jax.reference.match import resolve_mission

    g = pp.default_gains()
    rng = np.random.default_rng(2)
    n = 3000
    r = np.full(n, np.float32(resolve_mission("ball_race").ball_radii[0]), np.float32)
    s = rng.choice([-1, 1], n).astype(np.float32)
    u, w = rng.uniform(1000, 1440, n), rng.uniform(-600, 600, n)
    ball = np.stack([s * u, w], -1).astype(np.float32)
    # fish around the ball: some near the standoff point on the line, some anywhere
    ang = rng.uniform(-np.pi, np.pi, n)
    dist = rng.uniform(150, 450, n)
    fish = (ball + np.stack([dist * np.cos(ang), dist * np.sin(ang)], -1)).astype(np.float32)
    theta = rng.uniform(-np.pi, np.pi, n).astype(np.float32)
    bj, rj, sj = jnp.asarray(ball), jnp.asarray(r), jnp.asarray(s)
    dest_r, _ = jax.vmap(lambda b, rr, ss: pp.ball_route(g, b[None], rr[None], ss))(bj, rj, sj)
    dest_r = dest_r[:, 0]
    # put a third of the fish on the push line at the standoff point, heading near the line's
    d = np.asarray(pushing_unit(dest_r - bj))
    on = rng.random(n) < 0.35
    spot = np.asarray(bj) - float(g.standoff_mm) * d + rng.normal(0, 30, (n, 2))
    fish = np.where(on[:, None], spot, fish).astype(np.float32)
    theta = np.where(on, np.arctan2(d[:, 1], d[:, 0]) + rng.normal(0, 0.3, n), theta).astype(np.float32)
    fin = np.asarray(jax.vmap(lambda b, rr, ss: pp.is_final(g, b[None], rr[None], ss)[0])(bj, rj, sj))
    dest, v, tc = pp.final_push(g, jnp.asarray(fish), jnp.asarray(theta), bj, dest_r)
    dest, v, tc = np.asarray(dest), np.asarray(v), np.asarray(tc)
    assert 0.2 < fin.mean() < 0.9 and (v == -1).mean() > 0.02 and (v == np.float32(g.end_vcode)).mean() > 0.02

    rows = np.stack([bits(c) for c in (ball[:, 0], ball[:, 1], r, s, fish[:, 0], fish[:, 1], theta)], -1)
    cs = export_probe.run(tmp_path, "pocket_pusher", "ball_race", _FINAL_PROBE, rows)
    py = np.stack([fin.astype(np.int32), bits(dest[:, 0]), bits(dest[:, 1]), bits(v), tc.astype(np.int32)], -1)
    bad = np.nonzero((cs != py).any(-1))[0]
    assert cs.shape == py.shape and bad.size == 0, (bad.size, ball[bad[:3]], fish[bad[:3]], cs[bad[:3]],
                                                    py[bad[:3]])


def test_turn_on_the_spot_keeps_the_fish_moving():
    """At the standoff point, heading off the push line, the whole policy turns the fish at a VCode whose
    speed is at least 2 mm/s: a slower fish does not turn at all (spec 2.2, ``|V| < 2 => W = 0``), so the
    harness's V0 turn froze a fish that had come to rest at its standoff point for the rest of the half."""
    from urwpg_jax.observe import observe
    from urwpg_jax.params import V_TABLE_MMPS

    m = urwpg_jax.make("ball_race", noise=False, minutes=1)
    g = pp.default_gains()
    b = jnp.asarray([BALL], jnp.float32)
    bd, _ = pp.ball_route(g, b, jnp.asarray([R], jnp.float32), LEFT)
    d = np.asarray(bd[0] - b[0]) / np.linalg.norm(np.asarray(bd[0] - b[0]))
    heading = float(np.arctan2(d[1], d[0]))
    pol = strategies.get("pocket_pusher", mission=m)
    balls = [[-400.0 + 100.0 * k, 800.0] for k in range(8)]
    balls.insert(4, BALL)  # ball 4 counts 3: fish 0 takes it
    for off, want_tc in ((1.0, 0), (-1.0, 14)):
        # the hull-pose centre is 80 mm behind the head base; place the body so that it sits on the spot
        spot = np.asarray(BALL, np.float32) - float(g.standoff_mm) * d
        fish = [[float(spot[0]), float(spot[1]), heading + off], [-300.0, 700.0, 0.0], [700.0, 100.0, 3.0],
                [400.0, -500.0, -2.0]]
        st = m.place(m.init(jax.random.key(0)), fish=fish, balls=balls)
        obs = observe(m.params.replace(obs_noise=False), st, 0, jax.random.key(1))
        hp, _ = pp.hull_pose(obs.own)
        assert np.linalg.norm(np.asarray(hp[0]) - spot) < float(g.arrive_mm)  # at the spot, so it turns there
        dec, target = pol.decide(g, obs, jax.random.key(2), pol.init_state(m.fish_per_team))
        vc, tc = (int(c) for c in np.asarray(dec[0]))
        assert int(target[0]) == 4 and tc == want_tc, (vc, tc)
        assert V_TABLE_MMPS[vc] >= 2.0 and vc <= 2, vc
