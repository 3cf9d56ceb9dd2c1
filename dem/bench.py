"""The engine benchmark: the dense-bed case of tools/liggghts/in.bench, run identically.

3000 spheres (R = 2 mm, rho = 1250 kg/m3, G = 1e8 Pa, nu = 0.36) inserted once, non-overlapping,
in a 56 x 56 x 150 mm box (20 % solid fraction) falling at 0.5 m/s into a 60 x 60 mm steel box
(E = 2.1e11 Pa, nu = 0.3; four side planes and a floor); Hertz-Mindlin with LIGGGHTS-compatible
`cdt` rolling friction (e = 0.48, mu = 0.5, mu_r = 0.3 for every pair); dt = 5.9e-6 s; skin 1 mm.
30 000 fill steps, then two timed segments of 20 000 steps (settling, then quasi-static).
Throughput = spheres x steps / seconds of a timed segment, as LIGGGHTS' "Loop time".

For the scaling check (`surrogate-cal bench --spheres N`, N a multiple of 3000) the bed of 3000
spheres is run as above (fill and both 20 000-step segments; reported together as its "fill")
and then laid out N / 3000 times side by side (tiles of 60 x 60 mm in a
box as much wider, the walls between tiles left out), so that every size has the same bed height,
packing and contacts per sphere; the timed segments run on the tiled bed, its bodies numbered in
Z-order as an insertion numbers them (`--tile-order random` for the order an insertion gave
before it sorted, `tiles` for tile after tile). The insertion of N
spheres is timed separately, in the in.bench box widened by sqrt(N / 3000).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .contact.models import ContactModel
from core.errors import ConfigError
from .insertion import BoxRegion, Insertion
from .materials import Interaction, Material
from .placement import morton_order
from .simulation import Simulation, TimeStep
from .templates import ClumpTemplate
from .walls import primitives as P

STEEL_E = 2.1e11
STEEL_NU = 0.30


def bench_simulation(
    n_spheres: int = 3000, threads: int | None = None, seed: int = 32452867,
    half_width: tuple[float, float] | None = None, insert: bool = True,
) -> Simulation:
    """The in.bench set-up as a Simulation (not yet run). ``half_width`` (m, x and y) defaults to
    the case's 30 mm, widened by sqrt(n / 3000) beyond 3000 spheres; ``insert=False`` leaves the
    box empty (for a bed placed with `add_bodies`)."""
    if half_width is None:
        half_width = (0.03 * math.sqrt(max(n_spheres, 3000) / 3000.0),) * 2
    hx, hy = half_width
    soil = Material("soil", 1250.0, 1.0e8, 0.36)
    steel = Material("steel", 7850.0, STEEL_E / (2 * (1 + STEEL_NU)), STEEL_NU)
    inter = [Interaction(("soil", "soil"), 0.48, 0.5, 0.3), Interaction(("soil", "steel"), 0.48, 0.5, 0.3)]
    sim = Simulation(
        domain=((-hx, -hy, 0.0), (hx, hy, 0.16)),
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
        ("x_min", (-hx, 0, 0), (1, 0, 0)),
        ("x_max", (hx, 0, 0), (-1, 0, 0)),
        ("y_min", (0, -hy, 0), (0, 1, 0)),
        ("y_max", (0, hy, 0), (0, -1, 0)),
    ):
        sim.add_wall(P.plane(name, "steel", point, normal))
    sim.add_template(ClumpTemplate.sphere("sphere", 0.002))
    if insert:  # the region keeps in.bench's 2 mm from the walls
        sim.add_insertion(
            Insertion(
                name="pack", material="soil", mixture={"sphere": 1.0},
                region=BoxRegion((-hx + 0.002, -hy + 0.002, 0.005), (hx - 0.002, hy - 0.002, 0.155)),
                count=n_spheres, velocity=(0.0, 0.0, -0.5), max_attempts=300,
            )
        )
    return sim


def tile_counts(n_spheres: int) -> tuple[int, int]:
    """Tiles (along x, along y) of the 3000-sphere bed for a bed of ``n_spheres``, as square as
    the count allows (10 -> 2 x 5, 100 -> 10 x 10); a bed of up to 3000 spheres is one box."""
    if n_spheres <= 0 or (n_spheres > 3000 and n_spheres % 3000):
        raise ConfigError(
            f"spheres: {n_spheres!r} is not allowed; use up to 3000 (one box; the LIGGGHTS case is "
            f"3000) or a multiple of 3000 (tiles of it; 30000 and 300000 are the scaling sizes)"
        )
    if n_spheres <= 3000:
        return 1, 1
    k = n_spheres // 3000
    nx = max(d for d in range(1, math.isqrt(k) + 1) if k % d == 0)
    return nx, k // nx


TILE_ORDERS = ("morton", "random", "tiles")


def tiled_bed(base: Simulation, nx: int, ny: int, threads: int | None = None, order: str = "morton") -> Simulation:
    """``nx`` x ``ny`` copies of the bench bed ``base`` side by side (positions, velocities and
    angular velocities; contact histories start afresh) in a box as much wider.

    ``order`` of the bodies in memory: "morton" (Z-order of the centres, as an insertion numbers
    them), "random" (as an insertion numbered them before it sorted: neighbours in space far apart
    in memory) or "tiles" (tile after tile, each in its base order)."""
    if order not in TILE_ORDERS:
        raise ConfigError(f"tile order: {order!r} is not allowed; allowed: {', '.join(TILE_ORDERS)}")
    width = base.upper[:2] - base.lower[:2]
    sim = bench_simulation(threads=threads, half_width=(0.5 * width[0] * nx, 0.5 * width[1] * ny), insert=False)
    alive = base.balive
    pos, vel, omg = base.xb[alive], base.vb[alive], base.wb[alive]
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (pos.shape[0], 1))
    shifts = [np.array([(ix - 0.5 * (nx - 1)) * width[0], (iy - 0.5 * (ny - 1)) * width[1], 0.0])
              for ix in range(nx) for iy in range(ny)]
    p_all = np.vstack([pos + d for d in shifts])
    v_all, w_all = np.vstack([vel] * len(shifts)), np.vstack([omg] * len(shifts))
    if order == "morton":
        perm = morton_order(p_all, 0.004)
    elif order == "random":
        perm = np.random.default_rng(1).permutation(p_all.shape[0])
    else:
        perm = np.arange(p_all.shape[0])
    sim.add_bodies(["sphere"] * p_all.shape[0], "soil", p_all[perm], np.tile(quat, (len(shifts), 1)),
                   v_all[perm], w_all[perm])
    return sim.prepare()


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
    on_progress=None, kernels: bool = False, tile_order: str = "morton", tile_base_extra_steps: int = 40000,
) -> dict:
    """Run the benchmark and return its figures (a JSON-ready dict); with ``kernels`` also the
    time of each kernel of a step on the settled bed (`dem.profile.kernel_times`). A tiled bed's
    3000-sphere base runs ``fill_steps + tile_base_extra_steps`` before it is tiled."""
    nx, ny = tile_counts(n_spheres)
    warm = _warm_up(threads)
    t0 = time.perf_counter()
    sim = bench_simulation(n_spheres, threads).prepare()
    sim.run(sim.dt)  # the insertion happens at the first step
    insertion_seconds = time.perf_counter() - t0
    tiled = (nx, ny) != (1, 1)
    if tiled:  # that was the insertion timing; the bed is tiled from the 3000 case, settled
        sim = bench_simulation(3000, threads).prepare()
        sim.run(sim.dt)
    # a tiled bed is made from the whole 3000-sphere run (fill and both segments of 20 000 steps),
    # so that its tiles start settled, with the contacts per sphere of the timed 3000 case
    base_steps = fill_steps + (tile_base_extra_steps if tiled else 0)
    total = base_steps + 2 * bench_steps
    fill_steps = base_steps - 1  # the insertion step above

    offset = [0]  # steps done on earlier simulations (the tiled bed counts from 0 again)

    def progress(s, frac):
        if on_progress is not None:
            on_progress((offset[0] + s.step) / total)

    segments = []
    for label, n in (("fill", fill_steps), ("settling", bench_steps), ("quasi_static", bench_steps)):
        if label == "settling" and tiled:
            offset[0] = sim.step
            sim = tiled_bed(sim, nx, ny, threads, order=tile_order)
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
        "case": "tools/liggghts/in.bench",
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
        "insertion_seconds": insertion_seconds,
        "tiles": [nx, ny],
        "tile_order": tile_order if (nx, ny) != (1, 1) else None,
        "state_bytes_per_sphere": state_bytes(sim) / max(sim.n_spheres, 1),
        **warm,
        **extra,
    }


def _threads_in_use() -> int:
    import numba

    return numba.get_num_threads()
