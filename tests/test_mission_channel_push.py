"""协作过孔 (``channel_push``, TwoFishPushBallViaChannel): recorded runs of the original replayed bit for bit, the
stage rules on hand-built states, the conformance checker, and its strategies.

Pool 3000 x 2000 with goals; walls 150 x 1600 (gaps: z < -600 at x = +-675, z > +600 at x = 0); the ball's
right edge must pass x = 600 (stage 1), -75 (stage 2), -750 (stage 3) and -1350 (stage 4, the goal line)::

    +------------+---+-----+---+-----+---+----------+ z=-1000
    |            gap |     |obs|     gap |          |
    |GOAL        |obs|     | 2 |     |obs|        o | ball (1442, 0)
    |   0 1      | 3 |     +---+     | 1 |          |
    |            |   |      gap      |   |          |
    +------------+---+---------------+---+----------+ z=+1000
"""

from __future__ import annotations

import urwpg_jax  # noqa: F401  (XLA flags before jax)

import _mission_replay as R  # noqa: N812
from _mission_replay import placed_match, play_cli
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import strategies
from urwpg_jax.engine import no_collisions
from urwpg_jax.missions.channel_push import DEG_TO_RAD_F, TwoFishPushBallViaChannel
from urwpg_jax.testing import check_mission

RECORDINGS = ("channel_push_scripted_600", "channel_push_stage1_600", "channel_push_stage2_400",
              "channel_push_cycle1_goal_30", "channel_push_goal_unscored_29", "channel_push_back_300",
              "channel_push_stage4_flags_600")


@pytest.fixture(scope="module")
def mission() -> TwoFishPushBallViaChannel:
    return urwpg_jax.make("channel_push", noise=False, total_seconds=60)


@pytest.fixture(scope="module")
def replays(mission):
    recs = [R.load(n) for n in RECORDINGS]
    gs = [R.arrays(r) for r in recs]
    decs = [np.asarray(g["dec"][: len(r["trace"]) - 1]) for g, r in zip(gs, recs, strict=True)]
    return recs, gs, [R.replay(mission, g, d) for g, d in zip(gs, decs, strict=True)]


def _private(st) -> list:
    r = st.rules
    t = np.asarray(r.touched)
    return ([bool(t[k, i]) for k in range(4) for i in range(2)] + [int(r.task), bool(r.completed)]
            + np.asarray(r.remaining_ms_scored).tolist() + [np.asarray(r.stage_score).tolist()])


def test_channel__names_layout_and_walls(mission):
    """make() by its three names; fish, InitPhase, ball and wall vertices as recorded; random whole-degree
    headings drawn from the key."""
    for name in ("channel_push", "TwoFishPushBallViaChannel", "协作过孔"):
        assert urwpg_jax.make(name).name == "channel_push"
    rec = R.load(RECORDINGS[0])
    s = mission.init(jax.random.key(0))
    ini = np.float32(R.initial(R.arrays(rec))["fish"])
    np.testing.assert_array_equal(np.asarray(s.fish.pos), ini[:, :2])
    np.testing.assert_array_equal(np.asarray(s.fish.init_phase), [f["InitPhase"] for f in rec["inputs"]["fish"]])
    np.testing.assert_array_equal(np.asarray(s.balls.pos), np.float32(R.initial(R.arrays(rec))["balls"]))
    want = [o["PolygonVertices"] for o in rec["inputs"]["obstacles"]["ObstaclesRect"]]
    np.testing.assert_array_equal(np.asarray(mission.obstacles.rect), np.float32(want))
    assert mission.mission_variables(s) == rec["trace"][0]["ht"]
    assert _private(s) == rec["trace"][0]["pv"][:15]
    # the recorded headings are whole degrees, and so are ours (different keys, different draws)
    assert np.all(np.float32(np.round(ini[:, 2] / DEG_TO_RAD_F)) * DEG_TO_RAD_F == ini[:, 2])
    heads = np.stack([np.asarray(mission.init(jax.random.key(k)).fish.theta) for k in range(40)])
    deg = np.round(heads / DEG_TO_RAD_F)
    assert np.all(np.float32(deg) * DEG_TO_RAD_F == heads) and deg.min() >= 0 and deg.max() <= 359
    assert len(np.unique(deg)) > 30


@pytest.mark.parametrize("i", range(len(RECORDINGS)))
def test_channel__recorded_run_replays_bit_exact(mission, replays, i):
    """Every cycle: fish, ball, collision bits, tails, score, clock, the flags and task (strings), the stage
    scores and their time stamps."""
    recs, gs, trajs = replays
    bad = R.compare(mission, trajs[i], gs[i], done="stopped", private=_private)
    assert not bad, bad[:6]


def test_channel__recorded_scoring_and_ends(mission, replays):
    """Stage 1 scored when the ball passes obs1 with both flags (cycle 40), stage 2 likewise (cycle 28); a ball
    left of every wall touched by both fish in cycle 1 scores stage 1 at once (the original checks the lines,
    not the route) and the goal at cycle 30 ends the match early; a goal with one flag ends it unscored; the
    task goes back from 3 to 2 when the ball is pushed back right of obs2 (cycle 31)."""
    recs, gs, trajs = replays
    stage1, stage2, quirk, unscored, back = trajs[1], trajs[2], trajs[3], trajs[4], trajs[5]
    assert np.flatnonzero(np.diff(stage1.scores[:, 0])).tolist() == [39]
    assert np.asarray(stage1.rules.stage_score[-1]).tolist() == [1, 0, 0, 0]
    assert np.asarray(stage2.rules.stage_score[-1]).tolist() == [0, 1, 0, 0]
    assert int(quirk.scores[1, 0]) == 1 and np.asarray(quirk.rules.task[1]) == 4
    assert np.asarray(quirk.done).tolist() == [False] * 30 + [True]
    assert np.asarray(unscored.done).tolist() == [False] * 29 + [True] and int(unscored.scores[-1, 0]) == 0
    assert np.asarray(back.rules.task[29:33]).tolist() == [3, 3, 2, 2]
    last = jax.tree_util.tree_map(lambda a: a[-1], quirk)
    np.testing.assert_allclose(np.asarray(mission.measure(last)), [1 + 57000 / 60001], rtol=1e-6)  # ended at 570


# ------------------------------------------------------------------------------------------- rule scenes
@pytest.fixture(scope="module")
def rules(mission):
    """apply_rules (jitted) on a state with the ball and this cycle's FISH_BALL flags set by hand."""
    fn = jax.jit(mission.apply_rules)

    def apply(state, ball, touch=(False, False)):
        st = state.replace(balls=state.balls.replace(pos=jnp.asarray([ball], jnp.float32)),
                           contacts=state.contacts.replace(fish_ball=jnp.asarray(touch)))
        return fn(st)

    return apply


def test_stages__lines_cascade_and_need_both_flags(mission, rules):
    """A ball left of all three walls sets task 4 in one call; a stage scores only with both of its flags."""
    s0 = mission.init(jax.random.key(0))
    s = rules(s0, (400.0, -800.0), (True, False))  # stage 1 passed with fish 0's flag only
    assert int(s.rules.task) == 2 and int(s.scores[0]) == 0
    s = rules(s, (400.0, -800.0), (False, True))  # fish 1 now sets stage 2's flag, not stage 1's
    assert np.asarray(s.rules.touched).tolist() == [[True, False], [False, True], [False, False], [False, False]]
    s = rules(s, (-200.0, 800.0), (True, False))  # both stage-2 flags, ball past obs2: stage 2 scores
    assert (int(s.rules.task), np.asarray(s.rules.stage_score).tolist()) == (3, [0, 1, 0, 0])
    assert np.asarray(s.rules.remaining_ms_scored).tolist() == [60000, -1, -1, -1]  # at score 1
    s = rules(mission.init(jax.random.key(0)), (-1000.0, 0.0))
    assert int(s.rules.task) == 4 and not bool(s.done)


def test_stages__back_to_the_right_and_the_goal(mission, rules):
    """A ball back right of obs2 returns to task 2 (never to 1); past the goal line the mission completes."""
    s0 = mission.init(jax.random.key(0))
    s = rules(rules(s0, (-300.0, 800.0)), (100.0, 800.0))
    assert int(s.rules.task) == 2
    s = rules(rules(s0, (-1000.0, 0.0), (True, True)), (-1409.0, 0.0))
    # both fish touched while the task was still 1: stage 1 scores, the goal completes the mission
    assert np.asarray(s.rules.stage_score).tolist() == [1, 0, 0, 0] and bool(s.done) and bool(s.rules.completed)
    assert not bool(rules(s0, (-1408.0, 0.0)).done)  # -1408 + 58 = -1350 is not < -1350


def test_channel__variables_strings(mission, rules):
    """"false" after SetMission, bool.ToString() ("False"/"True") after the first cycle; ExecutingTaskNo."""
    s0 = mission.init(jax.random.key(0))
    assert set(mission.mission_variables(s0).values()) == {"false", "1"}
    s = rules(s0, (1000.0, 0.0), (False, True))
    ht = mission.mission_variables(s)
    assert ht["IsCollidedBallAndFish1AtStage1"] == "True" and ht["IsCollidedBallAndFish0AtStage1"] == "False"
    assert ht["ExecutingTaskNo"] == "1" and len(ht) == 9
    touched, task = mission.info_from_variables(ht)
    np.testing.assert_array_equal(np.asarray(touched), np.asarray(mission.public_info(s)[0]))
    assert int(task) == int(mission.public_info(s)[1]) == 1


def test_channel__time_up_ends_without_message_box(mission, rules):
    """At RemainingCycles 0 the match ends; the original's plain MessageBox sets no IsPauseNeeded."""
    s = mission.init(jax.random.key(0)).replace(remaining_cycles=jnp.asarray(0, jnp.int32))
    s = rules(s, (1000.0, 0.0))
    assert bool(s.done) and not bool(s.pause_needed)


def test_channel__conformance():
    """channel_push passes the conformance checker."""
    check_mission(urwpg_jax.make("channel_push", collide=no_collisions))


# ------------------------------------------------------------------------------------------- strategies
def test_demo__twin_and_policy_play_the_same_match():
    """The official sample (the bare template: every fish V0/T0): IStrategy twin and JAX policy agree."""
    from urwpg_jax.commands import compat

    assert strategies.demo_for("channel_push") == "demo_channel_push"
    assert strategies.istrategy("demo_channel_push")().GetTeamName() == "CoopratingPassHole Test Team"
    report = compat.check("demo_channel_push", mission=urwpg_jax.make("channel_push", collide=no_collisions),
                          seeds=(0,), cycles=30)
    assert report.identical, str(report)


def test_match__plays_from_a_given_placement():
    """reference.Match(mission, channel_pusher, initial=...) starts from the placement and plays (no stage
    scored in 3 cycles: measure 0)."""
    bare = urwpg_jax.make("channel_push", noise=False, collide=no_collisions)
    s0 = bare.init(jax.random.key(0))
    fish = np.concatenate([np.asarray(s0.fish.pos) - 40, np.asarray(s0.fish.theta)[:, None] - 0.25], 1)
    balls = (np.asarray(s0.balls.pos) + 30).tolist()
    result, _ = placed_match(bare, ["channel_pusher"], fish.tolist(), balls)
    assert result.cycles == 3 and result.scores == (0,) and result.measure == (0.0,)


@pytest.mark.slow
def test_cli__play_prints_the_result(capsys):
    """``urwpg play --mission 协作过孔 channel_pusher --seconds 1`` plays the 10 cycles and prints the result
    with the mission's measure."""
    out = play_cli(capsys, "协作过孔", ["channel_pusher"])
    assert "channel_push: " in out and "stages: " in out and "after 10 cycles" in out


@pytest.mark.slow
def test_parametric__scores_a_stage(mission):
    """channel_pusher with its default gains scores a stage in a 3-minute match (noise off; the fish need most
    of a minute to reach the ball through the three gaps); the same policy with every speed gain 0 (doing
    nothing) scores none."""
    from strategies import channel_pusher

    assert strategies.parametric_for("channel_push") == "channel_pusher"
    pol = strategies.get("channel_pusher", mission=mission)
    key = jax.random.key(0)
    start = mission.init(jax.random.split(key)[0]).replace(total_seconds=jnp.asarray(180, jnp.int32),
                                                           remaining_cycles=jnp.asarray(1800, jnp.int32))
    act = R.play(mission, (pol,), (pol.default_params,), key, 1800, state=start)
    idle = R.play(mission, (pol,), (channel_pusher.idle_gains(),), key, 1800, state=start)
    assert int(act.scores[-1, 0]) >= 1 and int(idle.scores[-1, 0]) == 0
