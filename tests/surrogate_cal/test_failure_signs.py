"""The loop's statistics on hand-made fits with known answers (no DEM): the parameter intervals
(model_fit.linear_intervals), the effect screen (diagnose.rank), and the failure signs trends,
incompatible and unreachable (surrogate_cal.loop.discrepancy). Where a sign is a test, its false-alarm
rate is checked by simulation in the layouts the loop meets (few rows, unequal sigmas, tests that
see different parameters), within three Monte Carlo standard errors."""

from types import SimpleNamespace

import numpy as np
import pytest
import statsmodels.api as sm

from surrogate_cal.loop import discrepancy
from surrogate_cal.loop.diagnose import rank, signature_column
from surrogate_cal.loop.discrepancy import incompatible, trends, unreachable, weighted_slope
from surrogate_cal.design.doe import Factor
from surrogate_cal.loop.model_fit import linear_intervals
from surrogate_cal.loop.results import ModelFit

FACTORS = [Factor("a", 0.0, 2.0), Factor("b", 10.0, 20.0), Factor("c", -1.0, 1.0)]


def _mc_ok(hits, n, p):
    """hits / n within three binomial standard errors of p."""
    return abs(hits / n - p) <= 3 * np.sqrt(p * (1 - p) / n)


# ------------------------------------------------------------------ intervals
def test_intervals_full_rank_are_the_least_squares_ones():
    J = np.array([[2.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 0.5], [1.0, 1.0, 0.0]])
    params = {"a": 1.0, "b": 15.0, "c": 0.0}
    rank_, iv = linear_intervals(J, FACTORS, params)
    cov = np.linalg.inv(J.T @ J)
    assert rank_ == 3
    for k, f in enumerate(FACTORS):
        half = 0.5 * (f.high - f.low)
        assert iv[f.name]["sd"] == pytest.approx(np.sqrt(cov[k, k]) * half, rel=1e-12)
    assert iv["a"]["identified"] and iv["b"]["identified"]
    # c: coded sd 2 (derivative 0.5): the 95 % interval is wider than the range, clipped to it
    assert not iv["c"]["identified"] and iv["c"]["clipped"] == ["low", "high"]
    assert (iv["c"]["low95"], iv["c"]["high95"]) == (-1.0, 1.0)


def test_fewer_rows_than_parameters_identify_nothing_alone():
    # two rows, three parameters: no parameter's own direction is in the row space
    J = np.array([[3.0, 1.0, 0.0], [0.0, 2.0, 5.0]])
    rank_, iv = linear_intervals(J, FACTORS, {"a": 1.0, "b": 15.0, "c": 0.0})
    assert rank_ == 2
    for f in FACTORS:
        assert not iv[f.name]["identified"] and iv[f.name]["sd"] is None
        assert (iv[f.name]["low95"], iv[f.name]["high95"]) == (f.low, f.high)


def test_a_parameter_the_data_do_not_see_gets_no_sd():
    # before: pinv gave a zero derivative sd 0 ("identified" with a point interval)
    J = 4 * np.array([[2.0, 1.0, 0.0], [1.0, 3.0, 0.0], [0.5, 0.5, 0.0]])
    _, iv = linear_intervals(J, FACTORS, {"a": 1.0, "b": 15.0, "c": 0.3})
    assert iv["a"]["identified"] and iv["b"]["identified"]
    assert iv["c"]["sd"] is None and not iv["c"]["identified"] and iv["c"]["low95"] == -1.0


def test_interval_clipped_at_a_bound_keeps_the_inner_side():
    J = np.array([[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 4.0]])
    _, iv = linear_intervals(J, FACTORS, {"a": 0.05, "b": 15.0, "c": 0.0})
    a = iv["a"]
    assert a["clipped"] == ["low"] and a["low95"] == 0.0
    assert a["high95"] == pytest.approx(0.05 + 1.959963984540054 * a["sd"])


def test_interval_coverage_by_simulation():
    # y = J x + e, e ~ N(0, 1): the linearised 95 % interval of an identified parameter covers the
    # truth 95 % of the time (exact here: the model is linear)
    rng = np.random.default_rng(7)
    J = rng.normal(size=(6, 3)) * 3
    truth = np.array([0.1, -0.2, 0.05])  # coded, well inside the box
    n, hits = 2000, np.zeros(3)
    for _ in range(n):
        y = J @ truth + rng.normal(size=6)
        x = np.linalg.lstsq(J, y, rcond=None)[0]
        params = {f.name: f.center + x[k] * f.half_range for k, f in enumerate(FACTORS)}
        _, iv = linear_intervals(J, FACTORS, params)
        for k, f in enumerate(FACTORS):
            t = f.center + truth[k] * f.half_range
            hits[k] += iv[f.name]["low95"] <= t <= iv[f.name]["high95"]
    assert all(_mc_ok(h, n, 0.95) for h in hits), hits / n


# ------------------------------------------------------------------ the effect screen
def _screen_fit(J, r):
    rows = [{"z": -float(v)} for v in r]  # rank reads r = (measured - model) / sigma = -z
    return ModelFit(rows=rows, cal_rows=list(range(len(r))), jacobian=J, free=np.ones(J.shape[1], bool))


def _sig(g, name="e", switch=False):
    eff = SimpleNamespace(description=name, signature=name)
    return {name: {"effect": eff, "probes": {} if switch else {f"{name}.k": 1.0}, "switch": switch,
                   "columns": [(f"{name}.k", np.asarray(g, float))]}}


def test_rank_a_signature_the_parameters_absorb_scores_nothing():
    J = np.array([[1.0], [1.0], [1.0], [1.0]])
    r = np.array([0.5, 0.5, 0.5, 0.5]) + np.array([0.3, -0.3, 0.1, -0.1])
    e = rank(_screen_fit(J, r), _sig([2.0, 2.0, 2.0, 2.0]))[0]  # parallel to J's column
    assert abs(e["score"]) < 1e-12 and e["z"] == 0.0


def test_rank_recovers_strength_and_score():
    J = np.array([[1.0], [1.0], [1.0], [1.0]])
    g = np.array([1.0, -1.0, 1.0, -1.0])  # orthogonal to J
    r = 1.5 * g + 0.7  # + a part the parameter absorbs
    e = rank(_screen_fit(J, r), _sig(g))[0]
    assert e["strength"]["e.k"] == pytest.approx(1.5)
    assert e["score"] == pytest.approx(1.5 ** 2 * 4)  # all of r_perp
    assert e["z"] == pytest.approx(1.5 * 2) and e["delta_aic"] == pytest.approx(-9.0 + 2)
    # the opposite sign: an effect is switched on, never below off: no strength, no score
    e = rank(_screen_fit(J, -r), _sig(g))[0]
    assert e["strength"]["e.k"] == 0.0 and e["score"] == pytest.approx(0.0, abs=1e-12) and e["z"] < 0


def test_rank_flags_a_strength_beyond_the_effect_range():
    J = np.ones((4, 1))
    g = np.array([1.0, -1.0, 1.0, -1.0])
    sig = _sig(g)
    sig["e"]["highs"] = {"e.k": 2.0}
    e = rank(_screen_fit(J, 5 * g), sig)[0]
    assert e["strength"]["e.k"] == pytest.approx(5.0)
    assert e["beyond_range"] == ["e.k = 5 is above the top of its range (2): the linear screen extrapolates; "
                                 "the refit, inside the range, decides"]
    assert rank(_screen_fit(J, 1.5 * g), sig)[0]["beyond_range"] == []


def test_rank_z_is_standard_normal_for_an_independent_signature():
    # under the null with a signature independent of the residual's noise, z ~ N(0, 1)
    rng = np.random.default_rng(3)
    J = rng.normal(size=(5, 2))
    g = rng.normal(size=5)
    zs = np.array([rank(_screen_fit(J, rng.normal(size=5)), _sig(g))[0]["z"] for _ in range(3000)])
    n = len(zs)
    assert abs(zs.mean()) < 3 / np.sqrt(n) and abs(zs.std() - 1) < 3 / np.sqrt(2 * n)
    assert _mc_ok(int(np.sum(zs >= 2)), n, 0.02275)


def _null_z(baseline_shared, n, rng):
    """z of one candidate under the null in the loop's DEM layout: 4 condition sets of one row
    each, 5 seeds, a run's scatter tau = 2 (the band of a mean 0.89) against a reading sigma 0.5,
    two parameters; the probe's run with a seed correlates 0.5 with the baseline's run with the
    same seed (common random numbers). The residual's model value is the mean of the verification
    runs; the signature's baseline is those same runs (``baseline_shared``, the construction before
    2026-12-20) or runs at other seeds (model.signature_seeds)."""
    n_sets, n_seeds, tau, sig_m, rho = 4, 5, 2.0, 0.5, 0.5
    total = np.full(n_sets, np.sqrt(sig_m ** 2 + tau ** 2 / n_seeds))
    J = np.array([[1.0, 0.2], [0.8, -0.5], [0.3, 1.0], [-0.4, 0.6]]) / total[:, None]
    delta = np.array([1.0, 2.0, -0.5, 0.3])  # the effect's true signature at its probe
    zs = np.empty(n)
    for k in range(n):
        eps_v = rng.normal(size=(n_sets, n_seeds))
        meas = sig_m * rng.normal(size=n_sets)  # about a true value 0
        r = (meas - tau * eps_v.mean(axis=1)) / total
        eps_b = eps_v if baseline_shared else rng.normal(size=(n_sets, n_seeds))
        base = tau * eps_b
        probe = delta[:, None] + tau * (rho * eps_b + np.sqrt(1 - rho ** 2) * rng.normal(size=(n_sets, n_seeds)))
        g = signature_column(probe, base, range(n_sets), total)
        zs[k] = rank(_screen_fit(J, r), _sig(g))[0]["z"]
    return zs


def test_signature_on_its_own_seeds_gives_an_unbiased_z():
    # issue 18, item 1: with the verification runs as the signature's baseline z is biased upward
    # under the null; with a baseline on other seeds z ~ N(0, 1)
    n = 4000
    zs = _null_z(False, n, np.random.default_rng(21))
    assert abs(zs.mean()) < 3 / np.sqrt(n) and abs(zs.std() - 1) < 3 / np.sqrt(2 * n)
    assert _mc_ok(int(np.sum(zs >= 2)), n, 0.02275)
    old = _null_z(True, n, np.random.default_rng(21))
    assert old.mean() > 10 / np.sqrt(n)  # the bias this construction removes is far beyond MC error


# ------------------------------------------------------------------ trends
def test_weighted_slope_matches_statsmodels_wls():
    rng = np.random.default_rng(1)
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    s = np.array([0.5, 1.0, 2.0, 1.0, 0.5])
    y = 0.3 + 2.0 * x + rng.normal(size=5) * s
    b, se, p = weighted_slope(x, y, s)
    ref = sm.WLS(y, sm.add_constant(x), weights=1 / s ** 2).fit()
    assert b == pytest.approx(ref.params[1], rel=1e-10) and se == pytest.approx(ref.bse[1], rel=1e-10)
    assert p == pytest.approx(ref.pvalues[1], rel=1e-8)


def _trend_fit(x, resid, sigma, role="calibrate"):
    return ModelFit(rows=[{"test": "repose", "role": role, "conditions": {"experiments.repose.sample.mass": float(m)},
                           "residual": float(e), "total_sigma": float(s)} for m, e, s in zip(x, resid, sigma)])


def test_trends_false_alarm_rate_at_nominal():
    # five rows, unequal sigmas, no trend: the sign fires at its nominal rate
    rng = np.random.default_rng(11)
    x = np.array([0.1, 0.15, 0.2, 0.25, 0.3])
    s = np.array([0.4, 1.0, 2.5, 1.0, 0.4])
    n, alpha = 4000, 0.05
    hits = sum(bool(trends(_trend_fit(x, rng.normal(size=5) * s, s), alpha)) for _ in range(n))
    assert _mc_ok(hits, n, alpha), hits / n


def test_trends_finds_a_slope_and_keeps_roles_apart():
    x = np.array([0.1, 0.2, 0.3, 0.4, 0.5])
    s = np.full(5, 0.1)
    found = trends(_trend_fit(x, 10.0 * x + np.array([0.05, -0.05, 0.0, 0.05, -0.05]), s))
    assert len(found) == 1 and found[0]["role"] == "calibrate" and found[0]["slope"] == pytest.approx(10.0, rel=0.05)
    # two calibrate and two validate rows: neither role has 3 distinct values, so no trend is read
    rows = _trend_fit(x[:2], 10 * x[:2], s[:2]).rows + _trend_fit(x[2:4], 10 * x[2:4], s[2:4], "validate").rows
    assert trends(ModelFit(rows=rows)) == []


# ------------------------------------------------------------------ incompatible and unreachable
class _Linear:
    """A stand-in surrogate: y = a + b . x (coded x)."""

    def __init__(self, a, b):
        self.a, self.b = float(a), np.asarray(b, float)

    def predict(self, X):
        return self.a + np.atleast_2d(X) @ self.b


def _two_test_fit(values, slopes, tests, sigma=1.0, factors=FACTORS[:2]):
    ms = [SimpleNamespace(value=float(v), test=t, line=3 + i) for i, (v, t) in enumerate(zip(values, tests))]
    surs = [_Linear(0.0, b) for b in slopes]
    J = np.array(slopes, float) / sigma
    return ModelFit(rows=[{"total_sigma": sigma} for _ in ms], measurements=ms, surrogates=surs,
                    row_set=list(range(len(ms))), cal_rows=list(range(len(ms))), factors=factors, jacobian=J)


def _fewer_starts(monkeypatch):
    # the stand-ins are linear (one minimum): two starts find it
    from surrogate_cal.chain import search

    real = search.slsqp_multistart
    monkeypatch.setattr(search, "slsqp_multistart", lambda p, t, k, starts, seed: real(p, t, k, 2, seed))


def test_incompatible_null_rate_uses_the_rank_of_each_test(monkeypatch):
    # test A sees only parameter a, test B both: the separate fits move 1 + 2 directions, the joint
    # fit 2, so the difference is chi-square on 1 degree of freedom (the old k (T - 1) = 2 made the
    # sign fire at a third of its nominal rate)
    _fewer_starts(monkeypatch)
    rng = np.random.default_rng(5)
    slopes = [[8.0, 0.0], [6.0, 0.0], [5.0, 4.0], [-3.0, 7.0], [4.0, -6.0]]
    tests = ["A", "A", "B", "B", "B"]
    n, alpha, hits = 400, 0.1, 0
    for _ in range(n):
        fit = _two_test_fit(rng.normal(size=5), slopes, tests)
        hits += bool(incompatible(fit, alpha))
    assert _mc_ok(hits, n, alpha), hits / n


def test_incompatible_names_the_parameter_the_tests_fight_over(monkeypatch):
    _fewer_starts(monkeypatch)
    slopes = [[8.0, 0.0], [6.0, 1.0], [5.0, 4.0], [4.0, 7.0], [5.0, -6.0]]
    truth_a, truth_b = np.array([0.5, 0.0]), np.array([-0.5, 0.0])  # the tests want a apart
    values = [np.dot(s, truth_a if t == "A" else truth_b) for s, t in zip(slopes, "AABBB")]
    signs = incompatible(_two_test_fit(values, slopes, list("AABBB")))
    assert len(signs) == 1 and "most for a: A wants 1.5, B wants 0.5" in signs[0]


def test_incompatible_is_silent_when_no_test_sees_a_direction_the_others_miss(monkeypatch):
    # each test sees one parameter only: 1 + 1 - 2 = 0 degrees of freedom: they cannot conflict
    _fewer_starts(monkeypatch)
    fit = _two_test_fit([3.0, -2.0, 5.0, 1.0], [[8.0, 0.0], [6.0, 0.0], [0.0, 5.0], [0.0, 4.0]], list("AABB"))
    assert incompatible(fit) == []
    assert discrepancy._rank(fit.jacobian) == 2


def test_unreachable_names_the_side():
    fit = _two_test_fit([5.0, 30.0, -30.0], [[8.0, 0.0], [6.0, 1.0], [5.0, 4.0]], list("AAB"))
    out = unreachable(fit)
    assert len(out) == 2
    assert out[0].startswith("line 4 (A): measured 30 lies above everything the model reaches")
    assert out[1].startswith("line 5 (B): measured -30 lies below")


def test_rank_leaves_out_a_candidate_whose_probe_could_not_be_run():
    J = np.ones((4, 1))
    g = np.array([1.0, -1.0, 1.0, -1.0])
    sigs = {**_sig(g, "a"), **_sig(g, "b")}
    sigs["b"]["failed"] = "b cannot be screened: every run of its probe failed"
    assert [e["name"] for e in rank(_screen_fit(J, 2 * g), sigs)] == ["a"]
