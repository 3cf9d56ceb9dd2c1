"""Goodness of fit of a calibrated model: the reference distribution of its chi-square.

A model fit (`model_fit.fit_model`) reports per calibration row the standardised residual

    z_i = (D_i - y_i) / t_i,   t_i^2 = sigma_i^2 + b_i^2,

where y_i is the measurement (uncertainty sigma_i), D_i the mean of fresh DEM runs at the solution
and b_i their band (standard error and the surrogate's uncertainty there). The parameters were
fitted on the surrogates S, not on D, so the residual has two parts:

    D - y = (D - S) + (S - y).

For a correct model, D - S is noise the fit never saw (covariance b_i^2, shared by rows of one
condition set, which share one DEM mean) and S - y is the least-squares residual of the weighted
fit, covariance Sigma^1/2 (I - H) Sigma^1/2 with H the projection on the columns of the fit's
weighted Jacobian (parameters at a bound of their range fit nothing and are left out). Counting
``rows - parameters`` degrees of freedom, as if D were fitted, expects too small a chi-square
whenever the DEM bands are not small against the measurement uncertainties: with 4 rows, 3
parameters and bands as wide as the data's sigma, a correct model gives chi-square about 3, not 1.

So the chi-square of a fit is referred to its own distribution: z has covariance C_z, chi-square
= sum_k lambda_k chi2_1 over the eigenvalues of C_z; its mean (the effective degrees of freedom,
what chi-square per dof divides by) is trace(C_z), and the p-value is Satterthwaite's: chi-square
/ g against chi2 with h degrees of freedom, g and h matching its mean and variance. With zero bands
this is exactly chi2 with rows - free parameters degrees of freedom.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Chi2Reference:
    dof: float             # mean of the chi-square for a correct model (effective degrees of freedom)
    fit_dof: int           # calibration rows minus the parameters the fit could move (rank)
    scale: float           # Satterthwaite: chi-square ~ scale x chi2(shape)
    shape: float

    def p_value(self, chi2: float) -> float:
        if self.dof <= 1e-12:
            return float("nan")
        return float(stats.chi2.sf(chi2 / self.scale, self.shape))


def chi2_reference(sigma, band, groups, jacobian, tol: float = 1e-3) -> Chi2Reference:
    """The chi-square's distribution for a correct model (module docstring).

    sigma (n,): measurement uncertainties of the calibration rows; band (n,): the band of each row's
    DEM mean; groups (n,): the condition set of each row (rows of one set share a DEM mean);
    jacobian (n, k): d(surrogate)/d(parameter) of the k parameters the fit could move (k may be 0);
    tol: singular values below tol x the largest count as no parameter (as the intervals do).
    """
    sigma = np.asarray(sigma, float)
    band = np.asarray(band, float)
    groups = np.asarray(groups)
    n = sigma.size
    J = np.asarray(jacobian, float).reshape(n, -1)
    proj = np.eye(n)
    rank = 0
    if J.shape[1] > 0 and n > 0:
        u, s, _ = np.linalg.svd(J / sigma[:, None], full_matrices=False)
        if s.size and s.max() > 0:
            keep = s > tol * s.max()
            rank = int(keep.sum())
            proj -= u[:, keep] @ u[:, keep].T
    cov = (groups[:, None] == groups[None, :]) * np.outer(band, band) + sigma[:, None] * proj * sigma[None, :]
    t = np.sqrt(sigma ** 2 + band ** 2)
    lam = np.clip(np.linalg.eigvalsh(cov / np.outer(t, t)), 0.0, None)
    mean, sq = float(lam.sum()), float((lam ** 2).sum())
    if mean <= 1e-12:
        return Chi2Reference(0.0, n - rank, 1.0, 0.0)
    return Chi2Reference(mean, n - rank, sq / mean, mean ** 2 / sq)
