"""The chi-square reference of a model fit (surrogate_cal.loop.goodness) against simulation.

The simulated world: a linear DEM response f(x) = A x in coded units, a truth x0 inside [-1, 1]
(or at a bound), measurements y = A x0 + sigma eps, a surrogate S(x) = A x + u with an error u per
condition set (its latent std), the fit x_hat = the bounded weighted least-squares fit of S to y,
and the "DEM" at the solution D = A x_hat + e with noise e per condition set (shared by its rows);
z = (D - y) / sqrt(sigma^2 + e_band^2 + u_band^2). Over many simulated data sets a correct
reference gives uniform p-values: 5 % below 0.05, 10 % below 0.1, within Monte Carlo error
(2000 data sets: sd 0.5 % and 0.7 %; the bands below are 3 sd).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from scipy import stats
from scipy.optimize import lsq_linear

from surrogate_cal.loop.goodness import chi2_reference


@functools.cache
def _case_world(name: str, n_sets: int = 2000):
    A, sigma, e_band, u_band, groups, x0 = CASES[name]
    return _world(A, sigma, e_band, u_band, groups, x0, n_sets)


def _world(A, sigma, e_band, u_band, groups, x0, n_sets, seed=0, draws=500):
    """chi-square and p-value of each of n_sets simulated fits (module docstring)."""
    rng = np.random.default_rng(seed)
    n = len(sigma)
    set_ids, g = np.unique(groups, return_inverse=True)
    W = 1.0 / sigma
    chi2, p, old_p = np.empty(n_sets), np.empty(n_sets), np.empty(n_sets)
    t = np.sqrt(sigma ** 2 + e_band ** 2 + u_band ** 2)
    for d in range(n_sets):
        y = A @ x0 + sigma * rng.normal(size=n)
        u = u_band * rng.normal(size=set_ids.size)[g]
        x_hat = lsq_linear(A * W[:, None], (y - u) * W, bounds=(-1.0, 1.0), method="bvls").x
        D = A @ x_hat + e_band * rng.normal(size=set_ids.size)[g]
        chi2[d] = np.sum(((D - y) / t) ** 2)
        ref = chi2_reference(sigma, e_band, groups, A, u_band, x_hat, draws=draws, seed=1000 + d)
        p[d] = ref.p_value(chi2[d])
        old_p[d] = _old_p_value(A[:, np.abs(x_hat) < 1 - 1e-6], sigma, np.hypot(e_band, u_band), groups, chi2[d])
    return chi2, p, old_p


def _old_p_value(J, sigma, band, groups, chi2):
    """The reference before 2026-12-20: the whole band (DEM and surrogate) as unabsorbed noise,
    parameters at a bound dropped, Satterthwaite on the exact moments."""
    n = sigma.size
    proj = np.eye(n)
    if J.shape[1]:
        u, s, _ = np.linalg.svd(J / sigma[:, None], full_matrices=False)
        keep = s > 1e-3 * s.max()
        proj -= u[:, keep] @ u[:, keep].T
    groups = np.asarray(groups)
    cov = (groups[:, None] == groups[None, :]) * np.outer(band, band) + sigma[:, None] * proj * sigma[None, :]
    t = np.sqrt(sigma ** 2 + band ** 2)
    lam = np.clip(np.linalg.eigvalsh(cov / np.outer(t, t)), 0.0, None)
    mean, sq = lam.sum(), (lam ** 2).sum()
    return stats.chi2.sf(chi2 / (sq / mean), mean ** 2 / sq)


A4 = np.array([[1.0, 0.2, 0.8], [1.1, 0.1, 0.9], [0.1, 1.0, 0.3], [0.05, 0.9, 0.5]])
CASES = {
    # the loop's shape: 4 rows, 3 parameters, DEM bands as wide as the data's sigma, surrogate bands
    "4 rows 3 parameters": (A4, np.array([0.96, 1.17, 0.3, 0.3]), np.array([1.0, 1.0, 0.4, 0.2]),
                            np.array([1.0, 0.9, 0.4, 0.25]), np.array([0, 1, 2, 3]), np.array([0.2, -0.3, 0.1])),
    # a parameter whose truth is at its lower bound; two rows of one condition set (one DEM mean)
    "truth at a bound, shared set": (np.array([[1.0, 0.5], [1.0, 0.5], [0.3, 1.0], [0.2, 1.2], [0.8, 0.1]]),
                                     np.array([0.5, 0.7, 0.3, 0.4, 0.6]), np.array([0.3, 0.3, 0.1, 0.4, 0.2]),
                                     np.array([0.3, 0.3, 0.1, 0.2, 0.1]), np.array([0, 0, 1, 2, 3]),
                                     np.array([0.1, -1.0])),
    # one test only: 3 rows (three sample masses), 2 parameters that it sees nearly alike
    "one test, nearly parallel": (np.array([[1.0, 0.9], [1.0, 1.0], [1.0, 1.15]]), np.array([0.4, 0.4, 0.5]),
                                  np.array([0.5, 0.5, 0.5]), np.array([0.3, 0.3, 0.3]), np.array([0, 1, 2]),
                                  np.array([0.5, 0.5])),
}


@pytest.mark.parametrize("name", list(CASES))
def test_p_values_are_uniform_for_a_correct_model(name):
    chi2, p, _ = _case_world(name)
    assert 0.0355 <= np.mean(p < 0.05) <= 0.0645, np.mean(p < 0.05)
    assert 0.080 <= np.mean(p < 0.1) <= 0.120, np.mean(p < 0.1)


def test_the_old_reference_rejected_too_rarely():
    """Counting the surrogate's band as unabsorbed noise: a nominal 5 % test rejected about 2 %
    (issue 18, item 2); this pins the finding the new reference fixes."""
    _, p, old_p = _case_world("4 rows 3 parameters")  # the same simulated fits as the test above
    assert np.mean(old_p < 0.05) < 0.035 < np.mean(p < 0.05)


def test_a_wrong_model_pushed_to_a_bound_is_not_let_off():
    """A model whose best fit runs into a bound: the old reference dropped that parameter and so
    counted one more degree of freedom; the bootstrap keeps the bound in the fit's distribution
    and its expected chi-square is smaller."""
    A, sigma, e_band, u_band, groups, _ = CASES["truth at a bound, shared set"]
    x_hat = np.array([0.2, -1.0])  # the second parameter pinned at its lower bound
    new = chi2_reference(sigma, e_band, groups, A, u_band, x_hat, draws=20000)
    J = A[:, [0]]
    band = np.hypot(e_band, u_band)
    proj = np.eye(5)
    uu, _, _ = np.linalg.svd(J / sigma[:, None], full_matrices=False)
    proj -= uu @ uu.T
    cov = (groups[:, None] == groups[None, :]) * np.outer(band, band) + sigma[:, None] * proj * sigma[None, :]
    old_dof = np.trace(cov / np.outer(np.hypot(sigma, band), np.hypot(sigma, band)))
    assert new.dof < old_dof - 0.2
    assert new.fit_dof == 3  # 5 rows, rank 2: what the data can test does not depend on the bound


def test_zero_bands_no_bounds_give_the_classical_count():
    """Without DEM noise, surrogate error or bounds in play: chi2 with rows - parameters dof."""
    A, sigma, _, _, groups, _ = CASES["4 rows 3 parameters"]
    ref = chi2_reference(sigma, np.zeros(4), groups, A[:, :2], draws=200000)
    assert ref.dof == pytest.approx(2.0, rel=0.01) and ref.fit_dof == 2
    assert ref.scale == pytest.approx(1.0, rel=0.03) and ref.shape == pytest.approx(2.0, rel=0.03)
    assert ref.p_value(3.0) == pytest.approx(stats.chi2.sf(3.0, 2), rel=0.03)


def test_no_parameters_and_exactly_determined():
    sigma, band = np.array([1.0, 2.0]), np.array([0.0, 0.0])
    ref = chi2_reference(sigma, band, [0, 1], np.zeros((2, 0)), draws=100000)
    assert ref.dof == pytest.approx(2.0, rel=0.02) and ref.fit_dof == 2
    ref = chi2_reference(sigma, band, [0, 1], np.eye(2))
    assert ref.dof == pytest.approx(0.0, abs=1e-9) and ref.fit_dof == 0 and np.isnan(ref.p_value(1.0))


def test_the_reference_is_reproducible():
    A, sigma, e_band, u_band, groups, x0 = CASES["truth at a bound, shared set"]
    a = chi2_reference(sigma, e_band, groups, A, u_band, x0)
    b = chi2_reference(sigma, e_band, groups, A, u_band, x0)
    assert a == b
