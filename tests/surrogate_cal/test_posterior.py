"""The posterior of a model fit on its surrogates (surrogate_cal.loop.posterior), on stand-ins with known
answers: the likelihood against scipy's multivariate normal, the credible intervals' coverage by
simulation, a degenerate pair the data see only as a sum."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

from surrogate_cal.design.doe import Factor
from surrogate_cal.loop.posterior import log_likelihood, sample
from surrogate_cal.loop.results import ModelFit

FACTORS = [Factor("a", 0.0, 2.0), Factor("b", 10.0, 20.0)]


class _Linear:
    """y = c + b . x (coded x), with a constant latent std."""

    def __init__(self, c, b, latent=0.0):
        self.c, self.b, self.latent = float(c), np.asarray(b, float), float(latent)

    def predict(self, X):
        return self.c + np.atleast_2d(X) @ self.b

    def latent_std(self, X):
        return np.full(len(np.atleast_2d(X)), self.latent)

    def mean_and_latent_std(self, X):
        return self.predict(X), self.latent_std(X)


def _fit(values, sigmas, surrogates, row_set, x_hat):
    ms = [SimpleNamespace(value=float(v), sigma=float(s)) for v, s in zip(values, sigmas)]
    return ModelFit(factors=FACTORS, cal_rows=list(range(len(ms))), measurements=ms, surrogates=surrogates,
                    row_set=list(row_set), x_hat=np.asarray(x_hat, float))


def test_likelihood_is_the_correlated_normal_of_each_set():
    # two rows share set 0 (and its latent std), one row is set 1
    surs = [_Linear(1.0, [2.0, -1.0], latent=0.7), _Linear(-0.5, [0.5, 1.5], latent=0.2)]
    values, sigmas, row_set = np.array([1.3, 0.4, 0.9]), np.array([0.3, 0.5, 0.4]), [0, 0, 1]
    X = np.array([[0.1, -0.2], [0.5, 0.3], [-0.7, 0.9]])
    got = log_likelihood(X, surs, row_set, [0, 1, 2], values, sigmas)
    ref = []
    for x in X:
        m0, m1 = surs[0].predict(x)[0], surs[1].predict(x)[0]
        c0 = np.diag(sigmas[:2] ** 2) + 0.7 ** 2
        ref.append(stats.multivariate_normal(np.full(2, m0), c0).logpdf(values[:2])
                   + stats.norm(m1, np.sqrt(sigmas[2] ** 2 + 0.2 ** 2)).logpdf(values[2]))
    ref = np.array(ref)
    np.testing.assert_allclose(got - got[0], ref - ref[0], rtol=1e-10, atol=1e-10)
    assert log_likelihood(np.array([[1.2, 0.0]]), surs, row_set, [0, 1, 2], values, sigmas)[0] == -np.inf


def test_credible_intervals_cover_the_truth_by_simulation():
    # linear model, flat prior, the truth well inside the box: the 95 % credible interval is the
    # 95 % confidence interval, so it covers the truth 95 % of the time
    rng = np.random.default_rng(4)
    B = np.array([[3.0, 0.5], [1.0, 2.5], [-2.0, 1.0], [0.5, -3.0]])
    truth = np.array([0.1, -0.15])
    sig = np.full(4, 0.4)
    n, hits = 200, np.zeros(2)
    for k in range(n):
        y = B @ truth + sig * rng.normal(size=4)
        x_ls = np.linalg.lstsq(B, y, rcond=None)[0]
        fit = _fit(y, sig, [_Linear(0.0, b) for b in B], range(4), np.clip(x_ls, -0.9, 0.9))
        post = sample(fit, steps=500, burn=150, seed=k)["parameters"]
        for j, f in enumerate(FACTORS):
            t = f.center + truth[j] * f.half_range
            hits[j] += post[f.name]["low95"] <= t <= post[f.name]["high95"]
    for h in hits:
        assert abs(h / n - 0.95) <= 3 * np.sqrt(0.95 * 0.05 / n), hits / n


def test_a_pair_seen_only_as_a_sum_is_not_identified():
    surs = [_Linear(0.0, [1.0, 1.0]), _Linear(0.0, [2.0, 2.0])]
    fit = _fit([0.2, 0.4], [0.05, 0.05], surs, [0, 1], [0.1, 0.1])
    post = sample(fit, seed=1)
    a, b = post["parameters"]["a"], post["parameters"]["b"]
    assert not a["identified"] and not b["identified"]
    assert a["high95"] - a["low95"] > 0.5 * 2.0 and b["high95"] - b["low95"] > 0.5 * 10.0
    s = post["samples"]
    coded = (s - np.array([1.0, 15.0])) / np.array([1.0, 5.0])
    assert np.abs(coded.sum(axis=1) - 0.2).max() < 0.25  # the valley a + b = 0.2 (coded), well sampled


def test_same_fit_same_chain():
    surs = [_Linear(0.0, [2.0, 0.5]), _Linear(0.0, [0.3, 1.5])]
    fit = _fit([0.2, -0.3], [0.1, 0.1], surs, [0, 1], [0.0, 0.0])
    a, b = sample(fit, steps=400, burn=100, seed=3), sample(fit, steps=400, burn=100, seed=3)
    np.testing.assert_array_equal(a["samples"], b["samples"])
    assert a["parameters"] == b["parameters"]
    assert pytest.approx(a["effective_samples"]) == b["effective_samples"]
