"""Event markers derived from replays: the rule events at the cycles the original recorded them, and the two
quirk markers checked against the original's own collision records (tests/golden)."""

from __future__ import annotations

import numpy as np
import pytest
from _golden import load
from _replays import golden_flags, golden_v2

import urwpg_jax  # noqa: F401  (before jax)
from urwpg_jax import events
from urwpg_jax.replay import Replay

MATCHES = ("match3v3_demo_600", "match3v3_chase_600", "match3v3_goal_600", "match3v3_crowd_600",
           "match1v1_chase_600", "match1v1_attack_600", "match5v5_chase_600")


def _of(rp: Replay, kind: str) -> list[dict]:
    return [e for e in rp.events if e["kind"] == kind]


def test_goals_exchange_full_time__at_the_recorded_cycles():
    """match3v3_goal_600: Team1 scores at 134, 267, 410 and 520 (tests/golden/README.md), the exchange is at
    300 and the match ends at 600."""
    rp = golden_v2("match3v3_goal_600")
    assert [(e["cycle"], e["slot"], e["score"]) for e in _of(rp, "goal")] == [
        (134, 0, [1, 0]), (267, 0, [2, 0]), (410, 0, [3, 0]), (520, 0, [4, 0])]
    assert [e["cycle"] for e in _of(rp, "exchange")] == [300]
    assert [e["cycle"] for e in _of(rp, "full_time")] == [600]


RULE_NOTES = (  # what the rule traces' notes say happened -> the event kind expected at that cycle
    ("score Team", "goal"), ("IsExchangedHalfCourt ->", "exchange"), ("CompetitionPeriod ", "period"),
    ("-> FOU", "foul"), ("IsRunning=false", "full_time"),
)


@pytest.mark.parametrize("name", ["match3v3_rules_foul1", "match3v3_rules_foul2", "match3v3_rules_goals",
                                  "match3v3_rules_clutch", "match3v3_rules_deadball"])
def test_rule_scenes__events_at_the_cycles_the_original_noted(name):
    """The rule traces note each goal, exchange, period change, foul and the end; the events derived from the
    recorded arrays are exactly those, at the same cycles (rows map to cycles through the trace). The dead
    ball shows in the cycle of its message box, when the duration counter stands at its maximum."""
    g = load(name)
    cycle_of = [row["cycle"] for row in g["trace"]]
    want = []
    for note in g["inputs"]["events"]:
        for text, kind in RULE_NOTES:
            if text in note["what"]:
                want.append((note["cycle"], kind))
    if name.endswith("deadball"):
        want.append((18, "dead_ball"))
    rp = golden_v2(name)
    got = [(cycle_of[e["cycle"]], e["kind"]) for e in rp.events if e["kind"] not in events.QUIRKS]
    assert sorted(got) == sorted(want)
    if name.endswith("foul1"):
        assert [(e["slot"], e["fish"], e["type"]) for e in _of(rp, "foul")] == [(0, 2, 1)]
    if name.endswith("clutch"):
        assert [(e["period"], e["total_seconds"]) for e in _of(rp, "period")] == [(3, 300)]


def test_ball_stop__on_fresh_contacts_the_original_records():
    """Every ball stop found in the crowd trace is a cycle where the original's ball has a FISH_BALL
    collision, and it finds many (the crowd pushes the ball all match)."""
    rp = golden_v2("match3v3_crowd_600")
    stops = _of(rp, "ball_stop")
    assert len(stops) >= 20
    trace = load("match3v3_crowd_600")["trace"]
    for e in stops:
        assert trace[e["cycle"]]["ball"]["col"] == "FISH_BALL", e
        assert e["fish"] and all(rp.fish_contact[e["cycle"], i] for i in e["fish"])


def test_ball_stop__not_a_goal_reset_or_friction():
    """match3v3_goal_600: the ball stops after a FISH_BALL contact at the goals of 410 and 520, but that is
    the kick-off reset (VDir 0), not the quirk; a ball slowing to 0 by friction is not one either."""
    rp = golden_v2("match3v3_goal_600")
    touched = rp.fish_contact[[410, 520]].any(axis=1)
    assert touched.all() and (rp.ball_v[[409, 519], 0] > 100).all() and (rp.ball_v[[410, 520], 0] == 0).all()
    assert _of(rp, "ball_stop") == []
    chase = golden_v2("match3v3_chase_600")
    assert chase.ball_v[108, 0] > 0 == chase.ball_v[109, 0] and chase.ball_vdir[109, 0] == 0  # friction
    assert 109 not in [e["cycle"] for e in _of(chase, "ball_stop")]


def test_wall_jump__only_on_fish_the_original_flags_at_the_wall():
    """Every wall jump found (from positions and speeds only) in seven recorded matches is a fish the
    original flagged FISH_POOL (a wall or goal-block hit) in that cycle, and the quirk does fire."""
    total = 0
    for name in MATCHES:
        rp = golden_v2(name)
        pool = golden_flags(name)["FISH_POOL"]
        jumps = _of(rp, "wall_jump")
        wrong = [e for e in jumps if not pool[e["cycle"], e["fish"]]]
        assert wrong == [], (name, wrong[:3])
        total += len(jumps)
    assert total >= 10


def test_wall_jump__the_jump_is_what_a_wall_adds_to_the_step():
    """The reported size is |displacement - locomotion step|, and the fish is pushed away from that wall."""
    rp = golden_v2("match3v3_goal_600")
    e = max(_of(rp, "wall_jump"), key=lambda e: e["mm"])
    c, i = e["cycle"], e["fish"]
    step = events.locomotion_step(rp.fish_v[c - 1, i], rp.fish_vdir[c - 1, i], 0.1)
    corr = rp.fish_pos[c, i].astype(float) - rp.fish_pos[c - 1, i] - step
    assert e["mm"] == pytest.approx(np.hypot(*corr), abs=0.05) and e["mm"] > 50
    assert e["wall"] == "bottom" and corr[1] < -50


def test_derive__missing_arrays_give_fewer_events_not_errors():
    """Without speeds, contacts or rule counters only the rule events from the state arrays remain."""
    rp = golden_v2("match3v3_goal_600", events=False)
    dropped = ("fish_v", "ball_v", "fish_c", "foul", "dead")
    bare = Replay(header={k: v for k, v in rp.header.items() if k != "contacts_known"},
                  arrays={k: v for k, v in rp.arrays.items() if not k.startswith(dropped)})
    kinds = {e["kind"] for e in events.derive(bare)}
    assert kinds == {"goal", "exchange", "full_time"}
    assert events.counts(events.derive(rp))["goal"] == 4
