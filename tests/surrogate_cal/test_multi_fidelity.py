"""Two-level co-kriging (``multi_fidelity``): the known scale and correction of the Forrester
pair recovered, better than a GP on the high runs alone, with intervals that cover; the fitted
correction moving a 2-D optimum; rho linear in x; errors; the interface's consistency."""

import numpy as np
import pytest

from core.errors import ConfigError
from surrogate_cal.surrogates import make_surrogate
from surrogate_cal.surrogates.gp import GP
from surrogate_cal.surrogates.multi_fidelity import MultiFidelityGP


# --- Forrester et al. (2007): y_hi = 2 y_lo - 20 (t - 0.5) + 10, so rho = 2 and delta is linear ---
def forrester_hi(t):
    return (6 * t - 2) ** 2 * np.sin(12 * t - 4)


def forrester_lo(t):
    return 0.5 * forrester_hi(t) + 10 * (t - 0.5) - 5


SD = 0.05                                                    # run noise of both levels
T_LO = np.r_[np.linspace(0, 1, 21), [0.5, 0.5, 0.5]]         # 21 even points + 3 centre replicates
T_HI = np.r_[0.0, 0.25, 0.5, 0.5, 0.75, 1.0]                 # nested in T_LO, one replicate
T_GRID = np.linspace(0, 1, 201)
SEEDS = (0, 1, 2)


def coded(t):
    return (2 * np.asarray(t) - 1)[:, None]


def rho_standard_error():
    """The scatter of rho's estimate that the noise alone allows: least squares of y_hi on
    [y_lo, 1, t] (delta known to be linear) at the high points, with residual sd
    sqrt(SD^2 + (2 SD)^2), the high run's noise plus rho times the low GP's error at X_hi taken,
    conservatively, as a whole low run's noise: sd / |part of y_lo(T_HI) not linear in t|."""
    F = np.column_stack([np.ones_like(T_HI), T_HI])
    v = forrester_lo(T_HI)
    rough = v - F @ np.linalg.lstsq(F, v, rcond=None)[0]
    return np.hypot(SD, 2 * SD) / np.linalg.norm(rough)       # 0.112 / 7.39 = 0.015


@pytest.fixture(scope="module")
def forrester():
    fits = {}
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        y_lo = forrester_lo(T_LO) + rng.normal(0, SD, T_LO.size)
        y_hi = forrester_hi(T_HI) + rng.normal(0, SD, T_HI.size)
        mf = make_surrogate("multi_fidelity").fit_levels(coded(T_LO), y_lo, coded(T_HI), y_hi, names=["t"])
        single = make_surrogate("gp").fit(coded(T_HI), y_hi, names=["t"])
        fits[seed] = (mf, single)
    return fits


def test_forrester_scale_is_recovered_within_what_the_noise_allows(forrester):
    se = rho_standard_error()
    assert 0.01 < se < 0.02
    for seed, (mf, _) in forrester.items():
        # 4 standard errors: a seed fails by chance with probability ~1e-4. Over 20 seeds the
        # fitted rho had sd 0.015 (as se says) and its largest error was 0.033
        assert abs(mf.rho - 2.0) < 4 * se, (seed, mf.rho)
        assert mf.describe()["fitted_rho"] == mf.rho


def test_forrester_prediction_beats_a_gp_on_the_high_runs_alone(forrester):
    truth = forrester_hi(T_GRID)
    for seed, (mf, single) in forrester.items():
        rmse_mf = np.sqrt(np.mean((mf.predict(coded(T_GRID)) - truth) ** 2))
        rmse_hi = np.sqrt(np.mean((single.predict(coded(T_GRID)) - truth) ** 2))
        assert rmse_mf * 3 < rmse_hi, (seed, rmse_mf, rmse_hi)  # measured 0.09-0.13 against 3.35
        # the parts for reports: the low model alone and the fitted correction y_hi - y_lo
        low = mf.low_model()
        assert isinstance(low, GP)
        assert np.sqrt(np.mean((low.predict(coded(T_GRID)) - forrester_lo(T_GRID)) ** 2)) < 0.1  # ~2 SD
        true_correction = forrester_hi(T_GRID) - forrester_lo(T_GRID)
        np.testing.assert_allclose(mf.correction(coded(T_GRID)), mf.predict(coded(T_GRID)) - low.predict(coded(T_GRID)))
        assert np.sqrt(np.mean((mf.correction(coded(T_GRID)) - true_correction) ** 2)) < 0.3


def test_forrester_intervals_cover_new_high_runs(forrester):
    cover, half_width = [], []
    for seed, (mf, _) in forrester.items():
        mean, sd = mf.predict(coded(T_GRID), return_std=True)
        runs = forrester_hi(T_GRID) + np.random.default_rng(100 + seed).normal(0, SD, T_GRID.size)
        cover.append(np.mean(np.abs(runs - mean) <= 1.96 * sd))
        half_width.append(np.mean(1.96 * sd))
    # Nominal 95 %. The noise levels are plug-in estimates (the high one from 6 runs with one
    # replicate pair), which makes intervals narrow more often than wide, and the 201 grid points
    # are strongly correlated, so one fit's coverage is one draw of a few effective samples: over
    # 20 seeds it ranged 0.54-1.00 (mean 0.88). The mean over 3 fits is asserted >= 0.75; and the
    # intervals must be informative, not just wide: a half width under 0.5 (y_hi spans 22)
    assert np.mean(cover) >= 0.75, cover
    assert np.mean(half_width) < 0.5, half_width


# --- 2-D: the correction moves the optimum ---
def lo_2d(X):
    x1, x2 = X[:, 0], X[:, 1]
    return 4 * (x1 - 0.3) ** 2 + 3 * (x2 + 0.2) ** 2 + x1 * x2 + 0.4 * np.sin(3 * x1)


def hi_2d(X):
    x1, x2 = X[:, 0], X[:, 1]
    return 1.3 * lo_2d(X) - 2.4 * x1 + 1.6 * np.sin(1.5 * x2) + 0.6


def test_the_fitted_correction_moves_the_optimum():
    g = np.linspace(-1, 1, 61)
    G = np.array(np.meshgrid(g, g)).reshape(2, -1).T
    best_hi, best_lo = G[np.argmin(hi_2d(G))], G[np.argmin(lo_2d(G))]   # (0.67, -0.53) and (0.2, -0.23)
    assert np.linalg.norm(best_hi - best_lo) > 0.5
    rng = np.random.default_rng(3)
    X_hi = np.array([[a, b] for a in (-1, 0, 1) for b in (-1, 0, 1)], float)    # 3^2 factorial
    X_lo = np.vstack([X_hi, rng.uniform(-1, 1, (21, 2))])                       # nested + 21 more
    y_lo = lo_2d(X_lo) + rng.normal(0, 0.02, len(X_lo))
    y_hi = hi_2d(X_hi) + rng.normal(0, 0.02, len(X_hi))
    quick = {"restarts": 2}  # fewer restarts than the default 8: the test's time, not its answer
    mf = make_surrogate({"kind": "multi_fidelity", "low": quick, "high": quick, "rho_grid": 7})
    mf.fit_levels(X_lo, y_lo, X_hi, y_hi, names=["a", "b"])
    at_mf = G[np.argmin(mf.predict(G))]
    at_lo = G[np.argmin(mf.low_model().predict(G))]
    assert abs(mf.rho - 1.3) < 0.1, mf.rho  # a sanity bound (1.29-1.32 over 8 seeds)
    assert np.linalg.norm(at_mf - best_hi) < 0.15, at_mf     # grid step 0.033; 0-0.075 over 8 seeds
    assert np.linalg.norm(at_lo - best_hi) > 0.4, at_lo
    assert hi_2d(at_mf[None])[0] - hi_2d(best_hi[None])[0] < 0.1   # the low optimum is 0.87 worse
    assert hi_2d(at_lo[None])[0] - hi_2d(best_hi[None])[0] > 0.5


# --- rho linear in x ---
def test_linear_rho_is_recovered_and_beats_a_constant_one():
    def lo(x):
        return np.sin(3 * x) + 0.5 * x

    def hi(x):
        return (1.5 + 0.5 * x) * lo(x) + 0.3 * x + 0.2

    x_lo = np.linspace(-1, 1, 21)
    x_hi = x_lo[::4]                                   # 6 nested runs
    rng = np.random.default_rng(0)
    y_lo = lo(x_lo) + rng.normal(0, 0.02, x_lo.size)
    y_hi = hi(x_hi) + rng.normal(0, 0.02, x_hi.size)
    x = np.linspace(-1, 1, 201)
    rmse = {}
    quick = {"restarts": 2}  # the test's time: the same rho as with the default 8 restarts
    for mode in ("constant", "linear"):
        spec = {"kind": "multi_fidelity", "rho": mode, "low": quick, "high": quick, "rho_grid": 7}
        mf = make_surrogate(spec).fit_levels(x_lo, y_lo, x_hi, y_hi)
        rmse[mode] = np.sqrt(np.mean((mf.predict(x[:, None]) - hi(x)) ** 2))
    fitted = mf.describe()["fitted_rho"]
    # 6 runs for rho0, rho1 and delta: rho0 1.46-1.54, rho1 0.45-0.52 over 5 seeds
    assert abs(fitted["rho0"] - 1.5) < 0.1 and abs(fitted["rho1"][0] - 0.5) < 0.15, fitted
    assert rmse["linear"] * 2 < rmse["constant"], rmse   # 0.01-0.03 against 0.13-0.15 over 5 seeds
    with pytest.raises(ValueError, match="at least 4"):  # k + 3 high runs for a linear rho
        make_surrogate({"kind": "multi_fidelity", "rho": "linear"}).fit_levels(x_lo, y_lo, x_hi[:3], y_hi[:3])


# --- errors ---
def test_errors_name_the_problem():
    X_lo, y_lo = coded(T_LO), forrester_lo(T_LO)
    X_hi, y_hi = coded(T_HI), forrester_hi(T_HI)
    mf = make_surrogate("multi_fidelity")
    with pytest.raises(ValueError, match="two fidelity levels.*fit_levels"):
        mf.fit(X_lo, y_lo)
    with pytest.raises(ValueError, match="columns"):
        mf.fit_levels(X_lo, y_lo, np.hstack([X_hi, X_hi]), y_hi)
    with pytest.raises(ValueError, match="too few high-fidelity runs .1.; at least 2"):
        mf.fit_levels(X_lo, y_lo, X_hi[:1], y_hi[:1])
    with pytest.raises(ValueError, match="y_high must be finite"):
        mf.fit_levels(X_lo, y_lo, X_hi, np.r_[y_hi[:-1], np.nan])
    with pytest.raises(ValueError, match="y_low must be finite"):
        mf.fit_levels(X_lo, np.r_[y_lo[:-1], np.inf], X_hi, y_hi)
    with pytest.raises(ValueError, match="rows"):
        mf.fit_levels(X_lo, y_lo[:-1], X_hi, y_hi)
    with pytest.raises(ValueError, match="not fitted"):
        mf.low_model()
    with pytest.raises(ConfigError, match="rho_bounds.*low < high"):
        make_surrogate({"kind": "multi_fidelity", "rho_bounds": [3, 1]})
    with pytest.raises(ConfigError, match="low.nu"):
        make_surrogate({"kind": "multi_fidelity", "low": {"nu": 3}})


# --- the interface ---
def test_latent_and_predictive_std_are_consistent(forrester):
    mf, _ = forrester[SEEDS[0]]
    assert isinstance(mf, MultiFidelityGP)
    X = coded(np.linspace(0, 1, 37))
    mean, latent = mf.mean_and_latent_std(X)
    np.testing.assert_array_equal(mean, mf.predict(X))
    np.testing.assert_array_equal(latent, mf.latent_std(X))
    m2, sd = mf.predict(X, return_std=True)
    np.testing.assert_allclose(m2, mean, rtol=0, atol=1e-12)
    assert np.all(sd >= latent) and np.all(latent >= 0)
    np.testing.assert_allclose(sd ** 2, latent ** 2 + mf.noise_std() ** 2, rtol=1e-9, atol=1e-15)
    assert mf.noise_std() == mf.describe()["fitted_delta"]["noise_sd"] > 0
    assert mf.predict(X[0]).shape == (1,)
    d = mf.describe()
    assert d["kind"] == "multi_fidelity" and len(d["fitted_low"]["length_scales"]) == 1
    with pytest.raises(ValueError, match="columns"):
        mf.predict(np.zeros((2, 2)))
