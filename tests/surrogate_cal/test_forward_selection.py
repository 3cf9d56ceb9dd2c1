"""Model building by forward selection (surrogate_cal.loop.forward) on a linear stand-in of the loop
(no DEM, no surrogates): rows in units of their sigma, a response J theta + sum of the effects'
strengths times their signatures + N(0, 1) noise, fits by bounded least squares (strengths >= 0).
The signatures the screen sees are measured with their own noise (independent runs, as
model.signature_seeds). Checked: each branch of the building on hand-made data, and by simulation
in the loop's layouts the false-alarm rate of "effect needed" with every candidate offered, the
power against a known effect size, and the recovery of two effects acting together. The rates
are in docs/model_loop.md."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import lsq_linear
from scipy.stats import chi2 as chi2_dist
from scipy.stats import norm

from surrogate_cal.loop.diagnose import Z_NEEDED, rank
from surrogate_cal.loop.forward import select_effects, to_confirm, verdict_text
from surrogate_cal.loop.results import ModelFit


class World:
    """One layout: J (rows x parameters), bounds of the parameters (coded), candidate signatures
    (rows, at unit strength) and the noise of a measured signature."""

    def __init__(self, J, signatures, sig_noise=0.3, lower=None, upper=None):
        self.J = np.asarray(J, float)
        self.G = {k: np.asarray(v, float) for k, v in signatures.items()}
        self.sig_noise = sig_noise
        k = self.J.shape[1]
        self.lower = np.full(k, -np.inf) if lower is None else np.asarray(lower, float)
        self.upper = np.full(k, np.inf) if upper is None else np.asarray(upper, float)

    def data(self, rng, theta, strengths=None):
        y = self.J @ theta + rng.normal(size=self.J.shape[0])
        for e, s in (strengths or {}).items():
            y = y + s * self.G[e]
        return y

    def fit(self, y, effects=()):
        effects = list(effects)
        A = np.column_stack([self.J] + [self.G[e] for e in effects]) if effects else self.J
        lo = np.concatenate([self.lower, np.zeros(len(effects))])
        hi = np.concatenate([self.upper, np.full(len(effects), np.inf)])
        sol = lsq_linear(A, y, bounds=(lo, hi), method="bvls")
        resid = y - A @ sol.x
        n, q = A.shape
        chi2 = float(resid @ resid)
        dof = n - q
        free = (sol.x > lo + 1e-9) & (sol.x < hi - 1e-9)
        rows = [{"z": -float(r), "line": 2 + i, "test": "t", "conditions": {"c": float(i)}}
                for i, r in enumerate(resid)]
        return ModelFit(effects=effects, chi2=chi2, fit_dof=dof, chi2_per_dof=chi2 / dof if dof else np.nan,
                        p_value=float(chi2_dist.sf(chi2, dof)) if dof > 0 else 1.0, n_parameters=q,
                        n_calibrate=n, rows=rows, x_hat=sol.x, cal_rows=list(range(n)), jacobian=A, free=free)

    def screen(self, rng):
        def run(fit, names):
            sigs = {}
            for e in names:
                g = self.G[e] + self.sig_noise * rng.normal(size=self.J.shape[0])
                sigs[e] = {"effect": SimpleNamespace(description=e, signature=f"pattern {e}"),
                           "probes": {f"{e}.k": 1.0}, "columns": [(f"{e}.k", g)]}
            return rank(fit, sigs)
        return run

    def refit(self, y):
        def run(fit, e):
            new = self.fit(y, fit.effects + [e["name"]])
            return {"name": e["name"], "chi2": new.chi2, "chi2_per_dof": new.chi2_per_dof,
                    "p_value": new.p_value, "aic": new.chi2 + 2 * new.n_parameters, "fit": new}
        return run

    def build(self, y, rng, pool=None, confirm_top=1, max_added=3):
        base = self.fit(y)
        return select_effects(base, list(pool or self.G), self.screen(rng), self.refit(y), confirm_top, max_added,
                              addable)  # the library's exclusions (CLASH, below)


def _added(steps):
    return [s["added"] for s in steps if s["added"]]


N_ROWS = 8
C = np.linspace(-1, 1, N_ROWS)
J8 = np.column_stack([np.ones(N_ROWS), C])  # two parameters: a level and a slope in the condition


def _five(J=J8, probe=5.0):
    """The library's six candidate signatures (at their probe strengths; the name is from when it
    had five) with the shapes its effects have against a condition c (a level the parameters
    absorb plus a curvature, a step, ...), each scaled so that its pattern beyond the parameters
    is ``probe`` sigma long; two of them nearly parallel (cohesion and jkr_cohesion: cosine 0.95 on
    8 rows), and cohesion_all (one k on both pairs) the sum of the cohesion and adhesion shapes."""
    n = J.shape[0]
    c = np.linspace(-1, 1, n)
    raw = {"cohesion": 2.0 + c ** 2, "jkr_cohesion": 2.0 + c ** 2 + 0.25 * np.sin(3 * c),
           "adhesion": np.where(c > 0, 1.0, 0.0) + 0.5 * c ** 3, "size_spread": np.cos(5 * c),
           "rolling_type_c": np.sin(7 * c)}
    raw["cohesion_all"] = raw["cohesion"] + raw["adhesion"]
    return {k: probe * v / _perp(J, v) for k, v in raw.items()}


# the library's exclusions (diagnose.not_applicable): cohesion_all sets what cohesion and adhesion set
CLASH = {"cohesion_all": {"cohesion", "adhesion"}, "cohesion": {"cohesion_all"}, "adhesion": {"cohesion_all"}}


def addable(fit, name):
    return not any(name in CLASH.get(o, ()) for o in fit.effects)


def _perp(J, v):
    """The length of v beyond the column space of J."""
    P = np.eye(J.shape[0]) - J @ np.linalg.pinv(J)
    return float(np.linalg.norm(P @ v))


def _at(world, effect, z):
    """The strength (in probes) whose pattern beyond the parameters is z sigma long."""
    return z / _perp(world.J, world.G[effect])


# ------------------------------------------------------------------ the building, branch by branch
def test_a_second_effect_is_added_when_the_first_leaves_the_model_inconsistent():
    w = World(J8, _five(), sig_noise=0.0)
    rng = np.random.default_rng(1)
    y = w.data(rng, np.zeros(2), {"adhesion": _at(w, "adhesion", 12.0), "size_spread": _at(w, "size_spread", 9.0)})
    steps = w.build(y, rng)
    assert sorted(_added(steps)) == ["adhesion", "size_spread"] and steps[-1]["stop"] == "fits"
    assert steps[1]["model"].effects == [steps[0]["added"]]  # the second step starts from the first refit
    text = verdict_text(steps, [], 3)
    assert text[0].startswith("Missing effect:")
    assert any(t.startswith(f"On top of {steps[0]['added']}: Missing effect:") for t in text)
    assert text[-1].startswith("Model built: the model with ") and "fits the measurements" in text[-1]


def test_one_effect_that_fits_stops_the_building():
    w = World(J8, _five(), sig_noise=0.0)
    rng = np.random.default_rng(2)
    y = w.data(rng, np.zeros(2), {"size_spread": _at(w, "size_spread", 8.0)})
    steps = w.build(y, rng)
    assert _added(steps) == ["size_spread"] and len(steps) == 1 and steps[0]["stop"] == "fits"


def test_max_added_stops_and_says_what_is_left():
    w = World(J8, _five(), sig_noise=0.0)
    rng = np.random.default_rng(1)
    y = w.data(rng, np.zeros(2), {"adhesion": _at(w, "adhesion", 12.0), "size_spread": _at(w, "size_spread", 9.0)})
    steps = w.build(y, rng, max_added=1)
    assert len(_added(steps)) == 1 and steps[-1]["stop"] == "max_added"
    last = verdict_text(steps, [], 1)[-1]
    assert "still does not fit" in last and "model.max_added = 1" in last and "It misses most line" in last


def test_what_no_candidate_explains_is_said_with_the_rows_to_measure():
    w = World(J8, _five(), sig_noise=0.0)
    rng = np.random.default_rng(3)
    y = w.data(rng, np.zeros(2), {"adhesion": _at(w, "adhesion", 12.0)})
    y[5] += 6.0  # a misfit at one row that no candidate's pattern carries
    steps = w.build(y, rng)
    assert _added(steps)[0] == "adhesion"
    last = verdict_text(steps, [], 3)[-1]
    assert "still does not fit" in last and "none is needed" in last and "line 7" in last


def test_a_pair_the_data_cannot_tell_apart_is_refitted_both_ways():
    ranked = [{"name": "a", "score": 20.0, "delta_aic": -18.0}, {"name": "b", "score": 19.0, "delta_aic": -17.0},
              {"name": "c", "score": 1.0, "delta_aic": 1.0}]
    assert [e["name"] for e in to_confirm(ranked, 1, None)] == ["a"]
    assert [e["name"] for e in to_confirm(ranked, 1, {"cosine": 0.97})] == ["a", "b"]
    assert to_confirm(ranked, 0, {"cosine": 0.97}) == []  # confirm_top 0: no refits at all
    w = World(J8, _five(), sig_noise=0.0)
    rng = np.random.default_rng(4)
    y = w.data(rng, np.zeros(2), {"jkr_cohesion": _at(w, "jkr_cohesion", 10.0)})
    steps = w.build(y, rng)
    s0 = steps[0]
    assert {c["name"] for c in s0["confirmed"]} >= {"cohesion", "jkr_cohesion"}
    sep = s0["verdict"]["separation"]
    assert sep is not None and sep["cosine"] > 0.9 and sep["expected_z"] > 0 and sep["measurements_for_z"] >= 1
    assert any("cannot tell cohesion from jkr_cohesion" in t or "cannot tell jkr_cohesion from cohesion" in t
               for t in s0["verdict"]["text"])


def test_separation_expected_z_is_the_difference_of_the_fitted_patterns():
    from surrogate_cal.loop.diagnose import separation

    fit = ModelFit(cal_rows=[0, 1, 2])
    a = {"name": "a", "signature_perp": [2.0, 2.0, 0.0]}
    b = {"name": "b", "signature_perp": [2.0, 2.0, 1.0]}
    s = separation(fit, a, b)
    # b fits a's pattern at t = 8/9: a - t b = (2/9, 2/9, -8/9); a fits b's at t = 1: (0, 0, 1)
    assert s["row"] == 2 and s["expected_z"] == pytest.approx(1.0)
    assert s["z_now"] == pytest.approx(np.sqrt(8 / 81 + 64 / 81)) and s["measurements_for_z"] == 9


# ------------------------------------------------------------------ by simulation
def _simulate(world, n, rng, theta, strengths=None):
    out = []
    for _ in range(n):
        y = world.data(rng, theta, strengths)
        out.append(world.build(y, rng))
    return out


LAYOUTS = {
    # the loop's DEM layout: 4 rows (2 tests x 2 masses), 2 friction parameters
    "4 rows, 2 parameters": (World(np.array([[1.0, 0.2], [0.8, -0.5], [0.3, 1.0], [-0.4, 0.6]]),
                                   _five(np.array([[1.0, 0.2], [0.8, -0.5], [0.3, 1.0], [-0.4, 0.6]])),
                                   sig_noise=0.5), np.zeros(2)),
    "8 rows, 2 parameters": (World(J8, _five(), sig_noise=0.3), np.zeros(2)),
    # the truth of the slope at its lower bound: the fit sits there about half of the time
    "8 rows, a parameter at its bound": (World(J8, _five(), sig_noise=0.3, lower=[-np.inf, 0.0]), np.zeros(2)),
}
N_NULL = 1500


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_false_alarm_rate_of_effect_needed_with_every_candidate(layout):
    """Nothing is missing: "effect needed" (any candidate) at most at the Bonferroni bound of six
    one-sided z >= 3 tests (6 x 0.135 % = 0.81 %) plus three Monte Carlo standard errors; each
    candidate's rate of z >= 2 at most its nominal 2.28 % plus 3.5 standard errors (3 for the six
    together); z centred
    on 0 where no parameter sits at a bound (at a bound the residual along the parameter's
    outward direction is one-sided, and a signature with a part along it has a shifted mean,
    -0.40 sd for adhesion in the third layout, while its tail rate stays at nominal)."""
    world, theta = LAYOUTS[layout]
    rng = np.random.default_rng(11)
    runs = _simulate(world, N_NULL, rng, theta)
    needed = sum(bool(_added(s)) for s in runs)
    bound = len(world.G) * 0.00135
    assert needed / N_NULL <= bound + 3 * np.sqrt(bound * (1 - bound) / N_NULL)
    z = np.array([[e["z"] for e in sorted(s[0]["ranked"], key=lambda e: e["name"])] for s in runs])
    p2 = 0.02275
    # one check per candidate: each at the level that keeps this test's own false failure at 0.135 %
    # (one-sided 3 sd) for all of them together (Bonferroni), not at 3 sd each, which with six
    # candidates fails a correct statistic in 0.8 % of layouts (it did at 3.3 sd, 53 of 1500, where
    # 6000 data sets of three other seeds gave 2.05 - 2.85 % for every candidate)
    crit = norm.isf(0.00135 / z.shape[1])
    assert np.all((z >= 2).mean(axis=0) <= p2 + crit * np.sqrt(p2 * (1 - p2) / N_NULL))
    if np.all(np.isinf(world.lower)):
        assert np.all(np.abs(z.mean(axis=0)) < crit / np.sqrt(N_NULL))


def test_power_against_a_known_effect_size():
    """One effect (size_spread) whose pattern beyond the parameters is delta sigma long: it is
    found (the one added first) at about P(N(delta, 1) >= 3), the screen's power."""
    world = World(J8, _five(), sig_noise=0.3)
    rng = np.random.default_rng(5)
    for delta in (3.0, 4.0):
        runs = _simulate(world, 400, rng, np.zeros(2), {"size_spread": _at(world, "size_spread", delta)})
        found = np.mean([(_added(s)[:1] == ["size_spread"]) for s in runs])
        assert abs(found - norm.sf(Z_NEEDED - delta)) <= 3 * np.sqrt(0.25 / 400) + 0.03


def test_two_effects_acting_together_are_both_added():
    """adhesion and size_spread both present, each 6 sigma beyond the parameters: forward selection
    adds both, and nothing else, in at least 90 % of 300 data sets."""
    world = World(J8, _five(), sig_noise=0.3)
    s = {e: _at(world, e, 6.0) for e in ("adhesion", "size_spread")}
    rng = np.random.default_rng(6)
    runs = _simulate(world, 300, rng, np.zeros(2), s)
    both = np.mean([sorted(_added(r)) == ["adhesion", "size_spread"] for r in runs])
    assert both >= 0.9


def test_an_effect_that_sets_what_an_added_one_sets_is_not_offered_after_it():
    """``addable`` (diagnose: `not_applicable`): once cohesion_all (one k on both pairs) is in the
    model, cohesion and adhesion (one pair each) are not screened again; the other candidates are."""
    world = World(J8, _five(), sig_noise=0.05)
    rng = np.random.default_rng(3)
    y = world.data(rng, np.array([1.0, 0.5]), {"cohesion_all": _at(world, "cohesion_all", 8.0),
                                               "size_spread": _at(world, "size_spread", 6.0)})
    steps = world.build(y, rng, max_added=3)
    assert [s["added"] for s in steps][:2] == ["cohesion_all", "size_spread"] or \
        [s["added"] for s in steps][:2] == ["size_spread", "cohesion_all"]
    for s in steps:
        assert all(addable(s["model"], c) for c in s["candidates"])
    after = [s for s in steps if "cohesion_all" in s["model"].effects]
    assert after and all("cohesion" not in s["candidates"] and "adhesion" not in s["candidates"] for s in after)
