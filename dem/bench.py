"""The engine benchmark: the dense-bed case of ../shared/peers/liggghts/in.bench, run identically.

3000 spheres (R = 2 mm, rho = 1250 kg/m3, G = 1e8 Pa, nu = 0.36) inserted once, non-overlapping,
in a 56 x 56 x 150 mm box (20 % solid fraction) falling at 0.5 m/s into a 60 x 60 mm steel box
(E = 2.1e11 Pa, nu = 0.3; four side planes and a floor); Hertz-Mindlin with LIGGGHTS-compatible
`cdt` rolling friction (e = 0.48, mu = 0.5, mu_r = 0.3 for every pair); dt = 5.9e-6 s; skin 1 mm.
30 000 fill steps, then two timed segments of 20 000 steps (settling, then quasi-static).
Throughput = spheres x steps / seconds of a timed segment, as LIGGGHTS' "Loop time".

For the scaling check (`surrogate-cal bench --spheres N`) a bed of N spheres is the same case
widened: the box and the insertion region grow in x and y by sqrt(N / 3000), depth, packing and
everything else unchanged, so every size has the same bed height and contacts per sphere.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .contact.models import ContactModel
from .insertion import BoxRegion, Insertion
from .materials import Interaction, Material
from .simulation import Simulation, TimeStep
from .templates import ClumpTemplate
from .walls import primitives as P

STEEL_E = 2.1e11
STEEL_NU = 0.30


def bench_simulation(n_spheres: int = 3000, threads: int | None = None, seed: int = 32452867) -> Simulation:
    """The in.bench set-up as a Simulation (not yet run); widened in x and y beyond 3000 spheres."""
    h = 0.03 * math.sqrt(max(n_spheres, 3000) / 3000.0)  # half width of the box (m)
    hi = h - 0.002  # insertion region: 2 mm inside the walls, as in.bench
    soil = Material("soil", 1250.0, 1.0e8, 0.36)
    steel = Material("steel", 7850.0, STEEL_E / (2 * (1 + STEEL_NU)), STEEL_NU)
    inter = [Interaction(("soil", "soil"), 0.48, 0.5, 0.3), Interaction(("soil", "steel"), 0.48, 0.5, 0.3)]
    sim = Simulation(
        domain=((-h, -h, 0.0), (h, h, 0.16)),
        materials=[soil, steel],
        interactions=inter,
        contact=ContactModel("hertz", "mindlin", "cdt"),
        time_step=TimeStep(value=5.9e-6),
        skin=0.001,
        seed=seed,
        threads=threads,
    )
    for name, point, normal in (
        ("floor", (0, 0, 0), (0, 0, 1)),
        ("x_min", (-h, 0, 0), (1, 0, 0)),
        ("x_max", (h, 0, 0), (-1, 0, 0)),
        ("y_min", (0, -h, 0), (0, 1, 0)),
        ("y_max", (0, h, 0), (0, -1, 0)),
    ):
        sim.add_wall(P.plane(name, "steel", point, normal))
    sim.add_template(ClumpTemplate.sphere("sphere", 0.002))
    sim.add_insertion(
        Insertion(
            name="pack", material="soil", mixture={"sphere": 1.0},
            region=BoxRegion((-hi, -hi, 0.005), (hi, hi, 0.155)),
            count=n_spheres, velocity=(0.0, 0.0, -0.5), max_attempts=300,
        )
    )
    return sim


def _warm_up(threads: int | None) -> dict:
    """Compile (or load from cache) the time loop on a tiny case; returns timing and cache info."""
    from .loop import run_segment

    t0 = time.perf_counter()
    sim = bench_simulation(n_spheres=20, threads=threads)
    sim.run(20 * 5.9e-6)
    stats = run_segment.stats
    return {
        "compile_or_load_seconds": time.perf_counter() - t0,
        "numba_cache_hits": int(sum(stats.cache_hits.values())),
        "numba_cache_misses": int(sum(stats.cache_misses.values())),
    }


def state_bytes(sim: Simulation) -> int:
    """Bytes of every array the engine keeps for a simulation (bodies, spheres, walls, neighbour
    lists and contact history): the memory a run needs beyond the Python process itself."""
    arrays = [v for v in vars(sim).values() if isinstance(v, np.ndarray)]
    arrays += [a for a in (sim._nl or ()) if isinstance(a, np.ndarray)]
    return int(sum(a.nbytes for a in arrays))


def run_bench(
    threads: int | None = None, n_spheres: int = 3000, fill_steps: int = 30000, bench_steps: int = 20000,
    on_progress=None, kernels: bool = False,
) -> dict:
    """Run the benchmark and return its figures (a JSON-ready dict); with ``kernels`` also the
    time of each kernel of a step on the settled bed (`dem.profile.kernel_times`)."""
    warm = _warm_up(threads)
    t0 = time.perf_counter()
    sim = bench_simulation(n_spheres, threads).prepare()
    sim.run(sim.dt)  # the insertion happens at the first step
    setup_seconds = time.perf_counter() - t0
    total = fill_steps + 2 * bench_steps
    fill_steps -= 1  # the insertion step above

    def progress(s, frac):
        if on_progress is not None:
            on_progress(s.step / total)

    segments = []
    for label, n in (("fill", fill_steps), ("settling", bench_steps), ("quasi_static", bench_steps)):
        rebuilds0 = sim.stats.rebuilds
        step0 = sim.step
        t0 = time.perf_counter()
        sim.run(n * sim.dt, on_progress=progress)
        sec = time.perf_counter() - t0
        steps = sim.step - step0
        segments.append(
            {
                "segment": label, "steps": steps, "seconds": sec,
                "sphere_steps_per_s": sim.n_alive * steps / sec if sec > 0 else float("nan"),
                "neighbour_rebuilds": sim.stats.rebuilds - rebuilds0,
            }
        )
    state = sim.neighbour_state()
    pairs = state["nbr"].shape[0]
    touching = int(np.count_nonzero(state["ptouch"]))
    timed = segments[1]
    alive = sim.n_alive
    z = sim.xs[sim.salive, 2]
    extra = {}
    if kernels:
        from .profile import kernel_times

        extra["kernel_us"] = kernel_times(sim)
    return {
        "case": "peers/liggghts/in.bench",
        "spheres": alive,
        "steps": timed["steps"],
        "threads": sim.threads_used if sim.threads_used is not None else _threads_in_use(),
        "seconds": timed["seconds"],
        "sphere_steps_per_s": timed["sphere_steps_per_s"],
        "segments": segments,
        "neighbour_pairs_per_sphere": pairs / alive,
        "contacts_per_sphere": touching / alive,
        "bed_height_m": float(np.max(z) + 0.002) if z.size else 0.0,
        "mean_z_m": float(np.mean(z)) if z.size else 0.0,
        "kinetic_energy_J": sum(sim.kinetic_energy()),
        "dt": sim.dt,
        "insertion_seconds": setup_seconds,
        "state_bytes_per_sphere": state_bytes(sim) / max(sim.n_spheres, 1),
        **warm,
        **extra,
    }


def _threads_in_use() -> int:
    import numba

    return numba.get_num_threads()
