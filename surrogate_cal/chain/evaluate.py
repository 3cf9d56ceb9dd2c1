"""The calibration problem as a function: parameters in, the lab tests' values out
(``surrogate-cal evaluate``), for any optimiser or calibration tool outside surrogate-cal (ACCES,
GrainLearning, a user's own loop; tools/peer_benchmark/).

`problem(study)` describes it: the parameters (the union of the calibration designs' factors,
with their ranges), the tests (each design's experiment) and the preset's targets. `evaluate`
runs every test at one parameter set and seed through the study's results store (a repeated
call is a cache hit; a failed run gives None), so every run an outside tool asks for is counted
and kept like the project's own.
"""

from __future__ import annotations

from typing import Mapping

from core.errors import ConfigError

from surrogate_cal.study import Study


def problem(study: Study) -> dict:
    """{"preset", "parameters": {name: {"low", "high"}}, "tests": {design: experiment},
    "targets": {design: {"value", "std", "band"}}, "verification", "verify_seeds"} of the study's
    calibration (band: the half-width within which a verified mean meets the target)."""
    from surrogate_cal.chain.calibration import target_for

    cal, ranges = study.calibration, study.raw.get("parameters") or {}
    names = list(dict.fromkeys(f for d in study.designs.values() for f in d.factors))
    targets = {}
    for n in study.designs:
        t = target_for(cal, study.chosen_preset, n)
        if t is not None:
            targets[n] = {"value": t.value, "std": t.std}
    from surrogate_cal.chain.verification import band

    for n, t in targets.items():
        t["band"] = band(t["value"], t["std"], cal.verification)
    return {"preset": study.chosen_preset,
            "parameters": {n: {"low": float(ranges[n]["low"]), "high": float(ranges[n]["high"])} for n in names},
            "tests": {n: d.experiment for n, d in study.designs.items()}, "targets": targets,
            "verification": cal.verification.model_dump(), "verify_seeds": list(cal.verify_seeds)}


def evaluate(study: Study, params: Mapping[str, float], seed: int, tests=None, workers=None, progress=None) -> dict:
    """Every test (default: every design with a target, else every design) at ``params`` with
    ``seed``: {"values": {design: value or None}, "errors": {design: message}, "parameters", "seed"}.
    A parameter outside its range is refused (an optimiser's step outside the box is its bug to
    see, not a run to store)."""
    from surrogate_cal.chain.pipeline import _run_records
    from surrogate_cal.runs.sweep import Point

    desc = problem(study)
    names = list(tests) if tests else (list(desc["targets"]) or list(desc["tests"]))
    unknown = [n for n in names if n not in desc["tests"]]
    if unknown:
        raise ConfigError(f"evaluate --test {unknown}: not calibration designs; allowed: {', '.join(desc['tests'])}")
    for name, v in params.items():
        r = desc["parameters"].get(name)
        eps = 1e-9 * (r["high"] - r["low"]) if r is not None else 0.0  # an optimiser's rounding at the ends
        if r is not None and not r["low"] - eps <= float(v) <= r["high"] + eps:
            raise ConfigError(f"evaluate: {name} = {float(v):g} is outside its range [{r['low']:g}, {r['high']:g}]; "
                              "allowed: values within parameters.<name>; fix: keep the optimiser in the box")
    pts = [Point.make(desc["tests"][n], dict(params), int(seed)) for n in names]
    rows, _ = _run_records(study, pts, workers, progress, "evaluate")
    values = {n: (r.get("value") if r.get("status") == "done" else None) for n, r in zip(names, rows)}
    errors = {n: f"{r.get('error_type')}: {r.get('error')}" for n, r in zip(names, rows) if r.get("status") == "failed"}
    return {"parameters": {k: float(v) for k, v in params.items()}, "seed": int(seed), "values": values,
            "errors": errors}


def verify_point(study: Study, params: Mapping[str, float], workers=None, progress=None) -> dict:
    """Noise-aware verification (`surrogate_cal.chain.pipeline.verify_parameters`) of one parameter
    set on every test with a target: the decision, the seeds used, each target's mean, interval and
    band, and the DEM runs it took (stored runs included: a repeat costs nothing)."""
    from surrogate_cal.chain.pipeline import verify_parameters

    desc = problem(study)
    if not desc["targets"]:
        raise ConfigError(f"calibration.targets.{desc['preset']}: no targets; fix: give the designs targets")
    targets = {n: (t["value"], t["std"]) for n, t in desc["targets"].items()}
    responses = {n: desc["tests"][n] for n in targets}
    v = verify_parameters(study, dict(params), responses, targets, workers=workers, progress=progress)
    return {"parameters": {k: float(x) for k, x in params.items()}, "decision": v["decision"], "seeds": v["seeds"],
            "targets": v["targets"], "capped": v["capped"], "dem_runs": len(v["seeds"]) * len(targets)}
