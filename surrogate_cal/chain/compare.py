"""Which surrogate predicts the DEM best? (``surrogate-cal compare``)

Every configured surrogate (``calibration.surrogates``) is fitted on the same stored design runs
of each design, and measured:

- leave-one-out and k-fold cross-validation: RMSE, Q2 = 1 - PRESS / SS_total, maximum error, and
  the coverage of the 95 % predictive intervals (mean ± 1.96 std of a new run);
- held-out DEM runs (``calibration.validation``: a separate design, e.g. a Latin hypercube, run
  with its own seed): the same errors on runs no surrogate has seen;
- sensitivity: first-order and total Sobol indices over the design region (closed form from the
  PCE, by sampling for the others), beside the ANOVA's order and any ``reference_order`` a design
  gives (e.g. the paper's);
- each surrogate's optimum against the target and its full-DEM verification (verify seeds).
"""

from __future__ import annotations


import numpy as np

from surrogate_cal.chain.calibration import surrogate_spec, target_for
from surrogate_cal.chain.pipeline import design_data, run_values, search_problem, sweep_stage, verify_stage
from surrogate_cal.study import Study
from surrogate_cal.surrogates import make_surrogate

Z95 = 1.959963984540054


def error_metrics(y, mean, sd=None) -> dict:
    """RMSE, maximum absolute error, Q2 (1 - SSE / SS about the mean of y) and, with ``sd``, the
    fraction of y inside mean ± 1.96 sd."""
    y, mean = np.asarray(y, float), np.asarray(mean, float)
    err = y - mean
    sst = float(np.sum((y - y.mean()) ** 2))
    out = {"rmse": float(np.sqrt(np.mean(err ** 2))), "max_error": float(np.max(np.abs(err))),
           "q2": float(1.0 - np.sum(err ** 2) / sst) if sst > 0 else float("nan"), "n": int(y.size)}
    if sd is not None:
        out["coverage95"] = float(np.mean(np.abs(err) <= Z95 * np.asarray(sd, float)))
    return out


def cross_validate(spec: dict, X, y, names, folds: int | None = None, seed: int = 0) -> dict:
    """Out-of-sample predictions (mean, sd) of every run, leaving out one run (``folds=None``) or
    one of ``folds`` shuffled groups at a time. Replicates of a point are left out together, so a
    surrogate is never judged on a point it has seen."""
    X, y = np.asarray(X, float), np.asarray(y, float)
    _, group = np.unique(np.round(X, 12), axis=0, return_inverse=True)
    group = np.asarray(group).ravel()
    ids = np.unique(group)
    if folds is not None:
        perm = np.random.default_rng(seed).permutation(ids)
        fold_of = {g: i % folds for i, g in enumerate(perm)}
        group = np.array([fold_of[g] for g in group])
        ids = np.arange(folds)
    mean, sd = np.empty_like(y), np.empty_like(y)
    for g in ids:
        test = group == g
        if not test.any():
            continue
        s = make_surrogate(spec).fit(X[~test], y[~test], names)
        mean[test], sd[test] = s.predict(X[test], return_std=True)
    return {"mean": mean, "sd": sd, **error_metrics(y, mean, sd)}


def sobol_of(sur, k: int, seed: int = 0) -> dict:
    closed = sur.sobol()
    if closed is not None:
        return {"first": np.asarray(closed["first"]), "total": np.asarray(closed["total"]), "method": "closed form"}
    from surrogate_cal.surrogates.sensitivity import sobol_indices

    est = sobol_indices(sur.predict, k, n=4096, seed=seed)
    return {"first": est["first"], "total": est["total"], "method": "sampling (Saltelli / Jansen)"}


def anova_order(fit, names) -> list[str]:
    """Factors by the RSM's summed sum of squares of every term that contains them, largest first."""
    ss = {n: 0.0 for n in names}
    for t in fit.terms:
        if t.factors and t.label in fit.anova.index:
            for i in set(t.factors):
                ss[names[i]] += float(fit.anova.loc[t.label, "sum_sq"])
    return sorted(ss, key=ss.get, reverse=True)


def validation_points(study: Study, name: str):
    """The held-out points of a design (``calibration.validation``), or [] without one."""
    from surrogate_cal.chain.calibration import build_design
    from surrogate_cal.runs.sweep import Point

    cal = study.calibration
    if cal.validation is None:
        return None, []
    spec = study.designs[name]
    vd = build_design(study.raw, spec.model_copy(update={"design": cal.validation.design}))
    return vd, [Point.make(spec.experiment, dict(zip(spec.factors, map(float, row))), cal.validation.seed)
                for row in vd.actual]


def compare_stage(study: Study, workers: int | None = None, progress=None,
                  verify: bool = True, folds: int = 5, starts: int | None = None, trials: int | None = None) -> dict:
    """Fit, cross-validate, hold-out test, Sobol, search and verify every surrogate on every design.
    Returns ``{"rows": [one per surrogate and design], "designs": {...}, "sweep": ...}``."""
    from surrogate_cal.design.doe import to_coded

    cal = study.calibration
    out = study.out
    out.mkdir(parents=True, exist_ok=True)
    sweep = sweep_stage(study, workers=workers, progress=progress)
    chosen_preset = study.chosen_preset
    cfg = cal.search.model_dump()
    cfg["starts"] = cfg["starts"] if starts is None else starts
    cfg["trials"] = cfg["trials"] if trials is None else trials
    rows, designs = [], {}
    for name, dspec in study.designs.items():
        spec, design, X, y, runs, warnings = design_data(study, name)
        vdesign, vpoints = validation_points(study, name)
        Xv = yv = None
        if vpoints:
            vals, _ = run_values(study, vpoints, workers, progress, f"validation {name}")
            ok = [i for i, v in enumerate(vals) if v is not None]
            if len(ok) < len(vals):
                warnings.append(f"{name}: {len(vals) - len(ok)} held-out runs failed; left out")
            Xv = to_coded(np.array([[vpoints[i].param_dict[f] for f in spec.factors] for i in ok], float), design.factors)
            yv = np.array([vals[i] for i in ok], float)
        from surrogate_cal.surrogates.rsm import fit_rsm

        rsm = fit_rsm(X, y, spec.factors)
        target = target_for(cal, chosen_preset, name)
        designs[name] = {"experiment": spec.experiment, "factors": list(spec.factors), "runs": int(len(y)),
                         "held_out": int(0 if yv is None else len(yv)), "warnings": warnings,
                         "anova_order": anova_order(rsm, list(spec.factors)),
                         "reference_order": dspec.reference_order,
                         "target": None if target is None else target.model_dump(),
                         "y": y.tolist(), "y_held_out": None if yv is None else yv.tolist()}
        for sname in cal.surrogates:
            _, sspec = surrogate_spec(cal, sname)
            sur = make_surrogate(sspec, f"calibration.surrogates.{sname}").fit(X, y, spec.factors)
            loo = cross_validate(sspec, X, y, spec.factors)
            kf = cross_validate(sspec, X, y, spec.factors, folds=min(folds, len(np.unique(np.round(X, 12), axis=0))))
            row = {"surrogate": sname, "kind": sspec["kind"], "response": name, "experiment": spec.experiment,
                   "loo": {k: v for k, v in loo.items() if k not in ("mean", "sd")},
                   "kfold": {k: v for k, v in kf.items() if k not in ("mean", "sd")},
                   "loo_predictions": {"mean": loo["mean"].tolist(), "sd": loo["sd"].tolist()},
                   "describe": sur.describe()}
            if yv is not None and len(yv):
                m, sd = sur.predict(Xv, return_std=True)
                row["held_out"] = error_metrics(yv, m, sd)
                row["held_out_predictions"] = {"mean": m.tolist(), "sd": sd.tolist()}
            sob = sobol_of(sur, len(spec.factors))
            row["sobol"] = {"method": sob["method"],
                            "first": dict(zip(spec.factors, map(float, sob["first"]))),
                            "total": dict(zip(spec.factors, map(float, sob["total"])))}
            row["sobol_order"] = sorted(spec.factors, key=lambda f: row["sobol"]["total"][f], reverse=True)
            if target is not None:
                res = search_problem({name: sur.predict}, {name: lambda x, _s=sur: _s.predict(x, return_std=True)[1]},
                                     {name: target}, list(design.factors), cfg, out,
                                     f"compare-{name}-{chosen_preset}-{sname}")
                best = res["solutions"][0]
                row["optimum"] = {"parameters": best["parameters"], "predicted": best["predictions"][name],
                                  "misfit_chi2": best["misfit_chi2"], "warnings": best["warnings"]}
                if verify:
                    res["responses"] = {name: spec.experiment}
                    res["targets"] = {name: {"value": target.value, "std": target.std, "note": target.note}}
                    (v,) = verify_stage(study, {name: res}, workers=workers, progress=progress)[name]
                    row["verification"] = {k: v[k] for k in ("seeds", "values", "simulated_mean", "simulated_sd",
                                                             "interval", "band", "decision", "target",
                                                             "relative_error")}
            rows.append(row)
    return {"preset": chosen_preset, "rows": rows, "designs": designs,
            "sweep": {k: sweep[k] for k in ("total", "done", "cached", "failed", "ran")}}
