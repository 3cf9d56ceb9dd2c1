"""Censored DEM runs (surrogate_cal.loop.censored): a read-out that was not reached enters as "above its
bound", not as a dropped NaN. Checked against closed forms and by simulation: the censored-normal
mean is unbiased where dropping is biased low, its standard error covers at the nominal rate, a
surrogate trained with censored runs predicts the response above the bound, and the model fit on
the analytic test with the DEM side censored recovers the truth (docs/model_loop.md)."""

import os

import numpy as np
import pytest
from scipy.stats import truncnorm

from surrogate_cal.loop.censored import conditional_mean, fill_censored, fit_censored, mean_and_se
from surrogate_cal.surrogates import make_surrogate
from surrogate_cal.study import Study


def test_conditional_mean_is_the_truncated_normal_mean():
    for mu, sd, b in ((0.0, 1.0, 0.5), (30.0, 2.0, 25.0), (10.0, 0.5, 14.0)):
        a = (b - mu) / sd
        assert conditional_mean(mu, sd, b) == pytest.approx(truncnorm.mean(a, np.inf, loc=mu, scale=sd), rel=1e-9)


def test_without_censored_runs_the_mean_is_the_plain_one():
    v = np.array([1.0, 2.0, 4.0, np.nan])  # a failed run: NaN without a bound
    m = mean_and_se(v, np.full(4, np.nan), 2.0)
    assert m["mean"] == pytest.approx(7 / 3) and m["se"] == pytest.approx(2 / np.sqrt(3))
    assert m["censored"] == 0 and m["n"] == 3


def test_censored_mean_is_unbiased_and_covers_where_dropping_is_biased():
    """5 runs of N(10, 2) censored above 11 (31 % of the runs): over 4000 sets the censored-normal
    mean is within 0.05 of 10 and its +-1.96 se interval covers 10 in 95 % +- 1.5 % (asymptotic
    in 5 runs); the mean of the runs that remain is biased low by more than 0.9."""
    rng = np.random.default_rng(1)
    mu, sd, b, n = 10.0, 2.0, 11.0, 5
    est, cover, dropped = [], 0, []
    for _ in range(4000):
        x = rng.normal(mu, sd, n)
        cens = x > b
        if cens.all():
            continue
        v, bounds = np.where(cens, np.nan, x), np.where(cens, b, np.nan)
        m = mean_and_se(v, bounds, sd)
        est.append(m["mean"])
        cover += abs(m["mean"] - mu) <= 1.96 * m["se"]
        dropped.append(np.nanmean(v))
    k = len(est)
    assert abs(np.mean(est) - mu) < 0.05
    assert abs(cover / k - 0.95) < 0.015
    assert np.mean(dropped) < mu - 0.9


def test_every_run_censored_takes_the_prior_and_says_so():
    m = mean_and_se(np.full(4, np.nan), np.full(4, 30.0), 1.0, prior=(33.0, 1.0))
    assert m["all_censored"] and m["censored"] == 4 and m["mean"] > 33.0  # pushed above the prior by "above 30"
    with pytest.raises(ValueError, match="every run is censored"):
        mean_and_se(np.full(2, np.nan), np.full(2, 30.0), 1.0)


def test_fill_censored_keeps_the_pairs_and_flags_bound_only_sets():
    V = np.array([[9.0, np.nan, 10.0], [np.nan, np.nan, np.nan]])
    B = np.array([[np.nan, 11.0, np.nan], [12.0, 12.0, 12.0]])
    F, only = fill_censored(V, B, [1.0, 1.0])
    assert F[0, 0] == 9.0 and F[0, 2] == 10.0 and F[0, 1] > 11.0 and only == [1]
    assert (F[1] == 12.0).all()


def test_a_surrogate_trained_with_censored_runs_predicts_above_the_bound():
    """y = 30 + 5 x + N(0, 1) on 40 points in [-1, 1], runs above 33 censored (28 % of them): the
    GP with the censored runs imputed predicts within 0.6 of the truth at x = 0.8 (34), the GP
    on the uncensored runs alone (the NaN dropped) 1 or more below it."""
    rng = np.random.default_rng(2)
    X = np.linspace(-1, 1, 40)[:, None]
    y = 30 + 5 * X[:, 0] + rng.normal(0, 1, 40)
    cens = y > 33.0
    yv, bounds = np.where(cens, np.nan, y), np.where(cens, 33.0, np.nan)
    make = lambda: make_surrogate({"kind": "gp", "restarts": 2})  # noqa: E731
    sur, filled = fit_censored(make, X, yv, bounds)
    at = np.array([[0.8]])
    assert abs(float(sur.predict(at)[0]) - 34.0) < 0.6
    assert (filled[cens] > 33.0).all()
    naive = make().fit(X[~cens], y[~cens])
    assert float(naive.predict(at)[0]) < 33.0


def test_model_fit_with_censored_dem_runs_recovers_the_truth(tmp_path, capsys):
    """The analytic loop (tests/data/analytic_loop.yaml), data from the friction-only truth, the
    model's runs censored above the 45th percentile of the measured values (the data's own
    apparatus reached further): the fit counts the censored runs, warns where they sit at the
    solution, fits (p >= 0.01) and the posterior holds the truth's friction."""
    import yaml

    from experiments.config import load_config
    from surrogate_cal.loop.measurements import load_measurements
    from surrogate_cal.loop.model_fit import fit_model, model_section

    from helpers.configs import run_json, write_loop_config
    from helpers.paths import DATA

    cfg = write_loop_config(tmp_path)
    meas = tmp_path / "none.csv"
    run_json(capsys, ["synth", str(cfg), "--truth", os.path.join(DATA, "truth_analytic_none.yaml"),
                      "--out", str(meas), "--workers", "1", "--json"])
    raw = load_config(str(cfg))
    sec = model_section(raw)
    ms = load_measurements(meas, raw, std_floor=sec.std_floor)
    bound = float(np.percentile([m.value for m in ms], 45))
    raw["experiments"]["analytic"]["censor_above"] = bound
    fit = fit_model(Study(raw, None, tmp_path / "d"), ms, workers=1)
    assert fit.censored_runs > 0 and fit.p_value >= 0.01
    assert any("censored" in w for w in fit.warnings) == any(r["censored_runs"] for r in fit.rows)
    with open(os.path.join(DATA, "truth_analytic_none.yaml")) as fh:
        truth = yaml.safe_load(fh)
    name = "soil_soil.static_friction"
    t = truth["set"][name]
    post = fit.posterior["parameters"][name]
    assert post["low95"] <= t <= post["high95"]


def test_synth_refuses_censored_runs_with_the_rows_and_the_fix(tmp_path):
    import yaml

    from core.errors import ConfigError
    from experiments.config import load_config
    from surrogate_cal.loop.synth import synthesize
    from surrogate_cal.study import Study

    from helpers.configs import write_loop_config
    from helpers.paths import DATA

    raw = load_config(str(write_loop_config(tmp_path)))
    raw["experiments"]["analytic"]["censor_above"] = 0.0  # every run lies above
    truth = tmp_path / "t.yaml"
    with open(os.path.join(DATA, "truth_analytic_none.yaml")) as fh:
        t = yaml.safe_load(fh)
    t["rows"] = t["rows"][:2]
    truth.write_text(yaml.safe_dump(t))
    with pytest.raises(ConfigError, match=r"rows \[1, 2\].*censored.*fix: raise the test's limit"):
        synthesize(Study(raw), truth, tmp_path / "m.csv", workers=1)
