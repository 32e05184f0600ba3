"""CMA-ES tuning (search/tune.py, search/gains.py) on a cheap synthetic evaluator with common random numbers.

The synthetic "match" scores goals from a noisy quadratic of the gains: every candidate of a generation sees
the same seed noise (CRN) plus its own small noise, so the search is noisy like real matches but runs in
milliseconds. The real simulator path is covered by test_tournament.py's batched-play tests.
"""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from search.evaluate import EvalStats
from search.gains import GainSpace, read_tuned, save_tuned
from search.tune import LOSS_NAME, SearchSettings, loss_from_stats, run_search

TARGET = np.array([0.7, -0.3, 2.0])  # the synthetic optimum, inside the box, away from the default


def _space() -> GainSpace:
    return GainSpace.from_pytrees(
        {"a": np.array(0.0), "b": np.array([0.0, 1.0])},
        {"a": np.array(-1.0), "b": np.array([-1.0, 0.0])},
        {"a": np.array(1.0), "b": np.array([1.0, 3.0])},
    )


def synthetic_evaluator(x: np.ndarray, stream: int, num_seeds: int) -> EvalStats:
    """(P, 3) gains -> goals over num_seeds matches; same seed noise for every candidate (CRN)."""
    rng = np.random.default_rng([7, stream])
    seed_noise = rng.normal(size=(1, num_seeds)) * 0.5
    own_noise = rng.normal(size=(x.shape[0], num_seeds)) * 0.3
    q = (((x - TARGET) ** 2) / np.array([1.0, 1.0, 4.0])).sum(axis=1, keepdims=True)
    own = np.clip(np.round(3.0 - 3.0 * q + seed_noise + own_noise), 0, None)
    return EvalStats.from_goals(own, np.ones_like(own))


SETTINGS = SearchSettings(generations=8, popsize=6, num_seeds=6, final_seeds=24, sigma0=0.2, seed=5)


def _rows(out: str) -> list[dict]:
    with open(os.path.join(out, "evaluations.jsonl"), encoding="utf-8") as fh:
        return [json.loads(line) for line in fh]


def test_run_search__tiny_search_improves_on_start(tmp_path) -> None:
    """A short search ends with a distribution mean that beats the default gains on held-out seeds."""
    out = str(tmp_path / "run")
    r = run_search(_space(), synthetic_evaluator, out, SETTINGS, strategy="synthetic", progress=False)
    assert r.generations_done == SETTINGS.generations
    assert r.final["mean"]["goal_diff"] > r.final["default"]["goal_diff"] + 1.0
    assert np.linalg.norm(r.mean - TARGET) < np.linalg.norm(_space().default - TARGET) / 2
    for name in (
        "config.json",
        "state.pkl",
        "evaluations.jsonl",
        "generations.jsonl",
        "mean.json",
        "best.json",
        "final.json",
        "fitness.png",
        "gains.png",
        "report.txt",
    ):
        assert os.path.getsize(os.path.join(out, name)) > 0, name
    rows = _rows(out)
    assert len(rows) == SETTINGS.generations * (SETTINGS.popsize + 1)  # the population and the mean
    assert {r_["candidate"] for r_ in rows if r_["generation"] == 0} == {*range(SETTINGS.popsize), "mean"}
    assert all(r_[LOSS_NAME] == -r_["goal_diff"] for r_ in rows)  # the loss is minus goal difference
    doc = read_tuned(os.path.join(out, "mean.json"))
    np.testing.assert_allclose(_space().from_dict(doc["gains"]), r.mean)
    with open(os.path.join(out, "report.txt"), encoding="utf-8") as fh:
        report = fh.read()
    assert "minus mean goal difference" in report and "win" in report


def test_run_search__fixed_seed_gives_same_search(tmp_path) -> None:
    """The same seed reproduces every evaluated candidate; another seed gives another search."""
    s3 = SearchSettings(generations=3, popsize=6, num_seeds=4, final_seeds=0, seed=5)
    run_search(_space(), synthetic_evaluator, str(tmp_path / "a"), s3, progress=False, plots=False)
    np.random.seed(123)  # cma must not depend on numpy's global RNG
    run_search(_space(), synthetic_evaluator, str(tmp_path / "b"), s3, progress=False, plots=False)
    run_search(
        _space(),
        synthetic_evaluator,
        str(tmp_path / "c"),
        SearchSettings(**{**s3.__dict__, "seed": 6}),
        progress=False,
        plots=False,
    )
    assert _rows(str(tmp_path / "a")) == _rows(str(tmp_path / "b"))
    assert _rows(str(tmp_path / "a"))[0]["gains"] != _rows(str(tmp_path / "c"))[0]["gains"]


class _InterruptError(Exception):
    pass


def test_run_search__resume_continues_at_next_generation_with_same_results(tmp_path) -> None:
    """An interrupted search rerun with the same folder continues where it stopped and ends identical."""
    full, cut = str(tmp_path / "full"), str(tmp_path / "cut")
    r_full = run_search(_space(), synthetic_evaluator, full, SETTINGS, progress=False, plots=False)

    def stop_after_3(g: int) -> None:
        if g == 2:
            raise _InterruptError

    with pytest.raises(_InterruptError):
        run_search(
            _space(),
            synthetic_evaluator,
            cut,
            SETTINGS,
            progress=False,
            plots=False,
            on_generation=stop_after_3,
        )
    assert {r["generation"] for r in _rows(cut)} == {0, 1, 2}
    # An interruption while writing: a half-written row of generation 3 must be redone, not kept.
    with open(os.path.join(cut, "evaluations.jsonl"), "a", encoding="utf-8") as fh:
        fh.write('{"generation": 3, "candidate": 0, "goal_di')
    seen: list[int] = []
    np.random.seed(99)
    r_cut = run_search(
        _space(), synthetic_evaluator, cut, SETTINGS, progress=False, plots=False, on_generation=seen.append
    )
    assert seen == list(range(3, SETTINGS.generations))  # no generation lost or repeated
    assert _rows(cut) == _rows(full)
    np.testing.assert_array_equal(r_cut.mean, r_full.mean)
    assert r_cut.final == r_full.final


def test_run_search__more_generations_extend_a_finished_search(tmp_path) -> None:
    """Raising --generations on a finished folder runs only the new generations, as if run in one go."""
    s4 = SearchSettings(generations=4, popsize=6, num_seeds=4, final_seeds=8, seed=2)
    s6 = SearchSettings(**{**s4.__dict__, "generations": 6})
    run_search(_space(), synthetic_evaluator, str(tmp_path / "x"), s4, progress=False, plots=False)
    r = run_search(_space(), synthetic_evaluator, str(tmp_path / "x"), s6, progress=False, plots=False)
    ref = run_search(_space(), synthetic_evaluator, str(tmp_path / "y"), s6, progress=False, plots=False)
    assert _rows(str(tmp_path / "x")) == _rows(str(tmp_path / "y"))
    assert r.final == ref.final


def test_run_search__folder_of_another_search_is_refused(tmp_path) -> None:
    """Resuming with different settings (here popsize) names the setting instead of mixing two searches."""
    s = SearchSettings(generations=1, popsize=4, num_seeds=2, final_seeds=0)
    run_search(_space(), synthetic_evaluator, str(tmp_path), s, progress=False, plots=False)
    with pytest.raises(ValueError, match=r"settings.popsize = 4.*asks for 6"):
        run_search(
            _space(),
            synthetic_evaluator,
            str(tmp_path),
            SearchSettings(**{**s.__dict__, "popsize": 6}),
            progress=False,
            plots=False,
        )


def test_run_search__nan_fitness_is_treated_as_worst(tmp_path) -> None:
    """Candidates whose evaluation is NaN get loss +inf, are never the best, and the search carries on."""

    def nan_right_half(x: np.ndarray, stream: int, num_seeds: int) -> EvalStats:
        st = synthetic_evaluator(x, stream, num_seeds)
        gd = np.where(x[:, 0] > 0.05, np.nan, st.goal_diff)
        return EvalStats(**{**st.__dict__, "goal_diff": gd})

    s = SearchSettings(generations=4, popsize=8, num_seeds=4, final_seeds=0, sigma0=0.3, seed=1)
    r = run_search(_space(), nan_right_half, str(tmp_path), s, progress=False, plots=False)
    rows = [row for row in _rows(str(tmp_path)) if row["candidate"] != "mean"]
    nan_rows = [row for row in rows if row["gains"][0] > 0.05]
    assert nan_rows and all(row[LOSS_NAME] == float("inf") for row in nan_rows)
    assert np.isfinite(r.best_loss) and r.best[0] <= 0.05
    np.testing.assert_array_equal(
        loss_from_stats(EvalStats.from_goals(np.array([[1.0]]), np.array([[2.0]]))), [1.0]
    )


def test_gain_space__start_outside_bounds_is_refused() -> None:
    """Bounds that exclude the start give an error naming the gain, its value and its bounds."""
    with pytest.raises(ValueError, match=r"gain 'b\[1\]' = 5 is outside its bounds \[0, 3\]"):
        GainSpace.from_pytrees(
            {"a": np.array(0.0), "b": np.array([0.0, 5.0])},
            {"a": np.array(-1.0), "b": np.array([-1.0, 0.0])},
            {"a": np.array(1.0), "b": np.array([1.0, 3.0])},
        )
    with pytest.raises(ValueError, match="lower 2 > upper 1"):
        GainSpace.from_pytrees({"a": np.array(1.5)}, {"a": np.array(2.0)}, {"a": np.array(1.0)})


def test_search_settings__bad_values_are_refused(tmp_path) -> None:
    """popsize < 2, generations < 1 or sigma0 outside (0, 1] are refused with the allowed range."""
    for bad, pat in (
        (dict(popsize=1), "popsize = 1 must be >= 2"),
        (dict(generations=0), "generations"),
        (dict(sigma0=1.5), r"sigma0 = 1.5 must be in \(0, 1\]"),
    ):
        s = SearchSettings(**{**SearchSettings(generations=2).__dict__, **bad})
        with pytest.raises(ValueError, match=pat):
            run_search(_space(), synthetic_evaluator, str(tmp_path), s, progress=False)


def test_gain_space__roundtrip_fixed_and_integer_gains(tmp_path) -> None:
    """Vectors, unit coordinates, params and named files round-trip; equal bounds fix a gain; ints round."""
    sp = GainSpace.from_pytrees(
        {"k": np.array(3, np.int32), "g": np.array([0.5, 2.0])},
        {"k": np.array(0, np.int32), "g": np.array([0.0, 2.0])},
        {"k": np.array(10, np.int32), "g": np.array([1.0, 2.0])},
    )
    assert sp.names == ("g[0]", "g[1]", "k") and sp.free.tolist() == [True, False, True]
    x = np.array([0.25, 2.0, 6.6])
    np.testing.assert_allclose(sp.from_unit(sp.to_unit(x)), x)
    params = sp.to_params(x)
    assert params["k"].dtype == np.int32 and int(params["k"]) == 7  # rounded
    batched = sp.to_params(np.stack([x, x]))
    assert batched["g"].shape == (2, 2)
    save_tuned(tmp_path / "t.json", "synthetic", sp, x)
    doc = read_tuned(tmp_path / "t.json")
    assert doc["strategy"] == "synthetic" and doc["gains"]["k"] == 7
    with pytest.raises(ValueError, match="missing"):
        sp.from_dict({"k": 1})


@pytest.mark.slow  # compiles a real 3v3 rollout (minutes on CPU)
def test_tune_and_tournament_cli__real_matches_end_to_end(tmp_path) -> None:
    """`urwpg tune` on short real matches writes a resumable folder whose mean.json plays in a tournament."""
    from urwpg_jax.cli import main

    out = str(tmp_path / "tune")
    common = ["--mission", "match3v3", "--seconds", "4", "--no-progress", "--no-plots"]
    search_args = ["--popsize", "3", "--seeds", "1", "--final-seeds", "1", "--out", out]
    assert main(["tune", *common, "--generations", "1", *search_args]) == 0
    assert main(["tune", *common, "--generations", "2", *search_args]) == 0  # resume: one more generation
    assert {r["generation"] for r in _rows(out)} == {0, 1}
    t_out = str(tmp_path / "tour")
    tuned = "tuned=" + os.path.join(out, "mean.json")
    tour = [
        "tournament",
        tuned,
        "parametric",
        "demo",
        *common,
        "--seeds",
        "1",
        "--bootstrap",
        "0",
        "--out",
        t_out,
    ]
    assert main(tour) == 0
    with open(os.path.join(t_out, "tournament.json"), encoding="utf-8") as fh:
        doc = json.load(fh)
    assert doc["labels"] == ["tuned", "striker", "demo_3v3"] and doc["matches"] == 3 * 2
