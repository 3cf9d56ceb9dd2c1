"""Head-on impacts in full simulations (no gravity, tangential model off): restitution, contact
duration and peak force against Hertz theory.

Theory (Hertz; PHYSICS.md section 2): with the Tsuji-type damping of the engine the coefficient
of restitution equals the input e at any impact speed (an accurate ODE integration of the
contact law gives e to 1e-9). An elastic impact at approach speed v0 lasts
t_c = 2.868 (m*^2 / (R* E*^2 v0))^(1/5) and reaches the overlap
delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5), force 4/3 E* sqrt(R*) delta_max^1.5.

The step is t_c / 397.3. The velocity-Verlet integrator evaluates the damping force with the
half-step velocity, which makes the restitution error first order in dt / t_c (measured for a
sphere on a wall at e = 0.1: -6 % with 25 steps per contact, -1.6 % with 100, about -0.4 % with
400); 400 steps per contact keep every e within 1 %.
"""

from __future__ import annotations

import numpy as np
import pytest

from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from helpers.physics import hertz_contact_time, hertz_max_overlap, make_sim

R = 0.002
V0 = 0.5
STEPS_PER_CONTACT = 397.3  # not an integer, so the measured duration is not exact by construction


def _dt_for(mstar, rstar, es, v0):
    return hertz_contact_time(mstar, rstar, es, v0) / STEPS_PER_CONTACT


def _wall_impact(e, v0=V0):
    """Sphere of radius R onto the plane z = 0 at speed v0. Returns (e_measured, t_contact, t_theory,
    peak force, peak theory, sim)."""
    probe = make_sim(e=e)
    probe.add_template(ClumpTemplate.sphere("s", R))
    probe.add_body("s", "soil", (0, 0, 0.01))
    m = float(probe.bmass[0])
    es = float(probe.table[0, 1, 0])
    dt = _dt_for(m, R, es, v0)
    sim = make_sim(e=e, dt=dt)
    sim.add_template(ClumpTemplate.sphere("s", R))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    gap = 3.0 * v0 * dt
    sim.add_body("s", "soil", (0, 0, R + gap), velocity=(0, 0, -v0))
    tc = hertz_contact_time(m, R, es, v0)
    fz = []
    sim.run(gap / v0 + 2.5 * tc, wall_every=dt, on_wall_sample=lambda s: fz.append(s.force[0, 2]))
    fz = np.array(fz)
    assert sim.xb[0, 2] > R, "the sphere must have left the wall"
    n_contact = int(np.count_nonzero(fz))
    peak = -float(fz.min())  # force of the sphere on the wall points down (-z)
    dmax = hertz_max_overlap(m, R, es, v0)
    return sim.vb[0, 2] / v0, n_contact * dt, tc, peak, 4.0 / 3.0 * es * np.sqrt(R) * dmax**1.5, sim


def _pair_impact(e, v0=V0):
    """Two equal spheres approaching head-on along x at relative speed v0."""
    probe = make_sim(e=e)
    probe.add_template(ClumpTemplate.sphere("s", R))
    probe.add_body("s", "soil", (0, 0, 0))
    m = float(probe.bmass[0])
    es = float(probe.table[0, 0, 0])
    mstar, rstar = 0.5 * m, 0.5 * R
    dt = _dt_for(mstar, rstar, es, v0)
    sim = make_sim(e=e, dt=dt)
    sim.add_template(ClumpTemplate.sphere("s", R))
    gap = 3.0 * v0 * dt
    sim.add_body("s", "soil", (-R - gap / 2, 0, 0), velocity=(v0 / 2, 0, 0))
    sim.add_body("s", "soil", (R + gap / 2, 0, 0), velocity=(-v0 / 2, 0, 0))
    tc = hertz_contact_time(mstar, rstar, es, v0)
    fx = []
    p0 = float(np.sum(sim.bmass * sim.vb[:, 0]))
    sim.run(gap / v0 + 2.5 * tc, snapshot_every=dt, on_snapshot=lambda s: fx.append(s.fb[1, 0]))
    fx = np.array(fx[:-1])  # the last call repeats the final state
    assert sim.xb[1, 0] - sim.xb[0, 0] > 2 * R, "the spheres must have separated"
    # momentum: equal and opposite contact forces
    assert float(np.sum(sim.bmass * sim.vb[:, 0])) == pytest.approx(p0, abs=1e-12 * m * v0)
    n_contact = int(np.count_nonzero(fx))
    peak = float(fx.max())
    dmax = hertz_max_overlap(mstar, rstar, es, v0)
    e_meas = (sim.vb[1, 0] - sim.vb[0, 0]) / v0
    return e_meas, n_contact * dt, tc, peak, 4.0 / 3.0 * es * np.sqrt(rstar) * dmax**1.5, sim


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_restitution_sphere_on_wall(e):
    """Rebound speed / impact speed = e within 1 % (relative), sphere onto a plane."""
    e_meas, *_ = _wall_impact(e)
    assert e_meas == pytest.approx(e, rel=0.01)


@pytest.mark.parametrize("e", [0.1, 0.5, 0.9])
def test_restitution_sphere_on_sphere(e):
    """Relative separation speed / approach speed = e within 1 % (relative), two equal spheres
    head-on (m* = m/2, R* = R/2); total momentum conserved to 1e-12."""
    e_meas, *_ = _pair_impact(e)
    assert e_meas == pytest.approx(e, rel=0.01)


def test_restitution_independent_of_speed():
    """Hertz + Tsuji damping: e does not depend on the impact speed (0.1 and 2 m/s; each within
    1 % of the input 0.5, and within 0.5 % of each other)."""
    slow = _wall_impact(0.5, v0=0.1)[0]
    fast = _wall_impact(0.5, v0=2.0)[0]
    assert slow == pytest.approx(0.5, rel=0.01)
    assert fast == pytest.approx(0.5, rel=0.01)
    assert slow == pytest.approx(fast, rel=0.005)


@pytest.mark.parametrize("impact", [_wall_impact, _pair_impact], ids=["wall", "pair"])
def test_elastic_contact_duration_and_peak_force(impact):
    """e = 1: contact duration (steps with a non-zero contact force x dt) within 3 % of Hertz
    t_c = 2.868 (m*^2/(R* E*^2 v0))^(1/5); the peak force within 1 % of
    4/3 E* sqrt(R*) delta_max^1.5; the rebound speed equals the impact speed within 0.1 %."""
    e_meas, t_meas, t_theory, peak, peak_theory, sim = impact(1.0)
    assert sim.dt < t_theory / 100
    assert t_meas == pytest.approx(t_theory, rel=0.03)
    assert peak == pytest.approx(peak_theory, rel=0.01)
    assert e_meas == pytest.approx(1.0, rel=1e-3)
