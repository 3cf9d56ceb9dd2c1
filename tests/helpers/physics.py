"""Shared set-up and theory for the physics verification tests (tests/test_physics_*.py).

Soft materials keep the step count low: the Rayleigh step grows as 1/sqrt(G), so a soil of
G = 1e6 Pa has a step 10x longer than the paper's 1e8 Pa. Every simulation here runs on one numba
thread (``threads=1``) unless a test is about threads: on the shared 2-core test machine an OpenMP
barrier with a descheduled second thread costs milliseconds per step.
"""

from __future__ import annotations

import math

import numpy as np

from dem.contact.models import ContactModel
from dem.materials import Interaction, Material
from dem.simulation import Simulation, TimeStep
from dem.walls.geometry import closest_point

# Hertz: t_c = HERTZ_TC * (m*^2 / (R* E*^2 v0))^(1/5), HERTZ_TC = (15/16)^(2/5) * 2.9432 ...
HERTZ_TC = 2.868


def materials(g_soil: float = 1e6, g_steel: float = 1e6, rho_soil: float = 1250.0, rho_steel: float = 7850.0):
    """Soil-like particle material and a wall material (both soft by default)."""
    return [Material("soil", rho_soil, g_soil, 0.36), Material("steel", rho_steel, g_steel, 0.3)]


def make_sim(
    *,
    e: float = 0.5,
    mu_s: float = 0.0,
    mu_r: float = 0.0,
    e_wall: float | None = None,
    mu_s_wall: float | None = None,
    mu_r_wall: float | None = None,
    tangential: str = "none",
    rolling: str = "none",
    gravity=(0.0, 0.0, 0.0),
    dt: float | None = None,
    rayleigh_fraction: float = 0.25,
    domain=((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05)),
    g_soil: float = 1e6,
    g_steel: float = 1e6,
    threads: int = 1,
    seed: int = 0,
    skin: float | None = None,
) -> Simulation:
    """A simulation with materials "soil" (particles) and "steel" (walls)."""
    mats = materials(g_soil, g_steel)
    inter = [
        Interaction(("soil", "soil"), e, mu_s, mu_r),
        Interaction(
            ("soil", "steel"),
            e if e_wall is None else e_wall,
            mu_s if mu_s_wall is None else mu_s_wall,
            mu_r if mu_r_wall is None else mu_r_wall,
        ),
    ]
    return Simulation(
        domain=domain,
        materials=mats,
        interactions=inter,
        contact=ContactModel(normal="hertz", tangential=tangential, rolling=rolling),
        gravity=gravity,
        time_step=TimeStep(value=dt, rayleigh_fraction=rayleigh_fraction),
        seed=seed,
        threads=threads,
        skin=skin,
    )


def hertz_contact_time(mstar: float, rstar: float, es: float, v0: float) -> float:
    """Duration of an elastic Hertz impact at approach speed v0 (s)."""
    return HERTZ_TC * (mstar * mstar / (rstar * es * es * v0)) ** 0.2


def hertz_max_overlap(mstar: float, rstar: float, es: float, v0: float) -> float:
    """Largest overlap of an elastic Hertz impact: (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5) (m)."""
    return (15.0 * mstar * v0 * v0 / (16.0 * es * math.sqrt(rstar))) ** 0.4


def elastic_energy(sim: Simulation) -> float:
    """Hertz elastic potential 8/15 E* sqrt(R*) delta^(5/2), summed over every sphere-sphere pair
    (spheres of different bodies, brute force over all pairs) and every sphere-wall element (J).
    Uses the interaction table the kernels use (column 0 = E*)."""
    xs, rs, body, mat, alive = sim.xs, sim.rs, sim.sbody, sim.smat, sim.salive
    idx = np.nonzero(alive)[0]
    total = 0.0
    x = xs[idx]
    r = rs[idx]
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    overlap = r[:, None] + r[None, :] - d
    iu, ju = np.triu_indices(idx.size, 1)
    for a, b in zip(iu, ju):
        dl = overlap[a, b]
        if dl > 0 and body[idx[a]] != body[idx[b]]:
            i, j = idx[a], idx[b]
            es = sim.table[mat[i], mat[j], 0]
            rstar = rs[i] * rs[j] / (rs[i] + rs[j])
            total += 8.0 / 15.0 * es * math.sqrt(rstar) * dl**2.5
    if sim.walls:
        for s in idx:
            for e in range(sim.etype.shape[0]):
                res = closest_point(sim.etype[e], sim.geo[e], xs[s, 0], xs[s, 1], xs[s, 2])
                dl = rs[s] - res[6]
                if dl > 0:
                    es = sim.table[mat[s], sim.wmat[sim.ewall[e]], 0]
                    total += 8.0 / 15.0 * es * math.sqrt(rs[s]) * dl**2.5
    return total


def total_energy(sim: Simulation) -> float:
    """Kinetic (translational + rotational) plus Hertz elastic energy (J)."""
    kt, kr = sim.kinetic_energy()
    return kt + kr + elastic_energy(sim)


def record(sim: Simulation, duration: float, every: float, fn):
    """Run ``duration`` s calling ``fn(sim)`` every ``every`` s (and at the start); returns the list."""
    out = [fn(sim)]
    sim.run(duration, snapshot_every=every, on_snapshot=lambda s: out.append(fn(s)))
    return out


def nl_field(sim: Simulation, name: str) -> np.ndarray:
    """An entry of the simulation's neighbour-list state by name (start, nbr, wstart, welem, ...)."""
    state = sim.neighbour_state()
    assert name in state, f"no neighbour state entry {name!r}; entries: {sorted(state)}"
    return state[name]


def drop_two_spheres(sim: Simulation, r: float, duration: float = 0.1) -> np.ndarray:
    """Two spheres (template "s", material "soil") dropped onto a steel floor at z = 0, the upper one
    off-centre so that they collide; the body positions after ``duration``. The scene of the
    "an effect switched off is bit-identical" checks."""
    from dem.walls import primitives as P

    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_body("s", "soil", (0, 0, 3 * r))
    sim.add_body("s", "soil", (0.5 * r, 0, 5.5 * r))
    sim.run(duration)
    return sim.xb.copy()

