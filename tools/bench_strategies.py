"""Benchmark (not a test): DEM runs each calibration strategy needs, against the central composite
designs' fixed budget.

Strategies, each on its own results store under OUT/<strategy> so none reuses another's runs:

- ``ccd``: the paper's chain (`surrogate-cal run`): two 20-run rotatable CCDs (3 factors each),
  RSM, search, verification with 3 seeds; its budget is fixed, the errors are what it reaches;
- ``adaptive-<surrogate>`` (`surrogate-cal adaptive`): joint 6-factor calibration, a 12-point Latin
  hypercube, then GP- (or PCE-) guided batches until a solution is verified (noise-aware,
  surrogate_cal.chain.verification) to meet every target within its band, or the budget of points
  is spent; ``adaptive-multi_fidelity``: the same with the two-level guide, its start design run at
  the cheap preset ``--low`` and a nested half of it at ``--preset`` (its cheap runs counted as
  below);
- ``multi-fidelity`` (`surrogate-cal multi-fidelity`): each design's 20 points at the cheap preset
  ``--low`` (default ``coarse``), a quarter of them (one at the cheap model's own optimum) at
  ``--preset``, the two-level surrogate, search, verification at ``--preset`` and up to ``--refine``
  rounds that add the verification runs to the high level while a design is not met. Its DEM runs
  are the runs at ``--preset`` plus the cheap ones counted at their measured cost (the mean wall time
  of a cheap run over a full one, per test, from the store: both ran in the same sweep).

"Reached" is the verification's decision "met" for every target (the mean's interval inside the
band of 2 x the target's std), for every strategy alike.

DEM runs count every test run (a 6-factor point runs both tests) and the verification runs.

    python tools/bench_strategies.py --preset fast --out out/bench_strategies --markdown
    python tools/bench_strategies.py --preset fast --seeds 1,2,3,4,5 --strategies ccd --markdown

``--seeds``: repeat each strategy with other random draws: seed k gives the designs' DEM runs the
seeds k, k+1, ... (calibration.designs.*.seed), the verification the seeds 100 k + 1, ... and
adaptive its start design seed k + 2 and DEM seed k; the table gives each run and the medians.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def analytic_config(raw: dict, noise_sd: float) -> dict:
    """The paper's designs and targets on the analytic test: both 'tests' are one smooth function
    of their own three parameters (plus a weak dependence on the other three), so the DEM's
    noise is replaced by a known ``noise_sd``; the targets are its values at coded 0.3."""
    import copy

    raw = copy.deepcopy(raw)
    cal = raw["calibration"]
    responses = {}
    for name, d in cal["designs"].items():
        f = d["factors"]
        others = [x for d2 in cal["designs"].values() for x in d2["factors"] if x not in f]
        responses[name] = {"intercept": 30.0 if name == "repose" else 15.0,
                           "linear": {f[2]: 6.0, f[1]: 2.0, f[0]: 0.3, **{o: 0.2 for o in others}},
                           "quadratic": {f[2]: -0.8}, "interactions": {f"{f[1]}*{f[2]}": 0.5},
                           "noise_sd": noise_sd}
    # one analytic experiment per design: the experiment name is the design's, registered below
    from experiments.analytic import Analytic
    from experiments.registry import register

    for name in responses:
        exp = f"analytic_{name}"
        register(type(exp, (Analytic,), {"name": exp}))
        raw["experiments"][exp] = responses[name]
        cal["designs"][name]["experiment"] = exp
    x = 0.3
    targets = {}
    for name, r in responses.items():
        value = r["intercept"] + sum(r["linear"].values()) * x + sum(r["quadratic"].values()) * x * x \
            + sum(r["interactions"].values()) * x * x
        targets[name] = {"value": value, "std": max(noise_sd, 0.01), "note": "analytic truth at coded 0.3"}
    cal["targets"] = {p: dict(targets) for p in (raw.get("presets") or {"paper": {}})}
    cal.setdefault("adaptive", {})["batch"] = 2  # as with two DEM workers
    return raw


def _low_cost_share(store_path, low: str, high: str) -> float:
    """The mean wall time of a finished run at the ``low`` preset over one at ``high``, per experiment
    and averaged over the experiments weighted by their low runs, from the store's own records: what
    one cheap run costs in full runs (both measured in the same sweep, under the same load)."""
    import sqlite3

    con = sqlite3.connect(str(store_path))
    try:
        rows = con.execute("SELECT experiment, preset, AVG(wall_seconds), COUNT(*) FROM runs WHERE status = 'done' "
                           "GROUP BY experiment, preset").fetchall()
    finally:
        con.close()
    by = {(e, p): (w, n) for e, p, w, n in rows}
    num = den = 0.0
    for (exp, preset), (w, n) in by.items():
        if preset == low and (exp, high) in by:
            num += n * w / by[(exp, high)][0]
            den += n
    return num / den if den else float("nan")


def _cheap_runs_counted(store_path, low: str, high: str, high_runs: int, low_runs: int) -> dict:
    """The cheap runs of a two-level strategy and what they count for: ``low_runs`` at their
    measured cost share (`_low_cost_share`) added to the ``high_runs``."""
    cost = _low_cost_share(store_path, low, high)
    return {"low_runs": low_runs, "low_cost_share": cost, "dem_runs_equivalent": high_runs + low_runs * cost}


def with_draw(raw: dict, draw: int | None) -> dict:
    """``raw`` with the random draws of seed ``draw`` (module docstring); None: as it is."""
    import copy

    if draw is None:
        return raw
    raw = copy.deepcopy(raw)
    cal = raw["calibration"]
    for d in cal["designs"].values():
        d["seed"] = draw
    cal["verify_seeds"] = [100 * draw + k for k in (1, 2, 3)]
    ad = cal.setdefault("adaptive", {})
    ad["seed"] = draw
    ad["initial"] = {**(ad.get("initial") or {"kind": "latin_hypercube", "n": 12}), "seed": draw + 2}
    return raw


def main(argv=None) -> int:
    from experiments.config import load_config
    from surrogate_cal.chain.adaptive import adaptive_stage
    from surrogate_cal.chain.multi_fidelity import multi_fidelity_stage
    from surrogate_cal.chain.pipeline import run_pipeline
    from surrogate_cal.study import Study

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=str(ROOT / "configs" / "paper.yaml"))
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--out", default="out/bench_strategies")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tolerance", type=float, default=None, help="relative floor of the verification band "
                    "(default: the config's)")
    ap.add_argument("--max-points", type=int, default=40)
    ap.add_argument("--strategies", default="ccd,adaptive-gp", help="comma list: ccd, adaptive-gp, adaptive-pce, "
                    "adaptive-multi_fidelity (its start design at --low), multi-fidelity")
    ap.add_argument("--low", default="coarse", help="multi-fidelity: the low-fidelity preset (default coarse)")
    ap.add_argument("--refine", type=int, default=2, help="multi-fidelity: refinement rounds while a design is not "
                    "met (calibration.multi_fidelity.refine; default 2)")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--seeds", default=None, help="comma list of draws (module docstring); default: the config's seeds")
    ap.add_argument("--analytic", type=float, default=None, metavar="NOISE_SD",
                    help="instead of the DEM: the analytic test (a known smooth response in the six parameters, "
                         "seeded noise of this sd per run, targets at a known optimum)")
    args = ap.parse_args(argv)
    raw = load_config(args.config)
    if args.analytic is not None:
        raw = analytic_config(raw, args.analytic)
        if args.workers != 1:  # worker processes would not know the stand-in tests registered here
            print("--analytic: running with --workers 1 (the stand-in tests exist in this process only)",
                  file=sys.stderr)
            args.workers = 1
    out = Path(args.out)
    rows = []
    draws = [None] if args.seeds is None else [int(k) for k in args.seeds.split(",")]
    for strat, draw in [(s, k) for s in args.strategies.split(",") for k in draws]:
        t0 = time.perf_counter()
        raw_k, sub = with_draw(raw, draw), out / (strat if draw is None else f"{strat}_seed{draw}")
        if strat == "ccd":
            res = run_pipeline(Study(raw_k, args.preset, sub), workers=args.workers)
            verification = json.loads((sub / "summary.json").read_text())["verification"]
            runs = res["sweep"]["total"] + sum(len(r["seeds"]) for rws in verification.values() for r in rws)
            errs = {n: t["relative_error"] for n, t in res["targets"].items()}
            rows.append({"strategy": strat, "seed": draw, "dem_runs": runs, "status": "fixed budget",
                         "errors": errs, "reached": all(t["decision"] == "met" for t in res["targets"].values()),
                         "decisions": {n: t["decision"] for n, t in res["targets"].items()},
                         "parameters": res["parameters"], "wall_s": time.perf_counter() - t0})
        elif strat.startswith("adaptive-"):
            ad = raw_k["calibration"].setdefault("adaptive", {})
            ad["surrogate"] = strat.split("-", 1)[1]
            if ad["surrogate"] == "multi_fidelity":
                ad["low"] = args.low
            study = Study(raw_k, args.preset, sub)
            res = adaptive_stage(study, workers=args.workers, max_points=args.max_points, tolerance=args.tolerance)
            last = res["rounds"][-1] if res["rounds"] else {}
            errs = (res["verified"] or {}).get("relative_error") or last.get("verified_relative_error") \
                or last.get("checked_relative_error", {})
            row = {"strategy": strat, "seed": draw, "dem_runs": res["dem_runs"], "status": res["status"],
                   "errors": errs, "reached": res["status"] == "converged", "parameters": res["parameters"],
                   "rounds": res["rounds"], "wall_s": time.perf_counter() - t0}
            if res.get("low_runs"):
                row.update(_cheap_runs_counted(study.store_path, args.low, args.preset, res["dem_runs"], res["low_runs"]))
            rows.append(row)
        elif strat == "multi-fidelity":
            mf = raw_k["calibration"].setdefault("multi_fidelity", {})
            mf.update({"low": args.low, "refine": args.refine})
            study = Study(raw_k, args.preset, sub)
            res = multi_fidelity_stage(study, workers=args.workers)
            designs = res["designs"]
            decisions = {r["response"]: r["decision"] for d in designs.values() for r in d["verification"]}
            errs = {r["response"]: (r["simulated_mean"] - r["target"]) / r["target"]
                    for d in designs.values() for r in d["verification"]}
            runs = res["dem_runs"]
            rows.append({"strategy": strat, "seed": draw, "dem_runs": runs["high"],
                         **_cheap_runs_counted(study.store_path, args.low, args.preset, runs["high"], runs["low"]),
                         "status": f"{len(res['rounds'])} round(s)", "errors": errs,
                         "reached": all(v == "met" for v in decisions.values()), "decisions": decisions,
                         "parameters": {k: v for d in designs.values() for k, v in d["multi_fidelity_optimum"].items()},
                         "wall_s": time.perf_counter() - t0})
        else:
            ap.error(f"--strategies: {strat!r} is not known; allowed: ccd, adaptive-gp, adaptive-pce, "
                     "adaptive-multi_fidelity, multi-fidelity")
        (out / "bench_strategies.json").write_text(json.dumps(rows, indent=1, default=float))
    if args.markdown:
        case = args.preset if args.analytic is None else f"analytic, noise sd {args.analytic:g}"
        print(f"| strategy ({case}) | seed | DEM runs | status | relative errors | verified (met) | wall (s) |")
        print("|---|---|---|---|---|---|---|")
        for r in rows:
            e = ", ".join(f"{k} {100 * v:+.1f} %" for k, v in r["errors"].items())
            runs = r["dem_runs"] if "low_runs" not in r else (
                f"{r['dem_runs']} + {r['low_runs']} {args.low} (= {r['dem_runs_equivalent']:.0f})")
            print(f"| {r['strategy']} | {r['seed'] if r['seed'] is not None else '-'} | {runs} | {r['status']} "
                  f"| {e} | {'yes' if r['reached'] else 'no'} | {r['wall_s']:.0f} |")
        import statistics

        for strat in dict.fromkeys(r["strategy"] for r in rows):
            rs = [r for r in rows if r["strategy"] == strat]
            met = [r["dem_runs"] for r in rs if r["reached"]]
            n = [r.get("dem_runs_equivalent", r["dem_runs"]) for r in rs]
            print(f"| {strat}: median | {len(rs)} draws | {statistics.median(n):.0f} | "
                  f"met in {len(met)} of {len(rs)} | | | |")
    else:
        print(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
