"""The embedded results store: one SQLite row per DEM run.

A run is identified by its *key*, the SHA-256 of (experiment, resolved config hash, parameter
values, seed): the same point run again is a cache hit. Each finished run is written in its own
transaction (SQLite WAL journal, synchronous=FULL), so a sweep killed at any moment (kill -9
included) loses at most the runs that were still going; rows left ``running`` by a killed sweep
are run again on resume. A run that fails is stored ``failed`` with its error type and message.

Every run records the `dem.versions.engine_version` of the process that made it. A stored run
(done or failed) made by another engine version, or by an unknown one (a store written before the
column existed, migrated on open with NULL), is *stale*: sweeps run it again and replace it, and
fits leave it out, each with a warning naming the count and the versions, unless the store reuses
stale runs (``ResultsStore(path, reuse_stale_runs=True)``, the environment variable
``SURROGATE_CAL_REUSE_STALE_RUNS=1``, or the CLI's ``--reuse-stale-runs``). The engine version is
a checked column, not part of the key, so a point keeps its key across engine versions and a
reused run is found as it is.

Columns of ``runs``: key, experiment, config_hash, params (JSON), seed, preset, status
(``running`` | ``done`` | ``failed``), value, unit, result (the run's full JSON record), error_type,
error, wall_seconds, started, finished (ISO times), host, pid, engine_version (NULL: unknown).
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import logging
import math
import os
import socket
import sqlite3
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

SCHEMA = """
CREATE TABLE IF NOT EXISTS runs (
    key TEXT PRIMARY KEY,
    experiment TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    params TEXT NOT NULL,
    seed INTEGER NOT NULL,
    preset TEXT,
    status TEXT NOT NULL CHECK (status IN ('running', 'done', 'failed')),
    value REAL,
    unit TEXT,
    result TEXT,
    error_type TEXT,
    error TEXT,
    wall_seconds REAL,
    started TEXT,
    finished TEXT,
    host TEXT,
    pid INTEGER,
    engine_version TEXT
);
CREATE INDEX IF NOT EXISTS runs_experiment ON runs (experiment, status);
CREATE TABLE IF NOT EXISTS model_versions (
    key TEXT PRIMARY KEY,
    measurements TEXT NOT NULL,
    effects TEXT NOT NULL,
    summary TEXT NOT NULL,
    created TEXT NOT NULL
);
"""


REUSE_STALE_ENV = "SURROGATE_CAL_REUSE_STALE_RUNS"
UNKNOWN_ENGINE = "unknown (made before stores recorded it)"
REUSE_FIX = f"--reuse-stale-runs (Python: reuse_stale_runs=True; environment: {REUSE_STALE_ENV}=1)"
log = logging.getLogger(__name__)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def canonical_params(params: dict[str, float]) -> str:
    """Parameters as canonical JSON (sorted names, floats by repr), the form the key hashes."""
    return json.dumps({str(k): float(v) for k, v in sorted(params.items())}, sort_keys=True)


def run_key(experiment: str, config_hash: str, params: dict[str, float], seed: int) -> str:
    text = json.dumps([experiment, config_hash, canonical_params(params), int(seed)])
    return hashlib.sha256(text.encode()).hexdigest()


def stale_message(path, stale: list[dict], current: str, reused: bool, instead: str) -> str:
    """The warning about ``stale`` rows: their count and engine versions, the current one, what
    happens to them (reused, or ``instead``, e.g. "running them again") and the switch that does
    the other thing."""
    by: dict[str, int] = {}
    for r in stale:
        v = r.get("engine_version") or UNKNOWN_ENGINE
        by[v] = by.get(v, 0) + 1
    made = ", ".join(f"{v}: {n}" for v, n in sorted(by.items()))
    head = (f"results store {path}: {len(stale)} stored run(s) were made by another engine version ({made}); "
            f"the current engine is {current}. ")
    if reused:
        return head + (f"Reusing them as asked (--reuse-stale-runs, reuse_stale_runs=True or {REUSE_STALE_ENV}=1): "
                       "their numbers may differ from this engine's; drop that switch to run them again.")
    return head + f"Not reusing them: {instead}; to reuse them instead pass {REUSE_FIX}."


class ResultsStore:
    """The SQLite results store at ``path`` (created with its folder when missing; a store without
    the ``engine_version`` column gets it, its rows counting as made by an unknown engine).

    ``reuse_stale_runs``: reuse runs made by another engine version (default: False, or True where
    the environment sets ``SURROGATE_CAL_REUSE_STALE_RUNS=1``)."""

    def __init__(self, path: str | os.PathLike, reuse_stale_runs: bool | None = None):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if reuse_stale_runs is None:
            reuse_stale_runs = os.environ.get(REUSE_STALE_ENV, "0") == "1"
        self.reuse_stale_runs = bool(reuse_stale_runs)
        with self._connect() as con:
            con.executescript(SCHEMA)
            if "engine_version" not in {r[1] for r in con.execute("PRAGMA table_info(runs)")}:
                try:
                    con.execute("ALTER TABLE runs ADD COLUMN engine_version TEXT")
                except sqlite3.OperationalError as exc:  # another process migrated it first
                    if "duplicate column" not in str(exc):
                        raise

    @functools.cached_property
    def engine_version(self) -> str:
        """This process's `dem.versions.engine_version` (what its runs are checked against)."""
        from dem.versions import engine_version

        return engine_version()

    def is_stale(self, row: dict[str, Any]) -> bool:
        """Whether a stored run was made by another (or an unknown) engine version."""
        return row.get("engine_version") != self.engine_version

    @contextmanager
    def _connect(self) -> Iterator[sqlite3.Connection]:
        con = sqlite3.connect(self.path, timeout=60.0, isolation_level=None)
        try:
            con.execute("PRAGMA journal_mode=WAL")
            con.execute("PRAGMA synchronous=FULL")
            con.row_factory = sqlite3.Row
            yield con
        finally:
            con.close()

    # ------------------------------------------------------------------ model versions
    def record_version(self, key: str, measurements: str, effects: list[str], summary: dict) -> None:
        """Keep a model version calibrated against a measurements table (``measurements``: its
        SHA-256): its effects and summary (chi2 per dof, parameters, per-test residuals). A
        refit of the same version replaces the summary, keeping its first creation time."""
        with self._connect() as con:
            con.execute(
                "INSERT INTO model_versions (key, measurements, effects, summary, created) VALUES (?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET summary=excluded.summary",
                (key, measurements, json.dumps(list(effects)), json.dumps(summary, default=float), _now()),
            )

    def versions(self, measurements: str) -> list[dict[str, Any]]:
        """The model versions of a measurements table, oldest first."""
        with self._connect() as con:
            rows = con.execute("SELECT * FROM model_versions WHERE measurements = ? ORDER BY created, rowid",
                               (measurements,)).fetchall()
        return [{"key": r["key"], "effects": json.loads(r["effects"]), "created": r["created"],
                 **json.loads(r["summary"])} for r in rows]

    # ------------------------------------------------------------------ writing
    def mark_running(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                     preset: str | None) -> None:
        """Record that a run started (replaces an earlier ``running`` or ``failed`` row; a ``done``
        row, stale or not, stays until the run's result replaces it)."""
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, started, host, pid, "
                "engine_version) VALUES (?, ?, ?, ?, ?, ?, 'running', ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='running', started=excluded.started, host=excluded.host, "
                "pid=excluded.pid, error=NULL, error_type=NULL, engine_version=excluded.engine_version "
                "WHERE runs.status != 'done'",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, _now(),
                 socket.gethostname(), os.getpid(), self.engine_version),
            )

    def record_done(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                    preset: str | None, value: float, unit: str, result: dict, wall_seconds: float,
                    engine_version: str | None = None) -> None:
        """Store a finished run (one transaction); ``engine_version``: of the process that ran it
        (default: this one's)."""
        v = float(value) if value is not None and math.isfinite(float(value)) else None
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, value, unit, result, "
                "wall_seconds, finished, host, pid, engine_version) VALUES (?, ?, ?, ?, ?, ?, 'done', ?, ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='done', value=excluded.value, unit=excluded.unit, "
                "result=excluded.result, wall_seconds=excluded.wall_seconds, finished=excluded.finished, "
                "error=NULL, error_type=NULL, engine_version=excluded.engine_version",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, v, unit,
                 json.dumps(result, allow_nan=False), float(wall_seconds), _now(), socket.gethostname(), os.getpid(),
                 engine_version or self.engine_version),
            )

    def record_failed(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                      preset: str | None, error_type: str, error: str, wall_seconds: float,
                      engine_version: str | None = None) -> None:
        """Store a run that failed, with its error (one transaction). It never replaces a ``done``
        run of the same engine version; it does replace one another version made (whose value
        must not be read as this engine's)."""
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, error_type, error, "
                "wall_seconds, finished, host, pid, engine_version) VALUES (?, ?, ?, ?, ?, ?, 'failed', ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='failed', value=NULL, result=NULL, error_type=excluded.error_type, "
                "error=excluded.error, wall_seconds=excluded.wall_seconds, finished=excluded.finished, "
                "engine_version=excluded.engine_version "
                "WHERE runs.status != 'done' OR runs.engine_version IS NOT excluded.engine_version",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, error_type, error,
                 float(wall_seconds), _now(), socket.gethostname(), os.getpid(), engine_version or self.engine_version),
            )

    # ------------------------------------------------------------------ reading
    def get(self, key: str) -> dict[str, Any] | None:
        with self._connect() as con:
            row = con.execute("SELECT * FROM runs WHERE key = ?", (key,)).fetchone()
        return None if row is None else _row(row)

    def rows(self, experiment: str | None = None, status: str | None = None) -> list[dict[str, Any]]:
        q, args = "SELECT * FROM runs", []
        where = []
        if experiment is not None:
            where.append("experiment = ?")
            args.append(experiment)
        if status is not None:
            where.append("status = ?")
            args.append(status)
        if where:
            q += " WHERE " + " AND ".join(where)
        q += " ORDER BY rowid"
        with self._connect() as con:
            return [_row(r) for r in con.execute(q, args).fetchall()]

    def frame(self, experiment: str | None = None, status: str | None = "done", reuse_stale_runs: bool | None = None):
        """The runs as a pandas DataFrame, one column per parameter name: only those this engine
        version made (a warning names how many others were left out), or all of them with
        ``reuse_stale_runs`` (default: the store's setting), with a warning if versions mix."""
        import pandas as pd

        reuse = self.reuse_stale_runs if reuse_stale_runs is None else reuse_stale_runs
        rows = self.rows(experiment, status)
        stale = [r for r in rows if self.is_stale(r)]
        if stale:
            log.warning(stale_message(self.path, stale, self.engine_version, reuse, "leaving them out of this table"))
            if not reuse:
                rows = [r for r in rows if not self.is_stale(r)]
        records = []
        for r in rows:
            rec = {k: r[k] for k in ("key", "experiment", "config_hash", "seed", "preset", "status", "value", "unit",
                                     "error_type", "error", "wall_seconds", "finished", "engine_version")}
            rec.update(r["params"])
            records.append(rec)
        return pd.DataFrame.from_records(records)

    def counts(self) -> dict[str, int]:
        with self._connect() as con:
            got = dict(con.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall())
        return {s: int(got.get(s, 0)) for s in ("done", "failed", "running")}


def _row(row: sqlite3.Row) -> dict[str, Any]:
    d = dict(row)
    d["params"] = json.loads(d["params"])
    d["result"] = json.loads(d["result"]) if d.get("result") else None
    return d
