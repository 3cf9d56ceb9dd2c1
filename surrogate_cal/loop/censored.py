"""Censored DEM runs: a read-out that was not reached gives no value, only a bound.

A sliding sample that has not slid when the plate reaches ``tilt.max_angle_deg`` says only that
its sliding angle lies above the angle reached (`ExperimentResult.censored_above`). Dropping such
runs, as a NaN, biases every mean and every surrogate low exactly where the angle is high (strong
adhesion, heavy friction). Here they enter as what they are:

- `mean_and_se`: the mean of a condition set's runs at one parameter point, the maximum of the
  likelihood of N(mu, sigma) in which a value enters with its density and a censored run with
  P(Y > bound); sigma is the run-to-run scatter (the surrogate's pooled estimate), the standard
  error from the curvature of the log-likelihood at the maximum (observed information). Without
  censored runs it is the plain mean and sigma / sqrt(n). When every run is censored the
  likelihood has no maximum (it grows with mu); then the surrogate's prediction there, taken as a
  normal prior with its own uncertainty, gives the mode, and the caller is told (``all_censored``).
- `fit_censored`: a surrogate trained on runs some of which are censored, by iterated conditional
  expectation (an EM-type imputation): a censored run's value is replaced by E[Y | Y > bound]
  under the surrogate's predictive distribution of a new run there, the surrogate refitted, until
  the imputed values stop moving. A single imputation at the conditional mean: unbiased in the
  mean response, slightly overconfident in the noise at censored points (their spread is not
  drawn).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.stats import norm


def conditional_mean(mu, sd, bound):
    """E[Y | Y > bound] for Y ~ N(mu, sd^2) (the inverse Mills ratio), element-wise."""
    mu, sd, bound = np.broadcast_arrays(np.asarray(mu, float), np.asarray(sd, float), np.asarray(bound, float))
    sd = np.maximum(sd, 1e-12)
    a = (bound - mu) / sd
    lam = np.exp(norm.logpdf(a) - norm.logsf(a))
    return mu + sd * lam


def _neg_loglik(mu, x, b, sigma, prior=None):
    ll = np.sum(norm.logpdf(x, mu, sigma)) + np.sum(norm.logsf(b, mu, sigma))
    if prior is not None:
        ll += norm.logpdf(mu, prior[0], prior[1])
    return -ll


def mean_and_se(values, bounds, sigma: float, prior: tuple[float, float] | None = None) -> dict:
    """{"mean", "se", "n", "censored", "all_censored"} of one set's runs (module docstring).

    values: the runs' values (NaN where censored or failed); bounds: the censoring bound of each
    run (NaN where not censored); sigma: the run scatter; prior: (mean, sd), used only when every
    run is censored (the surrogate's prediction there and its latent std)."""
    v, b = np.asarray(values, float), np.asarray(bounds, float)
    x, c = v[np.isfinite(v)], b[np.isfinite(b) & ~np.isfinite(v)]
    sigma = float(max(sigma, 1e-12))
    n = len(x) + len(c)
    if n == 0:
        return {"mean": float("nan"), "se": float("nan"), "n": 0, "censored": 0, "all_censored": False}
    if len(c) == 0:
        return {"mean": float(x.mean()), "se": sigma / np.sqrt(len(x)), "n": n, "censored": 0, "all_censored": False}
    use_prior = len(x) == 0
    if use_prior and prior is None:
        raise ValueError("every run is censored: a prior (the surrogate's prediction) is needed")
    pts = np.concatenate([x, c] + ([[prior[0]]] if use_prior else []))
    lo, hi = pts.min() - 10 * sigma, pts.max() + 10 * sigma + (10 * prior[1] if use_prior else 0)
    res = minimize_scalar(_neg_loglik, bounds=(lo, hi), args=(x, c, sigma, prior if use_prior else None),
                          method="bounded", options={"xatol": 1e-9 * max(sigma, 1.0)})
    mu = float(res.x)
    a = (c - mu) / sigma
    lam = np.exp(norm.logpdf(a) - norm.logsf(a))
    info = len(x) / sigma ** 2 + np.sum(lam * (lam - a)) / sigma ** 2 + (1 / prior[1] ** 2 if use_prior else 0.0)
    return {"mean": mu, "se": float(1 / np.sqrt(info)), "n": n, "censored": int(len(c)), "all_censored": use_prior}


def fit_censored(make, X, y, bounds, names=None, rounds: int = 8, tol: float = 1e-3):
    """(surrogate, y with the censored runs imputed). ``make()`` gives an unfitted surrogate; X, y
    the runs (y NaN where censored or failed), bounds the censoring bound of each run (NaN where
    not censored). Runs that failed (NaN, no bound) are left out (module docstring)."""
    y, bounds = np.asarray(y, float), np.asarray(bounds, float)
    cens = np.isfinite(bounds) & ~np.isfinite(y)
    ok = np.isfinite(y) | cens
    yy = np.where(cens, bounds, y)
    sur = make().fit(X[ok], yy[ok], names)
    if not cens.any():
        return sur, yy
    for _ in range(rounds):
        m, s = sur.predict(X[cens], return_std=True)
        new = conditional_mean(m, s, bounds[cens])
        change = float(np.max(np.abs(new - yy[cens])))
        yy[cens] = new
        sur = make().fit(X[ok], yy[ok], names)
        if change < tol * max(sur.noise_std(), 1e-12):
            break
    return sur, yy


def fill_censored(V, VB, sigma) -> tuple[np.ndarray, list[int]]:
    """Runs of several condition sets (sets x seeds) with every censored run replaced by its
    conditional mean E[Y | Y > bound] under its set's censored-normal fit (`mean_and_se`, run
    scatter ``sigma`` per set), so that a difference of paired runs (a signature) keeps its
    uncensored pairs. A set whose runs are all censored keeps the bounds (a lower bound: a
    difference taken from it understates the effect); their indices are returned."""
    V, VB = np.array(V, float), np.asarray(VB, float)
    only_bounds = []
    for j in range(V.shape[0]):
        cens = np.isfinite(VB[j]) & ~np.isfinite(V[j])
        if not cens.any():
            continue
        if not np.isfinite(V[j]).any():
            V[j, cens] = VB[j, cens]
            only_bounds.append(j)
            continue
        mu = mean_and_se(V[j], VB[j], sigma[j])["mean"]
        V[j, cens] = conditional_mean(mu, sigma[j], VB[j, cens])
    return V, only_bounds
