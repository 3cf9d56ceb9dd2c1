"""JKR cohesion (dem/contact/jkr.py) against JKR theory.

Checked: the contact radius solves delta(a) = a^2/R - sqrt(4 pi gamma a / E*) (independent root
finding); the force at first touch is -8/3 pi gamma R* and JKR's pull-off minimum -3 pi gamma R*
lies below it; gamma = 0 is Hertz; a sphere resting on a floor settles where the JKR force
balances its weight; two free spheres stick at JKR's zero-force overlap; gamma = 0 leaves a run
bit-identical to one without the setting.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from dem.contact.jkr import jkr_attraction, jkr_force, jkr_radius
from dem.contact.models import ContactModel
from dem.materials import Interaction
from dem.simulation import Simulation, TimeStep
from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from helpers.physics import drop_two_spheres, materials

R = 0.002
G = 9.81
E, RS, GAMMA = 2.0e7, 1.0e-3, 0.5


def theory_force(a):
    return 4 * E * a ** 3 / (3 * RS) - 4 * math.sqrt(math.pi * GAMMA * E) * a ** 1.5


def theory_delta(a):
    return a * a / RS - math.sqrt(4 * math.pi * GAMMA * a / E)


@pytest.mark.parametrize("delta", [0.0, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4])
def test_contact_radius_and_force_are_jkr(delta):
    a0 = (4 * math.pi * GAMMA * RS * RS / E) ** (1 / 3)
    a = brentq(lambda x: theory_delta(x) - delta, 0.999 * a0, a0 + 2 * math.sqrt(RS * max(delta, 1e-12)) + 1e-9)
    assert jkr_radius(delta, RS, E, GAMMA) == pytest.approx(a, rel=1e-10)
    assert jkr_force(delta, RS, E, GAMMA) == pytest.approx(theory_force(a), rel=1e-9, abs=1e-15)
    hertz = 4 / 3 * E * math.sqrt(RS) * delta ** 1.5
    assert jkr_attraction(delta, RS, E, GAMMA) == pytest.approx(hertz - theory_force(a), rel=1e-9, abs=1e-9 * hertz)
    assert jkr_attraction(delta, RS, E, GAMMA) > 0


def test_first_touch_and_pull_off_forces():
    assert jkr_force(0.0, RS, E, GAMMA) == pytest.approx(-8 / 3 * math.pi * GAMMA * RS, rel=1e-12)
    pull_off = minimize_scalar(theory_force, bounds=(1e-9, jkr_radius(0.0, RS, E, GAMMA)), method="bounded",
                               options={"xatol": 1e-13})
    assert pull_off.fun == pytest.approx(-3 * math.pi * GAMMA * RS, rel=1e-6)
    assert theory_delta(pull_off.x) < 0  # JKR reaches it in tension, which the engine leaves out
    # large overlap: JKR tends to Hertz less a constant 2 pi gamma R* (second order in the expansion of
    # a(delta); the first-order terms cancel)
    assert jkr_attraction(0.05 * RS, RS, E, GAMMA) == pytest.approx(2 * math.pi * GAMMA * RS, rel=0.04)
    assert jkr_attraction(0.2 * RS, RS, E, GAMMA) == pytest.approx(2 * math.pi * GAMMA * RS, rel=0.02)
    assert jkr_force(1e-6, RS, E, 1e-12) == pytest.approx(4 / 3 * E * math.sqrt(RS) * 1e-9, rel=1e-4)


def sim_with(g_pp=0.0, g_pw=0.0, gravity=(0, 0, -G), set_zero=True):
    mats = materials()
    kw_pp = {"surface_energy": g_pp} if (g_pp or set_zero) else {}
    kw_pw = {"surface_energy": g_pw} if (g_pw or set_zero) else {}
    inter = [Interaction(("soil", "soil"), 0.1, 0.0, 0.0, **kw_pp), Interaction(("soil", "steel"), 0.1, 0.0, 0.0, **kw_pw)]
    sim = Simulation(domain=((-0.02, -0.02, -0.02), (0.02, 0.02, 0.02)), materials=mats, interactions=inter,
                     contact=ContactModel(tangential="none", rolling="none"), gravity=gravity,
                     time_step=TimeStep(rayleigh_fraction=0.2), seed=0, threads=1)
    sim.add_template(ClumpTemplate.sphere("s", R))
    return sim


@pytest.mark.parametrize("gamma", [0.05, 0.5])
def test_sphere_on_floor_settles_where_jkr_balances_weight(gamma):
    sim = sim_with(g_pw=gamma)
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_body("s", "soil", (0, 0, R * 0.999))
    sim.run(0.6)
    assert np.max(np.abs(sim.vb)) < 1e-6, "not at rest"
    m, es = float(sim.bmass[0]), float(sim.table[0, 1, 0])
    delta = brentq(lambda d: jkr_force(d, R, es, gamma) - m * G, 0.0, 0.5 * R)
    assert R - sim.xb[0, 2] == pytest.approx(delta, rel=1e-6)
    hertz_only = (m * G / (4 / 3 * es * math.sqrt(R))) ** (2 / 3)
    assert R - sim.xb[0, 2] > 1.5 * hertz_only  # pulled in beyond the Hertz overlap


def test_two_free_spheres_stick_at_the_jkr_zero_force_overlap():
    gamma = 0.5
    sim = sim_with(g_pp=gamma, gravity=(0, 0, 0))
    sim.add_body("s", "soil", (-R * 0.9995, 0, 0))
    sim.add_body("s", "soil", (R * 0.9995, 0, 0))
    sim.run(0.4)
    es = float(sim.table[0, 0, 0])
    rs = R / 2
    a = (3 * rs * math.sqrt(math.pi * gamma / es)) ** (2 / 3)  # F_JKR(a) = 0
    d_eq = a * a / rs - math.sqrt(4 * math.pi * gamma * a / es)
    assert 2 * R - (sim.xb[1, 0] - sim.xb[0, 0]) == pytest.approx(d_eq, rel=1e-6)


def test_zero_surface_energy_is_bit_identical():
    runs = []
    for set_zero in (True, False):
        runs.append(drop_two_spheres(sim_with(set_zero=set_zero), R))
    np.testing.assert_array_equal(runs[0], runs[1])
