"""Every registered surrogate honours the interface: fit, predict with a predictive std, errors,
reproducibility; and each kind's own known-answer check (RSM exact on a quadratic, GP on a smooth
function with honest intervals)."""

import numpy as np
import pytest
from scipy.stats import qmc

from core.errors import ConfigError
from surrogate_cal.surrogates import make_surrogate, surrogate_kinds
from surrogate_cal.surrogates.base import _REGISTRY

KINDS = [k for k in surrogate_kinds() if _REGISTRY[k].levels == 1]  # two-level kinds: test_multi_fidelity.py


def smooth(X):
    return 20 + 3 * X[:, 0] - 2 * X[:, 1] ** 2 + np.sin(2 * X[:, 2]) + X[:, 0] * X[:, 1]


def sample(n, k=3, seed=0):
    return 2 * qmc.LatinHypercube(d=k, seed=seed).random(n) - 1


def test_the_three_kinds_are_registered():
    assert {"rsm2", "gp", "pce"} <= set(KINDS)


@pytest.mark.parametrize("kind", KINDS)
def test_contract(kind):
    X = sample(40)
    y = smooth(X) + np.random.default_rng(1).normal(0, 0.1, len(X))
    s = make_surrogate({"kind": kind}).fit(X, y, names=["a", "b", "c"])
    Xt = sample(200, seed=9)
    mean = s.predict(Xt)
    m2, sd = s.predict(Xt, return_std=True)
    assert mean.shape == (200,) and sd.shape == (200,)
    np.testing.assert_array_equal(mean, m2)
    assert np.all(np.isfinite(sd)) and np.all(sd > 0)
    assert np.sqrt(np.mean((mean - smooth(Xt)) ** 2)) < 0.6  # each learns a smooth function from 40 runs
    assert s.predict(Xt[0]).shape == (1,)  # one point as a 1-D array
    again = make_surrogate({"kind": kind}).fit(X, y, names=["a", "b", "c"]).predict(Xt)
    np.testing.assert_allclose(again, mean, rtol=0, atol=1e-9)  # reproducible
    d = s.describe()
    assert d["kind"] == kind
    sob = s.sobol()
    if sob is not None:
        assert sob["first"].shape == (3,) and np.all(sob["total"] >= sob["first"] - 1e-12)
    with pytest.raises(ValueError, match="columns"):
        s.predict(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="rows"):
        make_surrogate(kind).fit(X, y[:-1])
    with pytest.raises(ValueError, match="finite"):
        make_surrogate(kind).fit(X, np.r_[y[:-1], np.nan])


def test_unknown_kind_and_bad_settings_are_config_errors():
    with pytest.raises(ConfigError, match="allowed: .*gp"):
        make_surrogate({"kind": "kriging"})
    with pytest.raises(ConfigError, match="nu"):
        make_surrogate({"kind": "gp", "nu": 3})
    with pytest.raises(ConfigError, match="restart"):
        make_surrogate({"kind": "gp", "restartz": 3})
    with pytest.raises(ConfigError, match="kind"):
        make_surrogate({"degree": 3})


def test_rsm2_is_exact_on_a_quadratic():
    X = sample(30)
    y = 5 + X[:, 0] - 2 * X[:, 1] * X[:, 2] + 0.5 * X[:, 2] ** 2
    s = make_surrogate("rsm2").fit(X, y)
    Xt = sample(50, seed=3)
    yt = 5 + Xt[:, 0] - 2 * Xt[:, 1] * Xt[:, 2] + 0.5 * Xt[:, 2] ** 2
    np.testing.assert_allclose(s.predict(Xt), yt, atol=1e-9)


def test_gp_reproduces_a_smooth_function_and_its_intervals_cover():
    rng = np.random.default_rng(4)
    X = sample(60, seed=2)
    noise = 0.3
    y = smooth(X) + rng.normal(0, noise, len(X))
    s = make_surrogate({"kind": "gp"}).fit(X, y)
    Xt = sample(400, seed=5)
    mean, sd = s.predict(Xt, return_std=True)
    assert np.sqrt(np.mean((mean - smooth(Xt)) ** 2)) < 0.3
    yt = smooth(Xt) + rng.normal(0, noise, len(Xt))
    cover = np.mean(np.abs(yt - mean) <= 1.96 * sd)
    assert 0.88 <= cover <= 0.99, cover  # stated rate 95 %
    assert s.noise_sd == pytest.approx(noise, rel=0.4)  # it learns the run-to-run scatter


@pytest.mark.parametrize("nu", [0.5, 1.5, 2.5])
def test_the_gps_own_prediction_path_is_scikit_learns_bit_for_bit(nu):
    """GP predicts through its own arithmetic (no input checks, no kernel objects) only where it equals
    GaussianProcessRegressor.predict exactly; here it must, at points it was not checked at."""
    from surrogate_cal.surrogates.gp import GP

    rng = np.random.default_rng(5)
    X = rng.uniform(-1.0, 1.0, (14, 3))
    y = np.sin(2.0 * X[:, 0]) + X[:, 1] * X[:, 2] + 0.05 * rng.normal(size=14)
    g = GP(GP.Settings(nu=nu)).fit(X, y)
    assert g._direct  # else the fast path would be silently off
    Z = rng.uniform(-1.0, 1.0, (40, 3))
    mean, std = g.model.predict(Z, return_std=True)
    m2, s2 = g._posterior(Z)
    np.testing.assert_array_equal(m2, mean)
    np.testing.assert_array_equal(s2, std)
