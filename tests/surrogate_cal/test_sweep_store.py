"""The results store and sweeps: cache hits, failures stored and not fatal, kill -9 and resume,
parallel workers and a Dask cluster. Runs use the `analytic` experiment (no DEM)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from experiments.config import load_config
from surrogate_cal.runs.store import ResultsStore, run_key
from surrogate_cal.runs.sweep import Point, run_sweep

from helpers.configs import analytic_raw, points, toy_sweep_config

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_store_round_trip(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    key = run_key("analytic", "h", {"a": 0.1}, 1)
    assert key == run_key("analytic", "h", {"a": 0.1 + 0.0}, 1) != run_key("analytic", "h", {"a": 0.1}, 2)
    assert st.claim(key, "analytic", "h", {"a": 0.1}, 1, "fast", "me")[0] == "claimed"
    assert st.get(key)["status"] == "running" and st.get(key)["owner"] == "me"
    st.record_done(key, "analytic", "h", {"a": 0.1}, 1, "fast", 3.5, "deg", {"x": 1}, 0.1)
    row = st.get(key)
    assert row["status"] == "done" and row["value"] == 3.5 and row["params"] == {"a": 0.1} and row["result"] == {"x": 1}
    st.record_failed(key, "analytic", "h", {"a": 0.1}, 1, "fast", "X", "boom", 0.1)  # never overwrites a done run
    assert st.get(key)["status"] == "done"
    assert st.counts() == {"done": 1, "failed": 0, "running": 0}
    assert list(st.frame()["a"]) == [0.1]


def test_sweep_runs_then_hits_the_cache(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    raw = analytic_raw()
    s1 = run_sweep(raw, points(), st, workers=2)
    assert (s1.total, s1.done, s1.cached, s1.failed, s1.ran) == (6, 6, 0, 0, 6)
    s2 = run_sweep(raw, points() + points()[:2], st, workers=2)  # duplicates run once
    assert (s2.total, s2.done, s2.cached, s2.ran) == (6, 6, 6, 0)
    df = st.frame("analytic")
    assert len(df) == 6 and df["value"].notna().all()
    # another seed is another run; another config is another run
    s3 = run_sweep(raw, points(seed=2), st, workers=1)
    assert s3.ran == 6
    s4 = run_sweep(analytic_raw(intercept=10.0), points(), st, workers=1)
    assert s4.ran == 6 and st.counts()["done"] == 18


def test_a_failed_run_is_stored_and_the_sweep_goes_on(tmp_path):
    st = ResultsStore(tmp_path / "r.sqlite")
    raw = analytic_raw(fail_above=32.0)  # the two highest static frictions fail (33 and 35)
    s = run_sweep(raw, points(), st, workers=2)
    assert (s.done, s.failed, s.ran) == (4, 2, 6)
    failed = st.rows("analytic", "failed")
    assert len(failed) == 2 and all(r["error_type"] == "SimulationError" and "fail_above" in r["error"] for r in failed)
    again = run_sweep(raw, points(), st, workers=1)
    assert (again.ran, again.failed, again.cached) == (0, 2, 4)  # failures are not retried by default
    retried = run_sweep(raw, points(), st, workers=1, retry_failed=True)
    assert retried.ran == 2 and retried.failed == 2


def test_killed_sweep_resumes_with_nothing_lost_or_duplicated(tmp_path):
    db = tmp_path / "r.sqlite"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {os.path.join(ROOT, "tests")!r})
        from helpers.configs import analytic_raw, points
        from surrogate_cal.runs.store import ResultsStore
        from surrogate_cal.runs.sweep import run_sweep
        run_sweep(analytic_raw(delay_s=0.25), points(12), ResultsStore({str(db)!r}), workers=2)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, start_new_session=True)
    st = None
    deadline = time.time() + 60
    while time.time() < deadline:  # wait until some, not all, runs are done
        time.sleep(0.1)
        if db.exists():
            st = ResultsStore(db)
            if 3 <= st.counts()["done"] < 12:
                break
    os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, at once
    proc.wait()
    before = {r["key"]: r for r in st.rows(status="done")}
    assert 3 <= len(before) < 12
    s = run_sweep(analytic_raw(delay_s=0.25), points(12), st, workers=2)
    assert s.cached == len(before) and s.ran == 12 - len(before) and s.done == 12
    rows = st.rows()
    assert len(rows) == 12 and len({r["key"] for r in rows}) == 12 and all(r["status"] == "done" for r in rows)
    for r in rows:  # the runs finished before the kill were not run again
        if r["key"] in before:
            assert r["finished"] == before[r["key"]]["finished"] and r["pid"] == before[r["key"]]["pid"]


def test_sweep_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        st = ResultsStore(tmp_path / "r.sqlite")
        s = run_sweep(analytic_raw(), points(4), st, scheduler=cluster.scheduler_address)
        assert (s.done, s.ran) == (4, 4)
        assert json.loads(json.dumps(s.to_dict()))["done"] == 4


def test_calibration_designs_replicate_centre_points_with_new_seeds():
    from surrogate_cal.chain.calibration import calibration_config, design_points
    from surrogate_cal.runs.sweep import plan

    raw = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    cal = calibration_config(raw)
    for name in ("repose", "sliding"):
        design, pts = design_points(raw, cal.designs[name])
        assert design.n_runs == 20 and len(pts) == 20
        assert design.alpha == pytest.approx(2 ** 0.75)
        assert [p.seed for p in pts[-6:]] == [1, 2, 3, 4, 5, 6]  # the 6 centre points
        keys = [p.key for p in plan(raw, pts, "fast")]
        assert len(set(keys)) == 20  # every run distinct, so pure error exists
        lo = [raw["parameters"][f]["low"] for f in cal.designs[name].factors]
        hi = [raw["parameters"][f]["high"] for f in cal.designs[name].factors]
        assert (design.actual.min(0) == pytest.approx(lo)) and (design.actual.max(0) == pytest.approx(hi))


def test_cli_sweep_json_counts(tmp_path, capsys):
    from surrogate_cal.cli import main

    cfg = toy_sweep_config(tmp_path)
    args = ["sweep", str(cfg), "--out", str(tmp_path / "out"), "--workers", "1", "--json"]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (first["total"], first["done"], first["cached"], first["failed"]) == (11, 11, 0, 0)
    assert main(args) == 0
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (again["total"], again["done"], again["cached"], again["ran"]) == (11, 11, 11, 0)


def test_parallel_sweep_after_the_engine_ran_in_this_process(tmp_path):
    """Workers are spawned: a worker forked from a process that has used the engine's OpenMP
    kernels is killed by GNU OpenMP as soon as it runs a kernel itself."""
    from experiments.run import run_experiment

    paper = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    tiny = (("experiments.sliding.sample.mass", 0.01), ("experiments.sliding.tilt.max_angle_deg", 1.0),
            ("experiments.sliding.vtk", False))
    run_experiment(paper, "sliding", "fast", tiny + (("threads", 2),), 1)
    st = ResultsStore(tmp_path / "r.sqlite")
    pts = [Point.make("sliding", {"soil_steel.static_friction": mu}, 1) for mu in (0.3, 0.4)]
    s = run_sweep(paper, pts, st, preset="fast", sets=tiny, workers=2)
    assert (s.done, s.failed) == (2, 0), s.errors


def test_store_keys_list_the_stated_parameters_only():
    """A key is (experiment, config hash, the parameters the config states, seed): a coefficient
    left at its default (an effect switched off) is not in it, so adding a new default coefficient
    to the engine keeps every stored run reusable; setting it makes a new key."""
    from surrogate_cal.runs.sweep import plan

    raw = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    six = {"soil_soil.restitution": 0.48, "soil_soil.rolling_friction": 0.24, "soil_soil.static_friction": 0.56,
           "soil_steel.restitution": 0.5, "soil_steel.rolling_friction": 0.1, "soil_steel.static_friction": 0.31}
    p = plan(raw, [Point.make("repose", {}, 1)], "fast")[0]
    assert p.key == run_key("repose", p.config_hash, six, 1)
    q = plan(raw, [Point.make("repose", {"soil_soil.cohesion": 0.0}, 1)], "fast")[0]
    assert q.key != p.key  # stated, even at 0: a different set-up as far as the store knows
