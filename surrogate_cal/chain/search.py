"""Search the parameter space of a fitted surrogate for the values that reproduce the targets.

Objective: the sum over targets of ((prediction - value) / std)^2 (chi-square), in the coded box
[-1, 1]^k of the design's factor ranges (the design region of an inscribed central composite
design). Two searchers:

- `slsqp_multistart`: scipy SLSQP from ``starts`` Latin-hypercube points (seeded);
- `optuna_search`: Optuna TPE or CMA-ES, with a persistent study (SQLite file) that resumes.

`distinct_solutions` keeps the good minima that differ (coded distance > ``min_distance``), ranked
by misfit, then by the surrogate's prediction uncertainty (a point near the design centre is
trusted more). `solution_warnings` flags a solution outside the design region or on a bound.
`identifiability` says, per parameter, how far the good solutions spread: a parameter the targets
do not pin down spreads over its range (the paper found restitution barely matters for sliding).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

Predict = Callable[[np.ndarray], np.ndarray]  # (n, k) coded -> (n,) predictions


@dataclass
class Solution:
    coded: np.ndarray
    misfit: float  # chi-square at the solution
    predictions: dict[str, float]
    uncertainty: float  # surrogate prediction standard error (largest over targets), NaN if unknown
    method: str
    warnings: list[str] = field(default_factory=list)


def chi2(predictors: dict[str, Predict], targets: dict[str, tuple[float, float]], X: np.ndarray) -> np.ndarray:
    X = np.atleast_2d(X)
    total = np.zeros(X.shape[0])
    for name, f in predictors.items():
        value, std = targets[name]
        total += ((f(X) - value) / std) ** 2
    return total


def slsqp_multistart(predictors, targets, k: int, starts: int = 40, seed: int = 0) -> list[Solution]:
    sampler = qmc.LatinHypercube(d=k, seed=seed)
    x0s = 2.0 * sampler.random(starts) - 1.0
    out = []
    h = 1e-6

    def fun_and_grad(x):
        # the value and a forward-difference gradient from one batched call per predictor
        # (k + 1 points at once; a surrogate's predict costs mostly per call, not per point)
        P = np.repeat(x[None, :], k + 1, axis=0)
        steps = np.where(x + h <= 1.0, h, -h)
        P[1:][np.arange(k), np.arange(k)] += steps
        v = chi2(predictors, targets, P)
        return float(v[0]), (v[1:] - v[0]) / steps

    for x0 in x0s:
        res = minimize(fun_and_grad, x0, jac=True, method="SLSQP",
                       bounds=[(-1.0, 1.0)] * k, options={"ftol": 1e-12, "maxiter": 300})
        x = np.clip(res.x, -1.0, 1.0)
        out.append(Solution(x, float(chi2(predictors, targets, x)[0]), {}, math.nan, "slsqp"))
    return out


def problem_digest(predictors, targets, names: list[str], sampler: str, seed: int) -> str:
    """A fingerprint of a search problem: the targets, the factor names, the sampler and its seed,
    and each surrogate's predictions at 16 fixed points of the coded box (a refitted surrogate or a
    changed target is another problem, so a persistent study never mixes trial values of two)."""
    import hashlib
    import json

    probe = 2 * qmc.Sobol(d=len(names), scramble=True, seed=12345).random(16) - 1
    key = {"targets": {n: [float(v) for v in targets[n]] for n in sorted(targets)}, "names": list(names),
           "sampler": sampler, "seed": int(seed),
           "surrogates": {n: [float(f"{v:.10g}") for v in np.ravel(predictors[n](probe))] for n in sorted(predictors)}}
    return hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]


def optuna_search(predictors, targets, names: list[str], trials: int = 200, seed: int = 0,
                  sampler: str = "tpe", storage: str | None = None, study_name: str = "calibration") -> list[Solution]:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    samplers = {"tpe": lambda: optuna.samplers.TPESampler(seed=seed),
                "cmaes": lambda: optuna.samplers.CmaEsSampler(seed=seed)}
    if sampler not in samplers:
        from core.errors import ConfigError

        raise ConfigError(f"search.sampler: {sampler!r} is not allowed; allowed: {', '.join(samplers)}")
    if storage is not None:  # a stored study resumes only for the same problem (its trial values stay true)
        study_name = f"{study_name}-{problem_digest(predictors, targets, names, sampler, seed)}"
    study = optuna.create_study(direction="minimize", sampler=samplers[sampler](), storage=storage,
                                study_name=study_name, load_if_exists=storage is not None)

    def objective(trial):
        x = np.array([trial.suggest_float(n, -1.0, 1.0) for n in names])
        return float(chi2(predictors, targets, x)[0])

    remaining = max(0, trials - len(study.trials))
    if remaining:
        study.optimize(objective, n_trials=remaining)
    good = sorted(study.trials, key=lambda t: t.value if t.value is not None else math.inf)[: max(10, trials // 10)]
    return [Solution(np.array([t.params[n] for n in names]), float(t.value), {}, math.nan, f"optuna-{sampler}")
            for t in good if t.value is not None]


def distinct_solutions(cands: list[Solution], predictors, targets, stderr: Callable[[np.ndarray], float] | None = None,
                       max_solutions: int = 5, min_distance: float = 0.25, chi2_ok: float = 1.0) -> list[Solution]:
    """Good (misfit <= chi2_ok, or the best if none is) and mutually distinct solutions, ranked."""
    for c in cands:
        c.predictions = {n: float(f(c.coded[None, :])[0]) for n, f in predictors.items()}
        c.uncertainty = float(stderr(c.coded)) if stderr is not None else math.nan
    good = [c for c in cands if c.misfit <= chi2_ok] or sorted(cands, key=lambda c: c.misfit)[:1]
    # rank: misfit in bands of 0.1 chi-square, then the surrogate's uncertainty
    good.sort(key=lambda c: (round(c.misfit, 1), c.uncertainty if math.isfinite(c.uncertainty) else 0.0))
    chosen: list[Solution] = []
    for c in good:
        if all(np.linalg.norm(c.coded - o.coded) > min_distance for o in chosen):
            chosen.append(c)
        if len(chosen) == max_solutions:
            break
    return chosen


def solution_warnings(sol: Solution, names: list[str], tol: float = 1e-6) -> list[str]:
    out = []
    for n, x in zip(names, sol.coded):
        if abs(x) > 1 + tol:
            out.append(f"{n} lies outside the design region (coded {x:+.3f})")
        elif abs(abs(x) - 1) <= 1e-3:
            out.append(f"{n} is on a bound of the design region (coded {x:+.3f}): the optimum may lie beyond it")
    return out


def identifiability(cands: list[Solution], names: list[str], chi2_ok: float = 1.0) -> dict[str, dict]:
    """Per parameter: the coded range spanned by the solutions that fit (misfit <= chi2_ok)."""
    good = np.array([c.coded for c in cands if c.misfit <= chi2_ok])
    out = {}
    for j, n in enumerate(names):
        if len(good) == 0:
            out[n] = {"identified": False, "coded_min": None, "coded_max": None, "reason": "no solution fits"}
            continue
        lo, hi = float(good[:, j].min()), float(good[:, j].max())
        span = hi - lo
        out[n] = {"identified": span < 0.5, "coded_min": lo, "coded_max": hi,
                  "reason": ("pinned down by the targets" if span < 0.5 else
                             f"solutions that fit span {span / 2:.0%} of its range: the targets cannot decide it")}
    return out
