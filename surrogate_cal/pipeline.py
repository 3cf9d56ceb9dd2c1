"""The calibration chain, stage by stage (what ``surrogate-cal sweep`` / ``run`` call).

Stages: `sweep_stage` (designs -> DEM runs in the results store). Fitting, search, verification
and the report build on the store (issue 4, in progress).
"""

from __future__ import annotations

import os
from pathlib import Path

from .calibration import calibration_config, design_points
from .store import ResultsStore
from .sweep import SweepSummary, run_sweep


def store_for(raw: dict, out: str | os.PathLike) -> ResultsStore:
    cal = calibration_config(raw)
    return ResultsStore(Path(out) / cal.store)


def sweep_stage(raw: dict, preset: str | None, out: str | os.PathLike, designs=None, workers: int | None = None,
                scheduler: str | None = None, retry_failed: bool = False, progress=None) -> dict:
    """Run every design point of the chosen designs (default: all) into the store under ``out``.

    Returns ``{"total", "done", "cached", "failed", "ran", "designs": {name: summary}}``.
    ``progress(design_name, summary, remaining, eta_s)`` after each finished run.
    """
    cal = calibration_config(raw)
    names = list(cal.designs) if not designs else list(designs)
    unknown = [n for n in names if n not in cal.designs]
    if unknown:
        from dem.errors import ConfigError

        raise ConfigError(f"--design {unknown}: not in calibration.designs; allowed: {', '.join(cal.designs)}")
    store = ResultsStore(Path(out) / cal.store)
    per: dict[str, SweepSummary] = {}
    for name in names:
        _, points = design_points(raw, cal.designs[name])
        cb = None if progress is None else (lambda s, rem, eta, _n=name: progress(_n, s, rem, eta))
        per[name] = run_sweep(raw, points, store, preset=preset, workers=workers or cal.workers,
                              scheduler=scheduler or cal.scheduler, retry_failed=retry_failed, progress=cb)
    totals = {k: sum(getattr(s, k) for s in per.values()) for k in ("total", "done", "cached", "failed", "ran")}
    return {**totals, "store": str(store.path), "designs": {n: s.to_dict() for n, s in per.items()}}
