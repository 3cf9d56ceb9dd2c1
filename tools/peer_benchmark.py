"""Benchmark (not a test): DEM runs to a verified solution for the open peers, ACCES (PyPI
``coexist``) and GrainLearning (``grainlearning``), on the same calibration problem as
surrogate-cal's own strategies (tools/bench_strategies.py).

The peers pin numpy < 2, which the engine's numba does not take, so they live in their own
virtual environment and reach the lab tests through ``surrogate-cal evaluate`` (JSON in, JSON
out, every run in one results store):

    python3 -m venv ../peers-venv
    ../peers-venv/bin/pip install coexist==0.3.2 grainlearning==2.0.5
    ../peers-venv/bin/python tools/peer_benchmark.py --surrogate-cal .venv/bin/surrogate-cal \\
        --config configs/paper.yaml --preset fast --peers acces,grainlearning --seeds 1,2,3 \\
        --budget 120 --out out/peers --markdown

Protocol, the same for every strategy: the peer proposes batches of parameter sets (ACCES: a
CMA-ES population per epoch; GrainLearning: the samples of one iteration of its Bayesian
filter); each set runs every test once (one DEM run per test; seed ``--run-seed``); the error a
peer minimises is the chi-square sum_j ((y_j - target_j) / std_j)^2. After each batch the best
set so far (least chi-square of its runs) is verified when it is new and each of its runs lies
within its verification band (2 x the target's std, the config's ``calibration.verification``):
``surrogate-cal evaluate --verify``, noise-aware, its runs counted. The count stops at the first
verification that says "met" (every target's mean interval inside its band): DEM runs = the
peer's runs up to that batch + every verification run until then. A peer that reaches its
budget of runs without one is reported as not verified, with its runs.

The peers run to their own end (or the budget) first and are then replayed batch by batch, so
the verifications do not change what a peer does (their runs come from the same store and cost
the same either way).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path


class EvaluationError(RuntimeError):
    """`surrogate-cal evaluate` itself failed (our side, not the peer's)."""


class Evaluator:
    """The lab tests behind ``surrogate-cal evaluate`` (another venv's executable)."""

    def __init__(self, exe: str, config: str, preset: str, out: Path, seed: int):
        self.exe, self.config, self.preset, self.out, self.seed = exe, config, preset, Path(out), seed

    def _call(self, extra, params=None) -> dict:
        cmd = [self.exe, "evaluate", self.config, "--preset", self.preset, "--out", str(self.out)] + extra
        if params is not None:
            cmd += ["--params", "-"]
        got = subprocess.run(cmd, input=None if params is None else json.dumps(params), capture_output=True,
                             text=True)
        if got.returncode != 0:
            raise EvaluationError(f"{' '.join(cmd)} failed ({got.returncode}): {got.stderr.strip()[-500:]}")
        return json.loads(got.stdout.strip().splitlines()[-1])

    def describe(self) -> dict:
        return self._call(["--describe"])

    def evaluate(self, params: dict) -> dict:
        return self._call(["--seed", str(self.seed)], params)["values"]

    def verify(self, params: dict) -> dict:
        return self._call(["--verify"], params)


def chi2(values: dict, targets: dict) -> float:
    if any(values.get(n) is None for n in targets):
        return float("inf")
    return sum(((values[n] - t["value"]) / t["std"]) ** 2 for n, t in targets.items())


def replay(batches: list[list[dict]], targets: dict, ev: Evaluator, tests: int) -> dict:
    """The protocol (module docstring) over a peer's batches [{"params", "values"}, ...]."""
    runs, best, best_key, checks = 0, None, None, []
    for b, batch in enumerate(batches, start=1):
        runs += tests * len(batch)
        for e in batch:
            if best is None or chi2(e["values"], targets) < chi2(best["values"], targets):
                best = e
        key = json.dumps(best["params"], sort_keys=True) if best else None
        inside = best is not None and all(best["values"].get(n) is not None
                                          and abs(best["values"][n] - t["value"]) <= t["band"]
                                          for n, t in targets.items())
        if inside and key != best_key:
            best_key = key
            v = ev.verify(best["params"])
            runs += v["dem_runs"]
            checks.append({"batch": b, "runs_so_far": runs, "decision": v["decision"], "seeds": len(v["seeds"]),
                           "parameters": best["params"]})
            if v["decision"] == "met":
                return {"verified": True, "dem_runs": runs, "batches": b, "parameters": best["params"],
                        "checks": checks}
    return {"verified": False, "dem_runs": runs, "batches": len(batches),
            "parameters": best["params"] if best else None, "checks": checks}


def run_grainlearning(prob: dict, ev: Evaluator, seed: int, budget: int, samples: int, workers: int,
                      crashes: list) -> list:
    """GrainLearning 2.0.5's iterative Bayesian filter with a callback that runs each iteration's
    samples (``samples`` per iteration, its defaults otherwise) until ``budget`` parameter sets. An
    exception inside GrainLearning ends it: the message goes to ``crashes``, the iterations run are
    kept (a failure of `surrogate-cal evaluate` itself is raised)."""
    import numpy as np
    from grainlearning import BayesianCalibration

    names = list(prob["parameters"])
    tnames = list(prob["targets"])
    batches = []

    class Budget(Exception):
        pass

    def callback(calib):
        # GrainLearning 2.0.5's resampling sizes its next draw from num_samples_max, which its secant
        # search can leave below num_samples (even <= 0: scikit-learn then refuses to sample, seen on
        # seed 2); keeping it at least num_samples only restores the draw it intends
        calib.system.num_samples_max = max(int(calib.system.num_samples_max), int(calib.system.num_samples))
        P = calib.system.param_data
        with ThreadPoolExecutor(workers) as pool:
            vals = list(pool.map(lambda row: ev.evaluate(dict(zip(names, map(float, row)))), P))
        batches.append([{"params": dict(zip(names, map(float, row))), "values": v} for row, v in zip(P, vals)])
        sim = np.array([[[v[n] if v.get(n) is not None else np.nan] for n in tnames] for v in vals], float)
        # a failed run: the worst value seen (the filter cannot take NaN)
        for j in range(sim.shape[1]):
            col = sim[:, j, 0]
            col[~np.isfinite(col)] = np.nanmax(col) if np.isfinite(col).any() else 0.0
        calib.system.set_sim_data(sim)
        if sum(len(b) for b in batches) >= budget:
            raise Budget()

    np.random.seed(seed)
    calib = BayesianCalibration.from_dict({
        "num_iter": max(1, budget // samples + 1),
        "callback": callback,
        "system": {"param_min": [prob["parameters"][n]["low"] for n in names],
                   "param_max": [prob["parameters"][n]["high"] for n in names],
                   "param_names": names, "num_samples": samples,
                   "obs_data": np.array([[prob["targets"][n]["value"]] for n in tnames], float),
                   "obs_names": tnames, "ctrl_data": np.array([0.0]), "sim_name": "surrogate_cal",
                   "inv_obs_weight": [1.0 / prob["targets"][n]["std"] ** 2 for n in tnames]},
        "inference": {"Bayes_filter": {"ess_target": 0.3}, "sampling": {"max_num_components": 2}},
        "save_fig": -1,
    })
    try:
        calib.run()
    except Budget:
        pass
    except EvaluationError:
        raise
    except Exception as exc:  # the peer's own failure: reported with the batches it ran
        crashes.append(f"{type(exc).__name__}: {exc} (after {len(batches)} iterations)")
    return batches


ACCES_SCRIPT = '''#!/usr/bin/env python3
# ACCESS PARAMETERS START
import coexist
parameters = coexist.create_parameters(variables={names!r}, minimums={lows!r}, maximums={highs!r})
# ACCESS PARAMETERS END
import json, os, fcntl, subprocess
values = dict(zip(parameters.index, map(float, parameters["value"])))
got = subprocess.run({cmd!r} + ["--params", "-"], input=json.dumps(values), capture_output=True, text=True)
out = json.loads(got.stdout.strip().splitlines()[-1])["values"] if got.returncode == 0 else {{}}
targets = {targets!r}
error = sum(((out[n] - t["value"]) / t["std"]) ** 2 for n, t in targets.items()) \\
    if all(out.get(n) is not None for n in targets) else 1e12
with open({log!r}, "a") as fh:
    fcntl.flock(fh, fcntl.LOCK_EX)
    fh.write(json.dumps({{"params": values, "values": out}}) + "\\n")
    fh.flush()
with open({log!r}) as fh:
    n = sum(1 for _ in fh)
if n >= {budget}:
    open({stop!r}, "w").write(str(n))
'''


def run_acces(prob: dict, ev: Evaluator, seed: int, budget: int, batch: int, workdir: Path, crashes: list) -> list:
    """ACCES (coexist 0.3.2, CMA-ES) on a script that runs the tests through `surrogate-cal evaluate`
    and logs each evaluation; stopped once ``budget`` parameter sets ran (it would go on until
    its own sigma target). ACCES ending with an error before that goes to ``crashes`` (the last
    line of its acces.err), the epochs run are kept."""
    workdir.mkdir(parents=True, exist_ok=True)
    log, stop = workdir / "evaluations.jsonl", workdir / "STOP"
    for f in (log, stop):
        if f.exists():
            f.unlink()
    names = list(prob["parameters"])
    cmd = [ev.exe, "evaluate", ev.config, "--preset", ev.preset, "--out", str(ev.out), "--seed", str(ev.seed)]
    script = workdir / "simulation.py"
    script.write_text(ACCES_SCRIPT.format(names=names, lows=[prob["parameters"][n]["low"] for n in names],
                                          highs=[prob["parameters"][n]["high"] for n in names], cmd=cmd,
                                          targets=prob["targets"], log=str(log), stop=str(stop), budget=budget))
    driver = workdir / "driver.py"
    driver.write_text(f"import coexist\ncoexist.Access({str(script)!r}).learn(num_solutions={batch}, "
                      f"target_sigma=0.1, random_seed={seed}, verbose=1)\n")
    p = subprocess.Popen([sys.executable, str(driver)], cwd=workdir, stdout=subprocess.DEVNULL,
                         stderr=open(workdir / "acces.err", "w"), start_new_session=True)
    while p.poll() is None:
        if stop.exists():
            os.killpg(p.pid, signal.SIGTERM)
            break
        time.sleep(1.0)
    p.wait()
    if p.returncode != 0 and not stop.exists():
        err = (workdir / "acces.err").read_text().strip().splitlines()
        crashes.append(f"ACCES exited with {p.returncode}: {err[-1] if err else '(no message)'}")
    rows = [json.loads(x) for x in log.read_text().splitlines()] if log.exists() else []
    return [rows[i:i + batch] for i in range(0, len(rows), batch)]  # one epoch per batch of solutions


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate-cal", required=True, help="the surrogate-cal executable of the project's venv")
    ap.add_argument("--config", required=True)
    ap.add_argument("--preset", default="fast")
    ap.add_argument("--peers", default="acces,grainlearning")
    ap.add_argument("--seeds", default="1", help="peer seeds, comma list")
    ap.add_argument("--budget", type=int, default=120, help="parameter sets per peer run")
    ap.add_argument("--batch", type=int, default=8, help="ACCES solutions per epoch, GrainLearning samples per iteration")
    ap.add_argument("--run-seed", type=int, default=1, help="DEM seed of the peers' runs")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="out/peers")
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)
    # absolute: ACCES runs its script in a folder of its own, where a relative path would not resolve
    args.surrogate_cal = str(Path(args.surrogate_cal).absolute())
    out = Path(args.out).absolute()
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for peer in args.peers.split(","):
        for seed in map(int, args.seeds.split(",")):
            ev = Evaluator(args.surrogate_cal, str(Path(args.config).absolute()), args.preset, out / "store", args.run_seed)
            prob = ev.describe()
            t0 = time.perf_counter()
            crashes: list[str] = []
            if peer == "grainlearning":
                batches = run_grainlearning(prob, ev, seed, args.budget, args.batch, args.workers, crashes)
            elif peer == "acces":
                batches = run_acces(prob, ev, seed, args.budget, args.batch, out / f"acces_{seed}", crashes)
            else:
                ap.error(f"--peers: {peer!r}; allowed: acces, grainlearning")
            res = replay(batches, prob["targets"], ev, len(prob["targets"]))
            rows.append({"peer": peer, "seed": seed, **res, "sets_run": sum(len(b) for b in batches),
                         "crashed": crashes[0] if crashes else None, "wall_s": time.perf_counter() - t0})
            (out / "peer_benchmark.json").write_text(json.dumps(rows, indent=1))
    if args.markdown:
        print("| peer | seed | verified | DEM runs to it | parameter sets run | wall (s) | crashed |")
        print("|---|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r['peer']} | {r['seed']} | {'yes' if r['verified'] else 'no'} | {r['dem_runs']} | "
                  f"{r['sets_run']} | {r['wall_s']:.0f} | {r['crashed'] or ''} |")
    else:
        print(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
