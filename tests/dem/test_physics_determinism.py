"""Bit-identical reruns: same seed -> same trajectory, whatever the thread count; another seed
-> another trajectory.

The engine draws every random number from one numpy Generator(seed) (insertion positions,
orientations) and its kernels write per-pair / per-body slots that are summed in a fixed order,
so a run must not depend on how threads are scheduled (dem/forces.py, dem/neighbors.py).
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from dem.insertion import BoxRegion, Insertion
from dem.templates import ClumpTemplate, builtin_template
from dem.walls import primitives as P
from helpers.physics import make_sim

N_STEPS = 300  # short: a 2-thread run on the shared 2-core machine costs ms per step


def _pour(seed: int, threads: int):
    sim = make_sim(
        e=0.4, mu_s=0.5, mu_r=0.2, tangential="mindlin", rolling="type_a", gravity=(0, 0, -9.81),
        domain=((-0.03, -0.03, -0.01), (0.03, 0.03, 0.05)), g_soil=1e7, seed=seed, threads=threads,
    )
    sim.add_template(ClumpTemplate.sphere("s2", 0.002))
    sim.add_template(ClumpTemplate.sphere("s3", 0.003))
    sim.add_template(builtin_template("square_four"))
    sim.add_wall(P.box("box", "steel", (-0.02, -0.02, 0.0), (0.02, 0.02, 0.04),
                       faces=("x_min", "x_max", "y_min", "y_max", "z_min")))
    # a dense, agitated bed (fixed velocities, not from the seed) for many contacts at once ...
    vel = np.random.default_rng(123).normal(0.0, 0.5, (64, 3))
    g = np.linspace(-0.0062, 0.0062, 4)
    for k, (x, y, z) in enumerate(np.array(np.meshgrid(g, g, g + 0.0083)).reshape(3, -1).T):
        sim.add_body("s2", "soil", (x, y, z), velocity=vel[k])
    # ... and a seeded insertion in two batches, spheres and clumps, falling onto it
    sim.add_insertion(Insertion(
        "pour", "soil", {"s2": 0.4, "s3": 0.3, "square_four": 0.3},
        BoxRegion((-0.018, -0.018, 0.016), (0.018, 0.018, 0.04)), count=40, rate=40 / 0.004,
        interval=0.002, velocity=(0.0, 0.0, -1.0),
    ))
    sim.run(0.0)
    sim.run(N_STEPS * sim.dt)
    assert sim.stats.steps == N_STEPS
    return sim


def _state(sim):
    return {k: getattr(sim, k).copy() for k in ("xb", "vb", "lb", "wb", "bq", "fb", "tb", "xs", "vs")}


@pytest.fixture(scope="module")
def reference():
    sim = _pour(seed=7, threads=1)
    # the run must exercise contacts, insertion batches and clumps for the comparison to mean much
    assert sim.n_bodies == 104 and np.any(sim.bclump)
    # most bed spheres have collided: their velocity is not the free-flight one
    v_free = np.random.default_rng(123).normal(0.0, 0.5, (64, 3)) + np.array([0, 0, -9.81]) * sim.time
    assert np.count_nonzero(np.linalg.norm(sim.vb[:64] - v_free, axis=1) > 0.05) > 40
    return _state(sim)


def test_same_seed_same_trajectory(reference):
    """Two runs with seed 7 on one thread: positions, velocities, angular momenta, angular
    velocities, quaternions, forces and torques are bit-identical (np.array_equal)."""
    other = _state(_pour(seed=7, threads=1))
    for k, v in reference.items():
        assert np.array_equal(v, other[k]), f"{k} differs between identical runs"


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_two_threads_bit_identical(reference):
    """threads = 2 gives the same bits as threads = 1 (no thread-order dependent reduction)."""
    other = _state(_pour(seed=7, threads=2))
    for k, v in reference.items():
        assert np.array_equal(v, other[k]), f"{k} differs between 1 and 2 threads"


def test_different_seed_differs(reference):
    """Seed 8 places the particles elsewhere: the positions differ."""
    other = _state(_pour(seed=8, threads=1))
    assert reference["xb"].shape != other["xb"].shape or not np.array_equal(reference["xb"], other["xb"])
    n = min(reference["xb"].shape[0], other["xb"].shape[0])
    assert np.max(np.abs(reference["xb"][:n] - other["xb"][:n])) > 1e-3


def _cache_files(folder):
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}


def test_compiled_and_cached_engines_agree(tmp_path):
    """The engine compiled in a process and the same engine loaded from numba's cache in another
    give the same bits. (With the fast-math flag ``reassoc`` they did not: LLVM re-associated
    sums differently in the JIT and in the cached object code, docs/engine.md "Determinism";
    with ``reassoc`` put back this test fails: the two runs take different numbers of steps.) Two child processes share an empty cache folder: the first compiles
    and writes it, the second only loads it (no cache file is written or touched). Each runs a
    small fast-preset funnel test (40 g; funnel, cone and disc walls, clumps, rolling friction;
    with the insertion of 2026-12-18 a 30 g pile came out 14.9 mm high, under the 3 sphere
    diameters the read-out needs, and the run stopped with a MeasurementError)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "SURROGATE_CAL_CACHE": str(tmp_path / "cache")}
    for k in ("SURROGATE_CAL_NO_CACHE", "NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT"):
        env.pop(k, None)
    runs = []
    for name in ("compiled", "cached"):
        cmd = [sys.executable, "-m", "surrogate_cal.cli", "experiment", "repose", "--config",
               str(root / "configs" / "demo.yaml"), "--set", "mass_g=40", "--threads", "1",
               "--out", str(tmp_path / name), "--json"]
        done = subprocess.run(cmd, env=env, capture_output=True, text=True)
        assert done.returncode == 0, f"{name} run failed: {done.stderr[-2000:]}"
        runs.append((json.loads(done.stdout.strip().splitlines()[-1]), _cache_files(tmp_path / "cache")))
    (compiled, after_compile), (cached, after_load) = runs
    assert len(after_compile) > 10, "the first child did not write the engine's cache"
    assert after_load == after_compile, "the second child compiled instead of loading the cache"
    assert compiled["simulation"]["steps"] == cached["simulation"]["steps"]
    assert compiled["simulation"]["rebuilds"] == cached["simulation"]["rebuilds"]
    assert compiled["details"]["angles_deg"] == cached["details"]["angles_deg"]
    assert compiled["value"] == cached["value"]


def test_cache_hash_covers_the_compile_flags_and_every_kernel_file():
    """The cache folder is named by a hash of the files compiled code depends on: every file with
    a kernel, and dem/jit.py, whose fast-math flags are compiled into all of them (a change of the
    flags must not load code compiled with the old ones)."""
    from pathlib import Path

    from dem import jit

    root = Path(jit.__file__).resolve().parent
    sources = set(jit.engine_sources())
    assert Path("jit.py") in sources
    decorators = [name for name in dir(jit) if name.endswith("kernel") and callable(getattr(jit, name))]
    assert {"kernel", "parallel_kernel", "inline_kernel"} <= set(decorators)
    for path in root.rglob("*.py"):
        text = path.read_text()
        if any(f"@{name}" in text for name in decorators):
            assert path.relative_to(root) in sources
    assert {"forces.py", "loop.py", "integrate.py", "neighbors.py", "contact/law.py"} <= {str(p) for p in sources}
