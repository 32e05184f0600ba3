"""A batch policy run as an IStrategy in the reference Match decides exactly as in the batch rollout."""

import urwpg_jax  # noqa: F401

import pytest

import strategies
from urwpg_jax import engine, make
from urwpg_jax.commands.compat import check
from urwpg_jax.reference import Decision
from urwpg_jax.reference.loader import load_strategy
from urwpg_jax.reference.policy_strategy import PolicyStrategy


@pytest.fixture(scope="module")
def mission():
    return make("match3v3", collide=engine.no_collisions, total_seconds=60)


def test_loader__builtin_policy_without_twin_becomes_policy_strategy():
    """'striker' has no hand-written IStrategy: the loader wraps the JAX policy instead of refusing it."""
    s = load_strategy("striker")
    assert isinstance(s, PolicyStrategy) and s.GetTeamName() == "striker"


def test_policy_strategy__identical_to_batch_rollout(mission):
    """striker (wrapped) vs the demo twin: decisions and states equal the batch rollout's for 60 noisy cycles."""
    rep = check("striker", strategies.get("striker"), mission=mission, opponent="demo_3v3",
                opponent_policy=strategies.get("demo_3v3"), seeds=(0, 1), cycles=60)
    assert rep.identical, rep.difference


def test_policy_strategy__same_policy_in_both_slots(mission):
    """striker vs striker: the rollout decides for both slots with one vmapped policy instance
    (rollout._decide); every decision and state still equals the reference Match's, one slot at a time."""
    rep = check("striker", strategies.get("striker"), mission=mission, opponent="striker",
                opponent_policy=strategies.get("striker"), seeds=(2,), cycles=60)
    assert rep.identical, rep.difference


def test_policy_strategy__returns_one_decision_per_fish(mission):
    """GetDecision returns FishCntPerTeam Decision objects with gears in 0..15."""
    from urwpg_jax.reference import Match

    m = Match(mission, ["striker", "demo_3v3"], seed=3)
    m.step()
    view = m.observed_mission(0)
    out = PolicyStrategy(strategies.get("striker")).GetDecision(view, 0)
    assert len(out) == 3 and all(isinstance(d, Decision) and 0 <= d.VCode <= 15 and 0 <= d.TCode <= 15
                                 for d in out)
