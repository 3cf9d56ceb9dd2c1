"""Rigid clumps: torque-free rotation (Euler's equations) and coming to rest on a plane.

A free rigid body keeps its angular momentum L (world frame) exactly, its rotational energy
1/2 w.L, and its orientation a unit quaternion. For an axisymmetric body (dual_sphere: I1 about
the axis, I2 = I3 = It) the body-frame angular velocity precesses: w1 = const and (w2, w3) turns
at the rate lambda = (It - I1)/It w1 (Euler: w2' = lambda w3, w3' = -lambda w2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.insertion import quat_to_matrix
from dem.templates import ClumpTemplate, builtin_template
from dem.walls import primitives as P
from helpers.physics import make_sim, record

SMALL = ((-0.02, -0.02, -0.02), (0.02, 0.02, 0.02))  # a small domain keeps the neighbour grid small
Q0 = np.array([0.9, 0.1, 0.3, -0.2]) / np.linalg.norm([0.9, 0.1, 0.3, -0.2])
ASYM = ClumpTemplate(
    "asym", np.array([[0.0, 0.0, 0.0], [3.0e-3, 0.0, 0.0], [0.0, 2.6e-3, 1.0e-3]]),
    np.array([2.0e-3, 1.5e-3, 1.2e-3]),
)


def _template(name):
    return ASYM if name == "asym" else builtin_template(name)


@pytest.mark.parametrize("name,omega", [
    ("asym", (30.0, -20.0, 45.0)),
    ("asym", (1.0, 60.0, 1.0)),  # near the intermediate axis: the body flips (Dzhanibekov)
    ("square_four", (30.0, -20.0, 45.0)),
    ("straight_four", (-10.0, 50.0, 25.0)),
])
def test_free_clump_conserves_angular_momentum_and_energy(name, omega):
    """No gravity, no walls, initial omega (given in the body frame) about a non-principal axis, 1e5 steps (30-80 turns):
    L constant to 1e-12 relative (no torque acts), rotational energy within 1e-4 (measured
    <= 5e-8), |q| = 1 within 1e-12 at 100 samples, centre of mass at rest."""
    sim = make_sim(domain=SMALL)
    sim.add_template(_template(name))
    w = quat_to_matrix(Q0) @ np.asarray(omega)  # omega is given in the body frame
    sim.add_body(name, "soil", (0, 0, 0), angular_velocity=w, quaternion=Q0)
    sim.run(0.0)
    l0 = sim.lb[0].copy()
    k0 = sim.kinetic_energy()[1]
    # the initial omega is not along a principal axis: L is not parallel to omega
    assert np.linalg.norm(np.cross(l0, w)) > 0.005 * np.linalg.norm(l0) * np.linalg.norm(w)
    n = 100_000
    rows = np.array(record(sim, n * sim.dt, n * sim.dt / 100, lambda s: (
        np.max(np.abs(s.lb[0] - l0)) / np.linalg.norm(l0),
        s.kinetic_energy()[1] / k0 - 1.0,
        abs(np.linalg.norm(s.bq[0]) - 1.0),
        np.linalg.norm(s.wb[0] - w) / np.linalg.norm(w),
    )))
    assert sim.stats.steps == n
    assert rows[:, 0].max() <= 1e-12
    assert np.abs(rows[:, 1]).max() < 1e-4
    assert rows[:, 2].max() < 1e-12
    assert np.all(sim.xb[0] == 0.0) and np.all(sim.vb[0] == 0.0)
    # omega really changed direction (the body tumbles); omega = R I^-1 R^T L
    assert rows[:, 3].max() > 0.1
    rot = quat_to_matrix(sim.bq[0])
    assert np.allclose(sim.wb[0], rot @ ((rot.T @ sim.lb[0]) / sim.bprin[0]), rtol=1e-12, atol=1e-12)


def test_symmetric_top_precession_rate():
    """dual_sphere, body-frame omega = (40, 10, 0) rad/s: w1 stays constant within 1e-6 relative
    and the angle of (w2, w3) falls at lambda = (It - I1)/It w1 (~17 rad/s): fitted rate within
    1e-4 relative, phase error below 1e-3 rad after ~5 precession periods."""
    sim = make_sim(domain=SMALL)
    sim.add_template(builtin_template("dual_sphere"))
    rot0 = quat_to_matrix(Q0)
    wb0 = np.array([40.0, 10.0, 0.0])
    sim.add_body("dual_sphere", "soil", (0, 0, 0), angular_velocity=rot0 @ wb0, quaternion=Q0)
    sim.run(0.0)
    i1, it, i3 = sim.bprin[0]
    assert it == pytest.approx(i3, rel=1e-12) and i1 < 0.7 * it
    lam = (it - i1) / it * wb0[0]

    def body_omega(s):
        wb = quat_to_matrix(s.bq[0]).T @ s.wb[0]
        return s.time, wb[0], math.atan2(wb[2], wb[1])

    rows = np.array(record(sim, 20_000 * sim.dt, 50 * sim.dt, body_omega))
    t, w1, phi = rows.T
    phi = np.unwrap(phi)
    assert lam * t[-1] > 4 * 2 * math.pi
    assert np.ptp(w1) < 1e-6 * wb0[0]
    rate = np.polyfit(t, phi, 1)[0]
    assert rate == pytest.approx(-lam, rel=1e-4)
    assert np.max(np.abs(phi - (phi[0] - lam * (t - t[0])))) < 1e-3


def _drop(name, rolling):
    sim = make_sim(
        e=0.5, mu_s=0.5, mu_r=0.1, tangential="mindlin", rolling=rolling, gravity=(0, 0, -9.81),
        domain=((-0.05, -0.05, -0.01), (0.05, 0.05, 0.05)),
    )
    sim.add_template(builtin_template(name))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    q = np.array([0.8, 0.3, -0.4, 0.2])
    sim.add_body(name, "soil", (0, 0, 0.02), velocity=(0.1, 0, 0), angular_velocity=(5, -3, 2),
                 quaternion=q / np.linalg.norm(q))
    return sim


@pytest.mark.parametrize("name", ["square_four", "dual_sphere", "straight_four"])
def test_clump_dropped_on_plane_comes_to_rest(name):
    """Clump dropped from 2 cm, tumbling, onto a plane (e = 0.5, mu_s = 0.5, type A mu_r = 0.1):
    within 1 s its kinetic energy falls below 1e-12 m g r (r its sphere radius; measured < 1e-25)
    and it then stays put (the centre moves < 1e-9 m over the next 0.1 s), resting on the plane
    (lowest sphere overlap < 1 % of r)."""
    sim = _drop(name, "type_a")
    m, r = float(sim.bmass[0]), float(sim.rs[0])
    sim.run(1.0)
    ke = sum(sim.kinetic_energy())
    assert ke < 1e-12 * m * 9.81 * r
    x1 = sim.xb[0].copy()
    sim.run(0.1)
    assert np.linalg.norm(sim.xb[0] - x1) < 1e-9
    gap = np.min(sim.xs[:, 2] - sim.rs)
    assert -0.01 * r < gap <= 0.0


@pytest.mark.parametrize("rolling", ["type_a", "cdt"])
@pytest.mark.parametrize("name", ["straight_four", "dual_sphere"])
def test_clump_rolling_on_plane_is_stopped_by_rolling_friction(name, rolling):
    """A clump lying on a plane (settled, 2 or 4 contacts in a line) is set rolling slowly about
    its long axis (omega = 1e-3 rad/s, v = omega r). Rolling friction mu_r = 0.1 gives a moment
    ~ mu_r m g r that stops it within a few steps (I omega / M ~ 1e-6 s): after 0.2 s |omega| <
    1e-6 rad/s and the clump moves less than 1e-8 m in the next 0.1 s. Both models: the rolling
    torque is capped per body (a per-contact cap let cdt clumps rock for ever)."""
    sim = make_sim(
        e=0.5, mu_s=0.5, mu_r=0.1, tangential="mindlin", rolling=rolling, gravity=(0, 0, -9.81),
        domain=((-0.05, -0.05, -0.01), (0.05, 0.05, 0.05)),
    )
    sim.add_template(builtin_template(name))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    r = float(builtin_template(name).radii[0])
    sim.add_body(name, "soil", (0, 0, r))  # body x axis (the long axis) along world x
    sim.run(0.05)
    assert sum(sim.kinetic_energy()) < 1e-12 * float(sim.bmass[0]) * 9.81 * r
    w = 1e-3
    sim.wb[0] = (w, 0.0, 0.0)
    sim.vb[0] = (0.0, -r * w, 0.0)  # rolling: contact point at rest
    rot = quat_to_matrix(sim.bq[0])
    sim.lb[0] = rot @ (sim.bprin[0] * (rot.T @ sim.wb[0]))
    sim.run(0.2)
    assert np.linalg.norm(sim.wb[0]) < 1e-6, f"still turning at {sim.wb[0]} rad/s"
    x1 = sim.xb[0].copy()
    sim.run(0.1)
    assert np.linalg.norm(sim.xb[0] - x1) < 1e-8
