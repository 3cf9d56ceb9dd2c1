"""The posterior of a model fit's parameters on its surrogates (issue 18: a posterior, not only a point).

Likelihood of the calibration rows at coded parameters x (flat prior on the coded box, i.e. uniform
on every parameter's range): per condition set j with rows R_j,

    m_R ~ N(mu_j(x) 1, diag(sigma_i^2) + s_j(x)^2 1 1^T)

mu_j the surrogate's mean response (the expected DEM value), s_j its latent std (its own
uncertainty about that mean, shared by the rows of the set), sigma_i the measurement's. The rows of
one set are correlated through s_j; the determinant and the quadratic form are those of the
rank-one update (Sherman-Morrison), exact.

Sampled by emcee's affine-invariant ensemble (``walkers`` x ``steps``, the first ``burn`` steps
dropped), seeded: the same fit gives the same chain. Reported per parameter: posterior mean,
median, the 95 % credible interval (2.5 and 97.5 % quantiles) and ``identified``: that interval
narrower than half the parameter's range (the data, not the prior, bound it). The integrated
autocorrelation time is checked: fewer than 400 effective samples (walkers x kept steps /
autocorrelation time) is named in ``warnings``.

Unlike the linearised intervals (`model_fit.linear_intervals`), the posterior follows curved and
degenerate valleys: on dem_cohesion_10.csv the cohesion refit's linearised interval for k was
[3.44e4, 4.41e4] (truth 3e4 outside; soil-soil friction traded against cohesion), its posterior
[0.91e4, 4.27e4].
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from surrogate_cal.loop.results import ModelFit


def _groups(surrogates, row_set, cal_rows, values, sigmas) -> list[tuple]:
    """Per condition set with calibration rows: (its surrogate, the rows' values, their weights
    1 / sigma^2, the sum of log sigma^2)."""
    values, sigmas = np.asarray(values, float), np.asarray(sigmas, float)
    out = []
    for j, s in enumerate(surrogates):
        rows = [k for k, i in enumerate(cal_rows) if row_set[i] == j]
        if rows:
            out.append((s, values[rows], 1.0 / sigmas[rows] ** 2, float(np.sum(np.log(sigmas[rows] ** 2)))))
    return out


def _log_likelihood(X: np.ndarray, groups) -> np.ndarray:
    X = np.atleast_2d(np.asarray(X, float))
    out = np.full(len(X), -np.inf)
    inside = np.all(np.abs(X) <= 1.0, axis=1)
    Xi = X[inside]
    if not len(Xi):
        return out
    ll = np.zeros(len(Xi))
    for s, v, w, log_det_sigma in groups:
        mu, lat = s.mean_and_latent_std(Xi)
        lat2 = lat ** 2
        d = v[None, :] - mu[:, None]  # (n, r)
        a = 1.0 + lat2 * w.sum()
        quad = (d ** 2 * w).sum(axis=1) - lat2 * ((d * w).sum(axis=1)) ** 2 / a
        ll += -0.5 * quad - 0.5 * (np.log(a) + log_det_sigma)
    out[inside] = ll
    return out


def log_likelihood(X: np.ndarray, surrogates, row_set, cal_rows, values, sigmas) -> np.ndarray:
    """Log-likelihood (up to a constant) of the calibration rows at coded points X (n, k); -inf
    outside the box."""
    return _log_likelihood(X, _groups(surrogates, row_set, cal_rows, values, sigmas))


MIN_EFFECTIVE_SAMPLES = 400  # fewer effective samples than this: the 2.5 / 97.5 % quantiles are rough


def sample(fit: "ModelFit", walkers: int | None = None, steps: int = 3000, burn: int = 800, seed: int = 0) -> dict:
    """Posterior of ``fit`` (a `model_fit.fit_model` result) on its surrogates; see the module
    docstring. Returns {"parameters": {name: {mean, median, low95, high95, identified, range}},
    "samples": (n, k) actual units, "autocorr_steps", "steps", "walkers", "warnings"}."""
    import emcee

    from surrogate_cal.design.doe import to_actual

    factors, cal = fit.factors, fit.cal_rows
    ms = fit.measurements
    values = [ms[i].value for i in cal]
    sigmas = [ms[i].sigma for i in cal]
    k = len(factors)
    nw = walkers or max(16, 4 * k)
    if nw % 2:
        nw += 1

    groups = _groups(fit.surrogates, fit.row_set, cal, values, sigmas)  # once, not at every step

    def logp(X):
        return _log_likelihood(X, groups)

    rng = np.random.default_rng(seed)
    start = np.clip(np.asarray(fit.x_hat, float)[None, :] + 0.05 * rng.normal(size=(nw, k)), -0.999, 0.999)
    sampler = emcee.EnsembleSampler(nw, k, logp, vectorize=True)
    sampler.random_state = np.random.RandomState(seed).get_state()
    sampler.run_mcmc(start, steps, progress=False)
    chain = sampler.get_chain(discard=burn, flat=True)
    warnings = []
    import logging

    log = logging.getLogger("emcee.autocorr")  # its "chain too short" message: judged below instead
    level = log.level
    log.setLevel(logging.ERROR)
    try:
        tau = np.asarray(sampler.get_autocorr_time(discard=burn, quiet=True), float)
    finally:
        log.setLevel(level)
    ess = nw * (steps - burn) / max(float(np.nanmax(tau)), 1.0)
    if ess < MIN_EFFECTIVE_SAMPLES:
        warnings.append(f"the posterior chain has about {ess:.0f} effective samples ({nw} walkers x {steps - burn} "
                        f"steps after {burn} of burn-in, autocorrelation up to {np.nanmax(tau):.0f} steps), fewer than "
                        f"{MIN_EFFECTIVE_SAMPLES}: its 95 % limits are rough")
    A = to_actual(chain, factors)
    params = {}
    for j, f in enumerate(factors):
        lo, med, hi = np.percentile(A[:, j], [2.5, 50.0, 97.5])
        params[f.name] = {"mean": float(A[:, j].mean()), "median": float(med), "low95": float(lo),
                          "high95": float(hi), "identified": bool(hi - lo < 0.5 * (f.high - f.low)),
                          "range": [f.low, f.high]}
    return {"parameters": params, "samples": A, "autocorr_steps": [float(t) for t in tau],
            "effective_samples": float(ess), "steps": steps,
            "burn": burn, "walkers": nw, "warnings": warnings}
