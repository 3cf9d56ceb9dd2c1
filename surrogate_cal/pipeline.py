"""The calibration chain, stage by stage (what ``surrogate-cal sweep`` / ``run`` call).

Stages: `sweep_stage` (designs -> DEM runs in the results store). Fitting, search, verification
and the report build on the store (issue 4, in progress).
"""

from __future__ import annotations

import os
from pathlib import Path

from .calibration import calibration_config, design_points
from .store import ResultsStore
from .sweep import SweepSummary, run_sweep


def store_for(raw: dict, out: str | os.PathLike) -> ResultsStore:
    cal = calibration_config(raw)
    return ResultsStore(Path(out) / cal.store)


def sweep_stage(raw: dict, preset: str | None, out: str | os.PathLike, designs=None, workers: int | None = None,
                scheduler: str | None = None, retry_failed: bool = False, progress=None) -> dict:
    """Run every design point of the chosen designs (default: all) into the store under ``out``.

    Returns ``{"total", "done", "cached", "failed", "ran", "designs": {name: summary}}``.
    ``progress(design_name, summary, remaining, eta_s)`` after each finished run.
    """
    cal = calibration_config(raw)
    names = list(cal.designs) if not designs else list(designs)
    unknown = [n for n in names if n not in cal.designs]
    if unknown:
        from dem.errors import ConfigError

        raise ConfigError(f"--design {unknown}: not in calibration.designs; allowed: {', '.join(cal.designs)}")
    store = ResultsStore(Path(out) / cal.store)
    per: dict[str, SweepSummary] = {}
    for name in names:
        _, points = design_points(raw, cal.designs[name])
        cb = None if progress is None else (lambda s, rem, eta, _n=name: progress(_n, s, rem, eta))
        per[name] = run_sweep(raw, points, store, preset=preset, workers=workers or cal.workers,
                              scheduler=scheduler or cal.scheduler, retry_failed=retry_failed, progress=cb)
    totals = {k: sum(getattr(s, k) for s in per.values()) for k in ("total", "done", "cached", "failed", "ran")}
    return {**totals, "store": str(store.path), "designs": {n: s.to_dict() for n, s in per.items()}}


def design_data(raw: dict, preset: str | None, out, name: str):
    """(design spec, Design, coded X, y, rows, warnings) of a design's finished runs in the store."""
    import numpy as np

    from .doe import to_coded
    from .sweep import plan

    cal = calibration_config(raw)
    spec = cal.designs[name]
    design, points = design_points(raw, spec)
    planned = plan(raw, points, preset)
    store = ResultsStore(Path(out) / cal.store)
    rows, warnings = [], []
    for p in planned:
        r = store.get(p.key)
        if r is None or r["status"] == "running":
            warnings.append(f"{name}: run {p.point.param_dict} seed {p.point.seed} is not in the store; run the sweep first")
        elif r["status"] == "failed" or r["value"] is None:
            warnings.append(f"{name}: run {p.point.param_dict} seed {p.point.seed} failed ({r['error_type']}: "
                            f"{(r['error'] or 'no value')[:120]}); left out of the fit")
        else:
            rows.append(r)
    X = to_coded(np.array([[r["params"][f] for f in spec.factors] for r in rows], float).reshape(-1, len(spec.factors)),
                 design.factors)
    y = np.array([r["value"] for r in rows], float)
    return spec, design, X, y, rows, warnings


def fit_stage(raw: dict, preset: str | None, out, backward: bool = False) -> dict:
    """Fit the quadratic RSM of every design on its stored runs; write ANOVA, coefficients, equations."""
    from .rsm import fit_rsm

    cal = calibration_config(raw)
    out = Path(out)
    fits = {}
    for name in cal.designs:
        spec, design, X, y, rows, warnings = design_data(raw, preset, out, name)
        fit = fit_rsm(X, y, spec.factors, backward=backward)
        low = [f.low for f in design.factors]
        high = [f.high for f in design.factors]
        fit.anova.to_csv(out / f"anova_{name}.csv")
        fit.coefficients.to_csv(out / f"coefficients_{name}.csv")
        (out / f"equations_{name}.txt").write_text(
            fit.equation_coded(name) + "\n" + fit.equation_actual(low, high, name) + "\n", encoding="utf-8")
        fits[name] = {"fit": fit, "design": design, "spec": spec, "rows": rows, "warnings": warnings}
    return fits


def search_stage(raw: dict, preset: str | None, fits: dict, out, starts: int = 40, trials: int = 200,
                 seed: int = 0, max_solutions: int = 5) -> dict:
    """Per design (the paper calibrates each test on its own factors): SLSQP multistart and Optuna
    TPE on the RSM against the preset's target; distinct ranked solutions with warnings and the
    identifiability of each parameter."""
    import numpy as np

    from dem.errors import ConfigError

    from .doe import to_actual
    from .search import distinct_solutions, identifiability, optuna_search, slsqp_multistart, solution_warnings

    cal = calibration_config(raw)
    chosen_preset = preset if preset is not None else raw.get("default_preset")
    targets = cal.targets.get(chosen_preset)
    if not targets:
        raise ConfigError(f"calibration.targets.{chosen_preset}: no targets for preset {chosen_preset!r}; "
                          f"presets with targets: {', '.join(cal.targets) or '(none)'}")
    results = {}
    for name, f in fits.items():
        if name not in targets:
            continue
        t = targets[name]
        fit, design, spec = f["fit"], f["design"], f["spec"]
        predictors = {name: fit.predict}
        tg = {name: (t.value, t.std)}
        k = len(spec.factors)
        cands = slsqp_multistart(predictors, tg, k, starts, seed)
        cands += optuna_search(predictors, tg, list(spec.factors), trials, seed, "tpe",
                               f"sqlite:///{Path(out) / 'optuna.sqlite'}", f"{name}-{chosen_preset}")
        sols = distinct_solutions(cands, predictors, tg, lambda x: float(fit.predict_se(x)[0]), max_solutions)
        ident = identifiability(cands, list(spec.factors))
        listed = []
        for rank, s in enumerate(sols, start=1):
            s.warnings = solution_warnings(s, list(spec.factors))
            actual = to_actual(s.coded[None, :], design.factors)[0]
            listed.append({"rank": rank, "parameters": dict(zip(spec.factors, map(float, actual))),
                           "coded": dict(zip(spec.factors, map(float, s.coded))), "misfit_chi2": s.misfit,
                           "predicted": s.predictions[name], "prediction_se": s.uncertainty,
                           "method": s.method, "warnings": s.warnings})
        results[name] = {"target": {"value": t.value, "std": t.std, "note": t.note}, "solutions": listed,
                         "identifiability": ident}
    return results
