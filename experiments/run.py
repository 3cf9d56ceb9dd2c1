"""Run a registered experiment from a config file: the Python API under ``surrogate-cal experiment``."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from .config import load_config, resolve
from .engines import run_on_engine
from .registry import ExperimentResult, get_experiment


def run_experiment(config: str | os.PathLike | Mapping, name: str, preset: str | None = None,
                   sets=(), seed: int | None = None, out: str | os.PathLike | None = None,
                   progress=None, threads: int | None = None) -> ExperimentResult:
    """Resolve ``config`` (a file or a raw mapping) for experiment ``name`` with ``preset`` and the
    ``sets`` overrides ((dotted name, value) pairs), run it with ``seed`` (default: the config's) and
    write its files under ``out`` (None: write nothing). Returns the `ExperimentResult`."""
    exp = get_experiment(name)
    raw = load_config(config) if not isinstance(config, Mapping) else dict(config)
    cfg = resolve(raw, name, preset, tuple(sets), exp.Settings)
    seed = cfg.common.seed if seed is None else int(seed)
    return run_on_engine(exp, cfg, seed, None if out is None else Path(out), progress, threads)


def replicate_summary(results: list[ExperimentResult]) -> dict:
    """Mean, sample standard deviation (ddof = 1) and range of the values of seed replicates; failed
    or NaN values are counted and left out."""
    import math

    import numpy as np

    vals = np.array([r.value for r in results], dtype=float)
    ok = vals[np.isfinite(vals)]
    return {
        "seeds": [r.seed for r in results],
        "values": [None if not math.isfinite(v) else float(v) for v in vals],
        "n": int(ok.size),
        "n_nan": int(vals.size - ok.size),
        "mean": float(ok.mean()) if ok.size else None,
        "std": float(ok.std(ddof=1)) if ok.size > 1 else None,
        "min": float(ok.min()) if ok.size else None,
        "max": float(ok.max()) if ok.size else None,
        "wall_seconds": [r.wall_seconds for r in results],
    }


def run_replicates(config, name: str, seeds, preset: str | None = None, sets=(), out=None,
                   progress=None, threads: int | None = None) -> tuple[list[ExperimentResult], dict]:
    """Run ``name`` once per seed (outputs under ``out/seed_<n>``); returns the results and
    `replicate_summary` of them: the seed-to-seed spread is the DEM noise of this test."""
    results = []
    for seed in seeds:
        sub = None if out is None else Path(out) / f"seed_{int(seed)}"
        results.append(run_experiment(config, name, preset, sets, int(seed), sub, progress, threads))
    return results, replicate_summary(results)
