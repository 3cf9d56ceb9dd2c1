"""Insertion: non-overlapping, inside the region, at a rate, to a target count or mass."""

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from dem.insertion import BoxRegion, CylinderRegion, Insertion
from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.mass_properties import mass_properties
from dem.templates import ClumpTemplate, builtin_template
from dem.walls import primitives as P

SOIL = Material("soil", 1250.0, 1e7, 0.36)
STEEL = Material("steel", 7850.0, 7.9e10, 0.3)


def _sim(seed=3):
    inter = [Interaction(("soil", "soil"), 0.5, 0.5, 0.1), Interaction(("soil", "steel"), 0.5, 0.5, 0.1)]
    sim = Simulation(((-0.05, -0.05, -0.01), (0.05, 0.05, 0.12)), [SOIL, STEEL], inter, seed=seed)
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    return sim


def test_all_at_once_in_a_box_without_overlap():
    sim = _sim()
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    region = BoxRegion((-0.02, -0.02, 0.02), (0.02, 0.02, 0.06))
    sim.add_insertion(Insertion("fill", "soil", {"s": 1.0}, region, count=300))
    sim.run(sim_dt_steps(sim, 1))
    assert sim.n_bodies == 300
    d = pdist(sim.xs)
    assert d.min() >= 2 * 0.002 * (1 - 1e-9)
    x = sim.xb
    assert np.all(x >= np.array(region.lower) + 0.002 - 1e-4) and np.all(x <= np.array(region.upper) - 0.002 + 1e-4)


def sim_dt_steps(sim, n):
    sim.prepare()
    return n * sim.dt


def test_clump_mixture_by_mass_fraction_in_a_cylinder():
    sim = _sim()
    for name in ("dual_sphere", "straight_four"):
        sim.add_template(builtin_template(name))
    region = CylinderRegion((0.0, 0.0, 0.02), 0.03, 0.08)
    sim.add_insertion(Insertion("fill", "soil", {"dual_sphere": 0.4, "straight_four": 0.6}, region, mass=0.02))
    sim.run(sim_dt_steps(sim, 1))
    masses = {t: mass_properties(builtin_template(t), 1250.0).mass for t in ("dual_sphere", "straight_four")}
    total = sim.bmass.sum()
    assert abs(total - 0.02) <= 0.5 * max(masses.values()) + 1e-12
    frac_dual = sim.bmass[sim.btemplate == sim.template_index["dual_sphere"]].sum() / total
    assert abs(frac_dual - 0.4) * total <= max(masses.values())
    # spheres of different bodies never overlap at insertion
    from scipy.spatial import cKDTree

    tree = cKDTree(sim.xs)
    for i, j in tree.query_pairs(2 * 0.003):
        if sim.sbody[i] != sim.sbody[j]:
            assert np.linalg.norm(sim.xs[i] - sim.xs[j]) >= sim.rs[i] + sim.rs[j] - 1e-12
    r = np.hypot(sim.xb[:, 0], sim.xb[:, 1])
    assert r.max() <= 0.03


def test_rate_spreads_the_insertion_in_time():
    sim = _sim()
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    region = BoxRegion((-0.03, -0.03, 0.06), (0.03, 0.03, 0.1))
    sim.add_insertion(Insertion("pour", "soil", {"s": 1.0}, region, count=200, rate=2000.0, interval=0.01))
    sim.run(0.045)
    assert 80 <= sim.n_bodies <= 110  # ~2000/s over 0.05 s of batches (t = 0, .01, .02, .03, .04)
    sim.run(0.1)
    assert sim.n_bodies == 200


def test_same_seed_same_positions_other_seed_differs():
    def placed(seed):
        sim = _sim(seed)
        sim.add_template(ClumpTemplate.sphere("s", 0.002))
        sim.add_insertion(Insertion("f", "soil", {"s": 1.0}, BoxRegion((-0.02, -0.02, 0.02), (0.02, 0.02, 0.06)), count=50))
        sim.run(sim_dt_steps(sim, 1))
        return sim.xb.copy()

    assert np.array_equal(placed(5), placed(5))
    assert not np.array_equal(placed(5), placed(6))


def test_full_region_places_what_fits_and_warns(caplog):
    sim = _sim()
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    region = BoxRegion((-0.005, -0.005, 0.02), (0.005, 0.005, 0.03))
    sim.add_insertion(Insertion("f", "soil", {"s": 1.0}, region, count=500, max_attempts=50))
    with caplog.at_level("WARNING"):
        sim.run(sim_dt_steps(sim, 1))
    assert 0 < sim.n_bodies < 500
    assert "no room" in caplog.text
