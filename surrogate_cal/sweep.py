"""Sweeps: many runs of a virtual test at design points, in parallel, into the results store.

`run_sweep` resolves every point (experiment, parameter values, seed) against the config and
preset, looks its key up in the `ResultsStore` (a finished run is a cache hit and is not run
again; a stored failure is not retried unless ``retry_failed``), runs the rest in worker processes
(``workers``, default: the CPU count) or on a Dask cluster (``scheduler`` address), and writes each
finished or failed run to the store as soon as it returns. Only this process writes to the store,
so workers never contend for it; a sweep killed at any moment resumes where it stopped.

A stored run made by another engine version (`dem.versions.engine_version`; store.py) is not a
cache hit: it is run again and replaced, with a warning naming the count and the versions, unless
``reuse_stale_runs`` (default: the store's setting; CLI ``--reuse-stale-runs``) reuses it, also
with a warning. Each run is stored with the engine version of the worker that made it.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import time
import traceback
from collections.abc import Mapping
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Callable

from dem.errors import ConfigError

from .store import ResultsStore, run_key, stale_message

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Point:
    """One run to do: an experiment at parameter values (dotted names) with a seed."""

    experiment: str
    params: tuple[tuple[str, float], ...]
    seed: int

    @classmethod
    def make(cls, experiment: str, params: Mapping[str, Any], seed: int) -> "Point":
        """Numbers become floats; other settings (a condition such as a plate size [0.3, 0.3]) are
        kept, lists as tuples."""
        def norm(v):
            if isinstance(v, (list, tuple)):
                return tuple(norm(x) for x in v)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                return float(v)
            return v

        return cls(experiment, tuple(sorted((str(k), norm(v)) for k, v in params.items())), int(seed))

    @property
    def param_dict(self) -> dict[str, float]:
        return dict(self.params)


@dataclass(frozen=True)
class Planned:
    point: Point
    key: str
    config_hash: str
    preset: str | None


@dataclass
class SweepSummary:
    """Counts of a sweep: ``total`` points, ``done`` (finished now or before), ``cached`` (of those,
    found in the store), ``failed`` (now or before), ``ran`` (executed by this call), ``stale``
    (stored runs another engine version made: run again, or reused with ``reuse_stale_runs``)."""

    total: int = 0
    done: int = 0
    cached: int = 0
    failed: int = 0
    ran: int = 0
    stale: int = 0
    wall_seconds: float = 0.0
    keys: list[str] = field(default_factory=list)
    errors: list[dict[str, Any]] = field(default_factory=list)
    worker_engines: dict[str, int] = field(default_factory=dict)  # runs made by workers of another engine version

    def to_dict(self) -> dict[str, Any]:
        return {"total": self.total, "done": self.done, "cached": self.cached, "failed": self.failed,
                "ran": self.ran, "stale": self.stale, "wall_seconds": self.wall_seconds, "errors": self.errors}


def plan(raw: Mapping, points, preset: str | None = None, sets=()) -> list[Planned]:
    """Resolve every point (validating its config) and compute its store key."""
    from experiments import get_experiment
    from experiments.config import resolve

    out = []
    for p in points:
        exp = get_experiment(p.experiment)
        cfg = resolve(raw, p.experiment, preset, tuple(sets) + p.params, exp.Settings)
        params = cfg.key_parameters()
        out.append(Planned(p, run_key(p.experiment, cfg.config_hash, params, p.seed), cfg.config_hash, cfg.preset))
    return out


def _execute(raw: dict, experiment: str, preset: str | None, sets: tuple, seed: int) -> dict[str, Any]:
    """Worker body: run one experiment; never raises (errors come back as data). The result names
    the engine version of this worker process."""
    from dem.versions import engine_version
    from experiments.run import run_experiment

    version = engine_version()  # before the run, as near as can be to when the engine's code was read
    t0 = time.perf_counter()
    try:
        res = run_experiment(raw, experiment, preset, sets, seed, None)
        out = {"status": "done", "value": res.value, "unit": res.unit, "result": res.to_dict(),
               "wall_seconds": res.wall_seconds}
    except Exception as exc:  # a failed run is data for the store, not a crash of the sweep
        kind = type(exc).__name__
        msg = str(exc) if str(exc) else traceback.format_exc(limit=3)
        out = {"status": "failed", "error_type": kind, "error": msg, "wall_seconds": time.perf_counter() - t0}
    out["engine_version"] = version
    return out


def run_sweep(raw: Mapping, points, store: ResultsStore, preset: str | None = None, sets=(),
              workers: int | None = None, scheduler: str | None = None, retry_failed: bool = False,
              progress: Callable[[SweepSummary, int, float | None], None] | None = None,
              reuse_stale_runs: bool | None = None) -> SweepSummary:
    """Run every point not yet in the store made by this engine version; returns the `SweepSummary`.

    ``progress(summary, remaining, eta_seconds)`` is called after each finished run.
    ``reuse_stale_runs``: reuse stored runs another engine version made (default: the store's
    setting, `ResultsStore.reuse_stale_runs`).
    """
    t_start = time.perf_counter()
    raw = dict(raw)
    reuse = store.reuse_stale_runs if reuse_stale_runs is None else reuse_stale_runs
    planned = plan(raw, points, preset, sets)
    summary = SweepSummary(total=len(planned), keys=[p.key for p in planned])
    todo: list[Planned] = []
    stale: list[dict] = []
    seen = set()
    for p in planned:
        if p.key in seen:  # the same point listed twice runs once
            continue
        seen.add(p.key)
        row = store.get(p.key)
        if row is not None and row["status"] != "running" and store.is_stale(row):
            stale.append(row)
            if not reuse:
                todo.append(p)
                continue
        if row is not None and row["status"] == "done":
            summary.done += 1
            summary.cached += 1
        elif row is not None and row["status"] == "failed" and not retry_failed:
            summary.failed += 1
            summary.errors.append({"key": p.key, "params": p.point.param_dict, "seed": p.point.seed,
                                   "error_type": row["error_type"], "error": row["error"]})
        else:
            todo.append(p)
    summary.total = len(seen)
    summary.stale = len(stale)
    if stale:
        log.warning(stale_message(store.path, stale, store.engine_version, reuse,
                                  "running them again (their new results replace them)"))
    if progress is not None:
        progress(summary, len(todo), None)
    if todo:
        if scheduler:
            _run_dask(raw, todo, store, preset, sets, scheduler, summary, progress, t_start)
        else:
            _run_local(raw, todo, store, preset, sets, workers, summary, progress, t_start)
    if summary.worker_engines:
        made = ", ".join(f"{v}: {n}" for v, n in sorted(summary.worker_engines.items()))
        log.warning(f"results store {store.path}: workers ran another engine version than this process "
                    f"({store.engine_version}) and their runs are stored under theirs ({made}), so the next sweep "
                    "here counts them as stale; fix: run the workers from the same checkout and library versions "
                    "(or do not edit dem/ or experiments/ during a sweep)")
    summary.wall_seconds = time.perf_counter() - t_start
    return summary


def _record(store: ResultsStore, p: Planned, out: dict, summary: SweepSummary) -> None:
    args = (p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed, p.preset)
    version = out.get("engine_version") or store.engine_version  # a worker that died reported none
    if version != store.engine_version:
        summary.worker_engines[version] = summary.worker_engines.get(version, 0) + 1
    summary.ran += 1
    if out["status"] == "done":
        store.record_done(*args, out["value"], out["unit"], out["result"], out["wall_seconds"], version)
        summary.done += 1
    else:
        store.record_failed(*args, out["error_type"], out["error"], out["wall_seconds"], version)
        summary.failed += 1
        summary.errors.append({"key": p.key, "params": p.point.param_dict, "seed": p.point.seed,
                               "error_type": out["error_type"], "error": out["error"]})


def _eta(t_start: float, ran: int, remaining: int) -> float | None:
    if ran == 0:
        return None
    per = (time.perf_counter() - t_start) / ran
    return per * remaining


def _run_local(raw, todo, store, preset, sets, workers, summary, progress, t_start) -> None:
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ConfigError(f"workers: {workers!r} is not allowed; allowed: an integer >= 1")
    if n == 1:
        for k, p in enumerate(todo):
            store.mark_running(p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed, p.preset)
            _record(store, p, _execute(raw, p.point.experiment, preset, tuple(sets) + p.point.params, p.point.seed),
                    summary)
            if progress is not None:
                rem = len(todo) - k - 1
                progress(summary, rem, _eta(t_start, summary.ran, rem))
        return
    # spawn, not fork: a process that already ran the engine's OpenMP kernels cannot fork safely
    # (GNU OpenMP terminates the child), and spawned workers start from a clean state
    with ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {}
        for p in todo:
            store.mark_running(p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed, p.preset)
            try:
                f = pool.submit(_execute, raw, p.point.experiment, preset, tuple(sets) + p.point.params, p.point.seed)
            except BrokenProcessPool as exc:
                _record(store, p, _died(exc), summary)
                continue
            futures[f] = p
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in finished:
                try:
                    out = f.result()
                except BrokenProcessPool as exc:  # a worker was killed (out of memory, a signal, a crash)
                    out = _died(exc)
                _record(store, futures[f], out, summary)
            if progress is not None:
                progress(summary, len(pending), _eta(t_start, summary.ran, len(pending)))


def _died(exc: Exception) -> dict[str, Any]:
    return {"status": "failed", "error_type": "WorkerDied",
            "error": f"the worker process died before the run finished ({exc}); rerun with --retry-failed",
            "wall_seconds": 0.0}


def _run_dask(raw, todo, store, preset, sets, scheduler, summary, progress, t_start) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ConfigError(
            f"scheduler: {scheduler!r} needs dask.distributed, which is not installed; "
            "fix: pip install 'dask[distributed]', or run without a scheduler (local worker processes)"
        ) from None
    with Client(scheduler) as client:
        owner = {}
        for p in todo:
            store.mark_running(p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed, p.preset)
            f = client.submit(_execute, raw, p.point.experiment, preset, tuple(sets) + p.point.params, p.point.seed,
                              pure=False)
            owner[f] = p
        remaining = len(todo)
        for f in as_completed(list(owner)):
            _record(store, owner[f], f.result(), summary)
            remaining -= 1
            if progress is not None:
                progress(summary, remaining, _eta(t_start, summary.ran, remaining))
