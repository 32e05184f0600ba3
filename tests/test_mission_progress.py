"""Missions' dense progress signals (``Mission.progress``), which shaped search and training climb when the
mission's measure is flat (no ball in a hole yet)."""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import jax
import numpy as np

from urwpg_jax.missions.ball_moving import hole_positions


def test_ball_moving__progress_rises_as_balls_near_their_holes():
    """0.8 x the balls' closeness to their own holes + 0.2 x the fish's closeness to the nearest ball not in
    a hole: 1 with every ball in its hole; lower the farther they are; a ball on another's hole is not on its
    own; a fish nearer the balls scores more."""
    m = urwpg_jax.make("ball_moving", noise=False)
    s = m.init(jax.random.key(0))
    holes = hole_positions()
    on = m.place(s, balls=holes.tolist())
    on = on.replace(rules=on.rules.replace(in_hole=jax.numpy.ones_like(on.rules.in_hole)))
    far = m.place(s, balls=(holes + np.float32([600.0, 0.0])).tolist())
    swapped = m.place(s, balls=holes[::-1].tolist())
    p_on, p_far, p_sw, p0 = (float(m.progress(x)[0]) for x in (on, far, swapped, s))
    assert p_on == 1.0
    assert 0.0 <= p_far < p_on and p_sw < p_on
    assert p0 < p_on
    balls = np.asarray(s.balls.pos)
    fish = np.asarray(s.fish.pos)
    near = m.place(s, fish=[[*(balls[k] + np.float32([150.0, 0.0])), 0.0] for k in (0, 1)])
    before = np.min(np.hypot(*(fish[:, None, :] - balls[None]).transpose(2, 0, 1)), axis=1)
    assert before.min() > 150.0 and float(m.progress(near)[0]) > p0  # the fish moved nearer the balls


# --------------------------------------------------------------------------------------- every other mission
def _make(name):
    m = urwpg_jax.make(name, noise=False)
    return m, m.init(jax.random.key(0))


def _balls(s, pos):
    return s.replace(balls=s.balls.replace(pos=jax.numpy.asarray(np.float32(pos))))


def _fish(s, pos):
    return s.replace(fish=s.fish.replace(pos=jax.numpy.asarray(np.float32(pos))))


def _rules(s, **kw):
    return s.replace(rules=s.rules.replace(**{k: jax.numpy.asarray(v, getattr(s.rules, k).dtype)
                                              for k, v in kw.items()}))


def _p(m, s):
    return np.asarray(m.progress(s), np.float64)


def test_every_mission__progress_is_finite_and_in_range_at_kick_off():
    for name in urwpg_jax.missions.names():
        m, s = _make(name)
        p = _p(m, s)
        assert p.shape == (m.num_teams,), name
        assert np.all(np.isfinite(p)) and np.all(np.abs(p) <= 1.0), (name, p)
        if m.num_teams == 2:
            assert p[0] == -p[1], (name, p)  # zero-sum between the slots


def test_pocket_missions__balls_in_a_pocket_favour_its_team_and_follow_it_after_the_exchange():
    for name in ("ball_race", "rainbow_ball_race"):
        m, s = _make(name)
        left, right = m.pockets
        centre = [(left.x_min + left.x_max) / 2, (left.z_min + left.z_max) / 2]
        pos = np.asarray(s.balls.pos).copy()
        pos[4] = centre
        p0, p1 = _p(m, s), _p(m, _balls(s, pos))
        assert p1[0] > p0[0] and p1[1] < p0[1], name  # slot 0 plays the LEFT half first
        swapped = _p(m, _balls(s, pos).replace(exchanged=jax.numpy.asarray(True)))
        assert swapped[1] == p1[0] and swapped[0] == p1[1], name


def test_rainbow__a_ball_that_scored_counts_as_done_for_that_pocket():
    m, s = _make("rainbow_ball_race")
    base = _p(m, s)
    latched = _rules(s, ball_left=np.eye(9, dtype=np.int32)[3])  # ball 3 (far from the left pocket) scored
    assert _p(m, latched)[0] > base[0]


def test_rescue__balls_nearer_the_zone_favour_the_rescuing_team():
    m, s = _make("rescue")
    base = _p(m, s)
    moved = _p(m, _balls(s, [[2050.0, 0.0], [-1350.0, 1050.0]]))
    assert moved[0] > base[0] and moved[1] == -moved[0]
    after = _p(m, _balls(s, [[2050.0, 0.0], [-1350.0, 1050.0]]).replace(exchanged=jax.numpy.asarray(True)))
    assert after[1] > 0 > after[0]  # the other slot rescues in the second half


def test_staged_one_team_missions__every_stage_passed_outranks_any_state_before_it():
    # obstacle race: touching ball 0 beats the best stage-0 state; ball 0 on its target beats that
    m, s = _make("obstacle_race")
    from urwpg_jax.missions.obstacle_race import BALLS, TARGETS
    at_ball = _p(m, _fish(s, [[BALLS[0][0] + 100.0, BALLS[0][1]]]))[0]
    touched = _p(m, _rules(s, touch=[1, 0]))[0]
    assert _p(m, s)[0] < at_ball < 0.25 <= touched
    on_target = _p(m, _balls(_rules(s, touch=[1, 0]), [TARGETS[0], BALLS[1]]))[0]
    assert touched < on_target <= 0.5
    assert _p(m, _rules(s, touch=[1, 1], goal=[1, 1]))[0] == 1.0
    # relay: a trip done outranks any state of the trip before
    m, s = _make("relay")
    zone = [m.zone_x() / 2, 0.0]
    near = _p(m, _balls(s, [zone]))[0]
    assert _p(m, s)[0] < near < 0.25 <= _p(m, _rules(s, trips=1))[0]
    assert _p(m, _rules(s, trips=4))[0] == 1.0
    # 协作过孔: the ball at the task's waypoint scores more than at the start; a task passed outranks it
    m, s = _make("channel_push")
    wp = m.waypoints()
    at_wp = _p(m, _balls(s, [wp[0]]))[0]
    assert _p(m, s)[0] < at_wp < 0.25 <= _p(m, _rules(s, task=2))[0]
    # 带球避障: the fish through the left passage, then each leg
    m, s = _make("obstacle_dribble")
    wp = m.waypoints()
    fish0 = np.asarray(s.fish.pos)
    through = _p(m, _fish(s, [wp[0]]))[0]
    assert _p(m, s)[0] < through <= _p(m, _rules(s, count=1))[0]  # at most 1/5 before the first trip
    assert float(np.hypot(*(fish0[0] - wp[0]))) > 300.0
    assert _p(m, _rules(s, count=4, over_line=True))[0] == 1.0


def test_snooker__the_ball_due_next_near_a_pocket_raises_progress_and_a_clear_table_is_one():
    m, s = _make("snooker")
    pockets = m.pocket_centres()
    pos = np.asarray(s.balls.pos).copy()
    red_near, colour_near = pos.copy(), pos.copy()
    red_near[0] = pockets[1] + np.float32([0.0, 60.0])
    colour_near[6] = pockets[1] + np.float32([0.0, 60.0])
    base, red_p, col_p = _p(m, s)[0], _p(m, _balls(s, red_near))[0], _p(m, _balls(s, colour_near))[0]
    assert red_p > base and col_p == base  # a red is due first: a colour near a pocket does not count
    due_colour = _rules(_balls(s, colour_near), last=0, flag=0x03FE)  # red 0 potted: a colour is due
    assert _p(m, due_colour)[0] > _p(m, _rules(s, last=0, flag=0x03FE))[0]
    assert _p(m, _rules(s, flag=0))[0] == 1.0


def test_survival__the_hunter_nearer_an_uncaught_prey_gains_and_caught_prey_do_not_attract():
    m, s = _make("survival")
    pos = np.asarray(s.fish.pos).copy()
    base = _p(m, s)
    pos[0] = pos[5] + np.float32([-200.0, 0.0])  # slot 0's hunter next to slot 1's fish 1
    near = _fish(s, pos)
    assert _p(m, near)[0] > base[0] and _p(m, near)[1] == -_p(m, near)[0]
    caught = _rules(near, caught=[[0, 0, 0], [1, 0, 0]])
    assert _p(m, caught)[0] < _p(m, near)[0]
