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
import threading
import time
import traceback
from collections import deque
from collections.abc import Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Callable

from dem.deadline import check_limit
from core.errors import ConfigError

from surrogate_cal.runs.store import BUSY, CLAIMED, HEARTBEAT_SECONDS, LEASE_SECONDS, ResultsStore, new_owner, run_key, stale_message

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


def _execute(raw: dict, experiment: str, preset: str | None, sets: tuple, seed: int,
             max_run_seconds: float | None = None) -> dict[str, Any]:
    """Worker body: run one experiment within ``max_run_seconds`` of wall time (None: no limit);
    never raises (errors come back as data). The result names the engine version of this worker
    process."""
    from dem.deadline import run_deadline
    from dem.versions import engine_version
    from experiments.run import run_experiment

    version = engine_version()  # before the run, as near as can be to when the engine's code was read
    t0 = time.perf_counter()
    try:
        with run_deadline(max_run_seconds):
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
              reuse_stale_runs: bool | None = None, max_run_seconds: float | None = None) -> SweepSummary:
    """Run every point not yet in the store made by this engine version; returns the `SweepSummary`.

    ``progress(summary, remaining, eta_seconds)`` is called after each finished run.
    ``reuse_stale_runs``: reuse stored runs another engine version made (default: the store's
    setting, `ResultsStore.reuse_stale_runs`). ``max_run_seconds``: the wall-time limit of one run
    (`dem.deadline`; None: none); a run past it is stored as failed (``RunTimeLimitError``).

    Each run is claimed in the store just before it starts (`ResultsStore.claim`), so another sweep
    on the same store at the same time runs other points, waits for the ones this sweep holds and
    takes over those of a sweep that died.
    """
    t_start = time.perf_counter()
    raw = dict(raw)
    check_limit(max_run_seconds)  # before any run: a bad limit would otherwise fail every run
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
        if row is not None and (row["status"] == "done" or (row["status"] == "failed" and not retry_failed)):
            _count_stored(summary, p, row)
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
        job = _Job(raw, preset, tuple(sets), max_run_seconds, store, retry_failed, not reuse, new_owner())
        with _Heartbeat(store, job.owner):
            if scheduler:
                _run_dask(job, todo, scheduler, summary, progress, t_start)
            else:
                _run_local(job, todo, workers, summary, progress, t_start)
    if summary.worker_engines:
        made = ", ".join(f"{v}: {n}" for v, n in sorted(summary.worker_engines.items()))
        log.warning(f"results store {store.path}: workers ran another engine version than this process "
                    f"({store.engine_version}) and their runs are stored under theirs ({made}), so the next sweep "
                    "here counts them as stale; fix: run the workers from the same checkout and library versions "
                    "(or do not edit dem/ or experiments/ during a sweep)")
    summary.wall_seconds = time.perf_counter() - t_start
    return summary


def _count_stored(summary: SweepSummary, p: Planned, row: dict) -> None:
    """Count a run found in the store (finished or failed before, or by another sweep meanwhile)."""
    if row["status"] == "done":
        summary.done += 1
        summary.cached += 1
    else:
        summary.failed += 1
        summary.errors.append({"key": p.key, "params": p.point.param_dict, "seed": p.point.seed,
                               "error_type": row["error_type"], "error": row["error"]})


@dataclass(frozen=True)
class _Job:
    """What every run of one sweep shares."""

    raw: dict
    preset: str | None
    sets: tuple
    max_run_seconds: float | None
    store: ResultsStore
    retry_failed: bool
    rerun_stale: bool
    owner: str

    def args(self, p: Planned) -> tuple:
        return (self.raw, p.point.experiment, self.preset, self.sets + p.point.params, p.point.seed,
                self.max_run_seconds)

    def claim(self, p: Planned) -> tuple[str, dict | None]:
        return self.store.claim(p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed,
                                p.preset, self.owner, self.retry_failed, self.rerun_stale)


class _Heartbeat:
    """A thread that renews the sweep's claims every `HEARTBEAT_SECONDS`; on leaving (normally or
    not) the claims are released, so the next sweep can take over what did not finish."""

    def __init__(self, store: ResultsStore, owner: str):
        self.store, self.owner = store, owner
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="sweep-heartbeat", daemon=True)

    def _loop(self) -> None:
        while not self._stop.wait(HEARTBEAT_SECONDS):
            try:
                self.store.beat(self.owner)
            except Exception as exc:  # a missed beat only shortens the lease; the sweep goes on
                log.warning(f"sweep heartbeat: {exc}")

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()
        try:
            self.store.release(self.owner)
        except Exception as err:  # leaving on a store error: the lease expires by itself
            log.warning(f"sweep: could not release its claims ({err}); another sweep takes them over "
                        f"{LEASE_SECONDS:g} s after the last heartbeat")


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


WAIT_POLL_SECONDS = 0.5  # how often a sweep looks at runs another sweep holds


def _schedule(job: _Job, todo: list[Planned], slots: int, submit, wait_any, summary: SweepSummary,
              progress, t_start: float) -> None:
    """Keep up to ``slots`` runs going: claim the next point just before submitting it
    (``submit(planned) -> future``), record each result as it comes (``wait_any(futures,
    timeout) -> finished futures``, whose ``result()`` is the worker's dict or raises
    BrokenProcessPool), count points another sweep finished, and wait for those it holds."""
    queue = deque(todo)
    waiting: list[Planned] = []
    running: dict[Any, Planned] = {}

    def report():
        if progress is not None:
            left = len(queue) + len(waiting) + len(running)
            progress(summary, left, _eta(t_start, summary.ran, left))

    while queue or waiting or running:
        while queue and len(running) < slots:
            p = queue.popleft()
            outcome, row = job.claim(p)
            if outcome == CLAIMED:
                try:
                    running[submit(p)] = p
                except BrokenProcessPool as exc:
                    _record(job.store, p, _died(exc), summary)
            elif outcome == BUSY:
                waiting.append(p)
            else:  # finished or failed by another sweep since this one looked
                _count_stored(summary, p, row)
                report()
        if not running:
            if waiting:  # only runs another sweep holds are left: look again in a moment
                time.sleep(WAIT_POLL_SECONDS)
                queue.extend(waiting)
                waiting.clear()
            continue
        for f in wait_any(list(running), WAIT_POLL_SECONDS if waiting else None):
            p = running.pop(f)
            try:
                out = f.result()
            except BrokenProcessPool as exc:  # a worker was killed (out of memory, a signal, a crash)
                out = _died(exc)
            _record(job.store, p, out, summary)
            report()
        if waiting:
            queue.extend(waiting)
            waiting.clear()


def _run_local(job: _Job, todo, workers, summary, progress, t_start) -> None:
    n = workers or os.cpu_count() or 1
    if n < 1:
        raise ConfigError(f"workers: {workers!r} is not allowed; allowed: an integer >= 1")
    if n == 1:
        def run_here(p: Planned) -> Future:
            f: Future = Future()
            f.set_result(_execute(*job.args(p)))
            return f

        _schedule(job, todo, 1, run_here, lambda fs, timeout: fs, summary, progress, t_start)
        return
    # spawn, not fork: a process that already ran the engine's OpenMP kernels cannot fork safely
    # (GNU OpenMP terminates the child), and spawned workers start from a clean state
    with ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn")) as pool:
        def wait_any(fs, timeout):
            return wait(fs, timeout=timeout, return_when=FIRST_COMPLETED)[0]

        _schedule(job, todo, n, lambda p: pool.submit(_execute, *job.args(p)), wait_any, summary, progress, t_start)


def _died(exc: Exception) -> dict[str, Any]:
    return {"status": "failed", "error_type": "WorkerDied",
            "error": f"the worker process died before the run finished ({exc}); rerun with --retry-failed",
            "wall_seconds": 0.0}


def _run_dask(job: _Job, todo, scheduler, summary, progress, t_start) -> None:
    try:
        from dask.distributed import Client
        from dask.distributed import wait as dask_wait
    except ImportError:
        raise ConfigError(
            f"scheduler: {scheduler!r} needs dask.distributed, which is not installed; "
            "fix: pip install 'dask[distributed]', or run without a scheduler (local worker processes)"
        ) from None
    with Client(scheduler) as client:
        slots = max(1, sum(client.nthreads().values()))

        def wait_any(fs, timeout):
            try:
                return dask_wait(fs, timeout=timeout, return_when="FIRST_COMPLETED").done
            except TimeoutError:
                return set()

        _schedule(job, todo, slots, lambda p: client.submit(_execute, *job.args(p), pure=False), wait_any,
                  summary, progress, t_start)
