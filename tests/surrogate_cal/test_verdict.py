"""The loop's verdict in words (surrogate_cal.loop.diagnose.explain) and the at-a-bound failure sign, on
hand-made fits: each branch of the decision (needed, cannot decide, not needed, unexplained)."""

from surrogate_cal.loop.diagnose import explain
from surrogate_cal.loop.discrepancy import at_bound
from surrogate_cal.loop.results import ModelFit


def _fit(p_value, chi2=9.9, n_parameters=2, fit_dof=2):
    rows = [{"line": 3 + i, "test": "repose", "conditions": {"experiments.repose.sample.mass": m}}
            for i, m in enumerate((0.2, 0.3))]
    return ModelFit(fit_dof=fit_dof, p_value=p_value, chi2=chi2, n_parameters=n_parameters, n_calibrate=2,
                    chi2_per_dof=chi2 / max(fit_dof, 1), rows=rows, cal_rows=[0, 1])


def _cand(z, delta_aic, score=8.0, name="cohesion"):
    return {"name": name, "z": z, "delta_aic": delta_aic, "score": score, "fraction": 0.8, "carried_by": [1, 0],
            "description": "particle-particle cohesion", "signature_text": "steeper heaps",
            "signature_perp": [1.0, 0.0]}


def _conf(aic, name="cohesion"):
    return {"name": name, "aic": aic, "chi2_per_dof": 0.7}


def test_strong_evidence_names_the_winner():
    v = explain(_fit(0.001), [_cand(3.4, -9.0)], [_conf(6.0)])
    assert v["winner"] == "cohesion" and v["needed"] and not v["undecided"]
    assert v["text"][0].startswith("Missing effect: cohesion")


def test_consistent_fit_with_a_better_but_weak_candidate_cannot_decide():
    # p >= 0.01, the candidate lowers the AIC (screen and refit), z < 3: "cannot decide", the rows named
    v = explain(_fit(0.035), [_cand(2.95, -6.7)], [_conf(8.0)])
    assert v["winner"] is None and not v["needed"] and v["undecided"]
    t = v["text"][0]
    assert t.startswith("The data cannot decide whether cohesion is missing") and "z = 2.95" in t
    assert "AIC 13.9 -> 8.0" in t and "line 4 (repose, mass 0.3); line 3 (repose, mass 0.2)" in t


def test_a_refit_that_does_not_lower_the_aic_is_not_undecided():
    v = explain(_fit(0.2), [_cand(2.5, -4.0)], [_conf(14.5)])
    assert not v["undecided"] and v["text"][0].startswith("No candidate effect is needed")
    v = explain(_fit(0.2), [_cand(0.5, -0.2, score=0.2)], [])
    assert not v["undecided"] and "z = 0.50" in v["text"][0]


def test_a_poor_fit_no_candidate_explains():
    v = explain(_fit(0.001), [_cand(2.0, -2.5)], [_conf(12.0)])
    assert v["winner"] is None and not v["undecided"]
    assert v["text"][0].startswith("The model misses something")


def test_at_bound_names_the_parameter_and_the_side():
    from types import SimpleNamespace

    fit = ModelFit(intervals={"a": {"value": 0.7, "range": [0.3, 0.7]}, "b": {"value": 0.3, "range": [0.3, 0.6]},
                              "c": {"value": 0.45, "range": [0.3, 0.6]}},
                   factors=[SimpleNamespace(name=n) for n in "abc"], x_hat=[1.0, -1.0, 0.0], free=[False, False, True])
    signs = at_bound(fit)
    assert len(signs) == 2
    assert signs[0].startswith("a = 0.7 sits on the upper bound of its range [0.3, 0.7]")
    assert signs[1].startswith("b = 0.3 sits on the lower bound")


def test_no_degrees_of_freedom_cannot_test_the_model():
    fit = _fit(1.0, chi2=0.0, fit_dof=0)
    v = explain(fit, [_cand(0.0, 2.0, score=0.0)], [])
    assert v["winner"] is None and not v["needed"] and v["undecided"]
    assert v["text"][0].startswith("The data cannot test this model: 2 calibration rows and 2 parameters")
