"""Synthetic measurements from a truth model (``surrogate-cal synth``): the acceptance data of the
model-vs-measurement loop, made by the DEM itself with effects the calibrated model may lack.

Truth file (YAML)::

    preset: fast                  # fidelity preset of the DEM runs (default: the config's)
    set:                          # the truth: any parameters or settings, effects included
      soil_soil.static_friction: 0.5
      soil_soil.cohesion: 8000
    replicates: 3                 # readings per row (DEM runs with seeds seed, seed + 1, ...)
    seed: 11                      # first DEM seed; also seeds the measurement noise
    noise: {sd: 0.3, rel: 0.0}    # added to every reading: N(0, sd + rel |value|)
    rows:                         # one measurement per row: test, conditions (as in the CSV), role
      - {test: repose, mass_g: 100}
      - {test: repose, mass_g: 300, replicates: 5}
      - {test: sliding, mass_g: 50, role: validate}

Each row's value is the mean of its readings, ``std`` their standard deviation (ddof 1), ``n``
their count; the file's comment header names the truth file and its SHA-256.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np
from pydantic import Field

from core.errors import ConfigError
from core.validation import Int, Model, Real, read_yaml, validate_model

if TYPE_CHECKING:
    from surrogate_cal.study import Study


class Noise(Model):
    sd: Real = Field(0.0, ge=0, description="absolute noise sd per reading")
    rel: Real = Field(0.0, ge=0, description="relative noise sd per reading")


class Truth(Model):
    preset: Optional[str] = Field(None, description="preset of the DEM runs")
    set: dict[str, Any] = Field(default_factory=dict, description="dotted name -> truth value")
    replicates: Int = Field(3, ge=1, description="readings per row")
    seed: Int = Field(11, ge=0, description="first DEM seed and noise seed")
    noise: Noise = Field(default_factory=Noise, description="measurement noise")
    rows: list[dict[str, Any]] = Field(min_length=1, description="test, conditions, optional replicates and role")


def synthesize(study: "Study", truth_path, out_csv, workers=None, progress=None) -> dict:
    """Write the measurements CSV ``out_csv`` of the truth file (module docstring) from DEM runs of
    the study's config at the truth's preset; the runs go to the study's ``store_at``, else to a
    store beside the CSV."""
    from dataclasses import replace

    from experiments import get_experiment

    from surrogate_cal.loop.measurements import SETTING, load_measurements, write_measurements
    from surrogate_cal.chain.pipeline import run_values
    from surrogate_cal.runs.sweep import Point

    truth_path = Path(truth_path)
    truth = validate_model(Truth, read_yaml(truth_path, "truth file")[0], str(truth_path))
    preset = truth.preset
    raw = study.raw
    # validate the rows' tests and conditions with the measurements loader
    rows = []
    for r in truth.rows:
        if "test" not in r:
            raise ConfigError(f"{truth_path}: rows: {r!r} has no test; fix: give each row a test")
        q = get_experiment(r["test"]).quantity if r["test"] in _names() else "?"
        cond = {k: v for k, v in r.items() if k not in ("test", "replicates", "role")}
        rows.append({"test": r["test"], "quantity": q, "value": 0.0, "std": 1.0, "n": 1,
                     "role": r.get("role", "calibrate"), **cond})
    with tempfile.TemporaryDirectory() as tmp:
        probe = Path(tmp) / "rows.csv"
        write_measurements(probe, rows)
        parsed = load_measurements(probe, raw, preset=preset)
    runs = replace(study, preset=preset, store_at=study.store_at or Path(str(out_csv) + ".store.sqlite"))
    store = runs.store
    pts, spans = [], []
    for r, m in zip(truth.rows, parsed):
        n = int(r.get("replicates", truth.replicates))
        spans.append((len(pts), n))
        for j in range(n):
            pts.append(Point.make(m.test, {**truth.set, **dict(m.overrides)}, truth.seed + j))
    vals, summ = run_values(runs, pts, workers, progress, "synth")
    if summ.failed:
        raise ConfigError(f"synth: {summ.failed} DEM runs failed; see {store.path}")
    missing = [k for k, (start, n) in enumerate(spans) if any(v is None for v in vals[start:start + n])]
    if missing:
        r = truth.rows[missing[0]]
        raise ConfigError(f"synth: {truth_path}: rows {[k + 1 for k in missing]} (first: {r}) have runs that gave no "
                          "value, only a bound (censored: e.g. a sample that did not slide by "
                          "experiments.sliding.tilt.max_angle_deg); a measurements CSV holds values only; fix: raise "
                          "the test's limit (e.g. experiments.sliding.tilt.max_angle_deg) in the config given to synth")
    rng = np.random.default_rng(truth.seed)
    out_rows = []
    for (start, n), m in zip(spans, parsed):
        v = np.array(vals[start:start + n], float)
        v = v + rng.normal(0.0, 1.0, n) * (truth.noise.sd + truth.noise.rel * np.abs(v))
        out_rows.append({"test": m.test, "quantity": m.quantity, "value": float(v.mean()),
                         "std": float(v.std(ddof=1)) if n > 1 else 0.0, "n": n, "role": m.role,
                         **dict(m.conditions), **{SETTING + k: v for k, v in m.settings}})
    sha = hashlib.sha256(truth_path.read_bytes()).hexdigest()
    write_measurements(out_csv, out_rows, comment=f"synthetic: truth {truth_path.name} sha256 {sha}; "
                                                 f"preset {preset}; DEM seeds {truth.seed}..")
    return {"rows": len(out_rows), "dem_runs": len(pts), "file": str(out_csv), "truth_sha256": sha}


def _names():
    from experiments import experiment_names

    return experiment_names()
