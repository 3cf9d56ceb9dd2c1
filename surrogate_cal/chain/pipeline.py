"""The calibration chain, stage by stage (what ``surrogate-cal sweep`` / ``run`` call).

`sweep_stage` (designs -> runs in the results store), `fit_stage` (quadratic response surface and
ANOVA per design), `search_stage` (SLSQP multistart + Optuna on the surfaces against the preset's
targets), `verify_stage` (full DEM at the solutions with replicate seeds) and `run_pipeline` (all of
them plus the HTML report). Every stage reads the store, so a rerun only does what is missing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from surrogate_cal.chain.calibration import design_points
from surrogate_cal.runs.store import stale_message
from surrogate_cal.runs.sweep import SweepSummary, run_sweep
from surrogate_cal.study import Study


def sweep_stage(study: Study, designs=None, workers: int | None = None, scheduler: str | None = None,
                retry_failed: bool = False, progress=None, reuse_stale_runs: bool | None = None) -> dict:
    """Run every design point of the chosen designs (default: all) into the study's store.

    Returns ``{"total", "done", "cached", "failed", "ran", "stale", "designs": {name: summary}}``.
    ``progress(design_name, summary, remaining, eta_s)`` after each finished run.
    ``reuse_stale_runs``: reuse stored runs another engine version made (`run_sweep`).
    """
    cal, raw = study.calibration, study.raw
    names = list(study.designs) if not designs else list(designs)
    unknown = [n for n in names if n not in study.designs]
    if unknown:
        from core.errors import ConfigError

        raise ConfigError(f"--design {unknown}: not in calibration.designs; allowed: {', '.join(study.designs)}")
    store = study.store
    per: dict[str, SweepSummary] = {}
    for name in names:
        _, points = design_points(raw, study.designs[name])
        cb = None if progress is None else (lambda s, rem, eta, _n=name: progress(_n, s, rem, eta))
        per[name] = run_sweep(raw, points, store, preset=study.preset, workers=workers or cal.workers,
                              scheduler=scheduler or cal.scheduler, retry_failed=retry_failed, progress=cb,
                              reuse_stale_runs=reuse_stale_runs, max_run_seconds=cal.max_run_seconds)
    totals = {k: sum(getattr(s, k) for s in per.values()) for k in ("total", "done", "cached", "failed", "ran", "stale")}
    return {**totals, "store": str(store.path), "designs": {n: s.to_dict() for n, s in per.items()}}


def design_data(study: Study, name: str):
    """(design spec, Design, coded X, y, rows, warnings) of a design's finished runs in the store;
    runs another engine version made are left out with a warning, unless the store reuses them
    (`ResultsStore.reuse_stale_runs`), which also warns."""
    from surrogate_cal.design.doe import to_coded
    from surrogate_cal.runs.sweep import plan

    spec = study.designs[name]
    design, points = design_points(study.raw, spec)
    planned = plan(study.raw, points, study.preset)
    store = study.store
    rows, warnings, stale = [], [], []
    for p in planned:
        r = store.get(p.key)
        if r is not None and r["status"] == "done" and store.is_stale(r):
            stale.append(r)
            if not store.reuse_stale_runs:
                continue
        if r is None or r["status"] == "running":
            warnings.append(f"{name}: run {p.point.param_dict} seed {p.point.seed} is not in the store; run the sweep first")
        elif r["status"] == "failed" or r["value"] is None:
            warnings.append(f"{name}: run {p.point.param_dict} seed {p.point.seed} failed ({r['error_type']}: "
                            f"{(r['error'] or 'no value')[:120]}); left out of the fit")
        else:
            rows.append(r)
    if stale:
        text = f"{name}: " + stale_message(store.path, stale, store.engine_version, store.reuse_stale_runs,
                                           "leaving them out of the fit (run the sweep again to replace them)")
        if not rows:
            from core.errors import ConfigError

            raise ConfigError(f"design {text}")
        warnings.append(text)
    X = to_coded(np.array([[r["params"][f] for f in spec.factors] for r in rows], float).reshape(-1, len(spec.factors)),
                 design.factors)
    y = np.array([r["value"] for r in rows], float)
    return spec, design, X, y, rows, warnings


def fit_stage(study: Study, backward: bool = False, surrogate: str | None = None) -> dict:
    """Per design: the quadratic RSM with its ANOVA (always: the Design-Expert tables), written as
    CSV, and the surrogate the search uses (``calibration.surrogate``, or ``surrogate``)."""
    from surrogate_cal.chain.calibration import surrogate_spec
    from surrogate_cal.surrogates.rsm import fit_rsm
    from surrogate_cal.surrogates import make_surrogate

    cal = study.calibration
    sname, sspec = surrogate_spec(cal, surrogate)
    out = study.out
    fits = {}
    for name in study.designs:
        spec, design, X, y, rows, warnings = design_data(study, name)
        fit = fit_rsm(X, y, spec.factors, backward=backward)
        low = [f.low for f in design.factors]
        high = [f.high for f in design.factors]
        fit.anova.to_csv(out / f"anova_{name}.csv")
        fit.coefficients.to_csv(out / f"coefficients_{name}.csv")
        (out / f"equations_{name}.txt").write_text(
            fit.equation_coded(name) + "\n" + fit.equation_actual(low, high, name) + "\n", encoding="utf-8")
        sur = make_surrogate(sspec, f"calibration.surrogates.{sname}").fit(X, y, spec.factors)
        fits[name] = {"fit": fit, "design": design, "spec": spec, "rows": rows, "warnings": warnings,
                      "surrogate": sur, "surrogate_name": sname}
    return fits


def _on(columns: list[int], f):
    """A predictor of the union-coded X that reads its own factors' columns."""
    return lambda X: f(np.atleast_2d(X)[:, columns])


def search_problem(predictors: dict, stds: dict, targets: dict, factors: list, cfg, out, study: str) -> dict:
    """SLSQP multistart + Optuna on ``predictors`` (name -> f(coded X)) against ``targets`` (name ->
    Target) over ``factors`` (doe.Factor, coded box); distinct ranked solutions with warnings, and
    the identifiability of each factor."""
    from surrogate_cal.design.doe import to_actual
    from surrogate_cal.chain.search import distinct_solutions, identifiability, optuna_search, slsqp_multistart, solution_warnings

    names = [f.name for f in factors]
    tg = {n: (t.value, t.std) for n, t in targets.items()}
    cands = slsqp_multistart(predictors, tg, len(names), cfg["starts"], cfg["seed"])
    if cfg["trials"]:
        cands += optuna_search(predictors, tg, names, cfg["trials"], cfg["seed"], cfg["sampler"],
                               f"sqlite:///{Path(out) / 'optuna.sqlite'}", study)

    def spread(x):
        return max(float(sd(x[None, :])[0]) for sd in stds.values())

    sols = distinct_solutions(cands, predictors, tg, spread, cfg["solutions"])
    listed = []
    for rank, s in enumerate(sols, start=1):
        s.warnings = solution_warnings(s, names)
        actual = to_actual(s.coded[None, :], factors)[0]
        listed.append({"rank": rank, "parameters": dict(zip(names, map(float, actual))),
                       "coded": dict(zip(names, map(float, s.coded))), "misfit_chi2": s.misfit,
                       "predictions": s.predictions, "prediction_sd": s.uncertainty,
                       "method": s.method, "warnings": s.warnings})
    return {"solutions": listed, "identifiability": identifiability(cands, names)}


def search_stage(study: Study, fits: dict, starts: int | None = None, trials: int | None = None,
                 joint: bool | None = None) -> dict:
    """Per design with a target (the paper calibrates each test on its own factors), and with
    ``search.joint`` also all designs at once (the union of their factors, every target): SLSQP
    multistart and Optuna on the surrogates. Each result: ``{"responses": {design: experiment},
    "targets", "solutions", "identifiability"}``; a per-design solution also has ``predicted``."""
    from core.errors import ConfigError

    from surrogate_cal.chain.calibration import target_for
    from surrogate_cal.design.doe import make_factors

    cal = study.calibration
    cfg = cal.search.model_dump()
    cfg["starts"] = cfg["starts"] if starts is None else starts
    cfg["trials"] = cfg["trials"] if trials is None else trials
    joint = cal.search.joint if joint is None else joint
    chosen_preset = study.chosen_preset
    with_target = {n: target_for(cal, chosen_preset, n) for n in fits}
    with_target = {n: t for n, t in with_target.items() if t is not None}
    if not with_target:
        raise ConfigError(f"calibration.targets.{chosen_preset}: no targets for preset {chosen_preset!r} and the "
                          f"designs {', '.join(fits)}; presets with targets: {', '.join(cal.targets) or '(none)'}")
    problems = {n: [n] for n in with_target}
    if joint and len(with_target) > 1:
        problems["joint"] = list(with_target)
    results = {}
    for pname, members in problems.items():
        union = []
        for m in members:
            union += [f for f in fits[m]["design"].factors if f.name not in [u.name for u in union]]
        factors = list(make_factors({f.name: (f.low, f.high) for f in union}))
        col = {f.name: i for i, f in enumerate(factors)}
        predictors, stds = {}, {}
        for m in members:
            sur = fits[m]["surrogate"]
            cols = [col[f] for f in fits[m]["spec"].factors]
            predictors[m] = _on(cols, sur.predict)
            stds[m] = _on(cols, lambda X, _s=sur: _s.predict(X, return_std=True)[1])
        res = search_problem(predictors, stds, {m: with_target[m] for m in members}, factors, cfg, study.out,
                             f"{pname}-{chosen_preset}-{cfg['sampler']}-{fits[members[0]]['surrogate_name']}")
        if len(members) == 1:
            for sol in res["solutions"]:
                sol["predicted"] = sol["predictions"][pname]
        res["responses"] = {m: fits[m]["spec"].experiment for m in members}
        res["targets"] = {m: {"value": with_target[m].value, "std": with_target[m].std, "note": with_target[m].note}
                          for m in members}
        if len(members) == 1:
            res["target"] = res["targets"][pname]
        results[pname] = res
    return results


def _run_records(study: Study, points, workers, progress, label: str,
                 config=None) -> tuple[list[dict], SweepSummary]:
    """Run (or read from the study's store) ``points`` of ``config`` (default: the study's own; the
    model loop passes a version's copy of it); their stored rows in order ({} where none)."""
    summ = run_sweep(study.raw if config is None else config, points, study.store, preset=study.preset,
                     workers=workers or study.workers, scheduler=study.scheduler,
                     max_run_seconds=study.max_run_seconds,
                     progress=None if progress is None else (lambda s, rem, eta: progress(label, s, rem, eta)))
    return [study.store.get(k) or {} for k in summ.keys], summ


def run_values(study: Study, points, workers=None, progress=None, label: str = "runs",
               config=None) -> tuple[list, SweepSummary]:
    """Run (or read from the store) ``points``; their values in order (None where a run failed)."""
    got, summ = _run_records(study, points, workers, progress, label, config)
    return [g.get("value") for g in got], summ


def run_grid(study: Study, points, shape, workers=None, progress=None, label: str = "runs",
             config=None) -> np.ndarray:
    """`run_values` as a float array of ``shape`` (points in row-major order), NaN where a run failed."""
    vals, _ = run_values(study, points, workers, progress, label, config)
    return np.array([np.nan if v is None else v for v in vals], float).reshape(shape)


def run_grid_censored(study: Study, points, shape, workers=None, progress=None, label: str = "runs",
                      config=None) -> tuple[np.ndarray, np.ndarray]:
    """(`run_grid`'s values, the censoring bounds): a run whose read-out was not reached has value
    NaN and its bound (``censored_above``: the quantity lies above it); NaN where not censored
    (surrogate_cal.loop.censored)."""
    got, _ = _run_records(study, points, workers, progress, label, config)
    vals = np.array([np.nan if g.get("value") is None else g["value"] for g in got], float).reshape(shape)
    bounds = [((g.get("result") or {}).get("censored_above") if g.get("status") == "done" else None) for g in got]
    return vals, np.array([np.nan if b is None else b for b in bounds], float).reshape(shape)


def verify_parameters(study: Study, params: dict, responses: dict, targets: dict, seeds=None, fixed: bool = False,
                      workers: int | None = None, progress=None, label: str = "verify", settings=None) -> dict:
    """Noise-aware verification (surrogate_cal.chain.verification) of one parameter set: every
    response's experiment (``responses``: name -> experiment) at ``params``, look by look with the
    seeds from ``seeds`` (default ``verify_seeds``) on, against ``targets`` (name -> (value, std));
    ``fixed``: the given seeds, one look; ``settings``: a `VerificationSettings` other than the
    config's (adaptive's band floor). Each look's new runs go through the store in one sweep.
    Returns `verify_sequential`'s result with ``failed``: {name: runs that gave no value}."""
    from surrogate_cal.chain.verification import verify_sequential
    from surrogate_cal.runs.sweep import Point

    cal = study.calibration
    failed = {r: 0 for r in responses}

    def run(new_seeds):
        pts = [Point.make(exp, params, s) for exp in responses.values() for s in new_seeds]
        vals, _ = run_values(study, pts, workers, progress, label)
        out = {}
        for i, resp in enumerate(responses):
            got = vals[i * len(new_seeds):(i + 1) * len(new_seeds)]
            failed[resp] += sum(v is None for v in got)
            out[resp] = got
        return out

    v = verify_sequential(run, targets, settings or cal.verification, cal.verify_seeds if seeds is None else seeds,
                          fixed=fixed)
    return {**v, "failed": failed}


def verify_stage(study: Study, search: dict, seeds=None, top: int = 1, workers: int | None = None,
                 progress=None) -> dict:
    """Full DEM at the best ``top`` solution(s) of each search result, every test the result
    calibrated (runs go to the store, so a rerun is free): simulated vs target (paper Table 9),
    noise-aware (`verify_parameters`): seeds from ``verify_seeds`` on are added look by look until
    the mean's interval decides whether every target is met within its band, up to
    ``calibration.verification.max_seeds``; explicit ``seeds``: those, one look. One row per
    solution and response, with the seeds used, the interval, the band and the decision."""
    table = {}
    for name, res in search.items():
        rows = []
        for sol in res["solutions"][:top]:
            responses = dict(res["responses"])
            targets = {r: (res["targets"][r]["value"], res["targets"][r]["std"]) for r in responses}
            v = verify_parameters(study, sol["parameters"], responses, targets, seeds, seeds is not None, workers,
                                  progress, f"verify {name}")
            for resp, experiment in responses.items():
                t = v["targets"][resp]
                target = t["target"]
                rows.append({"rank": sol["rank"], "response": resp, "experiment": experiment,
                             "parameters": sol["parameters"], "seeds": list(v["seeds"]),
                             "values": [x for x in v["values"][resp] if x is not None],
                             "simulated_mean": t["mean"], "simulated_sd": t["sd"],
                             "interval": [t["low"], t["high"]], "confidence": v["confidence"],
                             "band": [t["band_low"], t["band_high"]], "decision": t["decision"],
                             "verdict": v["decision"], "capped": v["capped"], "looks": v["looks"],
                             "surrogate_predicted": sol["predictions"][resp], "target": target,
                             "target_std": t["target_std"],
                             "relative_error": (t["mean"] - target) / target if target else float("nan"),
                             "failed": v["failed"][resp]})
        table[name] = rows
    return table


def _provenance(study: Study, fits: dict, verify_seeds=None) -> dict:
    """What a reader needs to reproduce the report: the config file's SHA-256, the preset's
    targets with their notes, per design the experiment, the run config hash(es), the seeds and
    the DEM time spent, the engine version(s) of its runs, and the verification seeds."""
    import hashlib

    cal = study.calibration
    src = study.raw.get("_source")
    sha = hashlib.sha256(Path(src).read_bytes()).hexdigest() if src and Path(src).is_file() else None
    key = study.chosen_preset
    designs = {}
    for name, f in fits.items():
        secs = [r["wall_seconds"] for r in f["rows"] if r.get("wall_seconds") is not None]
        designs[name] = {
            "experiment": f["spec"].experiment,
            "design": f["spec"].design,
            "config_hash": sorted({r["config_hash"] for r in f["rows"]}),
            "engine_version": sorted({r["engine_version"] or "unknown" for r in f["rows"]}),
            "seeds": sorted({r["seed"] for r in f["rows"]}),
            "runs_used": len(f["rows"]),
            "dem_seconds_total": float(sum(secs)),
            "dem_seconds_per_run": float(sum(secs) / len(secs)) if secs else None,
        }
    targets = {n: t.model_dump() for n, t in cal.targets.get(key, {}).items()}
    return {"config_sha256": sha, "targets": targets, "designs": designs,
            "verify_seeds": list(verify_seeds or cal.verify_seeds)}


def run_pipeline(study: Study, workers: int | None = None, verify_seeds=None, starts: int | None = None,
                 trials: int | None = None, progress=None, joint: bool | None = None,
                 surrogate: str | None = None) -> dict:
    """Design, sweep, fit, search, verify and report, reusing every stored run. Returns the summary
    that ``surrogate-cal run --json`` prints and writes ``report.html`` + ``summary.json``. The
    chosen parameters are the joint solution when the search is joint, else each design's best."""
    import json
    import time

    from dem.versions import software_versions

    from surrogate_cal.report.calibration_report import write_report

    t0 = time.perf_counter()
    out = study.out
    out.mkdir(parents=True, exist_ok=True)
    sweep = sweep_stage(study, workers=workers, progress=progress)
    fits = fit_stage(study, surrogate=surrogate)
    search = search_stage(study, fits, starts=starts, trials=trials, joint=joint)
    verify = verify_stage(study, search, seeds=verify_seeds, workers=workers, progress=progress)
    chosen = {}
    targets = {}
    for name, rows in ({"joint": verify["joint"]} if "joint" in verify else verify).items():
        for r in rows:
            if r["rank"] != 1:
                continue
            chosen.update(r["parameters"])
            targets[r["response"]] = {"measured": r["target"], "verified": r["simulated_mean"],
                                      "verified_sd": r["simulated_sd"], "interval": r["interval"],
                                      "band": r["band"], "decision": r["decision"], "seeds": len(r["seeds"]),
                                      "relative_error": r["relative_error"]}
    summary = {
        "preset": study.chosen_preset,
        "config": study.raw.get("_source"),
        "parameters": chosen,
        "targets": targets,
        "identifiability": {n: s["identifiability"] for n, s in search.items()},
        "surrogate": next(iter(fits.values()))["surrogate"].describe() if fits else None,
        "sweep": {k: sweep[k] for k in ("total", "done", "cached", "failed", "ran")},
        "wall_seconds": time.perf_counter() - t0,
        "versions": software_versions(),
        "report": str(out / "report.html"),
    }
    provenance = {k: summary[k] for k in ("preset", "config", "sweep", "wall_seconds", "versions")}
    provenance.update(_provenance(study, fits, verify_seeds))
    write_report(out, fits, search, verify, provenance)
    (out / "summary.json").write_text(json.dumps({**summary, "search": search, "verification": verify, "provenance": provenance}, indent=1,
                                                 default=float), encoding="utf-8")
    return summary
