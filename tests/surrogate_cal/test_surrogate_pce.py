"""Sparse polynomial chaos surrogate and the sampling Sobol estimator against known answers."""

import numpy as np
import pytest
from scipy.stats import qmc

from core.errors import ConfigError
from surrogate_cal.surrogates.sensitivity import sobol_indices
from surrogate_cal.surrogates import make_surrogate
from surrogate_cal.surrogates.pce import PCE, basis, multi_indices

A, B = 7.0, 0.1


def ishigami(X):
    """Ishigami on [-pi, pi]^3, from coded X."""
    x = np.pi * np.asarray(X)
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def ishigami_exact():
    pi = np.pi
    V = A**2 / 8 + B * pi**4 / 5 + B**2 * pi**8 / 18 + 0.5
    V1, V2, V13 = 0.5 * (1 + B * pi**4 / 5) ** 2, A**2 / 8, B**2 * pi**8 * (1 / 18 - 1 / 50)
    return np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


def test_exact_values_match_the_literature():
    first, total = ishigami_exact()
    np.testing.assert_allclose(first, [0.3139, 0.4424, 0.0], atol=1e-4)
    np.testing.assert_allclose(total, [0.5576, 0.4424, 0.2437], atol=1e-4)


def test_basis_is_orthonormal_for_uniform_inputs():
    alpha = multi_indices(2, 4)
    assert alpha.shape == (15, 2) and not alpha[0].any()
    g, w = np.polynomial.legendre.leggauss(10)                # exact for these degrees
    X = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    W = np.outer(w, w).ravel() / 4                            # uniform density on [-1, 1]^2
    Psi = basis(X, alpha)
    np.testing.assert_allclose(Psi.T @ (W[:, None] * Psi), np.eye(15), atol=1e-12)
    assert len(multi_indices(3, 6, q=0.5)) < len(multi_indices(3, 6))


def test_pce_lars_sobol_indices_of_ishigami():
    X = 2 * qmc.LatinHypercube(d=3, seed=1).random(1000) - 1
    pce = make_surrogate({"kind": "pce", "degree": 12}).fit(X, ishigami(X))
    first, total = ishigami_exact()
    s = pce.sobol()
    assert np.abs(s["first"] - first).max() < 0.02
    assert np.abs(s["total"] - total).max() < 0.02
    assert pce.degree_used == 12 and pce.loo_error < 1e-4
    assert len(pce.coefficients) < len(multi_indices(3, 12)) / 4    # sparse
    Xt = 2 * np.random.default_rng(5).random((2000, 3)) - 1
    assert np.abs(pce.predict(Xt) - ishigami(Xt)).max() < 0.05


def test_sampling_sobol_indices_of_ishigami():
    res = sobol_indices(ishigami, 3, n=8192, seed=0)
    first, total = ishigami_exact()
    assert np.abs(res["first"] - first).max() < 0.02
    assert np.abs(res["total"] - total).max() < 0.02
    for key in ("first_se", "total_se"):
        assert res[key].shape == (3,) and np.all(res[key] > 0) and np.all(res[key] < 0.05)


def cubic(X):
    x1, x2, x3 = X.T
    return 2.0 + x1 - 3 * x2 + 0.5 * x1 * x2 * x3 + 1.5 * x3**3 - x1**2 * x2 + 0.8 * x2**2


@pytest.mark.parametrize("selection", ["lars", "ols"])
def test_pce_is_exact_on_a_polynomial_of_its_degree(selection):
    X = 2 * qmc.LatinHypercube(d=3, seed=2).random(60) - 1
    pce = PCE(PCE.Settings(degree=3, selection=selection)).fit(X, cubic(X))
    Xt = 2 * np.random.default_rng(3).random((500, 3)) - 1
    mean, std = pce.predict(Xt, return_std=True)
    assert np.abs(mean - cubic(Xt)).max() < 1e-8
    assert pce.loo_error < 1e-12 and np.all(std < 1e-6)
    s = pce.sobol()                                            # closed form agrees with sampling
    est = sobol_indices(pce.predict, 3, n=4096, seed=1)
    assert np.abs(s["first"] - est["first"]).max() < 0.02
    assert np.abs(s["total"] - est["total"]).max() < 0.02


def test_pce_predictive_std_covers_fresh_noisy_runs():
    rng = np.random.default_rng(4)
    sigma = 0.3
    X = 2 * qmc.LatinHypercube(d=3, seed=4).random(120) - 1
    pce = make_surrogate({"kind": "pce", "degree": 1, "max_degree": 5}).fit(X, cubic(X) + sigma * rng.normal(size=120))
    assert pce.degree_used >= 3
    Xt = 2 * rng.random((2000, 3)) - 1
    mean, std = pce.predict(Xt, return_std=True)
    yt = cubic(Xt) + sigma * rng.normal(size=2000)
    cover = np.mean(np.abs(yt - mean) <= 1.96 * std)
    assert 0.85 <= cover <= 1.0
    assert 0.75 * sigma < np.median(std) < 1.33 * sigma


def test_ols_with_too_few_runs_is_a_clear_value_error():
    X = 2 * qmc.LatinHypercube(d=3, seed=5).random(15) - 1
    with pytest.raises(ValueError, match=r"15 runs for 20 basis terms.*selection: lars"):
        make_surrogate({"kind": "pce", "degree": 3, "selection": "ols"}).fit(X, cubic(X))


def test_bad_settings_are_config_errors():
    with pytest.raises(ConfigError, match="degree"):
        make_surrogate({"kind": "pce", "degree": 0})
    with pytest.raises(ConfigError, match="selection"):
        make_surrogate({"kind": "pce", "selection": "lasso"})
