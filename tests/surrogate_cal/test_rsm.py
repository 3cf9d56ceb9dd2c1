"""Quadratic response surface and its Design-Expert ANOVA against known truths and statsmodels."""

import itertools

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from statsmodels.stats.anova import anova_lm

from surrogate_cal.surrogates.rsm import fit_rsm

ALPHA = 2 ** 0.75


def ccd3(center=6):
    fact = np.array(list(itertools.product([-1, 1], repeat=3)), float)[:, ::-1]
    axial = np.vstack([s * ALPHA * np.eye(3)[i] for i in range(3) for s in (-1, 1)])
    return np.vstack([fact, axial, np.zeros((center, 3))])


TRUE = {"Intercept": 30.0, "A": 0.8, "B": 2.5, "C": 4.0, "AB": 0.3, "AC": -0.5, "BC": 0.9,
        "A^2": -0.4, "B^2": 1.2, "C^2": -1.5}


def quad(X):
    A, B, C = X.T
    return (TRUE["Intercept"] + TRUE["A"] * A + TRUE["B"] * B + TRUE["C"] * C + TRUE["AB"] * A * B
            + TRUE["AC"] * A * C + TRUE["BC"] * B * C + TRUE["A^2"] * A**2 + TRUE["B^2"] * B**2 + TRUE["C^2"] * C**2)


@pytest.fixture(scope="module")
def noisy():
    X = np.vstack([ccd3(), ccd3()])  # 40 runs: enough to test intervals
    y = quad(X) + np.random.default_rng(7).normal(0, 0.5, len(X))
    return X, y, fit_rsm(X, y, ["e", "mu_r", "mu_s"])


def test_recovers_a_noisy_quadratic_within_its_intervals(noisy):
    _, _, fit = noisy
    for term, value in TRUE.items():
        row = fit.coefficients.loc[term]
        assert row.ci_low <= value <= row.ci_high, (term, value, row.ci_low, row.ci_high)
    assert fit.stats["r2"] > 0.95 and fit.stats["std_dev"] == pytest.approx(0.5, rel=0.35)


def test_anova_matches_statsmodels_type3(noisy):
    X, y, fit = noisy
    df = pd.DataFrame({"A": X[:, 0], "B": X[:, 1], "C": X[:, 2], "y": y})
    model = smf.ols("y ~ A + B + C + A:B + A:C + B:C + I(A**2) + I(B**2) + I(C**2)", df).fit()
    ref = anova_lm(model, typ=3)
    names = {"A": "A", "B": "B", "C": "C", "A:B": "AB", "A:C": "AC", "B:C": "BC",
             "I(A ** 2)": "A^2", "I(B ** 2)": "B^2", "I(C ** 2)": "C^2"}
    for src, label in names.items():
        assert fit.anova.loc[label, "sum_sq"] == pytest.approx(ref.loc[src, "sum_sq"], rel=1e-9)
        assert fit.anova.loc[label, "p"] == pytest.approx(ref.loc[src, "PR(>F)"], rel=1e-6, abs=1e-300)
    assert fit.anova.loc["Residual", "sum_sq"] == pytest.approx(ref.loc["Residual", "sum_sq"], rel=1e-9)
    assert fit.anova.loc["Model", "F"] == pytest.approx(model.fvalue, rel=1e-9)
    assert fit.stats["r2"] == pytest.approx(model.rsquared, rel=1e-12)
    assert fit.stats["adj_r2"] == pytest.approx(model.rsquared_adj, rel=1e-12)
    tot = fit.anova.loc["Cor Total"]
    assert tot.df == len(y) - 1
    assert fit.anova.loc["Lack of Fit", "sum_sq"] + fit.anova.loc["Pure Error", "sum_sq"] == pytest.approx(
        fit.anova.loc["Residual", "sum_sq"], rel=1e-12)


def test_predicted_r2_is_leave_one_out(noisy):
    X, y, fit = noisy
    press = 0.0
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        f = fit_rsm(X[keep], y[keep], fit.names)
        press += float(y[i] - f.predict(X[i:i + 1])[0]) ** 2
    assert fit.stats["press"] == pytest.approx(press, rel=1e-9)
    sst = float(np.sum((y - y.mean()) ** 2))
    assert fit.stats["pred_r2"] == pytest.approx(1 - press / sst, rel=1e-12)


def test_adequate_precision_and_cv(noisy):
    _, y, fit = noisy
    yhat = fit.predict(fit.X)
    p, n = len(fit.terms), len(y)
    assert fit.stats["adeq_precision"] == pytest.approx((yhat.max() - yhat.min()) / np.sqrt(p * fit.stats["std_dev"] ** 2 / n))
    assert fit.stats["cv_percent"] == pytest.approx(100 * fit.stats["std_dev"] / y.mean())


def test_lack_of_fit_flags_a_cubic_truth_and_not_a_quadratic():
    X = ccd3(center=6)
    rng = np.random.default_rng(3)
    noise = rng.normal(0, 0.3, len(X))
    ok = fit_rsm(X, quad(X) + noise, "ABC")
    bad = fit_rsm(X, quad(X) + 3.0 * X[:, 2] ** 3 + noise, "ABC")
    assert ok.anova.loc["Lack of Fit", "p"] > 0.05
    assert bad.anova.loc["Lack of Fit", "p"] < 0.01
    assert ok.anova.loc["Lack of Fit", "df"] == 5 and ok.anova.loc["Pure Error", "df"] == 5


def test_actual_unit_equation_predicts_the_same():
    X = ccd3()
    y = quad(X)
    fit = fit_rsm(X, y, ["e", "mu_r", "mu_s"])
    low, high = np.array([0.2, 0.14, 0.3]), np.array([0.6, 0.4, 0.7])
    coef = fit.actual_coefficients(low, high)
    V = 0.5 * (low + high) + X * 0.5 * (high - low)
    e, r, s = V.T
    yy = (coef["1"] + coef["e"] * e + coef["mu_r"] * r + coef["mu_s"] * s + coef["e*mu_r"] * e * r
          + coef["e*mu_s"] * e * s + coef["mu_r*mu_s"] * r * s + coef["e^2"] * e**2 + coef["mu_r^2"] * r**2
          + coef["mu_s^2"] * s**2)
    assert yy == pytest.approx(y, abs=1e-9)
    assert fit.equation_coded().startswith("Y = 30")
    assert "mu_s^2" in fit.equation_actual(low, high)


def test_backward_elimination_keeps_hierarchy():
    X = ccd3()
    A, B, C = X.T
    y = 10 + 3 * A + 2 * C ** 2 + np.random.default_rng(1).normal(0, 0.2, len(X))
    fit = fit_rsm(X, y, "ABC", backward=True, alpha_out=0.1)
    labels = [t.label for t in fit.terms]
    assert "A" in labels and "C^2" in labels
    assert "C" in labels  # kept: C^2 contains it
    assert "AB" not in labels and fit.removed


def test_significant_pairs_for_the_contour_plots():
    X = ccd3()
    A, B, C = X.T
    rng = np.random.default_rng(0)  # a seed without a chance p < 0.05 among the null terms
    # AB interacts strongly; A and C act alone; B only through AB
    y = 5 + 3 * A + 2 * C + 4 * A * B + rng.normal(0, 0.1, len(X))
    pairs = fit_rsm(X, y, "ABC").significant_pairs()
    assert [(i, j) for i, j, _ in pairs] == [(0, 1), (0, 2)]
    assert "interaction AB" in pairs[0][2] and "each significant" in pairs[1][2]
    # pure noise: no significant pair, the fallback says so
    pairs = fit_rsm(X, rng.normal(0, 1, len(X)), "ABC").significant_pairs()
    assert len(pairs) == 1 and "no significant pair" in pairs[0][2]
