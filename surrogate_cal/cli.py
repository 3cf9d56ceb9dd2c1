"""The `surrogate-cal` command line: a thin layer over the Python API.

Library code raises `ConfigError` / `SimulationError`; here they become a one-line message on
stderr and exit code 2 (bad input) or 3 (unstable run, or a test whose result cannot be read).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path

from . import __version__


def _progress():
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(), transient=False,
        disable=not sys.stderr.isatty(), console=None,
    )


def cmd_simulate(args) -> int:
    from dem.runner import run_scene
    from dem.scene import load_scene

    scene = load_scene(args.scene)
    with _progress() as prog:
        task = prog.add_task(f"simulate {scene.name}", total=1.0)
        res = run_scene(scene, args.out, threads=args.threads,
                        on_progress=lambda sim, f: prog.update(task, completed=f))
    summary = {
        "scene": scene.name, "out": str(res.out), "steps": res.steps, "simulated_time": res.time,
        "dt": res.dt, "bodies": res.bodies, "removed": res.removed, "neighbour_rebuilds": res.rebuilds,
        "wall_seconds": res.wall_seconds, "compute_seconds": res.compute_seconds,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{scene.name}: {res.steps} steps ({res.time:.4g} s simulated, dt {res.dt:.3g} s), "
              f"{res.bodies} bodies, {res.removed} removed, {res.wall_seconds:.1f} s wall time; "
              f"outputs in {res.out} (open series.pvd in ParaView)")
    return 0


def cmd_bench(args) -> int:
    from dem.bench import run_bench

    with _progress() as prog:
        task = prog.add_task("bench (in.bench)", total=1.0)
        res = run_bench(threads=args.threads, n_spheres=args.spheres, fill_steps=args.fill_steps,
                        bench_steps=args.steps, on_progress=lambda f: prog.update(task, completed=f),
                        kernels=args.kernels, tile_order=args.tile_order)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"in.bench: {res['spheres']} spheres, {res['steps']} steps on {res['threads']} thread(s): "
              f"{res['seconds']:.2f} s -> {res['sphere_steps_per_s']:.3e} sphere-steps/s "
              f"(quasi-static segment {res['segments'][2]['sphere_steps_per_s']:.3e}); "
              f"{res['neighbour_pairs_per_sphere']:.2f} neighbour pairs/sphere; "
              f"compile/load {res['compile_or_load_seconds']:.1f} s; insertion {res['insertion_seconds']:.1f} s; "
              f"{res['state_bytes_per_sphere']:.0f} bytes of engine state per sphere")
        for name, us in res.get("kernel_us", {}).items():
            print(f"  {name:20s} {us:9.1f} us per call")
    return 0


def cmd_experiment(args) -> int:
    from experiments.config import parse_assignment
    from pathlib import Path

    from experiments.run import run_experiment, run_replicates

    from surrogate_cal.loop.measurements import resolve_alias

    sets = [resolve_alias(args.name, *parse_assignment(text)) for text in (args.set or [])]
    out = args.out or f"out/{args.name}"
    with _progress() as prog:
        tasks: dict[str, int] = {}

        def progress(phase: str, fraction: float, message: str) -> None:
            if phase not in tasks:
                tasks[phase] = prog.add_task(f"{args.name}: {phase}", total=1.0)
            prog.update(tasks[phase], completed=fraction, description=f"{args.name}: {phase} ({message})")

        if args.replicates > 1:
            seed0 = args.seed if args.seed is not None else _config_seed(args.config)
            seeds = list(range(seed0, seed0 + args.replicates))
            results, summary = run_replicates(args.config, args.name, seeds, preset=args.preset, sets=sets,
                                              out=out, progress=progress, threads=args.threads)
        else:
            results = [run_experiment(args.config, args.name, preset=args.preset, sets=sets, seed=args.seed,
                                      out=out, progress=progress, threads=args.threads)]
            summary = None
    if summary is not None:
        first = results[0]
        payload = {
            "experiment": first.experiment, "quantity": first.quantity, "value": summary["mean"],
            "std": summary["std"], "unit": first.unit, "preset": first.preset, "seed": summary["seeds"],
            "wall_seconds": sum(r.wall_seconds for r in results), "replicates": summary,
            "runs": [r.to_dict() for r in results],
        }
        (Path(out) / "replicates.json").write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")
        if args.json:
            print(json.dumps(payload, allow_nan=False))
        else:
            vals = ", ".join("nan" if v is None else f"{v:.2f}" for v in summary["values"])
            std = "n/a" if summary["std"] is None else f"{summary['std']:.2f}"
            mean = "n/a" if summary["mean"] is None else f"{summary['mean']:.2f}"
            print(f"{first.experiment}: {first.quantity} = {mean} +- {std} {first.unit} (sd over seeds "
                  f"{summary['seeds']}: {vals}); preset {first.preset}; files in {out}")
        return 0
    res = results[0]
    if args.json:
        print(res.to_json())
    else:
        extra = ""
        if "angles_deg" in res.details:
            extra = " (directions: " + ", ".join(f"{a:.1f}" for a in res.details["angles_deg"]) + ")"
        print(f"{res.experiment}: {res.quantity} = {res.value:.2f} {res.unit}{extra}; preset {res.preset}, "
              f"seed {res.seed}, {res.wall_seconds:.1f} s wall time; files in {out}")
        for w in res.warnings:
            print(f"  warning: {w}")
    return 0


def _sweep_bars(prog, prefix: str = ""):
    """A sweep progress callback ``(name, summary, remaining, eta)``: one bar per design or stage
    showing done (cached), failed, to go and the time left."""
    tasks: dict[str, int] = {}

    def progress(name: str, summary, remaining: int, eta) -> None:
        if name not in tasks:
            tasks[name] = prog.add_task(f"{prefix}{name}", total=summary.total)
        eta_text = "" if eta is None else f", about {eta:.0f} s left"
        prog.update(tasks[name], completed=summary.done + summary.failed,
                    description=f"{prefix}{name}: {summary.done} done ({summary.cached} cached), "
                                f"{summary.failed} failed, {remaining} to go{eta_text}")

    return progress


def cmd_sweep(args) -> int:
    from experiments.config import load_config
    from surrogate_cal.chain.pipeline import sweep_stage

    raw = load_config(args.config)
    with _progress() as prog:
        res = sweep_stage(raw, args.preset, args.out, args.design, args.workers, args.scheduler,
                          args.retry_failed, _sweep_bars(prog, "sweep "))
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


def _loop_provenance(raw, args, fit) -> dict:
    from dem.versions import software_versions

    return {"config": raw.get("_source"), "preset": args.preset or raw.get("default_preset"),
            "measurements": str(getattr(args, "measurements", None)),
            "measurements_sha256": fit["measurements_sha256"], "model": raw.get("model"),
            "verify_seeds": fit["_state"]["section"].verify_seeds, "seed": fit["_state"]["section"].seed,
            "versions": software_versions()}


def cmd_run_measurements(args, raw) -> int:
    from surrogate_cal.report.loop_report import write_loop_report
    from surrogate_cal.loop.measurements import load_measurements
    from surrogate_cal.loop.model_fit import fit_model, model_section, public

    sec = model_section(raw)
    ms = load_measurements(args.measurements, raw, std_floor=sec.std_floor, rel_std_floor=sec.rel_std_floor,
                           preset=args.preset)
    with _progress() as prog:
        fit = fit_model(raw, args.preset, ms, args.out, effects=args.add_effect or [], workers=args.workers,
                        progress=_sweep_bars(prog))
    versions = fit["_state"]["store"].versions(fit["measurements_sha256"])
    report = write_loop_report(args.out, fit, versions, _loop_provenance(raw, args, fit))
    if args.json:
        print(json.dumps({**public(fit), "report": str(report)}, default=float))
        return 0
    from surrogate_cal.loop.discrepancy import overall

    print(f"model {'+'.join(fit['effects']) or 'friction only'}: {overall(fit)}")
    for k, v in fit["intervals"].items():
        q = fit["posterior"]["parameters"][k]
        print(f"  {k} = {v['value']:.4g} (posterior 95 %: {q['low95']:.4g} .. {q['high95']:.4g}; linearised "
              f"{v['low95']:.4g} .. {v['high95']:.4g}{'' if q['identified'] else '; not identified by these data'})")
    for w in fit.get("warnings", []):
        print(f"warning: {w}")
    print(f"report: {report}")
    return 0


def cmd_validate(args) -> int:
    from experiments.config import load_config, parse_assignment

    from surrogate_cal.loop.validation_table import validate

    sets = [parse_assignment(text) for text in (args.set or [])]
    with _progress() as prog:
        res = validate(load_config(args.config), args.preset, args.measurements, args.out, args.seeds, args.test,
                       sets, args.workers, _sweep_bars(prog))
    if args.json:
        print(json.dumps(res, default=float))
        return 0
    for r in res["rows"]:
        print(f"{r['test']} ({r['condition_text']}): measured {r['measured']:.4g} +- {r['measured_sigma']:.2g}, "
              f"DEM {r['simulated_mean']:.4g} +- {r['simulated_sd']:.2g}, relative error {100 * r['relative_error']:+.1f} %")
    print(f"report: {Path(args.out) / 'validation.html'}")
    return 0


def cmd_diagnose(args) -> int:
    from experiments.config import load_config

    pub = _diagnose(load_config(args.config), args)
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


def _diagnose(raw, args) -> dict:
    """Load the measurements, diagnose, write model.html and diagnose.json; the public result."""
    from surrogate_cal.loop.diagnose import diagnose, diagnose_public
    from surrogate_cal.report.loop_report import write_loop_report
    from surrogate_cal.loop.measurements import load_measurements
    from surrogate_cal.loop.model_fit import model_section

    sec = model_section(raw)
    ms = load_measurements(args.measurements, raw, std_floor=sec.std_floor, rel_std_floor=sec.rel_std_floor,
                           preset=args.preset)
    with _progress() as prog:
        res = diagnose(raw, args.preset, ms, args.out, workers=args.workers, progress=_sweep_bars(prog),
                       candidates=args.candidates.split(",") if args.candidates else None)
    fit = res["fit"]
    versions = fit["_state"]["store"].versions(fit["measurements_sha256"])
    report = write_loop_report(args.out, fit, versions, _loop_provenance(raw, args, fit), res)
    pub = {**diagnose_public(res), "report": str(report)}
    (Path(args.out) / "diagnose.json").write_text(json.dumps(pub, default=float, indent=1), encoding="utf-8")
    return pub


ROOT = Path(__file__).resolve().parents[1]
DEMO_CONFIG = ROOT / "configs" / "demo.yaml"
DEMO_DATA = ROOT / "tests" / "data" / "demo_adhesion.csv"
DEMO_TRUTH = ROOT / "tests" / "data" / "truth_demo_adhesion.yaml"


def cmd_demo(args) -> int:
    """The model-vs-measurement loop on a shipped data set with a hidden effect (docs/model_loop.md)."""
    import time

    from core.errors import ConfigError
    from experiments.config import load_config
    from surrogate_cal.loop.model_fit import store_path
    from surrogate_cal.runs.store import ResultsStore

    for what, path in (("--config", args.config), ("--measurements", args.measurements)):
        if not Path(path).is_file():
            raise ConfigError(f"demo: {what} {path} not found (the demo data ship with the source checkout); "
                              f"fix: run from a checkout (pip install -e .) or pass {what} FILE")
    raw = load_config(args.config)
    args.candidates = None
    store = ResultsStore(store_path(raw, args.out))
    if not args.json:
        print(f"demo: measurements {args.measurements} (synthetic: the DEM with an effect the friction-only "
              f"model lacks; the truth is in {DEMO_TRUTH.name}, read it afterwards)")
        print(f"      config {args.config}; every DEM run goes to {store.path} (a rerun is free)")
    before, t0 = sum(store.counts().values()), time.perf_counter()
    pub = _diagnose(raw, args)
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
    from experiments.config import load_config
    from surrogate_cal.loop.synth import synthesize

    raw = load_config(args.config)
    with _progress() as prog:
        res = synthesize(raw, args.truth, args.out, workers=args.workers, progress=_sweep_bars(prog))
    print(json.dumps(res) if args.json else f"synth: {res['rows']} measurements from {res['dem_runs']} DEM runs -> {res['file']}")
    return 0


def cmd_run(args) -> int:
    from experiments.config import load_config
    from surrogate_cal.chain.pipeline import run_pipeline

    raw = load_config(args.config)
    if args.measurements:
        return cmd_run_measurements(args, raw)
    if args.add_effect:
        from core.errors import ConfigError

        raise ConfigError("--add-effect: needs --measurements FILE (effects are calibrated against measurements)")
    with _progress() as prog:
        res = run_pipeline(raw, args.preset, args.out, workers=args.workers, progress=_sweep_bars(prog),
                           joint=args.joint or None, surrogate=args.surrogate)
    if args.json:
        print(json.dumps(res, default=float))
    else:
        print(f"calibration ({res['preset']} preset): report {res['report']}")
        for name, t in res["targets"].items():
            print(f"  {name}: measured {t['measured']:.2f}, verified {t['verified']:.2f} "
                  f"({100 * t['relative_error']:+.1f} %)")
        for k, v in res["parameters"].items():
            print(f"  {k} = {v:.4g}")
    return 0


def cmd_stage(args) -> int:
    """fit / search / verify on what the store holds (run `sweep` first)."""
    from experiments.config import load_config
    from surrogate_cal.chain import pipeline as pl

    raw = load_config(args.config)
    fits = pl.fit_stage(raw, args.preset, args.out, surrogate=args.surrogate)
    out: dict = {"fit": {n: {"stats": f["fit"].stats, "anova": json.loads(f["fit"].anova.to_json(orient="index")),
                             "warnings": f["warnings"]} for n, f in fits.items()}}
    if args.command in ("search", "verify"):
        out["search"] = pl.search_stage(raw, args.preset, fits, args.out, joint=args.joint or None)
    if args.command == "verify":
        out["verification"] = pl.verify_stage(raw, args.preset, out["search"], args.out, workers=args.workers)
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
            print(f"  {name} verified {r['response']}: {r['simulated_mean']:.2f} vs {r['target']:g} "
                  f"({100 * r['relative_error']:+.1f} %)")
    return 0


def cmd_compare(args) -> int:
    from dem.versions import software_versions
    from experiments.config import load_config
    from surrogate_cal.chain.compare import compare_stage
    from surrogate_cal.report.compare_report import metrics_frame, verdicts, write_compare_report

    raw = load_config(args.config)
    with _progress() as prog:
        res = compare_stage(raw, args.preset, args.out, workers=args.workers, progress=_sweep_bars(prog),
                            verify=not args.no_verify)
    prov = {"config": raw.get("_source"), "preset": res["preset"], "sweep": res["sweep"],
            "verify_seeds": None if args.no_verify else list(raw.get("calibration", {}).get("verify_seeds", [])),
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
    from experiments.config import load_config
    from surrogate_cal.chain.adaptive import adaptive_stage, write_adaptive_report

    raw = load_config(args.config)
    with _progress() as prog:
        res = adaptive_stage(raw, args.preset, args.out, workers=args.workers, progress=_sweep_bars(prog),
                             max_points=args.max_points, tolerance=args.tolerance)
    prov = {"config": raw.get("_source"), "preset": args.preset or raw.get("default_preset"),
            "adaptive": raw.get("calibration", {}).get("adaptive"), "versions": software_versions()}
    report = write_adaptive_report(Path(args.out), res, prov)
    if args.json:
        print(json.dumps({**{k: v for k, v in res.items() if k != "rounds"}, "rounds": len(res["rounds"]),
                          "report": str(report)}, default=float))
        return 0
    print(f"adaptive ({res['status']}): {res['message']}")
    print(f"  {res['dem_runs']} DEM runs, {res['points']} points; report {report}")
    for k, v in res["parameters"].items():
        print(f"  {k} = {v:.4g}")
    return 0


def _config_seed(path) -> int:
    from experiments.config import load_config

    seed = load_config(path).get("seed", 1)
    return int(seed) if isinstance(seed, int) else 1


STORE_COMMANDS = ("sweep", "run", "fit", "search", "verify", "compare", "adaptive", "diagnose", "validate", "demo",
                  "synth")


def _reuse_flag(parser) -> None:
    parser.add_argument("--reuse-stale-runs", action="store_true",
                        help="reuse stored runs that another engine version made (default: run them again, "
                             "and leave them out of fits, with a warning)")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="surrogate-cal",
        description="Calibrate DEM contact parameters against lab tests (compact numba DEM engine).",
    )
    p.add_argument("--version", action="version", version=f"surrogate-cal {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("simulate", help="run a scene file (YAML) and write particle states, wall forces and VTK")
    s.add_argument("scene", help="scene file, e.g. scenes/demo_pile.yaml")
    s.add_argument("--out", default="out/simulate", help="output folder (default: out/simulate)")
    s.add_argument("--threads", type=int, default=None, help="numba threads (default: the scene's, else all cores)")
    s.add_argument("--json", action="store_true", help="print one JSON object with the run summary")
    s.set_defaults(func=cmd_simulate)

    b = sub.add_parser("bench", help="engine throughput on the LIGGGHTS in.bench case (sphere-steps/s)")
    b.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--spheres", type=int, default=3000,
                   help="bed size (default 3000, the LIGGGHTS case; larger beds widen the box at the same depth)")
    b.add_argument("--fill-steps", type=int, default=30000, help="steps before the timed segments (default 30000)")
    b.add_argument("--steps", type=int, default=20000, help="steps of each timed segment (default 20000)")
    b.add_argument("--kernels", action="store_true", help="also time each kernel of a step on the settled bed")
    b.add_argument("--tile-order", choices=("morton", "random", "tiles"), default="morton",
                   help="with --spheres > 3000: bodies in memory in Z-order (default, as an insertion numbers them), "
                        "in random order, or tile after tile")
    b.set_defaults(func=cmd_bench)

    from experiments import experiment_names

    e = sub.add_parser("experiment", help="run one virtual lab test (angle of repose, sliding angle, draft force) from a config")
    e.add_argument("name", choices=experiment_names(), help="which test")
    e.add_argument("--config", default="configs/paper.yaml", help="config file (default: configs/paper.yaml)")
    e.add_argument("--preset", default=None, help="fidelity preset in the config (e.g. paper, fast); default: its default_preset")
    e.add_argument("--set", action="append", metavar="NAME=VALUE",
                   help="override a parameter (e.g. soil_soil.static_friction=0.5), any setting by its dotted path, or a "
                        "condition alias of the measurements CSV (e.g. speed_kmh=6 for draft, mass_g=200); repeatable")
    e.add_argument("--seed", type=int, default=None, help="random seed (default: the config's)")
    e.add_argument("--replicates", type=int, default=1, metavar="N",
                   help="run N seeds (seed, seed+1, ...) and report mean and standard deviation")
    e.add_argument("--out", default=None, help="output folder (default: out/<test>)")
    e.add_argument("--threads", type=int, default=None, help="numba threads (default: automatic)")
    e.add_argument("--json", action="store_true", help="print one JSON object with the result")
    e.set_defaults(func=cmd_experiment)

    w = sub.add_parser("sweep", help="run the calibration designs' DEM runs into the results store (resumable)")
    w.add_argument("config", help="config file with a calibration section, e.g. configs/paper.yaml")
    w.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    w.add_argument("--design", action="append", help="only this design (repeatable; default: all)")
    w.add_argument("--out", default="out/calibration", help="output folder holding the store (default: out/calibration)")
    w.add_argument("--workers", type=int, default=None, help="worker processes (default: the config's, else CPU count)")
    w.add_argument("--scheduler", default=None, help="Dask scheduler address (default: local worker processes)")
    w.add_argument("--retry-failed", action="store_true", help="run stored failures again")
    w.add_argument("--json", action="store_true", help="print one JSON object: total, done, cached, failed, ...")
    w.set_defaults(func=cmd_sweep)

    c = sub.add_parser("compare", help="fit every configured surrogate on the same runs; cross-validation, held-out "
                                       "errors, Sobol indices, each optimum verified by DEM; compare.html")
    c.add_argument("config", help="config file with a calibration section, e.g. configs/paper.yaml")
    c.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    c.add_argument("--out", default="out/calibration", help="output folder (store shared with run/sweep)")
    c.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    c.add_argument("--no-verify", action="store_true", help="skip the full-DEM verification of each optimum")
    c.add_argument("--json", action="store_true", help="print one JSON object with a row per surrogate and response")
    c.set_defaults(func=cmd_compare)

    a = sub.add_parser("adaptive", help="joint calibration of every target with adaptive DEM sampling "
                                        "(GP-guided batches) until the verified error is within a tolerance")
    a.add_argument("config", help="config file with a calibration section, e.g. configs/paper.yaml")
    a.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    a.add_argument("--out", default="out/calibration", help="output folder (store shared with run/sweep)")
    a.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    a.add_argument("--max-points", type=int, default=None, help="budget of points (default: calibration.adaptive.max_points)")
    a.add_argument("--tolerance", type=float, default=None, help="relative error to reach (default: calibration.adaptive.tolerance)")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(func=cmd_adaptive)

    d = sub.add_parser("diagnose", help="compare the calibrated model with measurements, show where it fails, "
                                        "rank the effects that could be missing")
    d.add_argument("config", help="config file with a model section")
    d.add_argument("--measurements", required=True, help="measurements CSV (surrogate_cal/loop/measurements.py)")
    d.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    d.add_argument("--out", default="out/diagnose", help="output folder (store, model.html)")
    d.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    d.add_argument("--candidates", default=None, help="comma list of effects to try (default: model.candidates or all)")
    d.add_argument("--json", action="store_true", help="print one JSON object: chi2_per_dof, effects (best first), ...")
    d.set_defaults(func=cmd_diagnose)

    v = sub.add_parser("validate", help="simulated vs measured per condition at the config's parameters (the "
                                        "paper's Table 10: draft force vs field values per speed)")
    v.add_argument("config", help="config file (the calibrated parameters, or --set them)")
    v.add_argument("--measurements", required=True, help="measurements CSV with the field or lab values")
    v.add_argument("--test", action="append", default=None, help="only rows of this test (repeatable; default: all)")
    v.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    v.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter or setting; repeatable")
    v.add_argument("--seeds", type=int, nargs="+", default=[1], help="DEM seeds per row (default: 1)")
    v.add_argument("--out", default="out/validate", help="output folder (store, validation.html)")
    v.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    v.add_argument("--json", action="store_true", help="print one JSON object with the rows")
    v.set_defaults(func=cmd_validate)

    m = sub.add_parser("demo", help="the model-vs-measurement loop on a shipped data set with a hidden effect: "
                                    "calibrate, see where it fails, find the missing effect, add it (a few minutes)")
    m.add_argument("--config", default=str(DEMO_CONFIG), help="config with a model section (default: %(default)s)")
    m.add_argument("--measurements", default=str(DEMO_DATA), help="measurements CSV (default: %(default)s)")
    m.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
    m.add_argument("--out", default="out/demo", help="output folder (store, model.html)")
    m.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    m.add_argument("--json", action="store_true", help="print one JSON object (as diagnose --json)")
    m.set_defaults(func=cmd_demo)

    y = sub.add_parser("synth", help="synthetic measurements from a truth model (DEM with any effects)")
    y.add_argument("config", help="config file")
    y.add_argument("--truth", required=True, help="truth YAML (surrogate_cal/loop/synth.py)")
    y.add_argument("--out", required=True, help="measurements CSV to write")
    y.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    y.add_argument("--json", action="store_true", help="print one JSON object")
    y.set_defaults(func=cmd_synth)

    stages = (
        ("run", cmd_run, "the whole calibration: designs, sweep, response surfaces, search, DEM verification, report"),
        ("fit", cmd_stage, "fit the response surfaces on the stored runs; write ANOVA, coefficients, equations"),
        ("search", cmd_stage, "fit, then search the surfaces for the parameters that hit the targets"),
        ("verify", cmd_stage, "fit, search, then verify the best solution by full DEM (3 seeds)"),
    )
    for name, func, text in stages:
        g = sub.add_parser(name, help=text)
        g.add_argument("config", help="config file with a calibration section, e.g. configs/paper.yaml")
        g.add_argument("--preset", default=None, help="fidelity preset (default: the config's default_preset)")
        g.add_argument("--out", default="out/calibration", help="output folder (store, tables, report.html)")
        g.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
        g.add_argument("--surrogate", default=None,
                       help="surrogate to search on: a name under calibration.surrogates or a kind (rsm2, gp, pce); "
                            "default: calibration.surrogate")
        g.add_argument("--joint", action="store_true", help="also search all designs' factors at once against every target")
        if name == "run":
            g.add_argument("--measurements", default=None,
                           help="calibrate the config's model section against this measurements CSV instead")
            g.add_argument("--add-effect", action="append", default=None,
                           help="switch on an effect (surrogate_cal.loop.effects) for this calibration (repeatable)")
        g.add_argument("--json", action="store_true", help="print one JSON object")
        g.set_defaults(func=func)
    for name in STORE_COMMANDS:
        _reuse_flag(sub.choices[name])
    return p


def main(argv: list[str] | None = None) -> int:
    from core.errors import ConfigError, MeasurementError, SimulationError, StoreError

    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help()
        return 0
    from surrogate_cal.runs.store import REUSE_STALE_ENV

    before = os.environ.get(REUSE_STALE_ENV)
    if getattr(args, "reuse_stale_runs", False):  # every store this command opens reuses stale runs
        os.environ[REUSE_STALE_ENV] = "1"
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"surrogate-cal: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"surrogate-cal: simulation failed: {exc}", file=sys.stderr)
        return 3
    except MeasurementError as exc:
        print(f"surrogate-cal: measurement failed: {exc}", file=sys.stderr)
        return 3
    except StoreError as exc:
        print(f"surrogate-cal: results store: {exc}", file=sys.stderr)
        return 4
    finally:
        if before is None:
            os.environ.pop(REUSE_STALE_ENV, None)
        else:
            os.environ[REUSE_STALE_ENV] = before


if __name__ == "__main__":
    sys.exit(main())
