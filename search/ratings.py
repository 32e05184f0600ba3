"""Ratings from match results: Bradley-Terry with ties (Davidson 1970), fitted by maximum likelihood.

Model, for strategies i, j with strengths theta (natural log scale) and tie parameter nu = exp(eta):

  P(i beats j) = exp(d/2) / Z,  P(tie) = nu / Z,  P(j beats i) = exp(-d/2) / Z,
  d = theta_i - theta_j,  Z = exp(d/2) + exp(-d/2) + nu   (Davidson 1970, over sqrt(pi_i pi_j))

Fitted by Newton's method on the negative log posterior with a weak Gaussian prior (sd ``prior_sd`` on
theta, and on eta around log 1), which keeps ratings finite when a strategy wins every match. Ratings are
reported on the Elo scale, ``400 / ln 10 * theta`` (400 points = 10:1 odds without ties), centred on the
field mean. Confidence intervals: from the inverse Hessian (Laplace) and, optionally, by a parametric
bootstrap of the per-pair W/D/L counts. numpy only (no new dependency): the problem is a few parameters.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

ELO_PER_NAT = 400.0 / np.log(10.0)


@dataclasses.dataclass(frozen=True)
class Ratings:
    """Fitted ratings of K strategies.

    Attributes:
      labels: (K,) names. elo: (K,) ratings [Elo points], mean 0. elo_se: (K,) standard errors [Elo].
      elo_lo, elo_hi: (K,) confidence interval [Elo] at ``level``; from the bootstrap when it ran, else the
        Hessian. tie_nu: the fitted tie parameter nu. level: e.g. 0.95. method: "hessian" or "bootstrap".
      games: () total games. loglik: () log likelihood at the fit.
    """

    labels: tuple[str, ...]
    elo: np.ndarray
    elo_se: np.ndarray
    elo_lo: np.ndarray
    elo_hi: np.ndarray
    tie_nu: float
    level: float
    method: str
    games: int
    loglik: float

    def order(self) -> list[str]:
        """Labels from strongest to weakest."""
        return [self.labels[i] for i in np.argsort(-self.elo, kind="stable")]

    def as_dict(self) -> dict[str, object]:
        return {
            "model": "Bradley-Terry-Davidson (ties), MLE with weak Gaussian prior",
            "scale": "Elo",
            "level": self.level,
            "ci_method": self.method,
            "tie_nu": self.tie_nu,
            "games": self.games,
            "loglik": self.loglik,
            "ratings": [
                {"label": lab, "elo": float(e), "se": float(s), "lo": float(lo), "hi": float(hi)}
                for lab, e, s, lo, hi in zip(
                    self.labels, self.elo, self.elo_se, self.elo_lo, self.elo_hi, strict=True
                )
            ],
        }


def counts_from_results(k: int, i: np.ndarray, j: np.ndarray, result: np.ndarray) -> np.ndarray:
    """(K, K, 3) counts [wins of i over j, draws, losses of i to j] from matches (i[m], j[m], result[m]).

    Args:
      k: number of strategies. i, j: (n,) int indices. result: (n,) +1 i won, 0 draw, -1 j won.
    Returns:
      counts with ``c[i, j] == c[j, i][::-1]`` (each match counted from both sides).
    """
    c = np.zeros((k, k, 3), np.int64)
    i, j, r = np.asarray(i), np.asarray(j), np.sign(np.asarray(result)).astype(np.int64)
    if np.any(i == j):
        raise ValueError("ratings: a match of a strategy against itself cannot be rated")
    if i.size and (min(i.min(), j.min()) < 0 or max(i.max(), j.max()) >= k):
        raise ValueError(f"ratings: strategy index outside 0..{k - 1}")
    np.add.at(c, (i, j, 1 - r), 1)  # +1 -> 0 (win), 0 -> 1 (draw), -1 -> 2 (loss)
    np.add.at(c, (j, i, 1 + r), 1)
    return c


def _pairs(counts: np.ndarray) -> tuple[np.ndarray, ...]:
    iu, ju = np.triu_indices(counts.shape[0], 1)
    w, t, lo = counts[iu, ju, 0], counts[iu, ju, 1], counts[iu, ju, 2]
    keep = (w + t + lo) > 0
    return iu[keep], ju[keep], w[keep].astype(float), t[keep].astype(float), lo[keep].astype(float)


def _neg_log_post(
    p: np.ndarray, pairs: tuple[np.ndarray, ...], prior_sd: float, want: int = 2
) -> tuple[float, np.ndarray | None, np.ndarray | None]:
    """Negative log posterior, its gradient and Hessian in p = [theta (K), eta]."""
    i, j, w, t, lo = pairs
    k = p.size - 1
    th, eta = p[:k], p[k]
    d = th[i] - th[j]
    a, b, c = np.exp(d / 2), np.exp(-d / 2), np.exp(eta)
    z = a + b + c
    n = w + t + lo
    ll = np.sum(w * d / 2 - lo * d / 2 + t * eta - n * np.log(z))
    prior = 0.5 * (np.sum(th**2) + eta**2) / prior_sd**2
    f = -ll + prior
    if want == 0:
        return f, None, None
    zd, zdd, ze = (a - b) / 2, (a + b) / 4, c  # dZ/dd, d2Z/dd2, dZ/deta
    gd = (w - lo) / 2 - n * zd / z  # dll/dd
    ge = np.sum(t - n * ze / z)  # dll/deta
    g = np.zeros(k + 1)
    np.add.at(g, i, gd)
    np.add.at(g, j, -gd)
    g[k] = ge
    g = -g + p / prior_sd**2
    hdd = -n * (zdd / z - (zd / z) ** 2)  # d2ll/dd2
    hde = -n * (-zd * ze / z**2)  # d2ll/dd deta
    hee = -np.sum(n * (ze / z - (ze / z) ** 2))
    h = np.zeros((k + 1, k + 1))
    np.add.at(h, (i, i), hdd)
    np.add.at(h, (j, j), hdd)
    np.add.at(h, (i, j), -hdd)
    np.add.at(h, (j, i), -hdd)
    np.add.at(h, (i, np.full_like(i, k)), hde)
    np.add.at(h, (np.full_like(i, k), i), hde)
    np.add.at(h, (j, np.full_like(j, k)), -hde)
    np.add.at(h, (np.full_like(j, k), j), -hde)
    h[k, k] = hee
    h = -h + np.eye(k + 1) / prior_sd**2
    return f, g, h


def fit_davidson(
    counts: np.ndarray, prior_sd: float = 10.0, tol: float = 1e-10, max_iter: int = 200
) -> tuple[np.ndarray, float, np.ndarray, float]:
    """Maximum a posteriori Bradley-Terry-Davidson fit.

    Args:
      counts: (K, K, 3) [wins, draws, losses] of row vs column (see :func:`counts_from_results`).
      prior_sd: sd of the Gaussian prior on theta and eta [nats]; large = nearly plain maximum likelihood.
    Returns:
      theta (K,) [nats], eta (), covariance (K + 1, K + 1) of [theta, eta], log likelihood.
    """
    counts = np.asarray(counts)
    k = counts.shape[0]
    pairs = _pairs(counts)
    p = np.zeros(k + 1)
    f, g, h = _neg_log_post(p, pairs, prior_sd)
    for _ in range(max_iter):
        step = np.linalg.solve(h, g)
        s = 1.0
        while True:  # backtracking: the objective is convex, so a halving line search always succeeds
            q = p - s * step
            fq = _neg_log_post(q, pairs, prior_sd, want=0)[0]
            if fq <= f + 1e-12 * abs(f) or s < 1e-8:
                break
            s *= 0.5
        p = q
        f, g, h = _neg_log_post(p, pairs, prior_sd)
        if np.max(np.abs(g)) < tol:
            break
    cov = np.linalg.inv(h)
    prior = 0.5 * np.sum(p**2) / prior_sd**2
    return p[:k], float(p[k]), cov, float(-(f - prior))


def rate(
    labels: Sequence[str],
    counts: np.ndarray,
    level: float = 0.95,
    bootstrap: int = 0,
    seed: int = 0,
    prior_sd: float = 10.0,
) -> Ratings:
    """Ratings with confidence intervals from a (K, K, 3) W/D/L table.

    Args:
      labels: (K,) names. counts: see :func:`counts_from_results`. level: confidence level of the intervals.
      bootstrap: number of parametric-bootstrap refits (resampling each pair's W/D/L counts from its observed
        frequencies); 0 uses the Hessian (normal) intervals. seed: bootstrap RNG seed.
    Raises:
      ValueError: fewer than two strategies, a table of the wrong shape, or no games.
    """
    counts = np.asarray(counts)
    k = len(labels)
    if k < 2:
        raise ValueError(f"ratings: need at least two strategies, got {k}")
    if counts.shape != (k, k, 3):
        raise ValueError(f"ratings: counts must have shape ({k}, {k}, 3), got {counts.shape}")
    games = int(counts[np.triu_indices(k, 1)].sum())
    if games == 0:
        raise ValueError("ratings: no games were played between the strategies")
    theta, eta, cov, ll = fit_davidson(counts, prior_sd)
    m = np.eye(k) - 1.0 / k  # centring: ratings relative to the field mean
    centred = m @ theta
    se = np.sqrt(np.clip(np.diag(m @ cov[:k, :k] @ m.T), 0.0, None))
    zq = _normal_quantile(0.5 + level / 2)
    lo, hi, method = centred - zq * se, centred + zq * se, "hessian"
    if bootstrap > 0:
        rng = np.random.default_rng(seed)
        iu, ju = np.triu_indices(k, 1)
        n = counts[iu, ju].sum(axis=1)
        freq = counts[iu, ju] / np.maximum(n, 1)[:, None]
        draws = np.empty((bootstrap, k))
        for b in range(bootstrap):
            c = np.zeros_like(counts)
            sample = np.array(
                [
                    rng.multinomial(nn, pp) if nn else np.zeros(3, np.int64)
                    for nn, pp in zip(n, freq, strict=True)
                ]
            )
            c[iu, ju] = sample
            c[ju, iu] = sample[:, ::-1]
            draws[b] = m @ fit_davidson(c, prior_sd)[0]
        lo = np.quantile(draws, 0.5 - level / 2, axis=0)
        hi = np.quantile(draws, 0.5 + level / 2, axis=0)
        method = f"bootstrap ({bootstrap} refits, percentile)"
    return Ratings(
        labels=tuple(labels),
        elo=centred * ELO_PER_NAT,
        elo_se=se * ELO_PER_NAT,
        elo_lo=lo * ELO_PER_NAT,
        elo_hi=hi * ELO_PER_NAT,
        tie_nu=float(np.exp(eta)),
        level=level,
        method=method,
        games=games,
        loglik=ll,
    )


def _normal_quantile(p: float) -> float:
    """Standard normal quantile (the standard library's ``NormalDist``)."""
    from statistics import NormalDist

    if not 0.0 < p < 1.0:
        raise ValueError(f"ratings: level must be in (0, 1); it gives the quantile {p}")
    return NormalDist().inv_cdf(p)
