"""The embedded results store: one SQLite row per DEM run.

A run is identified by its *key*, the SHA-256 of (experiment, resolved config hash, parameter
values, seed): the same point run again is a cache hit. Each finished run is written in its own
transaction (SQLite WAL journal, synchronous=FULL), so a sweep killed at any moment (kill -9
included) loses at most the runs that were still going; rows left ``running`` by a killed sweep
are run again on resume. A run that fails is stored ``failed`` with its error type and message.

Columns of ``runs``: key, experiment, config_hash, params (JSON), seed, preset, status
(``running`` | ``done`` | ``failed``), value, unit, result (the run's full JSON record), error_type,
error, wall_seconds, started, finished (ISO times), host, pid.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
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
    pid INTEGER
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


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


def canonical_params(params: dict[str, float]) -> str:
    """Parameters as canonical JSON (sorted names, floats by repr), the form the key hashes."""
    return json.dumps({str(k): float(v) for k, v in sorted(params.items())}, sort_keys=True)


def run_key(experiment: str, config_hash: str, params: dict[str, float], seed: int) -> str:
    text = json.dumps([experiment, config_hash, canonical_params(params), int(seed)])
    return hashlib.sha256(text.encode()).hexdigest()


class ResultsStore:
    """The SQLite results store at ``path`` (created with its folder when missing)."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._connect() as con:
            con.executescript(SCHEMA)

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
        """Record that a run started (replaces an earlier ``running`` or ``failed`` row)."""
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, started, host, pid) "
                "VALUES (?, ?, ?, ?, ?, ?, 'running', ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='running', started=excluded.started, host=excluded.host, "
                "pid=excluded.pid, error=NULL, error_type=NULL WHERE runs.status != 'done'",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, _now(),
                 socket.gethostname(), os.getpid()),
            )

    def record_done(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                    preset: str | None, value: float, unit: str, result: dict, wall_seconds: float) -> None:
        """Store a finished run (one transaction)."""
        v = float(value) if value is not None and math.isfinite(float(value)) else None
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, value, unit, result, "
                "wall_seconds, finished, host, pid) VALUES (?, ?, ?, ?, ?, ?, 'done', ?, ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='done', value=excluded.value, unit=excluded.unit, "
                "result=excluded.result, wall_seconds=excluded.wall_seconds, finished=excluded.finished, "
                "error=NULL, error_type=NULL",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, v, unit,
                 json.dumps(result, allow_nan=False), float(wall_seconds), _now(), socket.gethostname(), os.getpid()),
            )

    def record_failed(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                      preset: str | None, error_type: str, error: str, wall_seconds: float) -> None:
        """Store a run that failed, with its error (one transaction)."""
        with self._connect() as con:
            con.execute(
                "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, error_type, error, "
                "wall_seconds, finished, host, pid) VALUES (?, ?, ?, ?, ?, ?, 'failed', ?, ?, ?, ?, ?, ?) "
                "ON CONFLICT(key) DO UPDATE SET status='failed', error_type=excluded.error_type, "
                "error=excluded.error, wall_seconds=excluded.wall_seconds, finished=excluded.finished "
                "WHERE runs.status != 'done'",
                (key, experiment, config_hash, canonical_params(params), int(seed), preset, error_type, error,
                 float(wall_seconds), _now(), socket.gethostname(), os.getpid()),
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

    def frame(self, experiment: str | None = None, status: str | None = "done"):
        """The runs as a pandas DataFrame, one column per parameter name."""
        import pandas as pd

        rows = self.rows(experiment, status)
        records = []
        for r in rows:
            rec = {k: r[k] for k in ("key", "experiment", "config_hash", "seed", "preset", "status", "value", "unit",
                                     "error_type", "error", "wall_seconds", "finished")}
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
