"""The calibration chain's commands: `sweep`, `run`, `fit` / `search` / `verify`, `compare`, `adaptive`."""

from __future__ import annotations

import json
import os
from pathlib import Path

from surrogate_cal.cli.common import progress_bars, study_of, sweep_bars
from surrogate_cal.cli.loop import cmd_run_measurements


def cmd_sweep(args) -> int:
    from surrogate_cal.chain.pipeline import sweep_stage

    with progress_bars() as prog:
        res = sweep_stage(study_of(args), args.design, args.workers, args.scheduler, args.retry_failed,
                          sweep_bars(prog, "sweep "))
    if args.json:
        print(json.dumps(res))
    else:
        stale = ""
        if res["stale"]:
            from surrogate_cal.runs.store import REUSE_STALE_ENV

            how = "reused as asked" if os.environ.get(REUSE_STALE_ENV) == "1" else "run again"
            stale = f" ({res['stale']} stored by another engine version: {how})"
        print(f"sweep: {res['total']} runs, {res['done']} done ({res['cached']} from the store), "
              f"{res['failed']} failed{stale}; store {res['store']}")
        for name, d in res["designs"].items():
            for e in d["errors"]:
                print(f"  failed ({name}, seed {e['seed']}, {e['params']}): {e['error_type']}: {e['error'][:200]}")
    return 0


def cmd_run(args) -> int:
    from surrogate_cal.chain.pipeline import run_pipeline

    study = study_of(args)
    if args.measurements:
        return cmd_run_measurements(args, study)
    if args.add_effect:
        from core.errors import ConfigError

        raise ConfigError("--add-effect: needs --measurements FILE (effects are calibrated against measurements)")
    with progress_bars() as prog:
        res = run_pipeline(study, workers=args.workers, progress=sweep_bars(prog), joint=args.joint or None,
                           surrogate=args.surrogate)
    if args.json:
        print(json.dumps(res, default=float))
    else:
        print(f"calibration ({res['preset']} preset): report {res['report']}")
        for name, t in res["targets"].items():
            print(f"  {name}: measured {t['measured']:.2f}, verified {t['verified']:.2f} "
                  f"[{t['interval'][0]:.2f}, {t['interval'][1]:.2f}] ({t['decision']} within "
                  f"{t['band'][0]:.2f} .. {t['band'][1]:.2f}, {t['seeds']} seeds; {100 * t['relative_error']:+.1f} %)")
        for k, v in res["parameters"].items():
            print(f"  {k} = {v:.4g}")
    return 0


def cmd_stage(args) -> int:
    """fit / search / verify on what the store holds (run `sweep` first)."""
    from surrogate_cal.chain import pipeline as pl

    study = study_of(args)
    fits = pl.fit_stage(study, surrogate=args.surrogate)
    out: dict = {"fit": {n: {"stats": f["fit"].stats, "anova": json.loads(f["fit"].anova.to_json(orient="index")),
                             "warnings": f["warnings"]} for n, f in fits.items()}}
    if args.command in ("search", "verify"):
        out["search"] = pl.search_stage(study, fits, joint=args.joint or None)
    if args.command == "verify":
        out["verification"] = pl.verify_stage(study, out["search"], workers=args.workers)
    if args.json:
        print(json.dumps(out, default=float))
        return 0
    for name, f in fits.items():
        st = f["fit"].stats
        print(f"{name}: R2 {st['r2']:.3f}, adj R2 {st['adj_r2']:.3f}, pred R2 {st['pred_r2']:.3f}, "
              f"CV {st['cv_percent']:.1f} %, adeq precision {st['adeq_precision']:.2f} (tables in {args.out})")
        for w in f["warnings"]:
            print(f"  warning: {w}")
    for name, s in out.get("search", {}).items():
        for sol in s["solutions"]:
            pars = ", ".join(f"{k} = {v:.4g}" for k, v in sol["parameters"].items())
            pred = ", ".join(f"{k} {v:.2f} (target {s['targets'][k]['value']:g})" for k, v in sol["predictions"].items())
            print(f"  {name} solution {sol['rank']}: {pars} -> {pred}")
    for name, rows in out.get("verification", {}).items():
        for r in rows:
            print(f"  {name} verified {r['response']}: {r['simulated_mean']:.2f} "
                  f"[{r['interval'][0]:.2f}, {r['interval'][1]:.2f}] vs {r['target']:g} "
                  f"(band {r['band'][0]:.2f} .. {r['band'][1]:.2f}; {r['decision']}, {len(r['seeds'])} seeds; "
                  f"{100 * r['relative_error']:+.1f} %)")
    return 0


def cmd_compare(args) -> int:
    from dem.versions import software_versions
    from surrogate_cal.chain.compare import compare_stage
    from surrogate_cal.report.compare_report import metrics_frame, verdicts, write_compare_report

    study = study_of(args)
    with progress_bars() as prog:
        res = compare_stage(study, workers=args.workers, progress=sweep_bars(prog), verify=not args.no_verify)
    prov = {"config": study.raw.get("_source"), "preset": res["preset"], "sweep": res["sweep"],
            "verify_seeds": None if args.no_verify else list(study.calibration.verify_seeds),
            "versions": software_versions()}
    report = write_compare_report(Path(args.out), res, prov)
    table = metrics_frame(res)
    (Path(args.out) / "compare.json").write_text(json.dumps({**res, "provenance": prov}, default=float), encoding="utf-8")
    if args.json:
        rows = json.loads(table.to_json(orient="records"))
        for rec, r in zip(rows, res["rows"]):
            rec["sobol_total"] = r["sobol"]["total"]
            rec["optimum"] = r.get("optimum", {}).get("parameters")
        print(json.dumps({"preset": res["preset"], "rows": rows, "findings": verdicts(res), "report": str(report)},
                         default=float))
        return 0
    print(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    for v in verdicts(res):
        print(f"  {v}")
    print(f"report: {report}")
    return 0


def cmd_adaptive(args) -> int:
    from dem.versions import software_versions
    from surrogate_cal.chain.adaptive import adaptive_stage, write_adaptive_report

    study = study_of(args)
    with progress_bars() as prog:
        res = adaptive_stage(study, workers=args.workers, progress=sweep_bars(prog), max_points=args.max_points,
                             tolerance=args.tolerance)
    prov = {"config": study.raw.get("_source"), "preset": study.chosen_preset,
            "adaptive": study.raw.get("calibration", {}).get("adaptive"), "versions": software_versions()}
    report = write_adaptive_report(Path(args.out), res, prov)
    if args.json:
        print(json.dumps({**{k: v for k, v in res.items() if k != "rounds"}, "rounds": len(res["rounds"]),
                          "report": str(report)}, default=float))
        return 0
    print(f"adaptive ({res['status']}): {res['message']}")
    cheap = f" + {res['low_runs']} at {res['low_preset']} (the start design)" if res.get("low_runs") else ""
    print(f"  {res['dem_runs']} DEM runs{cheap}, {res['points']} points; report {report}")
    for k, v in res["parameters"].items():
        print(f"  {k} = {v:.4g}")
    return 0


def cmd_multi_fidelity(args) -> int:
    from dem.versions import software_versions
    from surrogate_cal.chain.multi_fidelity import multi_fidelity_stage, write_multi_fidelity_report

    study = study_of(args)
    for key, value in (("low", args.low), ("refine", getattr(args, "refine", None))):
        if value is not None:  # the command line's value, validated with the section
            study.raw.setdefault("calibration", {}).setdefault("multi_fidelity", {})[key] = value
            study = type(study)(study.raw, study.preset, study.out, study.store_at)
    with progress_bars() as prog:
        res = multi_fidelity_stage(study, workers=args.workers, progress=sweep_bars(prog),
                                   high_points=args.high_points)
    prov = {"config": study.raw.get("_source"), "preset": study.chosen_preset,
            "multi_fidelity": study.calibration.multi_fidelity.model_dump(), "versions": software_versions()}
    study.out.mkdir(parents=True, exist_ok=True)
    report = write_multi_fidelity_report(study.out, res, prov)
    if args.json:
        print(json.dumps({**res, "report": str(report)}, default=float))
        return 0
    print(f"multi-fidelity ({res['high_preset']} from {res['low_preset']}): {res['dem_runs']['low']} low, "
          f"{res['dem_runs']['high']} high DEM runs; report {report}")
    for name, d in res["designs"].items():
        v = "; ".join(f"{r['response']} {r['simulated_mean']:.3g} vs {r['target']:g}: {r['decision']}"
                      for r in d["verification"])
        print(f"  {name}: rho {d['rho']}, verified {v}")
        for k in d["factors"]:
            print(f"    {k} = {d['multi_fidelity_optimum'][k]:.4g} (low only {d['low_only_optimum'][k]:.4g})")
    return 0


def cmd_evaluate(args) -> int:
    """The lab tests at one parameter set, as JSON on stdout (a function for outside optimisers)."""
    import sys

    from core.errors import ConfigError
    from experiments.config import parse_assignment
    from surrogate_cal.chain.evaluate import evaluate, problem

    study = study_of(args)
    if args.describe:
        print(json.dumps(problem(study)))
        return 0
    params = {}
    if args.params:
        text = sys.stdin.read() if args.params == "-" else Path(args.params).read_text()
        try:
            params = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"--params {args.params}: not JSON ({exc}); allowed: an object "
                              '{"name": value, ...}; fix: e.g. {"soil_soil.static_friction": 0.5}') from None
        if not isinstance(params, dict) or not all(isinstance(v, (int, float)) for v in params.values()):
            raise ConfigError(f"--params {args.params}: {str(params)[:80]!r}; allowed: an object of numbers by "
                              "parameter name; fix: e.g. {\"soil_soil.static_friction\": 0.5}")
    for text in args.set or ():
        name, value = parse_assignment(text)
        params[name] = value
    if args.verify:
        from surrogate_cal.chain.evaluate import verify_point

        print(json.dumps(verify_point(study, params, workers=args.workers), default=float))
        return 0
    print(json.dumps(evaluate(study, params, args.seed, args.test, workers=args.workers)))
    return 0


def cmd_export(args) -> int:
    import sys

    from surrogate_cal.export import export

    res = export(args.run_dir, args.format, args.config)
    if args.out:
        Path(args.out).write_text(res.text, encoding="utf-8")
        print(f"{args.format}: written to {args.out}")
    else:
        sys.stdout.write(res.text)
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    return 0
