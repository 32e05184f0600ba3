"""One-team missions through the whole stack: engine, rollout, reference Match, tuning and rankings.

A toy plug-in (one team of one fish, 3000 x 2000 pool without goals) scores once when fish 0 first crosses
x = 0 from its start at x = -1020; the match ends at the whistle. It exercises what the real one-team missions
share: one strategy slot, no opponent in the observation, the mission's own measure, rankings on the same seeds.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from search.evaluate import match_keys
from search.gains import GainSpace
from search.loading import Contestant
from search.solo import SoloEvaluator, play_solo, run_ranking
from urwpg_jax import engine
from urwpg_jax.match_state import MatchState
from urwpg_jax.missions.base import Mission
from urwpg_jax.params import FIELD_3000_NO_GOALS, Params
from urwpg_jax.policy import Policy, constant_policy
from urwpg_jax.reference import Decision, Match
from urwpg_jax.rollout import rollout
from urwpg_jax.rules.common import message_box, select
from urwpg_jax.testing import check_mission


@dataclasses.dataclass(frozen=True, eq=False)
class Sprint(Mission):
    """Toy one-team mission: a point the first time fish 0 crosses x = 0; game over at the whistle."""

    class_name: ClassVar[str] = "Sprint"
    menu_name: ClassVar[str] = "冲刺"
    measure_name: ClassVar[str] = "crossings"

    def init(self, key: jax.Array) -> MatchState:
        del key
        return self.initial_state(np.array([[-1020.0, 0.0]], np.float32), np.zeros(1, np.float32),
                                  rules=jnp.zeros((), bool))

    def apply_rules(self, state: MatchState) -> MatchState:
        crossed = (state.fish.pos[0, 0] > 0) & ~state.rules
        state = select(crossed, message_box(state.replace(scores=state.scores + 1, rules=jnp.ones((), bool))),
                       state)
        return state.replace(done=state.done | (state.remaining_cycles <= 0))

    def mission_variables(self, state: MatchState) -> dict[str, str]:
        return {"Crossed": str(bool(state.rules))}


def sprint(**kw: Any) -> Sprint:
    p = Params.default(field=FIELD_3000_NO_GOALS, pose_noise=False, obs_noise=False)
    return Sprint(name="sprint", fish_per_team=1, num_balls=0, params=p, num_teams=1, total_seconds=20,
                  collide=engine.no_collisions, **kw)


@pytest.fixture(scope="module")
def mission() -> Sprint:
    return sprint()


def test_one_team__conformance(mission):
    """The toy one-team mission passes the conformance checker (T = 1, no balls)."""
    check_mission(mission, num_cycles=4)


def test_rollout__one_policy_and_the_measure(mission):
    """One policy per slot; winner -1 (no opponent); measure (B, 1); the fast swimmer scores, the idle one not."""
    fast, idle = constant_policy(14, 7), constant_policy(0, 7)
    keys = jax.random.split(jax.random.key(0), 2)
    r = rollout(mission, fast, keys=keys, record=True)
    assert r.scores.shape == (2, 1) and r.measure.shape == (2, 1) and np.asarray(r.winner).tolist() == [-1, -1]
    assert np.asarray(r.measure).tolist() == [[1.0], [1.0]] and bool(np.asarray(r.done).all())
    assert int(r.goal_cycles[0, 0]) > 0 and int(r.goal_slots[0, 0]) == 0 and int(r.goal_cycles[0, 1]) == -1
    assert r.trajectory.fish.pos.shape[2] == 1
    r0 = rollout(mission, (idle,), keys=keys)
    assert np.asarray(r0.measure).tolist() == [[0.0], [0.0]]
    with pytest.raises(ValueError, match="1 strategy slot"):
        rollout(mission, (fast, idle), keys=keys)


class _Fast:
    def GetTeamName(self) -> str:  # noqa: N802
        return "Fast"

    def GetDecision(self, mission: Any, teamId: int) -> list[Decision]:  # noqa: N802, N803
        assert len(mission.TeamsRef) == 1 and mission.CommonPara.TeamCount == 1 and teamId == 0
        assert mission.CommonPara.Name == "冲刺" and set(mission.HtMissionVariables) == {"Crossed"}
        return [Decision(14, 7)]


def test_reference_match__one_strategy(mission):
    """Match takes one strategy (alone or in a list); the view has one team; the result reports the measure."""
    result, traj = Match(mission, _Fast, seed=1).run()
    assert result.scores == (1,) and result.winner is None and result.done and result.measure == (1.0,)
    assert "crossings: Fast 1" in result.summary() and traj.decisions.shape[1:] == (1, 1, 2)
    with pytest.raises(ValueError, match="1 team"):
        Match(mission, [_Fast, _Fast])


@dataclasses.dataclass(frozen=True, eq=False)
class LateWhistle(Sprint):
    """Sprint whose time-up leaves IsRunning set (as 带球接力's does): the server's loop plays one more cycle,
    at RemainingCycles -1, and this toy scores in that cycle only."""

    plays_past_time_up: ClassVar[bool] = True

    def apply_rules(self, state: MatchState) -> MatchState:
        late = state.remaining_cycles < 0
        return select(late, state.replace(scores=state.scores + 1), state)


def test_rollout__plays_the_cycle_past_time_up_as_the_reference_match_does():
    """A mission whose server plays the cycle at RemainingCycles -1: rollout's default length
    (``match_cycles``) plays it, as reference.Match does, so what happens in it counts in both; stopping at
    ``total_cycles`` misses it."""
    late = LateWhistle(name="late", fish_per_team=1, num_balls=0, params=sprint().params, num_teams=1,
                       total_seconds=2, collide=engine.no_collisions)
    assert (late.total_cycles, late.match_cycles, sprint().match_cycles) == (20, 21, 200)
    keys = jax.random.split(jax.random.key(0), 2)
    idle = constant_policy(0, 7)
    r = rollout(late, idle, keys=keys, record=True)
    assert r.trajectory.fish.pos.shape[1] == 22 and bool(np.asarray(r.done).all())
    assert np.asarray(r.scores).tolist() == [[1], [1]]
    short = rollout(late, idle, keys=keys, num_cycles=late.total_cycles)
    assert np.asarray(short.scores).tolist() == [[0], [0]] and not bool(np.asarray(short.done).any())
    result, traj = Match(late, _Fast, seed=1).run()
    assert result.scores == (1,) and result.done and traj.decisions.shape[0] == late.match_cycles


def _contestant(label: str, policy: Policy) -> Contestant:
    return Contestant(label=label, base=label, policy=policy, params=policy.default_params, spec=label)


def test_solo__evaluator_and_ranking(mission):
    """Tuning a one-team mission scores candidates alone on the same seeds; a ranking orders the entrants on
    the measure and rates them from per-seed comparisons."""
    def decide(params: Any, obs: Any, key: jax.Array, state: Any) -> tuple[jax.Array, Any]:
        return jnp.stack([params.astype(jnp.int32), jnp.int32(7)])[None], state

    gear = Policy(name="gear", decide=decide, default_params=jnp.float32(0))
    space = GainSpace.from_pytrees(jnp.float32(0), jnp.float32(0), jnp.float32(14))
    ev = SoloEvaluator(mission, _contestant("gear", gear), space, mission.total_cycles)
    stats = ev(np.array([[0.0], [14.0]]), stream=0, num_seeds=2)
    assert stats.measure_name == "crossings" and stats.goal_diff.tolist() == [0.0, 1.0]
    assert ev.matches_per_candidate(2) == 2

    field = [_contestant("idle", constant_policy(0, 7)), _contestant("fast", constant_policy(14, 7))]
    keys = np.asarray(match_keys(0, 3, 3))
    runs = play_solo(mission, field, np.array([0, 1, 1]), keys, mission.total_cycles)
    assert runs.tolist() == [0.0, 1.0, 1.0]
    res = run_ranking(["idle", "fast"], lambda idx, si: play_solo(mission, field, idx, keys[si],
                                                                  mission.total_cycles), 3,
                      measure_name="crossings", bootstrap=0)
    assert [res.labels[i] for i in res.order()] == ["fast", "idle"]
    assert res.wdl[1, 0].tolist() == [3, 0, 0] and res.ratings.elo[1] > res.ratings.elo[0]
    assert "crossings" in res.report() and res.as_dict()["table"][0]["strategy"] == "fast"
