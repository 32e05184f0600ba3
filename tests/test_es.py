"""The evolution strategy and the training loop of ``urwpg train`` on synthetic evaluators (no matches):
ranks, gradients, optax steps, curriculum, league, checkpoints and resuming. The real simulator path is in
test_train.py."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

import urwpg_jax
from search.es import ESSettings, candidates, centered_ranks, es_gradient, perturbations, sigma_at
from search.loading import Contestant
from search.train import TrainSettings, active_opponents, final_stage, league_draw, run_training
from search.train_eval import GenerationOutcome, GenerationPlan
from strategies.learned import Architecture, learned, load_policy
from urwpg_jax.policy import constant_policy


def test_centered_ranks__range_ties_and_nan():
    """Ranks map to [-1/2, 1/2] by fitness; equal fitness gets equal utility; NaN is the worst."""
    u = centered_ranks(np.array([3.0, 1.0, 2.0, 2.0, np.nan]))
    assert u.tolist() == [0.5, -0.25, 0.125, 0.125, -0.5]
    assert centered_ranks(np.zeros(4)).tolist() == [0.0] * 4


def test_es_gradient__points_along_a_linear_fitness():
    """For f(theta) = c . theta, the antithetic rank gradient aligns with c."""
    c = np.array([1.0, -2.0, 0.5, 0.0, 3.0])
    eps = perturbations(0, 0, 500, 5)
    th = candidates(np.zeros(5, np.float32), eps, 0.1)
    g = es_gradient(eps, centered_ranks(th @ c), 0.1)
    assert g.dtype == np.float32 and g @ c / np.linalg.norm(g) / np.linalg.norm(c) > 0.95
    with pytest.raises(ValueError, match="utility of shape"):
        es_gradient(eps, np.zeros(3), 0.1)


def test_perturbations__depend_only_on_seed_and_generation():
    """The same (seed, generation) draws the same perturbations; another generation others; pairs mirror."""
    a, b = perturbations(1, 4, 3, 7), perturbations(1, 4, 3, 7)
    assert np.array_equal(a, b) and not np.array_equal(a, perturbations(1, 5, 3, 7))
    th = candidates(np.ones(7, np.float32), a, 0.5)
    np.testing.assert_allclose(th[:3] + th[3:], 2.0, atol=1e-6)
    assert sigma_at(ESSettings(sigma=0.1, sigma_decay=0.5, sigma_min=0.02), 3) == 0.02


def test_settings__bad_values_are_refused():
    """Odd popsizes, bad schedules, shaping < 0, opponents in one-team missions: a message naming them."""
    with pytest.raises(ValueError, match="popsize = 5 must be an even"):
        ESSettings(popsize=5).validate()
    with pytest.raises(ValueError, match="lr_schedule"):
        ESSettings(lr_schedule="step").validate()
    with pytest.raises(ValueError, match="shaping"):
        TrainSettings(generations=1, shaping=-1).validate(1, False)
    with pytest.raises(ValueError, match="one-team mission has no opponents"):
        TrainSettings(generations=1).validate(1, True)
    with pytest.raises(ValueError, match="at least one --opponent"):
        TrainSettings(generations=1).validate(0, False)
    with pytest.raises(ValueError, match="eval-seeds"):
        TrainSettings(generations=1, curriculum=True, eval_seeds=0).validate(2, False)


# ------------------------------------------------------------------------------------------ a fake world
TARGET_SEED = 11


class FakeEvaluator:
    """Goal difference from distance: quality + difficulty - noise, where quality = -|theta - target|^2 / D
    and each opponent has a difficulty (by label; league snapshots minus their own quality); the noise comes
    from the keys, the same for every candidate (common random numbers)."""

    def __init__(self, spec, difficulty):
        self.target = (
            np.random.default_rng(TARGET_SEED).standard_normal(spec.num_params).astype(np.float32) * 0.3
        )
        self.spec, self.difficulty, self.calls = spec, difficulty, []

    def quality(self, th):
        return -np.mean((np.atleast_2d(th) - self.target) ** 2, axis=1)

    def _vs(self, th, opps, keys):
        q = self.quality(th)  # (P,)
        out = np.zeros((q.size, max(len(opps), 1), keys.shape[1], 2))
        for o, opp in enumerate(opps or [None]):
            if opp is None or opp.policy is None:
                d = 0.0
            elif opp.label.startswith("self@"):
                d = -float(self.quality(self.spec.layout.flatten(opp.params))[0])
            else:
                d = self.difficulty[opp.label]
            noise = (keys[o, :, 0] % 1000).astype(np.float64) / 1000.0 * 0.02  # (S,)
            out[:, o] = (q[:, None] + d - noise[None])[..., None]
        return out

    def __call__(self, thetas, centre, plan: GenerationPlan) -> GenerationOutcome:
        self.calls.append(plan)
        own = self._vs(thetas, plan.opponents, plan.train_keys)
        ev = (
            self._vs(centre, plan.eval_opponents, plan.eval_keys)[0]
            if plan.eval_opponents
            else np.zeros((0, 0, 2))
        )
        z = 1 if self.spec.mission.num_teams == 1 else 2
        return GenerationOutcome(
            own=own[..., :z],
            opp=np.zeros_like(own[..., :z]),
            progress=np.zeros_like(own[..., :z]),
            eval_own=ev[..., :z],
            eval_opp=np.zeros_like(ev[..., :z]),
            eval_progress=np.zeros_like(ev[..., :z]),
            matches=own.size,
            cycles=10,
        )


@pytest.fixture(scope="module")
def spec():
    return learned(Architecture("mlp", hidden=(4,)), urwpg_jax.make("match1v1", total_seconds=60))


def _opponents(labels):
    return [
        Contestant(label=lab, base=lab, policy=constant_policy(i % 15, 7, f"fake{lab}"), params=(), spec=lab)
        for i, lab in enumerate(labels)
    ]


def _settings(**kw):
    es = ESSettings(popsize=kw.pop("popsize", 16), sigma=0.05, lr=0.03, seed=kw.pop("seed", 1))
    return TrainSettings(
        generations=kw.pop("generations", 4), es=es, seeds=2, eval_seeds=3, shaping=0.0, seed=es.seed, **kw
    )


def _strip(rows):
    return [
        {
            k: v
            for k, v in r.items()
            if k not in ("seconds", "perturbation_matches_per_second", "fish_steps_per_second")
        }
        for r in rows
    ]


def test_run_training__learns_on_a_synthetic_task_and_writes_its_folder(tmp_path, spec):
    """On the fake task the centre gets closer to the target; the folder holds config, checkpoint, the rows,
    a loadable policy.npz and best.npz, the curves and the report."""
    ev = FakeEvaluator(spec, {"easy": 0.5})
    out = str(tmp_path / "run")
    res = run_training(spec, _opponents(["easy"]), _settings(generations=25), out, ev, progress=False)
    q0, q1 = ev.quality(spec.init(1))[0], ev.quality(res.theta)[0]
    assert q1 > q0 + 0.3 * abs(q0)
    for f in (
        "config.json",
        "checkpoint.npz",
        "generations.jsonl",
        "policy.npz",
        "best.npz",
        "curves.png",
        "report.txt",
    ):
        assert os.path.exists(os.path.join(out, f)), f
    s2, flat, meta = load_policy(os.path.join(out, "policy.npz"), spec.mission)
    assert s2 is spec and np.array_equal(flat, res.theta) and meta["training"]["generation"] == 25
    rows = res.history
    assert [r["generation"] for r in rows] == list(range(25)) and rows[0]["eval"]["easy"]["n"] == 6
    with open(os.path.join(out, "report.txt")) as fh:
        assert "perturbation-matches/s" in fh.read()
    # Common random numbers: one generation's training keys are the same for every candidate (one key array
    # per opponent), and the held-out keys are the same every generation.
    assert ev.calls[0].train_keys.shape == (1, 2, 2)
    assert np.array_equal(ev.calls[0].eval_keys, ev.calls[5].eval_keys)
    assert not np.array_equal(ev.calls[0].train_keys, ev.calls[1].train_keys)


def test_run_training__interrupted_run_resumes_with_nothing_lost_or_doubled(tmp_path, spec):
    """Three generations in one go equal two, an interruption, and a resume: same parameters, optimiser
    state, league pool, stage and rows (the curriculum and the league are on)."""
    kw = dict(generations=5, curriculum=True, promote=0.5, league=2, snapshot_every=1)
    opps = _opponents(["easy", "hard"])
    diff = {"easy": 0.5, "hard": 0.1}
    full = run_training(
        spec,
        opps,
        _settings(**kw),
        str(tmp_path / "a"),
        FakeEvaluator(spec, diff),
        progress=False,
        plots=False,
    )

    class StopError(Exception):
        pass

    def stop(g):
        if g == 2:
            raise StopError

    with pytest.raises(StopError):
        run_training(
            spec,
            opps,
            _settings(**kw),
            str(tmp_path / "b"),
            FakeEvaluator(spec, diff),
            progress=False,
            plots=False,
            on_generation=stop,
        )
    # A cut-off write of the next generation's row is dropped on resume.
    with open(tmp_path / "b" / "generations.jsonl", "a") as fh:
        fh.write('{"generation": 3, "partial": tru')
    resumed = run_training(
        spec,
        opps,
        _settings(**kw),
        str(tmp_path / "b"),
        FakeEvaluator(spec, diff),
        progress=False,
        plots=False,
    )
    assert np.array_equal(full.theta, resumed.theta) and np.array_equal(full.best_theta, resumed.best_theta)
    assert _strip(full.history) == _strip(resumed.history) and len(resumed.history) == 5
    for name in ("checkpoint.npz",):
        with np.load(tmp_path / "a" / name) as a, np.load(tmp_path / "b" / name) as b:
            assert sorted(a.files) == sorted(b.files)
            for k in a.files:
                np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    stages = [r["stage"] for r in full.history]
    assert stages[0] == 0 and max(stages) >= 1 and stages == sorted(stages)


def test_run_training__extends_and_refuses_another_run(tmp_path, spec):
    """A rerun with more generations continues; one with other settings or another start is refused."""
    out = str(tmp_path / "r")
    opps = _opponents(["easy"])
    run_training(
        spec,
        opps,
        _settings(generations=2),
        out,
        FakeEvaluator(spec, {"easy": 0.5}),
        progress=False,
        plots=False,
    )
    res = run_training(
        spec,
        opps,
        _settings(generations=3),
        out,
        FakeEvaluator(spec, {"easy": 0.5}),
        progress=False,
        plots=False,
    )
    assert res.generations_done == 3 and len(res.history) == 3
    with pytest.raises(ValueError, match="settings.seeds"):
        run_training(
            spec,
            opps,
            TrainSettings(generations=3, es=_settings().es, seeds=5, eval_seeds=3, shaping=0.0, seed=1),
            out,
            FakeEvaluator(spec, {"easy": 0.5}),
            progress=False,
        )
    with pytest.raises(ValueError, match="another start"):
        run_training(
            spec,
            opps,
            _settings(generations=3),
            out,
            FakeEvaluator(spec, {"easy": 0.5}),
            init_theta=spec.init(5),
            progress=False,
        )
    with open(os.path.join(out, "config.json")) as fh:
        cfg = json.load(fh)
    assert cfg["settings"]["generations"] == 3 and cfg["policy"]["num_params"] == spec.num_params


def test_curriculum_and_league__schedules():
    """Stages add the fixed opponents in order, then the league; without a curriculum all play from the
    start; league draws depend only on (seed, generation)."""
    cur = TrainSettings(generations=1, curriculum=True, league=2)
    assert active_opponents(0, 3, cur) == ([0], False) and active_opponents(2, 3, cur) == ([0, 1, 2], False)
    assert active_opponents(3, 3, cur) == ([0, 1, 2], True) and final_stage(3, cur) == 3
    flat = TrainSettings(generations=1, league=2)
    assert active_opponents(0, 2, flat) == ([0, 1], True)
    assert final_stage(2, TrainSettings(generations=1, curriculum=True)) == 1
    a = league_draw(0, 7, 5, 4)
    assert np.array_equal(a, league_draw(0, 7, 5, 4)) and a.min() >= 0 and a.max() < 5


def test_run_training__curriculum_plays_one_opponent_then_adds_the_next(tmp_path, spec):
    """Stage 0 trains against the first opponent only (the second plays held-out matches alone); after a
    promotion both are trained against."""
    ev = FakeEvaluator(spec, {"easy": 0.9, "hard": 0.0})
    res = run_training(
        spec,
        _opponents(["easy", "hard"]),
        _settings(generations=3, curriculum=True, promote=0.5),
        str(tmp_path / "c"),
        ev,
        progress=False,
        plots=False,
    )
    assert [o.label for o in ev.calls[0].opponents] == ["easy"]
    assert [o.label for o in ev.calls[0].eval_opponents] == ["easy", "hard"]
    assert res.history[0]["promoted_to"] == 1 and [o.label for o in ev.calls[1].opponents] == ["easy", "hard"]
