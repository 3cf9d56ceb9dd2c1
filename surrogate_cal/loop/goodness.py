"""Goodness of fit of a calibrated model: the reference distribution of its chi-square.

A model fit (`model_fit.fit_model`) reports per calibration row the standardised residual

    z_i = (D_i - y_i) / t_i,   t_i^2 = sigma_i^2 + b_i^2,   b_i^2 = e_i^2 + u_i^2,

where y_i is the measurement (uncertainty sigma_i), D_i the mean of fresh DEM runs at the solution
with standard error e_i, and u_i the surrogate's own uncertainty there (its latent std). The
parameters were fitted on the surrogates S = f + u (f: the DEM's mean response), not on D = f + e,
so, to first order around the solution (W = diag(1/sigma), P the projection on the columns of the
weighted Jacobian W J),

    D - y = e - W^-1 P W u - W^-1 (I - P) W eps        (eps: the measurement errors).

Three parts: the DEM noise e the fit never saw (whole; rows of one condition set share one DEM
mean), the part of the surrogate's error that the fit absorbed by moving the parameters (P u: the
rest of u cancels between S and the DEM), and the least-squares residual of the measurements.
Counting ``rows - parameters`` degrees of freedom, as if D were fitted, expects too small a
chi-square when the DEM bands are not small against the sigmas (4 rows, 3 parameters, bands as
wide as sigma: about 3, not 1); counting the whole surrogate band as unabsorbed noise expects too
large a one (a nominal 5 % test rejected about 2 % in simulation).

Bounds: a parameter at a bound of its range is not free, and whether it sits there is itself
random. So the reference is a parametric bootstrap of the linearised fit: with the solution as the
truth, ``draws`` data sets y* = J x + eps, surrogate errors u and DEM noises e are drawn, each is
refitted by bounded least squares on the linear surrogate J x + u, and its chi-square taken as
above. The bootstrap's mean is the effective degrees of freedom (what chi-square per dof divides
by); the p-value is Satterthwaite's on the bootstrap's mean and variance (chi-square / g against
chi2 with h degrees of freedom), smooth into the far tail. Without bounds in play and without
surrogate uncertainty this is chi2 with rows - parameters degrees of freedom. Checked by simulation
in tests/surrogate_cal/test_goodness.py (p-values uniform, 5 % below 0.05, also with a parameter whose truth is
at a bound).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import stats
from scipy.optimize import lsq_linear


@dataclass(frozen=True)
class Chi2Reference:
    dof: float             # mean of the chi-square for a correct model (effective degrees of freedom)
    fit_dof: int           # calibration rows minus the rank of the parameters (what the data can test)
    scale: float           # Satterthwaite: chi-square ~ scale x chi2(shape)
    shape: float
    draws: int = 0         # bootstrap draws behind dof, scale and shape (0: exact)

    def p_value(self, chi2: float) -> float:
        if self.dof <= 1e-12 or self.fit_dof <= 0:
            return float("nan")
        return float(stats.chi2.sf(chi2 / self.scale, self.shape))


def chi2_reference(sigma, dem_band, groups, jacobian, surrogate_band=None, x=None, lower=-1.0, upper=1.0,
                   draws: int = 4000, seed: int = 0, tol: float = 1e-3) -> Chi2Reference:
    """The chi-square's distribution for a correct model (module docstring).

    sigma (n,): measurement uncertainties of the calibration rows; dem_band (n,): the standard error
    of each row's DEM mean; groups (n,): the condition set of each row (rows of one set share a DEM
    mean and a surrogate); jacobian (n, k): d(surrogate)/d(parameter) at the solution x (k may be
    0); surrogate_band (n,): the surrogate's uncertainty at x (None: 0); x (k,): the solution and
    ``lower``/``upper`` the bounds (scalars or (k,), coded units); x None: no bounds in play.
    ``draws``: bootstrap draws (seeded by ``seed``: the same inputs give the same reference).
    ``tol``: singular values below tol x the largest count as no parameter.
    """
    sigma = np.asarray(sigma, float)
    e_band = np.asarray(dem_band, float)
    n = sigma.size
    u_band = np.zeros(n) if surrogate_band is None else np.asarray(surrogate_band, float)
    groups = np.asarray(groups)
    J = np.asarray(jacobian, float).reshape(n, -1)
    k = J.shape[1]
    t = np.sqrt(sigma ** 2 + e_band ** 2 + u_band ** 2)
    set_ids, g = np.unique(groups, return_inverse=True)
    if n == 0:
        return Chi2Reference(0.0, 0, 1.0, 0.0)
    from surrogate_cal.loop.model_fit import seen_directions

    rng = np.random.default_rng(seed)
    W = 1.0 / sigma
    Jw = J * W[:, None]
    # the parameter directions the data see (tiny singular values count as none, as the intervals do)
    sv, V = seen_directions(Jw, tol)
    fit_dof = n - len(sv)
    if x is None or not len(sv):
        lo = hi = None
    else:
        x = np.asarray(x, float)
        lo = np.broadcast_to(np.asarray(lower, float), x.shape) - x  # bounds on the step from x
        hi = np.broadcast_to(np.asarray(upper, float), x.shape) - x
    # all draws at once; rows of one condition set share its draws (one surrogate, one DEM mean)
    eps = sigma * rng.normal(size=(draws, n))
    u = u_band * rng.normal(size=(draws, set_ids.size))[:, g]
    e = e_band * rng.normal(size=(draws, set_ids.size))[:, g]
    target = (eps - u) * W  # fit J dx + u to y* = J 0 + eps  ->  weighted J dx ~ eps - u
    dx = np.zeros((draws, k))
    if len(sv):
        dx = (target @ Jw @ V / sv ** 2) @ V.T  # unconstrained least squares in the seen directions
        if lo is not None:
            out = np.any(dx < lo - 1e-12, axis=1) | np.any(dx > hi + 1e-12, axis=1)
            if np.any(out):
                dx[out] = _bounded_steps(Jw, target[out], lo, hi, sv, V)
    resid = e + dx @ J.T - eps  # D* - y* = (f(x + dx) + e) - (f(x) + eps)
    chi2 = np.sum((resid / t) ** 2, axis=1)
    mean, var = float(chi2.mean()), float(chi2.var(ddof=1))
    if mean <= 1e-12 or var <= 1e-24:
        return Chi2Reference(0.0, fit_dof, 1.0, 0.0, draws)
    return Chi2Reference(mean, fit_dof, var / (2 * mean), 2 * mean ** 2 / var, draws)


def _bounded_steps(Jw, targets, lo, hi, sv, V) -> np.ndarray:
    """Least-squares steps dx with lo <= dx <= hi, one per row of ``targets``; the directions the
    data do not see (the complement of V's columns) are pinned at 0 by a tiny ridge. Exact, by
    enumerating which parameters sit at which bound (3^k faces of the box, all rows at once) for
    k <= 6: the box minimum is the feasible face minimum of least objective; scipy's bounded
    solver row by row beyond that."""
    A, B = Jw, targets
    k = Jw.shape[1]
    if len(sv) < k:
        A = np.vstack([Jw, 1e-6 * sv.max() * (np.eye(k) - V @ V.T)])
        B = np.hstack([targets, np.zeros((targets.shape[0], k))])
    lo, hi = np.minimum(lo, 0.0), np.maximum(hi, 0.0)
    if k > 6:
        return np.array([lsq_linear(A, b, bounds=(lo, hi), method="bvls").x for b in B])
    best = np.full(B.shape[0], np.inf)
    out = np.zeros((B.shape[0], k))
    for face in itertools.product((0, 1, 2), repeat=k):  # 0 free, 1 at lo, 2 at hi
        face = np.array(face)
        fixed = np.where(face == 1, lo, np.where(face == 2, hi, 0.0))
        if np.any(~np.isfinite(fixed[face > 0])):
            continue
        free = face == 0
        X = np.tile(fixed, (B.shape[0], 1))
        R = B - X @ A.T
        if free.any():
            X[:, free] = R @ np.linalg.pinv(A[:, free]).T
        ok = np.all(X >= lo - 1e-12, axis=1) & np.all(X <= hi + 1e-12, axis=1)
        obj = np.sum((X @ A.T - B) ** 2, axis=1)
        take = ok & (obj < best - 1e-15)
        best[take] = obj[take]
        out[take] = X[take]
    return out
