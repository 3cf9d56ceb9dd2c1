"""Stored runs know which engine made them: a run another engine version made is not a cache hit
(rerun with a warning) unless reuse is asked for; old stores migrate; the version follows the
code. Runs use the `analytic` experiment (no DEM)."""

import json
import logging
import os
import shutil
import sqlite3

import pytest

import dem.jit
import dem.versions
from core.errors import ConfigError
from dem.versions import engine_files, engine_version
from surrogate_cal.runs.store import REUSE_STALE_ENV, ResultsStore
from surrogate_cal.runs.sweep import run_sweep
from helpers.configs import analytic_raw, points, toy_sweep_config
from helpers.paths import ROOT
from surrogate_cal.study import Study


@pytest.fixture(autouse=True)
def _no_reuse_from_the_environment(monkeypatch):
    monkeypatch.delenv(REUSE_STALE_ENV, raising=False)


def _store_with_a_stale_run(tmp_path, **kw):
    """A store holding the three points of `points(3)`, the first one made by engine "old-engine"
    with the value 999."""
    st = ResultsStore(tmp_path / "r.sqlite", **kw)
    assert run_sweep(analytic_raw(), points(3), st, workers=1).ran == 3
    row = st.rows()[0]
    st.record_done(row["key"], row["experiment"], row["config_hash"], row["params"], row["seed"], row["preset"],
                   999.0, row["unit"], {}, 0.0, engine_version="old-engine")
    return st, row["key"]


def test_every_run_records_the_engine_version(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    run_sweep(analytic_raw(), points(2), st, workers=1)
    assert {r["engine_version"] for r in st.rows()} == {engine_version()} == {st.engine_version}
    assert engine_version() is engine_version()  # computed once per process
    assert engine_version().split()[1:] == [f"numba-{dem.jit.numba.__version__}",
                                           f"numpy-{__import__('numpy').__version__}"]


def test_a_run_of_another_engine_version_is_run_again_with_a_warning(tmp_path, caplog):
    st, key = _store_with_a_stale_run(tmp_path)
    with caplog.at_level(logging.WARNING):
        s = run_sweep(analytic_raw(), points(3), st, workers=1)
    assert (s.total, s.done, s.cached, s.ran, s.stale) == (3, 3, 2, 1, 1)
    row = st.get(key)
    assert row["engine_version"] == engine_version() and row["value"] != 999.0
    msg = caplog.text
    assert "1 stored run(s)" in msg and "old-engine: 1" in msg and engine_version() in msg
    assert "running them again" in msg and "--reuse-stale-runs" in msg and "reuse_stale_runs=True" in msg
    assert json.loads(json.dumps(s.to_dict()))["stale"] == 1
    caplog.clear()
    again = run_sweep(analytic_raw(), points(3), st, workers=1)  # now all current: plain cache hits
    assert (again.cached, again.ran, again.stale) == (3, 0, 0) and "engine version" not in caplog.text


def test_reuse_stale_runs_reuses_them_with_a_warning(tmp_path, caplog):
    st, key = _store_with_a_stale_run(tmp_path)
    with caplog.at_level(logging.WARNING):
        s = run_sweep(analytic_raw(), points(3), st, workers=1, reuse_stale_runs=True)
    assert (s.done, s.cached, s.ran, s.stale) == (3, 3, 0, 1)
    assert st.get(key)["value"] == 999.0 and st.get(key)["engine_version"] == "old-engine"
    assert "Reusing them as asked" in caplog.text and "old-engine: 1" in caplog.text
    # the store's own setting, and the environment variable the CLI sets, do the same
    assert run_sweep(analytic_raw(), points(3), ResultsStore(st.path, reuse_stale_runs=True), workers=1).ran == 0


def test_the_environment_variable_sets_the_default(tmp_path, monkeypatch):
    assert ResultsStore(tmp_path / "a.sqlite").reuse_stale_runs is False
    monkeypatch.setenv(REUSE_STALE_ENV, "1")
    assert ResultsStore(tmp_path / "a.sqlite").reuse_stale_runs is True
    assert ResultsStore(tmp_path / "a.sqlite", reuse_stale_runs=False).reuse_stale_runs is False


def test_frame_keeps_one_engine_version_unless_told(tmp_path, caplog):
    st, key = _store_with_a_stale_run(tmp_path)
    with caplog.at_level(logging.WARNING):
        df = st.frame("analytic")
    assert len(df) == 2 and key not in set(df["key"]) and set(df["engine_version"]) == {engine_version()}
    assert "leaving them out of this table" in caplog.text
    both = st.frame("analytic", reuse_stale_runs=True)
    assert len(both) == 3 and set(both["engine_version"]) == {engine_version(), "old-engine"}


def test_a_failed_rerun_replaces_the_stale_value(tmp_path):
    """Else the value of the old engine would be read back as this engine's result."""
    st, key = _store_with_a_stale_run(tmp_path)
    r = st.get(key)
    st.record_failed(key, r["experiment"], r["config_hash"], r["params"], r["seed"], r["preset"], "X", "boom", 0.1)
    r = st.get(key)
    assert (r["status"], r["value"], r["engine_version"]) == ("failed", None, engine_version())


OLD_SCHEMA = """CREATE TABLE runs (key TEXT PRIMARY KEY, experiment TEXT NOT NULL, config_hash TEXT NOT NULL,
    params TEXT NOT NULL, seed INTEGER NOT NULL, preset TEXT,
    status TEXT NOT NULL CHECK (status IN ('running', 'done', 'failed')), value REAL, unit TEXT, result TEXT,
    error_type TEXT, error TEXT, wall_seconds REAL, started TEXT, finished TEXT, host TEXT, pid INTEGER)"""


def test_an_old_store_without_the_column_opens_and_its_runs_are_stale(tmp_path, caplog):
    new = ResultsStore(tmp_path / "new.sqlite")
    run_sweep(analytic_raw(), points(3), new, workers=1)
    old = tmp_path / "old.sqlite"
    con = sqlite3.connect(old)
    con.execute(OLD_SCHEMA)
    cols = "key, experiment, config_hash, params, seed, preset, status, value, unit, result, wall_seconds"
    for r in new.rows():
        con.execute(f"INSERT INTO runs ({cols}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (r["key"], r["experiment"], r["config_hash"], json.dumps(r["params"]), r["seed"], r["preset"],
                     "done", 999.0, r["unit"], "{}", 0.0))
    con.commit()
    con.close()
    st = ResultsStore(old)
    assert [r["engine_version"] for r in st.rows()] == [None] * 3
    assert ResultsStore(old).rows()[0]["value"] == 999.0  # opening again: nothing to migrate
    with caplog.at_level(logging.WARNING):
        s = run_sweep(analytic_raw(), points(3), st, workers=1)
    assert (s.ran, s.cached, s.stale) == (3, 0, 3)
    assert "unknown (made before stores recorded it): 3" in caplog.text
    assert {r["engine_version"] for r in st.rows()} == {engine_version()} and 999.0 not in {r["value"] for r in st.rows()}


def _make_stale(db, n):
    con = sqlite3.connect(db)
    con.execute("UPDATE runs SET engine_version = 'old-engine' WHERE rowid IN (SELECT rowid FROM runs LIMIT ?)", (n,))
    con.commit()
    con.close()


def test_fits_leave_stale_runs_out_unless_told(tmp_path, monkeypatch):
    from experiments.config import load_config
    from surrogate_cal.chain.pipeline import design_data, sweep_stage

    raw = load_config(toy_sweep_config(tmp_path))
    out = tmp_path / "out"
    assert sweep_stage(Study(raw, None, out), workers=1)["done"] == 11
    _make_stale(out / "results.sqlite", 2)
    *_, rows, warnings = design_data(Study(raw, None, out), "toy")
    assert len(rows) == 9 and any("2 stored run(s)" in w and "leaving them out of the fit" in w for w in warnings)
    monkeypatch.setenv(REUSE_STALE_ENV, "1")
    *_, rows, warnings = design_data(Study(raw, None, out), "toy")
    assert len(rows) == 11 and any("Reusing them as asked" in w for w in warnings)
    monkeypatch.delenv(REUSE_STALE_ENV)
    _make_stale(out / "results.sqlite", 11)
    with pytest.raises(ConfigError, match="11 stored run.*another engine version.*--reuse-stale-runs"):
        design_data(Study(raw, None, out), "toy")


def test_cli_sweep_reruns_stale_runs_unless_told(tmp_path, capsys, caplog):
    from surrogate_cal.cli import main

    cfg, out = toy_sweep_config(tmp_path), tmp_path / "out"
    args = ["sweep", str(cfg), "--out", str(out), "--workers", "1", "--json"]
    assert main(args) == 0
    _make_stale(out / "results.sqlite", 3)
    capsys.readouterr()
    with caplog.at_level(logging.WARNING):
        assert main(args + ["--reuse-stale-runs"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (res["cached"], res["ran"], res["stale"]) == (11, 0, 3) and "Reusing them as asked" in caplog.text
    assert REUSE_STALE_ENV not in os.environ  # the flag is for that command only
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        assert main(args) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (res["cached"], res["ran"], res["stale"]) == (8, 3, 3) and "old-engine: 3" in caplog.text
    assert "running them again" in caplog.text


# ---------------------------------------------------------------------------- the version's rule
@pytest.fixture
def source_copy(tmp_path, monkeypatch):
    """A copy of dem/ and experiments/ that `engine_version` reads instead of the checkout."""
    for tree in ("dem", "experiments"):
        shutil.copytree(f"{ROOT}/{tree}", tmp_path / tree, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(dem.versions, "_ROOT", tmp_path)
    monkeypatch.setattr(dem.jit, "__file__", str(tmp_path / "dem" / "jit.py"))  # where jit looks for the kernels
    return tmp_path


def _version():
    return engine_version.__wrapped__()  # computed afresh, not the process's cached one


def _edit(path, old, new):
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))


def test_the_version_follows_the_code_that_makes_the_numbers(source_copy):
    v0 = _version()
    assert _version() == v0  # nothing changed
    assert "experiments/measure/repose.py" in engine_files() and "dem/output/vtk.py" not in engine_files()

    measure = source_copy / "experiments/measure/repose.py"
    _edit(measure, '"""', '"""A docstring edit only. ')  # documentation: the same engine
    assert _version() == v0
    measure.write_text(measure.read_text() + "\n# a comment\n")
    assert _version() == v0
    measure.write_text(measure.read_text() + "\n_SCALE = 1.0\n")  # code in a read-out: a new engine
    v1 = _version()
    assert v1 != v0

    (source_copy / "dem/output/vtk.py").write_text("X = 1\n")  # an output writer: not the numbers
    assert _version() == v1

    kernel = source_copy / "dem/contact/hertz.py"
    assert "contact/hertz.py" in [str(p) for p in dem.jit.engine_sources()]
    kernel.write_text(kernel.read_text() + "\n# a comment\n")  # kernel files count byte for byte
    v2 = _version()
    assert v2 not in (v0, v1)

    (source_copy / "experiments/new_read_out.py").write_text("def f():\n    return 2\n")  # new files count
    assert _version() != v2


def test_runs_are_stored_under_the_version_of_the_worker_that_made_them(tmp_path, monkeypatch, caplog):
    """A Dask worker with other code (or an engine edited during the sweep) makes runs of its own
    version: they are stored as such, with a warning, not passed off as this process's."""
    import surrogate_cal.runs.sweep as sweep

    real = sweep._execute
    monkeypatch.setattr(sweep, "_execute", lambda *a: {**real(*a), "engine_version": "worker-engine"})
    st = ResultsStore(tmp_path / "r.sqlite")
    with caplog.at_level(logging.WARNING):
        run_sweep(analytic_raw(), points(2), st, workers=1)
    assert {r["engine_version"] for r in st.rows()} == {"worker-engine"}
    assert "workers ran another engine version" in caplog.text and "worker-engine: 2" in caplog.text
