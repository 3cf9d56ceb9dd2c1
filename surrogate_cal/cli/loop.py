"""The model-vs-measurement loop's commands: `run --measurements`, `validate`, `diagnose`, `demo`, `synth`."""

from __future__ import annotations

import json
from pathlib import Path

from surrogate_cal.cli.common import progress_bars, study_of, sweep_bars


def _loop_provenance(study, args, fit) -> dict:
    from dem.versions import software_versions

    return {"config": study.raw.get("_source"), "preset": args.preset or study.raw.get("default_preset"),
            "measurements": str(getattr(args, "measurements", None)),
            "measurements_sha256": fit.measurements_sha256, "model": study.raw.get("model"),
            "verify_seeds": study.model.verify_seeds, "seed": study.model.seed,
            "versions": software_versions()}


def _study_measurements(study, args):
    """The measurements table of a loop command, with the model section's uncertainty floors."""
    return study.measurements(args.measurements)


def cmd_run_measurements(args, study) -> int:
    from surrogate_cal.report.loop_report import write_loop_report
    from surrogate_cal.loop.model_fit import fit_model

    ms = _study_measurements(study, args)
    with progress_bars() as prog:
        fit = fit_model(study, ms, effects=args.add_effect or [], workers=args.workers, progress=sweep_bars(prog))
    versions = study.store.versions(fit.measurements_sha256)
    report = write_loop_report(args.out, fit, versions, _loop_provenance(study, args, fit))
    if args.json:
        print(json.dumps({**fit.to_dict(), "report": str(report)}, default=float))
        return 0
    from surrogate_cal.loop.discrepancy import overall

    print(f"model {'+'.join(fit.effects) or 'friction only'}: {overall(fit)}")
    for k, v in fit.intervals.items():
        q = fit.posterior["parameters"][k]
        print(f"  {k} = {v['value']:.4g} (posterior 95 %: {q['low95']:.4g} .. {q['high95']:.4g}; linearised "
              f"{v['low95']:.4g} .. {v['high95']:.4g}{'' if q['identified'] else '; not identified by these data'})")
    for w in fit.warnings:
        print(f"warning: {w}")
    print(f"report: {report}")
    return 0


def cmd_validate(args) -> int:
    from experiments.config import parse_assignment

    from surrogate_cal.loop.validation_table import validate

    sets = [parse_assignment(text) for text in (args.set or [])]
    with progress_bars() as prog:
        res = validate(study_of(args), args.measurements, args.seeds, args.test, sets, args.workers, sweep_bars(prog))
    if args.json:
        print(json.dumps(res, default=float))
        return 0
    for r in res["rows"]:
        print(f"{r['test']} ({r['condition_text']}): measured {r['measured']:.4g} +- {r['measured_sigma']:.2g}, "
              f"DEM {r['simulated_mean']:.4g} +- {r['simulated_sd']:.2g}, relative error {100 * r['relative_error']:+.1f} %")
    print(f"report: {Path(args.out) / 'validation.html'}")
    return 0


def cmd_diagnose(args) -> int:
    pub = _diagnose(study_of(args), args)
    if args.json:
        print(json.dumps(pub, default=float))
        return 0
    print(pub["failure_signs"]["overall"])
    for e in pub["effects"]:
        print(f"  {e['name']}: removes {e['score']:.1f} of chi-square (z = {e['z']:.2f}, dAIC = {e['delta_aic']:.1f})")
    for t in pub["verdict"]:
        print(t)
    from surrogate_cal.loop.diagnose import effect_warnings

    for w in pub["model"].get("warnings", []) + effect_warnings(pub["effects"]):
        print(f"warning: {w}")
    print(f"report: {pub['report']}")
    return 0


def _diagnose(study, args) -> dict:
    """Load the measurements, diagnose, write model.html and diagnose.json; the public result."""
    from surrogate_cal.loop.diagnose import diagnose
    from surrogate_cal.report.loop_report import write_loop_report

    ms = _study_measurements(study, args)
    with progress_bars() as prog:
        res = diagnose(study, ms, workers=args.workers, progress=sweep_bars(prog),
                       candidates=args.candidates.split(",") if args.candidates else None)
    versions = study.store.versions(res.fit.measurements_sha256)
    report = write_loop_report(args.out, res.fit, versions, _loop_provenance(study, args, res.fit), res)
    pub = {**res.to_dict(), "report": str(report)}
    (Path(args.out) / "diagnose.json").write_text(json.dumps(pub, default=float, indent=1), encoding="utf-8")
    return pub


ROOT = Path(__file__).resolve().parents[2]  # the checkout (two folders above surrogate_cal/cli/)
DEMO_CONFIG = ROOT / "configs" / "demo.yaml"
DEMO_DATA = ROOT / "tests" / "data" / "demo_adhesion.csv"
DEMO_TRUTH = ROOT / "tests" / "data" / "truth_demo_adhesion.yaml"


def cmd_demo(args) -> int:
    """The model-vs-measurement loop on a shipped data set with a hidden effect (docs/model_loop.md)."""
    import time

    from core.errors import ConfigError

    for what, path in (("--config", args.config), ("--measurements", args.measurements)):
        if not Path(path).is_file():
            raise ConfigError(f"demo: {what} {path} not found (the demo data ship with the source checkout); "
                              f"fix: run from a checkout (pip install -e .) or pass {what} FILE")
    study = study_of(args)
    args.candidates = None
    store = study.store
    if not args.json:
        print(f"demo: measurements {args.measurements} (synthetic: the DEM with an effect the friction-only "
              f"model lacks; the truth is in {DEMO_TRUTH.name}, read it afterwards)")
        print(f"      config {args.config}; every DEM run goes to {store.path} (a rerun is free)")
    before, t0 = sum(store.counts().values()), time.perf_counter()
    pub = _diagnose(study, args)
    if args.json:
        print(json.dumps(pub, default=float))
        return 0
    print(f"demo: {sum(store.counts().values()) - before} new DEM runs (the rest from the store) in "
          f"{(time.perf_counter() - t0) / 60:.1f} min")
    print("1. calibrate the friction-only model against the measurements: " + pub["failure_signs"]["overall"])
    for key in ("outliers", "trends", "unreachable", "at_bound", "incompatible"):
        for item in pub["failure_signs"].get(key) or []:
            print("   - " + (item["text"] if isinstance(item, dict) else str(item)))
    print("2. which effect is missing (chi-square each removes beyond what the parameters absorb):")
    for e in pub["effects"]:
        print(f"   {e['name']}: {e['score']:.1f} (z = {e['z']:.2f})")
    print("3. " + " ".join(pub["verdict"]))
    for s in pub["steps"]:
        for c in s["confirmed"]:
            iv = "; ".join(f"{k} = {v['value']:.4g} (posterior 95 %: {c['posterior'][k]['low95']:.4g} .. "
                           f"{c['posterior'][k]['high95']:.4g})" for k, v in c["intervals"].items())
            on = "+".join(s["model_effects"]) or "friction only"
            print(f"4. {on} with {c['name']} added: chi2/dof {s['chi2_per_dof']:.2f} -> {c['chi2_per_dof']:.2f}; {iv}")
    if pub["not_offered"]:
        print("   not offered: " + "; ".join(f"{k} ({v})" for k, v in pub["not_offered"].items()))
    print(f"report: {pub['report']}")
    return 0


def cmd_synth(args) -> int:
    from surrogate_cal.loop.synth import synthesize
    from surrogate_cal.study import Study

    with progress_bars() as prog:
        res = synthesize(Study.load(args.config, store_at=args.store), args.truth, args.out, workers=args.workers,
                         progress=sweep_bars(prog))
    print(json.dumps(res) if args.json else f"synth: {res['rows']} measurements from {res['dem_runs']} DEM runs -> {res['file']}")
    return 0
