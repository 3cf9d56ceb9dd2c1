"""Noise-aware verification (surrogate_cal.chain.verification): the decision "met" / "not met" /
"undecided" from DEM runs with seeds added look by look, checked by simulation at its stated error
rates in the layouts the tool meets (two targets, the fast preset's run scatter: repose 2.9 deg
against a target std of 2.2, sliding 0.4 against 0.3), the truth at the worst place for each error
(just outside the band for a wrong "met", just inside for a wrong "not met")."""

import numpy as np
import pytest

from core.errors import ConfigError
from core.validation import validate_model
from surrogate_cal.chain.verification import (VerificationSettings, judge, looks, seed_list,
                                              verify_sequential)

TARGETS = {"repose": (27.0, 2.2), "sliding": (15.6, 0.3)}
SCATTER = {"repose": 2.9, "sliding": 0.4}
N_SIM = 3000


def _runner(mu, sd, rng, fail_every=0):
    count = [0]

    def run(seeds):
        out = {}
        for name in mu:
            vals = list(rng.normal(mu[name], sd[name], len(seeds)))
            if fail_every:
                vals = [None if (count[0] + i) % fail_every == 0 else v for i, v in enumerate(vals)]
            out[name] = vals
        count[0] += len(seeds)
        return out
    return run


def _rates(mu, settings, seed, sd=SCATTER, n=N_SIM):
    rng = np.random.default_rng(seed)
    got = {"met": 0, "not met": 0, "undecided": 0}
    seeds_used = []
    for _ in range(n):
        v = verify_sequential(_runner(mu, sd, rng), TARGETS, settings, [101, 102, 103])
        got[v["decision"]] += 1
        seeds_used.append(len(v["seeds"]))
    return {k: c / n for k, c in got.items()}, float(np.mean(seeds_used))


def _mc(p, n=N_SIM):
    return 3 * np.sqrt(p * (1 - p) / n)


def test_looks_and_seeds():
    assert looks(3, 12, 1.5) == [3, 5, 8, 12]
    assert looks(2, 2, 1.5) == [2]
    assert seed_list([101, 102, 103], 6) == [101, 102, 103, 104, 105, 106]
    assert seed_list([5, 1], 3) == [5, 1, 6]


@pytest.mark.parametrize("side", [+1, -1])
def test_a_mean_just_outside_the_band_is_rarely_called_met(side):
    """The worst case for a wrong "met": repose's mean just beyond its band (2 x 2.2 deg), sliding
    on its target. P(met) <= alpha (5 %) plus three Monte Carlo sd."""
    s = VerificationSettings()
    mu = {"repose": 27.0 + side * (4.4 + 1e-6), "sliding": 15.6}
    rates, _ = _rates(mu, s, seed=1 if side > 0 else 2)
    assert rates["met"] <= s.alpha + _mc(s.alpha)


def test_means_just_inside_their_bands_are_rarely_called_not_met():
    """The worst case for a wrong "not met": both means just inside their bands. P(not met) <=
    alpha plus three Monte Carlo sd."""
    s = VerificationSettings()
    mu = {"repose": 27.0 + 4.4 - 1e-6, "sliding": 15.6 - 0.6 + 1e-6}
    rates, _ = _rates(mu, s, seed=3)
    assert rates["not met"] <= s.alpha + _mc(s.alpha)


def test_on_target_with_small_scatter_it_decides_met_at_the_first_look():
    """Scatter a tenth of the band: at 3 runs the interval's half-width is t(0.0125, 2 dof) s /
    sqrt(3) = 3.6 s, inside the band unless the sample sd s exceeds about 2.6 run sd, which with 2
    degrees of freedom has P = exp(-2.6^2) = 0.12 % per target: about 0.25 % of verifications take
    a second look (2 more seeds), all end "met"."""
    s = VerificationSettings()
    mu = {"repose": 27.0, "sliding": 15.6}
    rates, seeds = _rates(mu, s, seed=4, sd={"repose": 0.44, "sliding": 0.06}, n=500)
    assert rates["met"] == 1.0 and 3.0 <= seeds <= 3.0 + 2 * 0.01  # at most 1 % with a second look


def test_far_off_target_it_decides_not_met():
    s = VerificationSettings()
    mu = {"repose": 27.0, "sliding": 15.6 + 3.0}  # sliding 10 target sd off, 7.5 run sd
    rates, seeds = _rates(mu, s, seed=5, n=500)
    assert rates["not met"] >= 0.99 and seeds <= 5


def test_failed_runs_do_not_count_and_fixed_seeds_take_one_look():
    s = VerificationSettings()
    rng = np.random.default_rng(6)
    v = verify_sequential(_runner({"repose": 27.0, "sliding": 15.6}, SCATTER, rng, fail_every=3), TARGETS, s,
                          [1, 2, 3])
    assert all(r["n"] < len(v["seeds"]) for r in v["targets"].values())  # every third run failed
    assert v["values"]["repose"].count(None) == len(v["seeds"]) // 3 + (len(v["seeds"]) % 3 > 0)
    one = verify_sequential(_runner({"repose": 27.0, "sliding": 15.6}, SCATTER, rng), TARGETS, s, [1, 2, 3, 4],
                            fixed=True)
    assert one["seeds"] == [1, 2, 3, 4] and len(one["looks"]) == 1
    # fewer than two values: nothing can be said
    lone = judge({"repose": [27.0], "sliding": [None, 15.6]}, TARGETS, s, 1)
    assert lone["decision"] == "undecided" and lone["targets"]["sliding"]["n"] == 1


def test_undecided_at_the_cap_says_so():
    """Repose on the edge of its band with its real scatter: often neither side is shown by 12
    runs; the result says it stopped at the cap."""
    s = VerificationSettings()
    rng = np.random.default_rng(7)
    caps = [verify_sequential(_runner({"repose": 27.0 + 4.4, "sliding": 15.6}, SCATTER, rng), TARGETS, s,
                              [101, 102, 103]) for _ in range(50)]
    capped = [v for v in caps if v["capped"]]
    assert capped and all(len(v["seeds"]) == 12 and v["decision"] == "undecided" for v in capped)


def test_settings_are_checked():
    with pytest.raises(ConfigError, match=r"min_seeds must be <= max_seeds"):
        validate_model(VerificationSettings, {"min_seeds": 9, "max_seeds": 4}, "calibration.verification")
    with pytest.raises(ConfigError, match=r"alpha"):
        validate_model(VerificationSettings, {"alpha": 0.7}, "calibration.verification")
