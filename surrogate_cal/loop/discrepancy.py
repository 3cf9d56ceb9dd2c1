"""Where does a calibrated model fail? Failure signs of a `model_fit.fit_model` result, each in words.

- **outliers**: measurements whose standardised residual z = (model - measured) / sqrt(sigma^2 +
  band^2) is beyond 3;
- **trends**: within one test and role (calibrate or validate rows), the residual against a
  condition with at least 3 distinct values: a weighted straight line (weights 1 / total sigma^2)
  whose slope differs from 0 (t test, p < 0.01): the model misses how the measurement changes
  with that condition;
- **unreachable**: a measurement that no parameter set inside the ranges can reach on its own
  (the best |z| over the whole box, from its surrogate, stays above 2);
- **at a bound**: a fitted parameter on a bound of its range (the data would move it further: the
  range is too narrow, or the model lacks an effect that the parameter stands in for);
- **incompatible tests**: calibrated one test at a time, the tests pull the parameters to places
  that fit jointly much worse (chi-square of the joint fit minus the sum of the separate ones,
  p < 0.01, on sum over tests of the parameter directions each test alone pins down minus those
  the joint fit does), with the parameters each test wants.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy import stats

if TYPE_CHECKING:
    from surrogate_cal.loop.results import ModelFit


def overall(fit: "ModelFit") -> str:
    c, dof, p = fit.chi2, fit.dof, fit.p_value
    if fit.fit_dof <= 0 or dof <= 0:
        return (f"chi-square {c:.2f} with {fit.n_calibrate} calibration rows and {fit.n_parameters} parameters: "
                "no degrees of freedom left, the data cannot test this model (add conditions or tests)")
    verdict = ("consistent with the measurement uncertainties" if p >= 0.01 else
               "the model does not fit the measurements within their uncertainties")
    return (f"chi-square per degree of freedom {c / dof:.2f} ({c:.1f} / {dof:.2f} effective degrees of freedom, "
            f"p = {p:.2g}): {verdict}")


def outliers(fit: "ModelFit", limit: float = 3.0) -> list[str]:
    out = []
    for r in fit.rows:
        if abs(r["z"]) > limit:
            cond = ", ".join(f"{k.split('.')[-1]} = {v:g}" if isinstance(v, float) else f"{k.split('.')[-1]} = {v}"
                             for k, v in r["conditions"].items()) or "the config's conditions"
            out.append(f"line {r['line']} ({r['test']}, {cond}, {r['role']}): model {r['model']:.3g} vs measured "
                       f"{r['measured']:.3g} (z = {r['z']:+.1f})")
    return out


def weighted_slope(x, y, sigma) -> tuple[float, float, float]:
    """Weighted least-squares line y = a + b x (weights 1 / sigma^2): (b, its standard error, the
    two-sided t-test p-value of b = 0 on n - 2 degrees of freedom, the scale estimated from the
    scatter about the line). NaN p-value with fewer than 3 points or distinct x values."""
    x, y, w = np.asarray(x, float), np.asarray(y, float), 1.0 / np.asarray(sigma, float)
    n = len(x)
    if n < 3 or len(np.unique(x)) < 2:
        return float("nan"), float("nan"), float("nan")
    A = np.column_stack([w, w * x])
    coef, *_ = np.linalg.lstsq(A, w * y, rcond=None)
    resid = w * y - A @ coef
    s2 = float(resid @ resid) / (n - 2)
    cov = s2 * np.linalg.inv(A.T @ A)
    se = float(np.sqrt(cov[1, 1]))
    if se == 0.0:
        return float(coef[1]), 0.0, 0.0 if coef[1] != 0 else 1.0
    t = float(coef[1]) / se
    return float(coef[1]), se, float(2.0 * stats.t.sf(abs(t), n - 2))


def trends(fit: "ModelFit", alpha: float = 0.01) -> list[dict]:
    """Per test, role (calibrate, validate) and condition with >= 3 distinct values: the weighted
    slope of the residual (model - measured, weights 1 / total sigma^2) against the condition,
    t test. Calibrate and validate rows are not mixed: the fit has shrunk the first, not the second."""
    found = []
    rows = fit.rows
    for test in sorted({r["test"] for r in rows}):
        for role in ("calibrate", "validate"):
            sub = [r for r in rows if r["test"] == test and r["role"] == role]
            keys = sorted({k for r in sub for k in r["conditions"]})
            for k in keys:
                pts = [r for r in sub if isinstance(r["conditions"].get(k), (int, float))
                       and not isinstance(r["conditions"].get(k), bool)]
                xs = np.array([r["conditions"][k] for r in pts], float)
                if len(np.unique(xs)) < 3:
                    continue
                slope, se, p = weighted_slope(xs, [r["residual"] for r in pts], [r["total_sigma"] for r in pts])
                if p < alpha:
                    unit = k.split(".")[-1]
                    found.append({"test": test, "role": role, "condition": k, "slope": slope, "se": se, "p": p,
                                  "text": f"{test} ({role} rows): the residual changes with {unit} (slope "
                                          f"{slope:+.3g} +- {se:.2g} per unit of {unit}, p = {p:.2g}): the model "
                                          f"misses how the measurement depends on it"})
    return found


def unreachable(fit: "ModelFit", limit: float = 2.0, n: int = 2048) -> list[str]:
    from scipy.stats import qmc

    k = len(fit.factors)
    C = 2 * qmc.Sobol(d=k, scramble=True, seed=0).random(n) - 1
    out = []
    preds = [s.predict(C) for s in fit.surrogates]
    for i, m in enumerate(fit.measurements):
        p = preds[fit.row_set[i]]
        z = np.abs(p - m.value) / fit.rows[i]["total_sigma"]
        if z.min() > limit:
            side = "above" if m.value > p.max() else "below"
            out.append(f"line {m.line} ({m.test}): measured {m.value:.3g} lies {side} everything the model reaches "
                       f"inside the parameter ranges ({p.min():.3g} to {p.max():.3g}); no friction setting can "
                       "produce it")
    return out


def at_bound(fit: "ModelFit") -> list[str]:
    """The parameters the fit left on a bound: the same mask (``fit.free``) by which the
    chi-square's reference counts them as fitting nothing (surrogate_cal.loop.goodness)."""
    out = []
    for f, free, x in zip(fit.factors, fit.free, fit.x_hat):
        if free:
            continue
        iv = fit.intervals[f.name]
        lo, hi = iv["range"]
        out.append(f"{f.name} = {iv['value']:.4g} sits on the {'upper' if x > 0 else 'lower'} bound of its range "
                   f"[{lo:.4g}, {hi:.4g}]: the data would move it further (the range is too narrow, or the model "
                   "lacks an effect it stands in for)")
    return out


def _rank(J: np.ndarray) -> int:
    """The number of parameter directions the rows of ``J`` tell apart (`model_fit.seen_directions`,
    as the intervals count them)."""
    from surrogate_cal.loop.model_fit import seen_directions

    return len(seen_directions(J)[0])


def incompatible(fit: "ModelFit", alpha: float = 0.01) -> list[str]:
    """Calibrate each test alone on the surrogates; compare with the joint fit."""
    from surrogate_cal.design.doe import to_actual
    from surrogate_cal.chain.search import slsqp_multistart

    ms, surs, row_set = fit.measurements, fit.surrogates, fit.row_set
    tests = sorted({ms[i].test for i in fit.cal_rows})
    if len(tests) < 2:
        return []
    k = len(fit.factors)

    def solve(rows):
        preds = {str(i): (lambda X, _s=surs[row_set[i]]: _s.predict(X)) for i in rows}
        tg = {str(i): (ms[i].value, fit.rows[i]["total_sigma"]) for i in rows}
        best = min(slsqp_multistart(preds, tg, k, 20, 0), key=lambda c: c.misfit)
        return best.misfit, best.coded

    joint, _ = solve(fit.cal_rows)
    sep, where = 0.0, {}
    for t in tests:
        c, x = solve([i for i in fit.cal_rows if ms[i].test == t])
        sep += c
        where[t] = dict(zip([f.name for f in fit.factors], to_actual(x[None, :], fit.factors)[0]))
    # the separate fits move sum_t rank(J_t) parameter directions, the joint fit rank(J): the
    # difference is chi-square with that many degrees of freedom (k (T - 1) only when every test
    # alone pins down all k parameters)
    J = fit.jacobian
    pos = {row: n for n, row in enumerate(fit.cal_rows)}
    dof = sum(_rank(J[[pos[i] for i in fit.cal_rows if ms[i].test == t]]) for t in tests) - _rank(J)
    if dof <= 0:  # no test sees a direction the others do not: they cannot pull apart
        return []
    delta = joint - sep
    p = float(stats.chi2.sf(delta, dof))
    if p >= alpha:
        return []
    diffs = []
    for name in where[tests[0]]:
        vals = [where[t][name] for t in tests]
        diffs.append((max(vals) - min(vals), name))
    name = max(diffs)[1]
    wants = ", ".join(f"{t} wants {where[t][name]:.3g}" for t in tests)
    return [f"the tests pull the parameters apart: fitted alone they reach chi-square {sep:.1f}, jointly {joint:.1f} "
            f"(p = {p:.2g}); most for {name}: {wants}"]


def failure_signs(fit: "ModelFit") -> dict:
    return {"overall": overall(fit), "outliers": outliers(fit), "trends": trends(fit),
            "unreachable": unreachable(fit), "at_bound": at_bound(fit), "incompatible": incompatible(fit)}
