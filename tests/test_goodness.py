"""The chi-square reference of a model fit (surrogate_cal.goodness) against simulation.

A linear model y = A x + noise is fitted by weighted least squares on an exact surrogate; the
"DEM" at the solution is A x_hat plus noise of its band (one draw per condition set, shared by the
rows of that set); z = (DEM - y) / sqrt(sigma^2 + band^2). Over many draws the mean chi-square must
match the reference's dof, and its p-values must be uniform (5 % below 0.05). The old count
(rows - parameters) is shown to expect far too little with bands as wide as the data's sigma.
"""

from __future__ import annotations

import numpy as np
import pytest

from surrogate_cal.goodness import chi2_reference


def _simulate(A, sigma, band, groups, free, n_draws=20000, seed=0):
    rng = np.random.default_rng(seed)
    n, k = A.shape
    Af = A[:, free]
    W = 1.0 / sigma
    x_true = rng.normal(size=k)
    chi2 = np.empty(n_draws)
    set_ids = np.unique(groups)
    for d in range(n_draws):
        y = A @ x_true + sigma * rng.normal(size=n)
        # fit the free parameters (the others stay at their true value: a parameter at a bound)
        r0 = y - A[:, ~free] @ x_true[~free]
        xf, *_ = np.linalg.lstsq(Af * W[:, None], r0 * W, rcond=None)
        s = Af @ xf + A[:, ~free] @ x_true[~free]
        noise = dict(zip(set_ids, rng.normal(size=set_ids.size)))
        dem = s + band * np.array([noise[g] for g in groups])
        chi2[d] = np.sum(((dem - y) / np.sqrt(sigma ** 2 + band ** 2)) ** 2)
    return chi2


CASES = {
    # the loop's shape: 4 rows, 3 parameters, DEM bands as wide as the data's sigma
    "4 rows 3 parameters": (np.array([[1.0, 0.2, 0.8], [1.1, 0.1, 0.9], [0.1, 1.0, 0.3], [0.05, 0.9, 0.5]]),
                            np.array([0.96, 1.17, 0.3, 0.3]), np.array([1.5, 1.4, 0.6, 0.33]),
                            np.array([0, 1, 2, 3]), np.array([True, True, True])),
    # one parameter at a bound (fits nothing), two rows of one condition set (share a DEM mean)
    "bound and shared set": (np.array([[1.0, 0.5], [1.0, 0.5], [0.3, 1.0], [0.2, 1.2], [0.8, 0.1]]),
                             np.array([0.5, 0.7, 0.3, 0.4, 0.6]), np.array([0.4, 0.4, 0.1, 0.5, 0.2]),
                             np.array([0, 0, 1, 2, 3]), np.array([True, False])),
}


@pytest.mark.parametrize("name", list(CASES))
def test_reference_matches_simulated_chi_square(name):
    A, sigma, band, groups, free = CASES[name]
    ref = chi2_reference(sigma, band, groups, A[:, free])
    chi2 = _simulate(A, sigma, band, groups, free)
    assert chi2.mean() == pytest.approx(ref.dof, rel=0.03)
    assert chi2.var() == pytest.approx(2 * ref.scale ** 2 * ref.shape, rel=0.08)
    p = np.array([ref.p_value(c) for c in chi2[:4000]])
    assert 0.035 <= np.mean(p < 0.05) <= 0.065
    assert 0.07 <= np.mean(p < 0.1) <= 0.13
    assert ref.fit_dof == A.shape[0] - int(free.sum())


def test_old_count_expects_too_little_when_bands_are_wide():
    A, sigma, band, groups, free = CASES["4 rows 3 parameters"]
    ref = chi2_reference(sigma, band, groups, A)
    assert ref.fit_dof == 1 and 2.5 < ref.dof < 4.0


def test_zero_bands_give_the_classical_count():
    """Without DEM noise the reference is chi2 with rows - free parameters degrees of freedom."""
    A, sigma, _, groups, free = CASES["4 rows 3 parameters"]
    ref = chi2_reference(sigma, np.zeros(4), groups, A[:, :2])
    assert ref.dof == pytest.approx(2.0) and ref.fit_dof == 2
    assert ref.scale == pytest.approx(1.0) and ref.shape == pytest.approx(2.0)
    from scipy import stats

    assert ref.p_value(3.0) == pytest.approx(stats.chi2.sf(3.0, 2))


def test_no_parameters_and_exactly_determined():
    sigma, band = np.array([1.0, 2.0]), np.array([0.0, 0.0])
    ref = chi2_reference(sigma, band, [0, 1], np.zeros((2, 0)))
    assert ref.dof == pytest.approx(2.0) and ref.fit_dof == 2
    ref = chi2_reference(sigma, band, [0, 1], np.eye(2))
    assert ref.dof == pytest.approx(0.0, abs=1e-9) and ref.fit_dof == 0 and np.isnan(ref.p_value(1.0))
