"""The `surrogate-cal` command line: a thin layer over the Python API.

The parser and `main` are here; the commands live by job in `engine` (simulate, bench,
experiment), `chain` (sweep, run, fit, search, verify, compare, adaptive) and `loop` (run
--measurements, validate, diagnose, demo, synth), their shared helpers in `common`.

Library code raises `ConfigError` / `SimulationError`; here they become a one-line message on
stderr and exit code 2 (bad input) or 3 (unstable run, or a test whose result cannot be read).
"""

from __future__ import annotations

import argparse
import logging
import os
import sys

from surrogate_cal import __version__
from surrogate_cal.cli.engine import cmd_bench, cmd_experiment, cmd_simulate
from surrogate_cal.cli.chain import (cmd_adaptive, cmd_compare, cmd_evaluate, cmd_export, cmd_multi_fidelity, cmd_run,
                                    cmd_stage, cmd_sweep)
from surrogate_cal.cli.loop import DEMO_CONFIG, DEMO_DATA, cmd_demo, cmd_diagnose, cmd_synth, cmd_validate


STORE_COMMANDS = ("sweep", "run", "fit", "search", "verify", "compare", "adaptive", "multi-fidelity", "evaluate",
                  "diagnose", "validate", "demo", "synth")


def _store_flags(parser) -> None:
    parser.add_argument("--reuse-stale-runs", action="store_true",
                        help="reuse stored runs that another engine version made (default: run them again, "
                             "and leave them out of fits, with a warning)")
    parser.add_argument("--store", default=None, metavar="FILE",
                        help="results store file (default: the output folder's, calibration.store); one store "
                             "shared by several --out folders lets data sets of one apparatus reuse each other's "
                             "runs while each keeps its own reports")


def _engine_flag(parser) -> None:
    from experiments.engines import KINDS

    parser.add_argument("--engine", choices=KINDS, default=None,
                        help="the simulator behind the lab tests (default: the config's engine.kind, else dem; "
                             "docs/engines.md)")


def _calibration_args(parser, preset_help: str = "fidelity preset (default: the config's default_preset)") -> None:
    """The positional config, --preset and --engine of every command that reads a calibration section."""
    parser.add_argument("config", help="config file with a calibration section, e.g. configs/paper.yaml")
    parser.add_argument("--preset", default=None, help=preset_help)
    _engine_flag(parser)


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
    _engine_flag(e)
    e.add_argument("--json", action="store_true", help="print one JSON object with the result")
    e.set_defaults(func=cmd_experiment)

    w = sub.add_parser("sweep", help="run the calibration designs' DEM runs into the results store (resumable)")
    _calibration_args(w)
    w.add_argument("--design", action="append", help="only this design (repeatable; default: all)")
    w.add_argument("--out", default="out/calibration", help="output folder holding the store (default: out/calibration)")
    w.add_argument("--workers", type=int, default=None, help="worker processes (default: the config's, else CPU count)")
    w.add_argument("--scheduler", default=None, help="Dask scheduler address (default: local worker processes)")
    w.add_argument("--retry-failed", action="store_true", help="run stored failures again")
    w.add_argument("--json", action="store_true", help="print one JSON object: total, done, cached, failed, ...")
    w.set_defaults(func=cmd_sweep)

    c = sub.add_parser("compare", help="fit every configured surrogate on the same runs; cross-validation, held-out "
                                       "errors, Sobol indices, each optimum verified by DEM; compare.html")
    _calibration_args(c)
    c.add_argument("--out", default="out/calibration", help="output folder (store shared with run/sweep)")
    c.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    c.add_argument("--no-verify", action="store_true", help="skip the full-DEM verification of each optimum")
    c.add_argument("--json", action="store_true", help="print one JSON object with a row per surrogate and response")
    c.set_defaults(func=cmd_compare)

    a = sub.add_parser("adaptive", help="joint calibration of every target with adaptive DEM sampling "
                                        "(GP-guided batches) until a solution is verified to meet every target within its band")
    _calibration_args(a)
    a.add_argument("--out", default="out/calibration", help="output folder (store shared with run/sweep)")
    a.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    a.add_argument("--max-points", type=int, default=None, help="budget of points (default: calibration.adaptive.max_points)")
    a.add_argument("--tolerance", type=float, default=None, help="relative floor of the verification band (default: calibration.adaptive.tolerance, else "
                   "calibration.verification.tolerance)")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(func=cmd_adaptive)

    m = sub.add_parser("multi-fidelity", help="calibrate at the study's preset from every design point at a cheap "
                                              "preset and a nested few at the full one (two-level co-kriging)")
    _calibration_args(m, "the high fidelity (default: the config's default_preset)")
    m.add_argument("--low", default=None, help="the low-fidelity preset (default: calibration.multi_fidelity.low)")
    m.add_argument("--high-points", type=int, default=None,
                   help="design points re-run at the high preset (default: calibration.multi_fidelity.high_points)")
    m.add_argument("--refine", type=int, default=None, metavar="N",
                   help="rounds that add a design's verification runs to its high level and search and verify again "
                        "while it is not met (default: calibration.multi_fidelity.refine)")
    m.add_argument("--out", default="out/multi_fidelity", help="output folder (store, multi_fidelity.html)")
    m.add_argument("--workers", type=int, default=None, help="worker processes (default: CPU count)")
    m.add_argument("--json", action="store_true", help="print one JSON object")
    m.set_defaults(func=cmd_multi_fidelity)

    v = sub.add_parser("evaluate", help="the calibration's lab tests at one parameter set, as JSON (for outside "
                                        "optimisers: ACCES, GrainLearning, your own loop)")
    _calibration_args(v)
    v.add_argument("--params", default=None, metavar="FILE", help='parameters as a JSON object {"name": value} in '
                                                                   "FILE, or - for standard input")
    v.add_argument("--set", action="append", metavar="NAME=VALUE", help="a parameter (repeatable; after --params)")
    v.add_argument("--seed", type=int, default=1, help="DEM seed (default 1)")
    v.add_argument("--test", action="append", help="only this design's test (repeatable; default: every design "
                                                   "with a target)")
    v.add_argument("--describe", action="store_true", help="print the problem instead: parameters with ranges, "
                                                           "tests, targets")
    v.add_argument("--verify", action="store_true", help="verify the parameters noise-aware instead (seeds from "
                                                         "calibration.verify_seeds on until every target is decided)")
    v.add_argument("--out", default="out/evaluate", help="output folder holding the store")
    v.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    v.set_defaults(func=cmd_evaluate)

    from surrogate_cal.export import FORMATS

    x = sub.add_parser("export", help="the calibrated parameters as another engine's input (LIGGGHTS lines, an EDEM "
                                      "table) or a config fragment, with the conventions converted")
    x.add_argument("run_dir", help="the --out folder of surrogate-cal run, adaptive or multi-fidelity")
    x.add_argument("--format", choices=FORMATS, default="yaml", help="yaml (default), liggghts or edem-table")
    x.add_argument("--config", default=None, help="the config file (default: the one the calibration names)")
    x.add_argument("--out", default=None, metavar="FILE", help="write to FILE (default: standard output)")
    x.set_defaults(func=cmd_export)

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
        ("verify", cmd_stage, "fit, search, then verify the best solution by full DEM (noise-aware: 3 to 12 seeds)"),
    )
    for name, func, text in stages:
        g = sub.add_parser(name, help=text)
        _calibration_args(g)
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
        _store_flags(sub.choices[name])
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
