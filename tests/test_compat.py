"""``urwpg compat`` and ``urwpg play``: the IStrategy adapter against the batch simulator, and one-match play.

As in test_reference.py, the mission is 3v3 with the collision pass off (``engine.no_collisions``) so that the
jitted step compiles in seconds; the pass changes positions, not what is compared here (both sides run the
same step function, so identity with it off and with it on test the same key schedule and decision timing).
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import urwpg_jax  # noqa: F401  (XLA flags before jax)
from urwpg_jax.commands import compat, play

ROOT = Path(__file__).resolve().parents[1]
TEMPLATES = ROOT / "strategies" / "templates"
CYCLES = 305  # past the half-court exchange at cycle 300 of a 60 s match
# Every check uses one seed and CYCLES cycles, so the jitted rollout compiles once for the module.


@pytest.fixture(scope="module")
def sim() -> Any:
    """3v3, 60 s, noise on, collision pass off, 10 s clutch time (so a whole match is 700 cycles)."""
    import dataclasses

    from urwpg_jax.engine import no_collisions
    from urwpg_jax.missions import Match3V3, make

    rules = dataclasses.replace(Match3V3.rule_config, clutch_seconds=10)
    return make("match3v3", collide=no_collisions, total_seconds=60, rule_config=rules)


def test_compat__demo_twins_are_identical(sim: Any) -> None:
    """The built-in demo's IStrategy twin and JAX policy agree on every field for 305 noisy cycles."""
    report = compat.check("demo_3v3", mission=sim, seeds=(0,), cycles=CYCLES)
    assert report.identical, str(report)
    assert report.cycles == (CYCLES,)
    assert str(report).startswith(f"identical for {CYCLES} cycles")


def test_compat__ported_template_matches_the_demo_policy(sim: Any) -> None:
    """The line-by-line C# port in strategies/templates is identical to the demo's JAX policy."""
    report = compat.check(str(TEMPLATES / "strategy3v3.py"), "strategies.demo_3v3:POLICY", mission=sim,
                          seeds=(3,), cycles=CYCLES)
    assert report.identical, str(report)


def _drifting(tmp_path: Path) -> Path:
    """The demo, except that fish 1 swims V5 from the decision issued after cycle 10 on."""
    p = tmp_path / "drifting.py"
    p.write_text(textwrap.dedent(f"""
        import importlib.util, sys
        sys.path.insert(0, {str(ROOT)!r})
        from strategies.demo_3v3 import POLICY, istrategy_class
        from urwpg_jax.reference import Decision

        class Strategy(istrategy_class()):
            def GetDecision(self, mission, teamId):
                out = super().GetDecision(mission, teamId)
                if mission.CommonPara.RemainingCycles <= mission.CommonPara.TotalSeconds * 10 - 10:
                    out[1] = Decision(5, 7)
                return out
    """))
    return p


def test_compat__reports_the_first_differing_cycle_and_field(sim: Any, tmp_path: Path) -> None:
    """A twin that differs from cycle 11 on is reported at cycle 11, field decisions, slot 0 fish 1 VCode."""
    report = compat.check(str(_drifting(tmp_path)), mission=sim, seeds=(0,), cycles=CYCLES)
    d = report.difference
    assert not report.identical and d is not None
    assert (d.seed, d.cycle, d.field, d.index, d.reference, d.twin) == (0, 11, "decisions",
                                                                        "[slot 0, fish 1] VCode", 5, 0)
    assert "issued after cycle 10" in str(report)


def test_compat__reports_a_state_field_when_decisions_agree(sim: Any) -> None:
    """Same decisions but different noise (the twin on another seed would differ): a state field is named."""
    from urwpg_jax.reference.match import Match

    _, ref = Match(sim, ["demo_3v3", "demo_3v3"], seed=0).run(3)
    _, other = Match(sim, ["demo_3v3", "demo_3v3"], seed=1).run(3)
    d = compat._first_difference(0, ref.states, other.states, 4, 3, 1e-4)
    assert d is not None and d.field.startswith("fish.") and "decisions agree" in str(d)
    assert 1 <= d.cycle <= 3


def _compat_args(**kw: Any) -> argparse.Namespace:
    base = dict(policy=None, opponent=None, opponent_policy=None, mission="match3v3", seeds=[0],
                cycles=CYCLES, no_noise=False, physics="urwpg", atol=1e-4)
    base.update(kw)
    return argparse.Namespace(**base)


def test_compat_command__exit_codes(sim: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Exit 0 with "identical for N cycles", exit 1 with the first difference."""
    assert compat.run(_compat_args(strategy="demo_3v3", mission=sim, seeds=[5])) == 0
    assert f"identical for {CYCLES} cycles" in capsys.readouterr().out
    assert compat.run(_compat_args(strategy=str(_drifting(tmp_path)), mission=sim)) == 1
    assert "first difference at cycle 11 in decisions[slot 0, fish 1] VCode" in capsys.readouterr().out


def test_compat__twin_must_be_found(tmp_path: Path) -> None:
    """A strategy file without POLICY and a bad --policy spec give clear errors."""
    with pytest.raises(ValueError, match="defines no POLICY"):
        compat.resolve_twin(str(TEMPLATES / "strategy3v3.py"), None, None)
    with pytest.raises(ValueError, match="expected module:attr"):
        compat.resolve_twin("demo_3v3", "strategies.demo_3v3", None)
    with pytest.raises(ValueError, match="has no attribute 'NOPE'"):
        compat.resolve_twin("demo_3v3", "strategies.demo_3v3:NOPE", None)


def _play_args(**kw: Any) -> argparse.Namespace:
    base = dict(mission="match3v3", seconds=None, seed=0, no_noise=False, physics="urwpg", render=None,
                render_every=5, replay=None)
    base.update(kw)
    return argparse.Namespace(**base)


def test_play__prints_the_result_and_writes_a_replay(sim: Any, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """A whole match (60 s and 10 s of clutch time): score, winner, goals, fouls; a replay file."""
    from urwpg_jax.replay import load_replay

    out = tmp_path / "m.npz"
    code = play.run(_play_args(mission=sim, strategies=[str(TEMPLATES / "strategy3v3.py"), "demo_3v3"],
                               replay=str(out)))
    text = capsys.readouterr().out
    assert code == 0
    assert "水球3VS3 Test Team [slot 0] 0 : 0 水球3VS3 Test Team [slot 1] after 700 cycles" in text
    assert "winner: none (tie)" in text and "goals: none" in text and "fouls: " in text
    rp = load_replay(out)
    assert rp.cycles == 700 and np.asarray(rp.arrays["done"])[-1]


def test_play__renders_a_gif(sim: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--render writes an animated GIF of the match (every K-th cycle)."""
    from PIL import Image

    gif = tmp_path / "m.gif"
    assert play.run(_play_args(mission=sim, strategies=["demo_3v3", "demo_3v3"], render=str(gif),
                               render_every=100)) == 0
    assert f"animation written to {gif}" in capsys.readouterr().out
    with Image.open(gif) as im:
        assert im.n_frames == 8  # rows 0, 100, ..., 700


def test_play__strategy_error_keeps_the_record(sim: Any, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """A strategy returning too few decisions stops the match with exit 1; the cycles played are printed."""
    bad = tmp_path / "short.py"
    bad.write_text(textwrap.dedent("""
        from urwpg_jax.reference import Decision
        class Strategy:
            def GetTeamName(self):
                return "short"
            def GetDecision(self, mission, teamId):
                return [Decision(1, 7)]
    """))
    code = play.run(_play_args(mission=sim, strategies=["demo_3v3", str(bad)]))
    captured = capsys.readouterr()
    assert code == 1
    assert "after 1 cycles (not finished)" in captured.out
    assert "team 1 ('short', teamId 1) at cycle 1" in captured.err and "expected 3 decisions" in captured.err
