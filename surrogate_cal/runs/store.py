"""The embedded results store: one SQLite row per DEM run.

A run is identified by its *key*, the SHA-256 of (experiment, resolved config hash, parameter
values, seed): the same point run again is a cache hit. Each finished run is written in its own
transaction (SQLite WAL journal, synchronous=FULL), so a sweep killed at any moment (kill -9
included) loses at most the runs that were still going. A run that fails is stored ``failed``
with its error type and message.

Claims: a sweep *claims* a run (`ResultsStore.claim`) just before it starts it: the row becomes
``running`` with the sweep's owner token, host and pid, and a heartbeat the sweep renews every
`HEARTBEAT_SECONDS` (`ResultsStore.beat`). A ``running`` row is *reclaimed* (claimed again by
another sweep) when its owner is gone: its process is not alive on this host, its heartbeat is
older than `LEASE_SECONDS` (another host, or a reused pid), or its sweep released it on leaving
(`ResultsStore.release`). So a killed sweep's runs are run again on resume, and two sweeps on one
store at once never run the same point twice: the second waits for the first one's runs.

Damage and a full disk: the file is checked on open (``PRAGMA quick_check``); a damaged file, a
file that is not a store, a full disk or a database locked for longer than the timeout raise a
`core.errors.StoreError` naming the file, what happened, what was kept and the fix. A write that
fails leaves no partial row (each write is one statement in one transaction).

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
error, wall_seconds, started, finished (ISO times), host, pid, engine_version (NULL: unknown),
owner (the claiming sweep's token), heartbeat (Unix time of its last sign of life).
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
import time
import uuid
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from core.errors import StoreError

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
    engine_version TEXT,
    owner TEXT,
    heartbeat REAL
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

HEARTBEAT_SECONDS = 15.0   # how often a sweep renews the heartbeat of the runs it holds
LEASE_SECONDS = 600.0      # a running row whose heartbeat is older than this has lost its owner
ADDED_COLUMNS = (("engine_version", "TEXT"), ("owner", "TEXT"), ("heartbeat", "REAL"))

# outcomes of `ResultsStore.claim`
CLAIMED, DONE, FAILED, BUSY = "claimed", "done", "failed", "busy"


def new_owner() -> str:
    """A token for one sweep: host, pid and a random part (a pid alone can be reused)."""
    return f"{socket.gethostname()}:{os.getpid()}:{uuid.uuid4().hex[:12]}"


def _pid_alive(pid: int | None) -> bool:
    if not pid or pid <= 0:
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    except OSError:
        return False
    return True


def owner_alive(row: dict[str, Any], now: float | None = None) -> bool:
    """Whether the sweep holding a ``running`` row is still there (the rule in the module text)."""
    now = time.time() if now is None else now
    beat = row.get("heartbeat")
    if beat is None:  # a row written before claims had heartbeats: its start time stands in
        try:
            beat = _dt.datetime.fromisoformat(row.get("started") or "").timestamp()
        except ValueError:
            return False
    if now - float(beat) > LEASE_SECONDS:
        return False
    if row.get("host") == socket.gethostname() and not _pid_alive(row.get("pid")):
        return False
    return True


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
        existed = self.path.exists() and self.path.stat().st_size > 0
        with self._connect("opening") as con:
            if existed:
                self._check_integrity(con)
            con.executescript(SCHEMA)
            have = {r[1] for r in con.execute("PRAGMA table_info(runs)")}
            for name, kind in ADDED_COLUMNS:
                if name not in have:
                    try:
                        con.execute(f"ALTER TABLE runs ADD COLUMN {name} {kind}")
                    except sqlite3.OperationalError as exc:  # another process migrated it first
                        if "duplicate column" not in str(exc):
                            raise

    def _check_integrity(self, con: sqlite3.Connection) -> None:
        problems = [r[0] for r in con.execute("PRAGMA quick_check").fetchall()]
        if problems != ["ok"]:
            raise StoreError(
                f"results store {self.path} is damaged (SQLite quick_check: {'; '.join(problems[:3])}); "
                f"fix: {self._damage_fix()}")

    def _damage_fix(self) -> str:
        return (f"restore {self.path.name} from a copy, or try `sqlite3 {self.path} .recover > rows.sql` to save "
                f"its rows, or move it aside and run again (a new store is made and the runs are run again)")

    @functools.cached_property
    def engine_version(self) -> str:
        """This process's `dem.versions.engine_version` (what its runs are checked against)."""
        from dem.versions import engine_version

        return engine_version()

    def is_stale(self, row: dict[str, Any]) -> bool:
        """Whether a stored run was made by another (or an unknown) engine version."""
        return row.get("engine_version") != self.engine_version

    TIMEOUT_SECONDS = 60.0  # how long a write waits for another process's transaction

    def _pragmas(self, con: sqlite3.Connection) -> None:
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")

    @contextmanager
    def _connect(self, doing: str = "using") -> Iterator[sqlite3.Connection]:
        """A connection (autocommit: every statement is its own transaction). SQLite's errors
        become a `StoreError` that says what ``doing`` was stopped and how to go on."""
        try:
            con = sqlite3.connect(self.path, timeout=self.TIMEOUT_SECONDS, isolation_level=None)
        except sqlite3.Error as exc:
            raise StoreError(f"results store {self.path}: cannot open it ({exc}); fix: check that its folder "
                             "exists and can be written") from None
        try:
            self._pragmas(con)
            con.row_factory = sqlite3.Row
            yield con
        except sqlite3.DatabaseError as exc:
            raise self._store_error(exc, doing) from None
        finally:
            con.close()

    def _store_error(self, exc: sqlite3.Error, doing: str) -> StoreError:
        text = str(exc)
        code = getattr(exc, "sqlite_errorname", "") or ""
        kept = "every run stored before is kept (each run is written in its own transaction)"
        if code == "SQLITE_FULL" or "full" in text:
            try:
                import shutil

                free = f", {shutil.disk_usage(self.path.parent).free / 1e6:.1f} MB free"
            except OSError:
                free = ""
            return StoreError(f"results store {self.path}: the disk is full ({text}{free}) while {doing}; nothing "
                              f"half-written was kept and {kept}; fix: free space on the disk of "
                              f"{self.path.parent} (or move the store: calibration.store) and run the same command "
                              "again: it resumes where it stopped")
        if code in ("SQLITE_BUSY", "SQLITE_LOCKED") or "locked" in text:
            return StoreError(f"results store {self.path}: the database stayed locked for {self.TIMEOUT_SECONDS:g} s "
                              f"while {doing} ({text}); another program holds a long transaction on it; {kept}; "
                              "fix: close that program (an open sqlite3 shell, a sync tool) and run again")
        if code in ("SQLITE_CORRUPT", "SQLITE_NOTADB") or "malformed" in text or "not a database" in text:
            return StoreError(f"results store {self.path} is damaged or is not a results store ({text}) while "
                              f"{doing}; fix: {self._damage_fix()}")
        return StoreError(f"results store {self.path}: {text} while {doing}; {kept}; fix: check the file and its "
                          "disk, then run the same command again")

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
    def claim(self, key: str, experiment: str, config_hash: str, params: dict, seed: int, preset: str | None,
              owner: str, retry_failed: bool = False, rerun_stale: bool = True) -> tuple[str, dict | None]:
        """Claim a run for the sweep ``owner`` (`new_owner`) before starting it, in one transaction.

        Returns ``(outcome, row)``: `CLAIMED` (the row is now ``running``, held by ``owner``; also
        when it was held by a sweep that is gone, which the log says), `DONE` (finished by this
        engine version, or by another one unless ``rerun_stale``), `FAILED` (a stored failure and
        not ``retry_failed``) or `BUSY` (another live sweep runs it now: wait for it). A ``done``
        row made by another engine version is claimed (when ``rerun_stale``) without losing its
        value until the new result replaces it."""
        now = time.time()

        def held_elsewhere(row) -> bool:  # another live sweep runs it now (a stale done row: again)
            if row["status"] == "running":
                return row.get("owner") != owner and owner_alive(row, now)
            return (row["status"] == "done" and rerun_stale and self.is_stale(row)
                    and row.get("owner") not in (None, owner) and owner_alive(row, now))

        seen = self.get(key)  # a plain read first: a run another live sweep holds needs no write lock
        if seen is not None and held_elsewhere(seen):
            return BUSY, seen
        with self._connect(f"claiming run {key[:12]}") as con:
            con.execute("BEGIN IMMEDIATE")
            try:
                got = con.execute("SELECT * FROM runs WHERE key = ?", (key,)).fetchone()
                row = None if got is None else _row(got)
                outcome = CLAIMED
                if row is not None:
                    if row["status"] == "done" and not (rerun_stale and self.is_stale(row)):
                        outcome = DONE
                    elif row["status"] == "failed" and not retry_failed and not (rerun_stale and self.is_stale(row)):
                        outcome = FAILED
                    elif held_elsewhere(row):
                        outcome = BUSY
                    elif row["status"] == "running" and row.get("owner") != owner:
                        log.warning(f"results store {self.path}: run {key[:12]} ({experiment}, seed {seed}) was left "
                                    f"running by {row.get('owner') or row.get('host')} (pid {row.get('pid')}), which is "
                                    "gone; running it again")
                if outcome == CLAIMED:
                    con.execute(
                        "INSERT INTO runs (key, experiment, config_hash, params, seed, preset, status, started, host, "
                        "pid, engine_version, owner, heartbeat) VALUES (?, ?, ?, ?, ?, ?, 'running', ?, ?, ?, ?, ?, ?) "
                        "ON CONFLICT(key) DO UPDATE SET started=excluded.started, host=excluded.host, pid=excluded.pid, "
                        "owner=excluded.owner, heartbeat=excluded.heartbeat, "
                        "status=CASE WHEN runs.status = 'done' THEN 'done' ELSE 'running' END, "
                        "error=CASE WHEN runs.status = 'done' THEN runs.error ELSE NULL END, "
                        "error_type=CASE WHEN runs.status = 'done' THEN runs.error_type ELSE NULL END, "
                        "engine_version=CASE WHEN runs.status = 'done' THEN runs.engine_version "
                        "ELSE excluded.engine_version END",
                        (key, experiment, config_hash, canonical_params(params), int(seed), preset, _now(),
                         socket.gethostname(), os.getpid(), self.engine_version, owner, now),
                    )
                con.execute("COMMIT")
            except BaseException:
                con.execute("ROLLBACK")
                raise
        return outcome, row

    def beat(self, owner: str) -> None:
        """Renew the heartbeat of the runs ``owner`` holds (a sweep calls it every `HEARTBEAT_SECONDS`)."""
        with self._connect("renewing a sweep's heartbeat") as con:
            con.execute("UPDATE runs SET heartbeat = ? WHERE owner = ? AND status IN ('running', 'done')",
                        (time.time(), owner))

    def release(self, owner: str) -> None:
        """Give up the claims of ``owner`` (a sweep leaving, normally or on an error): its runs that
        did not finish can be claimed by the next sweep at once."""
        with self._connect("releasing a sweep's runs") as con:
            con.execute("UPDATE runs SET heartbeat = 0 WHERE owner = ?", (owner,))

    def record_done(self, key: str, experiment: str, config_hash: str, params: dict, seed: int,
                    preset: str | None, value: float, unit: str, result: dict, wall_seconds: float,
                    engine_version: str | None = None) -> None:
        """Store a finished run (one transaction); ``engine_version``: of the process that ran it
        (default: this one's)."""
        v = float(value) if value is not None and math.isfinite(float(value)) else None
        with self._connect(f"storing the finished run {key[:12]}") as con:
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
        with self._connect(f"storing the failed run {key[:12]}") as con:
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
