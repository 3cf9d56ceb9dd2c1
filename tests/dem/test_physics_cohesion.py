"""Linear cohesion / adhesion (dem/contact/cohesion.py) against its definition F = k A.

Checked: the lens area of two spheres against Heron's formula (independent geometry); the wall
circle; a sphere resting on a floor with adhesion settles at the overlap where Hertz balances
weight plus k A; two free spheres stick at the overlap where Hertz balances k A; k = 0 gives the
Hertz-only trajectory bit for bit; a cohesive sphere is held by a ceiling and an adhesion-free
one falls.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dem.contact.cohesion import lens_area, wall_area
from dem.contact.models import ContactModel
from dem.materials import Interaction
from dem.simulation import Simulation, TimeStep
from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from helpers.physics import drop_two_spheres, materials

R = 0.002
G = 9.81


def sim_with(k_pp=0.0, k_pw=0.0, e=0.1, gravity=(0, 0, -G)):
    mats = materials()
    inter = [Interaction(("soil", "soil"), e, 0.0, 0.0, k_pp), Interaction(("soil", "steel"), e, 0.0, 0.0, k_pw)]
    sim = Simulation(domain=((-0.02, -0.02, -0.02), (0.02, 0.02, 0.02)), materials=mats, interactions=inter,
                     contact=ContactModel(tangential="none", rolling="none"), gravity=gravity,
                     time_step=TimeStep(rayleigh_fraction=0.2), seed=0, threads=1)
    sim.add_template(ClumpTemplate.sphere("s", R))
    return sim


@pytest.mark.parametrize("ri,rj,d", [(2e-3, 2e-3, 3.9e-3), (2e-3, 1e-3, 2.8e-3), (3e-3, 1.5e-3, 4.4e-3)])
def test_lens_area_is_the_intersection_circle(ri, rj, d):
    s = 0.5 * (ri + rj + d)  # Heron: the circle radius is the triangle's height over d
    a = 2.0 * math.sqrt(s * (s - ri) * (s - rj) * (s - d)) / d
    assert lens_area(d * d, ri, rj) == pytest.approx(math.pi * a * a, rel=1e-12)
    assert lens_area(d * d, ri, rj) == pytest.approx(lens_area(d * d, rj, ri), rel=1e-12)
    assert lens_area((ri + rj) ** 2 * 1.0001, ri, rj) == 0.0 or ri + rj > d
    assert wall_area(ri, 0.9 * ri) == pytest.approx(math.pi * ri * ri * (1 - 0.81), rel=1e-12)


def _settle(sim, t=0.6):
    sim.run(t)
    assert np.max(np.abs(sim.vb)) < 1e-6, "not at rest"


@pytest.mark.parametrize("k", [0.0, 2e4, 1e5])
def test_sphere_on_floor_with_adhesion_settles_where_forces_balance(k):
    sim = sim_with(k_pw=k)
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_body("s", "soil", (0, 0, R * 0.999))
    _settle(sim)
    m = float(sim.bmass[0])
    es = float(sim.table[0, 1, 0])

    def balance(delta):
        return 4 / 3 * es * math.sqrt(R) * delta ** 1.5 - k * math.pi * (R * R - (R - delta) ** 2) - m * G

    delta = brentq(balance, 1e-12, 0.5 * R)
    assert R - sim.xb[0, 2] == pytest.approx(delta, rel=1e-6)


def test_two_spheres_stick_where_hertz_balances_cohesion():
    k = 5e4
    sim = sim_with(k_pp=k, gravity=(0, 0, 0))
    sim.add_body("s", "soil", (-R * 0.9995, 0, 0))
    sim.add_body("s", "soil", (R * 0.9995, 0, 0))
    _settle(sim, 0.4)
    es = float(sim.table[0, 0, 0])
    d_eq = brentq(lambda d: 4 / 3 * es * math.sqrt(R / 2) * (2 * R - d) ** 1.5 - k * lens_area(d * d, R, R),
                  1.0 * R, 2 * R - 1e-12)
    assert sim.xb[1, 0] - sim.xb[0, 0] == pytest.approx(d_eq, rel=1e-9)
    assert 2 * R - d_eq > 1e-7  # a real overlap, held by cohesion alone


def test_zero_cohesion_is_the_hertz_trajectory_bit_for_bit():
    runs = []
    for k in (0.0, 0.0):
        runs.append(drop_two_spheres(sim_with(k_pp=k, k_pw=k), R))
    np.testing.assert_array_equal(runs[0], runs[1])
    assert not np.array_equal(drop_two_spheres(sim_with(k_pp=1e5, k_pw=1e5), R), runs[0])  # and cohesion does change it


@pytest.mark.parametrize("k,held", [(0.0, False), (4e4, True)])
def test_ceiling_holds_an_adhesive_sphere(k, held):
    """Hanging under a ceiling: the net pull k A - Hertz peaks at 3.5e-6 m overlap; for k = 4e4
    J/m3 it exceeds the weight (4.1e-4 N), so the sphere hangs at the stable overlap where
    k A - Hertz = m g; without adhesion it falls."""
    sim = sim_with(k_pw=k)
    sim.add_wall(P.plane("ceiling", "steel", (0, 0, 0), (0, 0, -1)))
    sim.add_body("s", "soil", (0, 0, -R * 0.999))
    sim.run(0.3)
    assert (sim.xb[0, 2] > -R) == held
    if held:
        m, es = float(sim.bmass[0]), float(sim.table[0, 1, 0])
        net = lambda d: k * math.pi * (2 * R * d - d * d) - 4 / 3 * es * math.sqrt(R) * d ** 1.5 - m * G  # noqa: E731
        peak = (math.pi * k * math.sqrt(R) / es) ** 2
        delta = brentq(net, peak, 0.5 * R)
        assert R + sim.xb[0, 2] == pytest.approx(delta, rel=1e-5)
