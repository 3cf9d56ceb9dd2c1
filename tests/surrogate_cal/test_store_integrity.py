"""Store integrity: claims shared by concurrent sweeps, runs of dead sweeps reclaimed, a per-run
wall-time limit, a damaged file and a full disk. Runs use the `analytic` experiment (no DEM),
except the wall-time limit inside the engine."""

import json
import os
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time

import pytest

from core.errors import RunTimeLimitError, StoreError
from surrogate_cal.runs import store as store_mod
from surrogate_cal.runs.store import BUSY, CLAIMED, DONE, ResultsStore
from surrogate_cal.runs.sweep import plan, run_sweep
from helpers.configs import analytic_raw, points, toy_sweep_config
from helpers.paths import ROOT


def _claim(st, p, owner, **kw):
    return st.claim(p.key, p.point.experiment, p.config_hash, p.point.param_dict, p.point.seed, p.preset, owner, **kw)


def test_two_sweeps_on_one_store_at_once_run_each_point_once(tmp_path):
    """Two processes sweep the same 12 points into one store at the same time: every point is run
    by exactly one of them, both end with all 12 done, and the store holds 12 rows."""
    db = tmp_path / "r.sqlite"
    ResultsStore(db)  # created before, so neither process races to make the schema
    script = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {os.path.join(ROOT, "tests")!r})
        from helpers.configs import analytic_raw, points
        from surrogate_cal.runs.store import ResultsStore
        from surrogate_cal.runs.sweep import run_sweep
        s = run_sweep(analytic_raw(delay_s=0.4), points(12), ResultsStore({str(db)!r}), workers=2)
        print(json.dumps(s.to_dict()))
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=240)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs)
    sums = [json.loads(o.strip().splitlines()[-1]) for o in outs]
    assert sum(s["ran"] for s in sums) == 12, sums  # nothing run twice
    assert all(s["done"] == 12 and s["failed"] == 0 for s in sums), sums  # nothing lost to either
    rows = ResultsStore(db).rows()
    assert len(rows) == 12 and all(r["status"] == "done" for r in rows)


def test_a_run_held_by_a_live_sweep_is_waited_for_and_then_counted(tmp_path, monkeypatch):
    monkeypatch.setattr("surrogate_cal.runs.sweep.WAIT_POLL_SECONDS", 0.05)
    st = ResultsStore(tmp_path / "r.sqlite")
    raw = analytic_raw()
    pts = points(3)
    held = plan(raw, pts)[1]
    assert _claim(st, held, "other-sweep")[0] == CLAIMED  # this process is alive: the claim is live

    def other_sweep_finishes():
        time.sleep(0.5)
        st.record_done(held.key, "analytic", held.config_hash, held.point.param_dict, held.point.seed, held.preset,
                       99.0, "deg", {"by": "the other sweep"}, 0.5)

    t = threading.Thread(target=other_sweep_finishes)
    t.start()
    s = run_sweep(raw, pts, st, workers=1)
    t.join()
    assert (s.done, s.ran, s.cached) == (3, 2, 1)  # the held point was not run here
    assert st.get(held.key)["value"] == 99.0


def test_runs_of_a_sweep_that_is_gone_are_reclaimed(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    raw = analytic_raw()
    a, b, c = plan(raw, points(3))
    # a: held by a process of this host that has exited
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    assert _claim(st, a, "dead-sweep")[0] == CLAIMED
    with sqlite3.connect(st.path) as con:
        con.execute("UPDATE runs SET pid = ? WHERE key = ?", (dead.pid, a.key))
    # b: a live pid (this one) whose heartbeat stopped longer ago than the lease (a reused pid)
    assert _claim(st, b, "silent-sweep")[0] == CLAIMED
    with sqlite3.connect(st.path) as con:
        con.execute("UPDATE runs SET heartbeat = ? WHERE key = ?", (time.time() - store_mod.LEASE_SECONDS - 1, b.key))
    # c: held by a live sweep: busy
    assert _claim(st, c, "live-sweep")[0] == CLAIMED
    assert _claim(st, a, "me")[0] == CLAIMED
    assert _claim(st, b, "me")[0] == CLAIMED
    assert _claim(st, c, "me")[0] == BUSY
    st.release("live-sweep")  # a sweep leaving gives its runs up at once
    assert _claim(st, c, "me")[0] == CLAIMED
    st.record_done(c.key, "analytic", c.config_hash, c.point.param_dict, c.point.seed, c.preset, 1.0, "deg", {}, 0.1)
    assert _claim(st, c, "someone")[0] == DONE


def test_a_sweep_that_stops_on_an_error_releases_its_claims(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    raw = analytic_raw()

    def stop(summary, remaining, eta):
        if summary.ran == 1:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(raw, points(4), st, workers=2, progress=stop)
    assert st.counts()["running"] >= 1  # the runs that were going when it stopped
    again = run_sweep(raw, points(4), st, workers=1)  # the same process (pid alive) at once
    assert again.done == 4 and again.ran == 4 - again.cached


def test_a_run_past_its_wall_time_limit_is_stopped_and_stored_failed(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    t0 = time.monotonic()
    s = run_sweep(analytic_raw(delay_s=30.0), points(2), st, workers=1, max_run_seconds=0.3)
    assert time.monotonic() - t0 < 10.0  # stopped, not slept for 30 s
    assert (s.failed, s.done) == (2, 0)
    for r in st.rows(status="failed"):
        assert r["error_type"] == "RunTimeLimitError"
        assert "0.3 s" in r["error"] and "calibration.max_run_seconds" in r["error"] and "fix:" in r["error"]


def test_the_wall_time_limit_comes_from_the_calibration_section(tmp_path):
    from surrogate_cal.chain.pipeline import run_values
    from surrogate_cal.study import Study

    raw = analytic_raw(delay_s=30.0)
    raw["calibration"]["max_run_seconds"] = 0.2
    vals, summ = run_values(Study(raw, None, tmp_path), points(2), workers=2)
    assert vals == [None, None] and summ.failed == 2
    raw["calibration"]["max_run_seconds"] = -1
    from core.errors import ConfigError

    with pytest.raises(ConfigError, match="max_run_seconds"):
        run_values(Study(raw, None, tmp_path), points(2), workers=1)
    with pytest.raises(ConfigError, match="max_run_seconds: 'an hour' is not allowed"):  # a raw value, as validate passes
        run_sweep(raw, points(2), ResultsStore(tmp_path / "r.sqlite"), workers=1, max_run_seconds="an hour")


def test_the_engine_stops_between_segments_at_the_limit():
    from dem.deadline import run_deadline
    from dem.templates import ClumpTemplate
    from helpers.physics import make_sim

    sim = make_sim(gravity=(0, 0, -9.81), dt=1e-5)
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    sim.add_body("s", "soil", (0, 0, 0))
    sim.run(1e-4)  # compiled (or loaded) before the clock starts
    with run_deadline(0.05), pytest.raises(RunTimeLimitError, match=r"at step \d+ .*0.05 s"):
        sim.run(1e9 * 1e-5, chunk_steps=200)  # 1e9 steps: only the limit ends it


def test_a_damaged_store_file_gives_a_clear_error(tmp_path):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database " * 200)
    with pytest.raises(StoreError, match=r"junk.sqlite is damaged or is not a results store.*fix: restore"):
        ResultsStore(junk)
    # a real store cut in half (a copy interrupted, a disk error)
    db = tmp_path / "r.sqlite"
    st = ResultsStore(db)
    run_sweep(analytic_raw(), points(40), st, workers=1)
    with sqlite3.connect(db) as con:
        con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    data = db.read_bytes()
    assert len(data) > 8192
    db.write_bytes(data[: len(data) // 2])
    for p in (db.with_name("r.sqlite-wal"), db.with_name("r.sqlite-shm")):
        p.unlink(missing_ok=True)
    with pytest.raises(StoreError, match=r"r.sqlite is damaged.*fix:"):
        st = ResultsStore(db)
        st.rows()


def test_the_cli_says_the_store_is_damaged_in_one_line(tmp_path, capsys):
    from surrogate_cal.cli import main

    cfg = toy_sweep_config(tmp_path, center=1)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "results.sqlite").write_bytes(b"\x00garbage" * 1000)
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "out"), "--workers", "1"]) == 4
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("surrogate-cal: results store:") and "results.sqlite" in err[0]
    assert "Traceback" not in err[0]


class _SmallDisk(ResultsStore):
    """A store on a 'disk' that holds `pages` pages of the database file (SQLite's own limit, which
    it reports as SQLITE_FULL exactly as a full disk)."""

    pages = None

    def _pragmas(self, con):
        super()._pragmas(con)
        if self.pages is not None:
            con.execute(f"PRAGMA max_page_count = {int(self.pages)}")


def test_a_full_disk_stops_the_sweep_clearly_and_keeps_every_finished_run(tmp_path):
    db = tmp_path / "r.sqlite"
    st = _SmallDisk(db)
    raw = analytic_raw()
    run_sweep(raw, points(3), st, workers=1)
    with sqlite3.connect(db) as con:
        used = con.execute("PRAGMA page_count").fetchone()[0]
    st.pages = used + 1  # room for about one more page of rows
    with pytest.raises(StoreError, match=r"the disk is full.*nothing half-written.*fix: free space"):
        run_sweep(raw, points(60), st, workers=1)
    st.pages = None
    rows = st.rows()
    done = [r for r in rows if r["status"] == "done"]
    assert len(done) >= 3 and all(r["value"] is not None and r["result"] is not None for r in done)
    assert all(r["status"] in ("done", "running") for r in rows)  # no half-written row of any kind
    wanted = {p.key for p in plan(raw, points(60))}
    kept = len({r["key"] for r in done} & wanted)  # points(3) shares two points with points(60)
    s = run_sweep(raw, points(60), st, workers=1)  # space again: it resumes
    assert s.done == 60 and s.cached == kept and s.ran == 60 - kept
    assert len(st.rows()) == 61 and all(r["status"] == "done" for r in st.rows())
