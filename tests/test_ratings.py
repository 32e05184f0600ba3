"""Bradley-Terry-Davidson ratings (search/ratings.py): the fit recovers known strengths."""

from __future__ import annotations

import numpy as np
import pytest

from search.ratings import ELO_PER_NAT, _neg_log_post, _pairs, counts_from_results, fit_davidson, rate

TRUE_THETA = np.array([-1.2, -0.4, 0.0, 0.5, 1.1])  # nats; strategy 4 is the strongest
TRUE_NU = 0.6


def _simulate(theta: np.ndarray, nu: float, games: int, seed: int) -> np.ndarray:
    """(K, K, 3) W/D/L from the Davidson model, ``games`` per pair."""
    rng = np.random.default_rng(seed)
    k = theta.size
    i, j, res = [], [], []
    for a in range(k):
        for b in range(a + 1, k):
            d = theta[a] - theta[b]
            p = np.array([np.exp(d / 2), nu, np.exp(-d / 2)])
            out = rng.choice(3, size=games, p=p / p.sum())  # 0 a wins, 1 draw, 2 b wins
            i += [a] * games
            j += [b] * games
            res += (1 - out).tolist()
    return counts_from_results(k, np.array(i), np.array(j), np.array(res))


@pytest.fixture(scope="module")
def counts() -> np.ndarray:
    return _simulate(TRUE_THETA, TRUE_NU, games=400, seed=3)


def test_rate__recovers_known_order_of_strengths(counts: np.ndarray) -> None:
    """Strategies simulated with known strengths come out in the true order, errors within the SEs."""
    labels = [f"s{i}" for i in range(5)]
    r = rate(labels, counts)
    assert r.order() == ["s4", "s3", "s2", "s1", "s0"]
    true_elo = (TRUE_THETA - TRUE_THETA.mean()) * ELO_PER_NAT
    z = (r.elo - true_elo) / r.elo_se
    assert np.all(np.abs(z) < 3.5), z  # every error within 3.5 standard errors (the SEs are calibrated below)
    assert np.all((r.elo_lo < r.elo) & (r.elo < r.elo_hi))
    assert abs(r.tie_nu - TRUE_NU) < 0.1
    assert abs(r.elo.mean()) < 1e-9  # centred on the field mean


def test_rate__standard_errors_match_spread_over_replications() -> None:
    """Over 60 simulated tournaments, the reported SEs match the spread of the estimates (calibrated CIs)."""
    est, se = [], []
    for seed in range(60):
        r = rate(list("abcde"), _simulate(TRUE_THETA, TRUE_NU, games=60, seed=100 + seed))
        est.append(r.elo)
        se.append(r.elo_se)
    ratio = np.std(est, axis=0) / np.mean(se, axis=0)
    assert np.all((ratio > 0.7) & (ratio < 1.35)), ratio


def test_rate__bootstrap_intervals_agree_with_hessian(counts: np.ndarray) -> None:
    """Parametric-bootstrap intervals have about the width of the Laplace (Hessian) intervals."""
    labels = list("abcde")
    h = rate(labels, counts)
    b = rate(labels, counts, bootstrap=150, seed=1)
    np.testing.assert_allclose(b.elo, h.elo)  # the point estimate does not depend on the interval method
    ratio = (b.elo_hi - b.elo_lo) / (h.elo_hi - h.elo_lo)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio
    assert b.method.startswith("bootstrap")


def test_neg_log_post__gradient_and_hessian_match_finite_differences(counts: np.ndarray) -> None:
    """The analytic gradient and Hessian used by Newton's method equal central differences."""
    pairs = _pairs(counts)
    p = np.array([0.3, -0.2, 0.1, 0.4, -0.5, -0.7])
    _, g, h = _neg_log_post(p, pairs, 3.0)
    eps = 1e-5
    eye = np.eye(p.size)
    g_fd = np.array(
        [
            (_neg_log_post(p + eps * e, pairs, 3.0, 0)[0] - _neg_log_post(p - eps * e, pairs, 3.0, 0)[0])
            / (2 * eps)
            for e in eye
        ]
    )
    h_fd = np.array(
        [
            (_neg_log_post(p + eps * e, pairs, 3.0)[1] - _neg_log_post(p - eps * e, pairs, 3.0)[1])
            / (2 * eps)
            for e in eye
        ]
    )
    np.testing.assert_allclose(g, g_fd, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(h, h_fd, rtol=1e-6, atol=1e-5)


def test_rate__relabelling_permutes_ratings(counts: np.ndarray) -> None:
    """Rating is a function of the results only: permuting the strategies permutes their ratings."""
    perm = np.array([3, 0, 4, 1, 2])
    r = rate(list("abcde"), counts)
    rp = rate([list("abcde")[i] for i in perm], counts[perm][:, perm])
    np.testing.assert_allclose(rp.elo, r.elo[perm], atol=1e-8)


def test_rate__unbeaten_strategy_gets_finite_top_rating() -> None:
    """A strategy that wins every game (MLE at infinity) gets a finite top rating (weak prior)."""
    c = counts_from_results(
        3,
        np.array([0] * 20 + [1] * 20),
        np.array([1] * 20 + [2] * 20),
        np.array([1] * 20 + [1] * 10 + [0] * 5 + [-1] * 5),
    )
    r = rate(["a", "b", "c"], c)
    assert np.all(np.isfinite(r.elo)) and np.all(np.isfinite(r.elo_hi))
    assert r.order() == ["a", "b", "c"]
    assert r.elo_lo[0] > r.elo[1]


def test_counts_from_results__both_sides_and_bad_input() -> None:
    """Each match counts as a win for one side, a loss for the other; bad input is refused."""
    c = counts_from_results(2, np.array([0, 1, 0]), np.array([1, 0, 1]), np.array([1, 1, 0]))
    assert c[0, 1].tolist() == [1, 1, 1] and c[1, 0].tolist() == [1, 1, 1]
    with pytest.raises(ValueError, match="itself"):
        counts_from_results(2, np.array([0]), np.array([0]), np.array([1]))
    with pytest.raises(ValueError, match="outside 0..1"):
        counts_from_results(2, np.array([0]), np.array([2]), np.array([1]))


def test_rate__bad_inputs_give_clear_errors() -> None:
    """Fewer than two strategies, a wrong-shaped table and an empty table are refused with the reason."""
    with pytest.raises(ValueError, match="at least two"):
        rate(["a"], np.zeros((1, 1, 3)))
    with pytest.raises(ValueError, match="shape"):
        rate(["a", "b"], np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="no games"):
        rate(["a", "b"], np.zeros((2, 2, 3)))


def test_fit_davidson__no_draws_gives_small_tie_parameter() -> None:
    """Without draws nu goes towards 0 (held finite by the prior), and the win odds match the data."""
    c = counts_from_results(2, np.zeros(100, int), np.ones(100, int), np.array([1] * 75 + [-1] * 25))
    theta, eta, _, _ = fit_davidson(c, prior_sd=10.0)
    assert np.exp(eta) < 0.05
    np.testing.assert_allclose(theta[0] - theta[1], np.log(3.0), atol=0.02)  # 75:25 odds
