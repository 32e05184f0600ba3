"""``urwpg train`` on the real simulator: the generation evaluator against direct rollouts, a one-team run,
the learned policy in the reference adapter (compat), and (slow tier) the command end to end with a
tournament."""

from __future__ import annotations

import dataclasses
import json
import os

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_one_team import sprint

import strategies
import urwpg_jax
from search.es import ESSettings
from search.evaluate import match_keys
from search.train import TrainSettings, run_training
from search.train_eval import GenerationPlan, LocalEvaluator, Opponent
from strategies.learned import Architecture, learned, load_policy, save_policy
from urwpg_jax import engine, nn
from urwpg_jax.missions import Match1V1
from urwpg_jax.rollout import rollout

T = 60  # cycles per match


@dataclasses.dataclass(frozen=True, eq=False)
class _Swim(Match1V1):
    """1v1 whose progress signal is each slot's fish x (so every match of a plumbing test reads apart)."""

    def progress(self, state):
        x = state.fish.pos[:, 0] / jnp.float32(1500)
        return jnp.stack([x[0], -x[1]])


@pytest.fixture(scope="module")
def m1():
    """1v1 without the collision pass (a fast compile; the evaluator's plumbing does not depend on it)."""
    return urwpg_jax.make("match1v1", collide=engine.no_collisions, total_seconds=60)


def _swimmers(spec, n):
    """(n, D) weights whose fish swim and turn (a larger output scale than the training start)."""
    return np.stack([nn.init_mlp(spec.layout, 10 + i, output_scale=3.0) for i in range(n)])


def test_local_evaluator__equals_direct_rollouts_on_both_sides(m1):
    """Every (candidate, seed, side) result and every held-out result of the centre equals a rollout of the
    same match played directly (in another batch order): rows, opponents, keys and sides are wired right."""
    m1 = _Swim(**{f.name: getattr(m1, f.name) for f in dataclasses.fields(m1)})
    spec = learned(Architecture("mlp", hidden=(8,)), m1)
    demo = strategies.get("demo_1v1")
    thetas = _swimmers(spec, 2)
    centre = _swimmers(spec, 3)[2]
    keys = np.asarray(match_keys(0, 9, 3))
    plan = GenerationPlan(
        opponents=(Opponent("demo", demo, ()),),
        train_keys=keys[None, :2],
        eval_opponents=(Opponent("demo", demo, ()),),
        eval_keys=keys[None, 2:],
    )
    out = LocalEvaluator(m1, spec, T)(thetas, centre, plan)
    assert out.own.shape == (2, 1, 2, 2) and out.eval_own.shape == (1, 1, 2) and out.matches == 10
    rows = np.concatenate([thetas, centre[None]])
    # The same five matches in reverse order: (row, key) pairs.
    pairs = [(2, 2), (1, 1), (1, 0), (0, 1), (0, 0)]
    params = spec.params(rows[[r for r, _ in pairs]])
    k = keys[[j for _, j in pairs]]
    for side in (0, 1):
        pols = (spec.policy, demo) if side == 0 else (demo, spec.policy)
        pp = (params, ()) if side == 0 else ((), params)
        res = rollout(m1, pols, pp, k, T, policy_params_batched=(True, True), progress=True)
        sc, pr = np.asarray(res.scores), np.asarray(res.progress)
        for m, (r, j) in enumerate(pairs):
            got = (
                (out.eval_own[0, 0, side], out.eval_progress[0, 0, side])
                if r == 2
                else (out.own[r, 0, j, side], out.progress[r, 0, j, side])
            )
            assert got == (sc[m, side], pr[m, side]), (side, r, j)
            if r < 2:
                assert out.opp[r, 0, j, side] == sc[m, 1 - side]
    assert len(np.unique(out.progress)) > 2  # the candidates and seeds play different matches


def test_run_training__one_team_mission_with_the_real_evaluator(tmp_path):
    """A one-team mission trains alone on its measure; the held-out measure equals a direct rollout of the
    saved policy on the held-out keys; policy.npz plays in a rollout."""
    m = sprint()
    spec = learned(Architecture("mlp", hidden=(8,)), m)
    st = TrainSettings(
        generations=2, es=ESSettings(popsize=4, sigma=0.5, lr=0.1), seeds=2, eval_seeds=2, shaping=0.0
    )
    out = str(tmp_path / "solo")
    res = run_training(spec, [], st, out, LocalEvaluator(m, spec, 40), progress=False, plots=False)
    assert [r["opponents"] for r in res.history] == [["solo"], ["solo"]]
    assert res.history[0]["matches"] == 4 * 2 + 2 and res.history[0]["fish_steps_per_second"] > 0
    # generation 1's held-out measure is that of the centre after generation 0's update
    with np.load(os.path.join(out, "checkpoint.npz")) as z:
        assert z["pool"].shape == (0, spec.num_params)
    from search.train import EVAL_STREAM

    flat_after_0 = run_training(
        spec,
        [],
        dataclasses.replace(st, generations=1),
        str(tmp_path / "one"),
        LocalEvaluator(m, spec, 40),
        progress=False,
        plots=False,
    ).theta
    ek = np.asarray(match_keys(0, EVAL_STREAM, 2))
    r = rollout(
        m, (spec.policy,), (spec.params(np.stack([flat_after_0] * 2)),), ek, 40, policy_params_batched=(True,)
    )
    assert res.history[1]["eval"]["solo"]["goal_diff"] == float(np.asarray(r.measure)[:, 0].mean())
    s2, flat, _ = load_policy(os.path.join(out, "policy.npz"), m)
    assert s2 is spec and np.array_equal(flat, res.theta)


def test_learned_policy_file__plays_identically_in_the_reference_adapter(tmp_path, m1):
    """A learned policy file is a strategy spec of the reference adapter: ``urwpg compat`` finds its decisions
    and states identical to the batch rollout's for 30 noisy cycles (both families)."""
    from urwpg_jax.commands.compat import check

    for family in ("mlp", "mlp-pose"):
        spec = learned(Architecture(family, hidden=(8,)), m1)
        path = save_policy(str(tmp_path / f"{family}.npz"), spec, _swimmers(spec, 1)[0])
        rep = check(
            path,
            mission=m1,
            opponent="demo_1v1",
            opponent_policy=strategies.get("demo_1v1"),
            seeds=(4,),
            cycles=30,
        )
        assert rep.identical, (family, rep.difference)


@pytest.mark.slow  # compiles real 1v1 rollouts (minutes on CPU)
def test_train_cli__resumes_and_its_policy_plays_a_tournament(tmp_path):
    """`urwpg train` writes a resumable folder whose policy.npz plays in `urwpg tournament`."""
    from urwpg_jax.cli import main

    out = str(tmp_path / "train")
    common = ["--mission", "match1v1", "--seconds", "2", "--no-progress"]
    args = [
        "train",
        *common,
        "--popsize",
        "2",
        "--seeds",
        "1",
        "--eval-seeds",
        "1",
        "--hidden",
        "8",
        "--opponent",
        "demo",
        "--out",
        out,
    ]
    assert main([*args, "--generations", "1"]) == 0
    assert main([*args, "--generations", "2"]) == 0
    with open(os.path.join(out, "generations.jsonl")) as fh:
        rows = [json.loads(x) for x in fh]
    assert [r["generation"] for r in rows] == [0, 1] and "demo_1v1" in rows[1]["eval"]
    t_out = str(tmp_path / "tour")
    pol = os.path.join(out, "policy.npz")
    assert (
        main(
            [
                "tournament",
                f"learned={pol}",
                "demo",
                *common,
                "--no-plots",
                "--seeds",
                "1",
                "--bootstrap",
                "0",
                "--out",
                t_out,
            ]
        )
        == 0
    )
    with open(os.path.join(t_out, "tournament.json")) as fh:
        doc = json.load(fh)
    assert doc["labels"] == ["learned", "demo_1v1"] and doc["matches"] == 2
    jax.clear_caches()
