"""Energy conservation of an elastic, frictionless gas of spheres in a closed box.

e = 1, tangential model off, rolling off, no gravity: the only forces are the conservative Hertz
springs, F = 4/3 E* sqrt(R*) delta^1.5 = -dU/d delta with U = 8/15 E* sqrt(R*) delta^2.5. The total
E = sum(1/2 m v^2 + 1/2 w.L) + sum over contacts (sphere-sphere and sphere-wall) of U must stay
constant; velocity Verlet keeps it within a bounded O(dt^2) band without drift.
"""

from __future__ import annotations

import numpy as np

from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from helpers.physics import make_sim, nl_field, total_energy

N_STEPS = 100_000


def test_total_energy_conserved_elastic_gas():
    """64 spheres (radii 1.5-2.5 mm, random velocities ~0.3 m/s) in a closed 24 mm box (P.box, six
    faces), step = 5 % of Rayleigh (about 50 steps per collision), 1e5 steps (~2 s): the total
    energy (kinetic + Hertz elastic of every sphere-sphere and sphere-wall contact), sampled 50
    times, stays within 0.1 % of its start (measured: 9e-5). The gas must actually collide: the
    mean velocity change is at least the mean speed, and there were wall contacts."""
    sim = make_sim(e=1.0, rayleigh_fraction=0.05)
    rng = np.random.default_rng(1)
    half = 0.012
    sim.add_wall(P.box("box", "steel", (-half,) * 3, (half,) * 3))
    g = np.linspace(-half + 0.003, half - 0.003, 4)
    pos = np.array(np.meshgrid(g, g, g)).reshape(3, -1).T
    radii = rng.uniform(0.0015, 0.0025, len(pos))
    for k, (p, r) in enumerate(zip(pos, radii)):
        sim.add_template(ClumpTemplate.sphere(f"s{k}", float(r)))
        sim.add_body(f"s{k}", "soil", p + rng.uniform(-4e-4, 4e-4, 3), velocity=rng.normal(0.0, 0.3, 3))
    v_start = sim.vb.copy()
    sim.run(0.0)  # builds; sets dt
    e0 = total_energy(sim)
    assert e0 > 0
    wall_hits = []
    energies = [e0]

    def sample(s):
        energies.append(total_energy(s))
        wall_hits.append(np.count_nonzero(nl_field(s, "wtouch")))

    sim.run(N_STEPS * sim.dt, snapshot_every=N_STEPS * sim.dt / 50, on_snapshot=sample)
    assert sim.stats.steps == N_STEPS
    rel = (np.array(energies) - e0) / e0
    assert np.max(np.abs(rel)) < 1e-3, f"energy error up to {np.max(np.abs(rel)):.3g}"
    assert sim.n_alive == 64
    dv = np.linalg.norm(sim.vb - v_start, axis=1).mean()
    assert dv > np.linalg.norm(v_start, axis=1).mean()
    assert sim.kinetic_energy()[1] == 0.0  # no tangential forces, no rotation
    assert sum(wall_hits) > 0
