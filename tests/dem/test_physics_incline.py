"""Sliding threshold on an incline: a body on a plane slides exactly past theta = atan(mu_s).

The body settles on the plane z = 0 with gravity along -z; then gravity is tilted by theta in the
x-z plane (equivalent to tilting the plane). Below atan(mu_s) the tangential spring holds the body
(after a short transient slip caused by the sudden load); above it the body slides with
a = g (sin theta - mu_s cos theta) (Coulomb: F_t = mu_s F_n, F_n = m g cos theta).

For the single sphere rolling is prevented by type A rolling friction with mu_r = 1: the friction
torque about its centre, F_t c <= mu_s F_n c, stays below the largest type A moment mu_r F_n c,
which holds a body at rest (dem/forces.py body_forces), so this is a sliding test.
The clumps (square_four flat, dual_sphere lying along the slope) rest on several spheres and
cannot roll.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.templates import ClumpTemplate, builtin_template
from dem.walls import primitives as P
from helpers.physics import make_sim, record

G = 9.81
SETTLE = 0.05  # s with gravity normal to the plane
TRANSIENT = 0.05  # s after the tilt before the hold is measured
HOLD = 0.3  # s


def _on_incline(shape: str, mu: float, theta: float):
    sim = make_sim(
        e=0.5, mu_s=mu, mu_r=1.0, tangential="mindlin", rolling="type_a", gravity=(0, 0, -G),
        domain=((-0.05, -0.05, -0.02), (0.1, 0.05, 0.05)),
    )
    if shape == "sphere":
        sim.add_template(ClumpTemplate.sphere("sphere", 0.002))
        z = 0.002
    else:
        sim.add_template(builtin_template(shape))
        z = 0.003  # body frame: the spheres lie in the x-y plane, radius 3 mm
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_body(shape, "soil", (0.0, 0.0, z))
    sim.run(SETTLE)
    assert np.all(np.linalg.norm(sim.vb, axis=1) < 1e-4), "not settled"
    sim.gravity[:] = (G * math.sin(theta), 0.0, -G * math.cos(theta))
    x0 = sim.xb[0, 0]
    rows = record(sim, TRANSIENT + HOLD, (TRANSIENT + HOLD) / 35,
                  lambda s: (s.time, s.xb[0, 0] - x0, float(np.linalg.norm(s.wb[0]))))
    return sim, np.array(rows)


SHAPES = ["sphere", "square_four", "dual_sphere"]


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_holds_just_below_friction_angle(shape, mu):
    """theta = atan(mu_s) - 0.5 deg: after a 0.05 s transient the body moves less than 1e-7 m
    over 0.3 s (a sliding body would cover ~4 mm), the slip during the transient is below 50 um,
    and the body does not turn (|omega| < 1e-6 rad/s)."""
    theta = math.atan(mu) - math.radians(0.5)
    sim, rows = _on_incline(shape, mu, theta)
    t, x, w = rows.T
    late = t - t[0] >= TRANSIENT - 1e-12
    assert np.ptp(x[late]) < 1e-7, f"crept {np.ptp(x[late]):.3g} m while it should hold"
    assert np.max(np.abs(x)) < 5e-5
    assert np.max(w) < 1e-6


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_slides_just_above_friction_angle(shape, mu):
    """theta = atan(mu_s) + 0.5 deg: the body slides (more than 2 mm in 0.35 s, downhill) with the
    acceleration of a quadratic fit x(t) after the transient within 1 % of g (sin - mu cos)
    (~0.09 m/s2); it slides without rolling (|omega| < 1e-6 rad/s)."""
    theta = math.atan(mu) + math.radians(0.5)
    sim, rows = _on_incline(shape, mu, theta)
    t, x, w = rows.T
    t = t - t[0]
    a_theory = G * (math.sin(theta) - mu * math.cos(theta))
    assert x[-1] > 2e-3
    late = t >= TRANSIENT - 1e-12
    a_fit = 2.0 * np.polyfit(t[late], x[late], 2)[0]
    assert a_fit == pytest.approx(a_theory, rel=0.01)
    assert np.max(w) < 1e-6
