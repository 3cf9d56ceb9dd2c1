"""Rolling friction: deceleration of a rolling sphere, no reversal, and type A vs cdt torques.

Theory (sphere of mass m, radius R, I = 2/5 m R^2, rolling without slip, v = omega R, on a plane
under gravity g, rolling moment M = mu_r F_n R = mu_r m g R opposing omega, static friction F at
the contact acting backwards on the centre):

    m dv/dt = -F
    I domega/dt = F R - M
    rolling: dv/dt = R domega/dt  =>  I/R dv/dt = -F R ... i.e. (m + I/R^2) dv/dt = -M/R
    =>  dv/dt = -M / (R (m + 2/5 m)) = -(5/7) mu_r g

so v falls linearly and the sphere stops at t = v0 / (5/7 mu_r g). For walls LIGGGHTS' cdt lever
R* equals R, so cdt gives the same deceleration. For two equal spheres R* = R/2 and cdt's torque
is half EDEM's type A torque at the same mu_r (PHYSICS.md section 4).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from helpers.physics import make_sim, record

G = 9.81
R = 0.002


def _roll(model: str, mu_r: float, v0: float):
    sim = make_sim(
        e=0.5, mu_s=0.5, mu_r=mu_r, tangential="mindlin", rolling=model, gravity=(0, 0, -G),
        domain=((-0.05, -0.05, -0.02), (0.1, 0.05, 0.05)),
    )
    sim.add_template(ClumpTemplate.sphere("s", R))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_body("s", "soil", (0, 0, R))
    sim.run(0.05)  # settle
    w0 = v0 / R
    sim.vb[0] = (v0, 0.0, 0.0)
    sim.wb[0] = (0.0, w0, 0.0)  # contact point velocity v - omega_y R = 0
    sim.lb[0] = (0.0, sim.bprin[0, 0] * w0, 0.0)
    t_stop = v0 / (5.0 / 7.0 * mu_r * G)
    rows = record(sim, 1.5 * t_stop, sim.dt, lambda s: (s.time, s.xb[0, 0], s.vb[0, 0], s.wb[0, 1],
                                                         abs(s.wb[0, 0]) + abs(s.wb[0, 2])))
    rows = np.array(rows)
    rows[:, 0] -= rows[0, 0]
    return sim, rows, t_stop


def _decelerates_and_stops(rows, mu_r, v0, t_stop):
    """dv/dt = -(5/7) mu_r g within 3 % and the spin stops within 5 % of t_stop; the indices of the
    record from the stop on."""
    t, wy = rows[:, 0], rows[:, 3]
    assert _deceleration(rows, v0) == pytest.approx(5.0 / 7.0 * mu_r * G, rel=0.03)
    stopped = np.nonzero(wy <= 0.0)[0]
    assert stopped.size > 0
    assert t[stopped[0]] == pytest.approx(t_stop, rel=0.05)
    return stopped


def _deceleration(rows, v0):
    t, _, v, _, _ = rows.T
    mid = (v > 0.2 * v0) & (v < 0.8 * v0)
    assert mid.sum() > 100
    return -np.polyfit(t[mid], v[mid], 1)[0]


@pytest.mark.parametrize("mu_r,v0", [(0.1, 0.1), (0.3, 0.05)])
def test_type_a_rolling_deceleration_and_stop(mu_r, v0):
    """Type A on a plane: dv/dt = -(5/7) mu_r g within 3 % (measured: 0.04 %), it rolls without
    slipping (|v - omega R| < 1 % of v0 once the tangential spring has loaded, < 5 % in the
    start-up transient), stops within 5 % of t = v0 / (5/7 mu_r g), and omega
    never changes sign (min omega_y >= -1e-9 omega_0: the type A moment stops a rotation but never
    reverses it, and then holds the sphere). Afterwards the sphere stays put (< 1e-6 m)."""
    sim, rows, t_stop = _roll("type_a", mu_r, v0)
    t, x, v, wy, w_other = rows.T
    a = _deceleration(rows, v0)
    assert a == pytest.approx(5.0 / 7.0 * mu_r * G, rel=0.03)
    mid = (v > 0.2 * v0) & (v < 0.8 * v0)
    assert np.max(np.abs(v - wy * R)) < 0.05 * v0  # start-up transient: the spring loads
    assert np.max(np.abs(v[mid] - wy[mid] * R)) < 0.01 * v0
    assert np.min(wy) >= -1e-9 * v0 / R
    stopped = np.nonzero(wy <= 1e-9 * v0 / R)[0]
    assert stopped.size > 0, "never stopped"
    assert t[stopped[0]] == pytest.approx(t_stop, rel=0.05)
    after = slice(stopped[0], None)
    assert np.all(wy[after] <= 1e-9 * v0 / R)  # stays stopped
    assert np.ptp(x[after]) < 1e-6
    assert np.max(w_other) == 0.0  # no spurious spin about x or z


@pytest.mark.parametrize("mu_r,v0", [(0.1, 0.1), (0.3, 0.05)])
def test_cdt_on_wall_same_deceleration(mu_r, v0):
    """cdt against a wall (lever R* = R): the same dv/dt = -(5/7) mu_r g within 3 %, stopping within
    5 % of the theoretical time. cdt has no static hold at omega = 0 (LIGGGHTS behaviour), so after
    the stop the tangential spring, unloading, turns the sphere back slightly; that residual
    rotation stays below 1 % of omega_0 (measured 0.04 % and 0.22 %) and the sphere moves less than 1e-6 m after stopping."""
    sim, rows, t_stop = _roll("cdt", mu_r, v0)
    t, x, v, wy, _ = rows.T
    stopped = _decelerates_and_stops(rows, mu_r, v0, t_stop)
    assert np.min(wy) > -1e-2 * v0 / R
    assert np.ptp(x[stopped[0]:]) < 1e-6


@pytest.mark.parametrize("mu_r", [0.1, 0.4])
def test_type_a_pair_torque_twice_cdt(mu_r):
    """Two equal spheres pressed together (overlap delta = 1e-5 m, at rest, tangential off), sphere 0
    spinning about y (perpendicular to the normal x), sphere 1 not turning; torques read from
    sim.tb after one step (forces from the initial positions):
    type A: T0 = -mu_r F_el (R - delta/2) y_hat (lever: contact point to the centre), T1 = 0 (own
    omega only); cdt: T0 = -mu_r F_el R* y_hat = -T1 with R* = R/2. All to 1e-10 relative, so
    |T0(type A)| / |T0(cdt)| = 2 (1 - delta / (2R)) = 2 within 0.3 %."""
    delta = 1e-5
    torques = {}
    for model in ("type_a", "cdt"):
        sim = make_sim(e=1.0, mu_r=mu_r, rolling=model)
        sim.add_template(ClumpTemplate.sphere("s", R))
        sim.add_body("s", "soil", (-(R - delta / 2), 0, 0), angular_velocity=(0, 100.0, 0))
        sim.add_body("s", "soil", (R - delta / 2, 0, 0))
        sim.run(0.0)
        sim.run(sim.dt)
        assert sim.stats.steps == 1
        es = sim.table[0, 0, 0]
        fel = 4.0 / 3.0 * es * math.sqrt(R / 2) * delta**1.5
        assert sim.fb[1, 0] == pytest.approx(fel, rel=1e-10)  # elastic repulsion, e = 1
        torques[model] = (sim.tb[0].copy(), sim.tb[1].copy(), fel)
    t0a, t1a, fel = torques["type_a"]
    t0c, t1c, _ = torques["cdt"]
    assert np.allclose(t0a, [0, -mu_r * fel * (R - delta / 2), 0], rtol=1e-10, atol=1e-30)
    assert np.all(t1a == 0.0)
    assert np.allclose(t0c, [0, -mu_r * fel * R / 2, 0], rtol=1e-10, atol=1e-30)
    assert np.allclose(t1c, -t0c, rtol=1e-12, atol=1e-30)
    assert abs(t0a[1] / t0c[1]) == pytest.approx(2.0, rel=3e-3)


def test_type_c_spring_loads_linearly_then_caps_at_the_rolling_limit():
    """EPSD kernel: under a constant relative rolling velocity w perpendicular to n, the stored
    moment grows by k_r w dt per step (k_r = 2.25 (F_el/delta) mu_r^2 R*^2) until it reaches
    mu_r R* F_el, then stays there; below the cap the torque adds the dashpot -C_r w with
    C_r = eta_r 2 sqrt(I_r k_r), at the cap it is the stored moment alone. A torsion component of
    w (along n) is ignored."""
    from dem.contact.rolling import type_c_torque

    mu_r, fel, delta, rstar, ir, eta, dt = 0.2, 0.05, 1e-5, 1e-3, 1e-10, 0.3, 1e-5
    kr = 2.25 * (fel / delta) * mu_r ** 2 * rstar ** 2
    mmax = mu_r * rstar * fel
    cr = eta * 2 * math.sqrt(ir * kr)
    w = 3.0
    m = np.zeros(3)
    steps_to_cap = mmax / (kr * w * dt)
    for step in range(1, int(steps_to_cap) + 5):
        tx, ty, tz, *m = type_c_torque(*m, 0.0, w, 7.0, 0.0, 0.0, 1.0, dt, mu_r, fel, delta, rstar, ir, eta)
        if step < steps_to_cap:
            assert m[1] == pytest.approx(-kr * w * dt * step, rel=1e-9)
            assert ty == pytest.approx(m[1] - cr * w, rel=1e-9)
        else:
            assert m[1] == pytest.approx(-mmax, rel=1e-12) and ty == pytest.approx(-mmax, rel=1e-12)
        assert m[0] == m[2] == 0.0 and tx == tz == 0.0


@pytest.mark.parametrize("mu_r,v0", [(0.1, 0.1), (0.3, 0.05)])
def test_type_c_on_wall_same_deceleration_and_holds(mu_r, v0):
    """Type C, fully mobilised while rolling, gives the constant moment mu_r R F_n: the same
    dv/dt = -(5/7) mu_r g within 3 %, a stop within 5 % of v0 / (5/7 mu_r g). At the stop the
    spring holds M_max = mu_r R F_n and gives it back: an elastic rebound whose rate cannot exceed
    the undamped M_max / sqrt(k_r I_c) (I_c = 7/5 m R^2 about the contact point), and eta_r = 0.3
    damps it (the last tenth of the record rings at under half the bound; measured 5 % and 11 %
    for mu_r = 0.1 and 0.3, whose record after the stop is shorter); the sphere moves back by at
    most twice the spring's elastic travel R M_max / k_r (= delta / (2.25 mu_r), 12 um here)."""
    sim, rows, t_stop = _roll("type_c", mu_r, v0)
    t, x, v, wy, _ = rows.T
    stopped = _decelerates_and_stops(rows, mu_r, v0, t_stop)
    m = float(sim.bmass[0])
    es = float(sim.table[0, 1, 0])
    fn = m * G
    delta = (fn / (4.0 / 3.0 * es * math.sqrt(R))) ** (2.0 / 3.0)
    kr = 2.25 * (fn / delta) * mu_r ** 2 * R ** 2
    w_reb = mu_r * R * fn / math.sqrt(kr * 1.4 * m * R * R)
    after = wy[stopped[0]:]
    assert np.min(after) >= -1.05 * w_reb
    assert np.max(np.abs(after[-len(after) // 10:])) < 0.5 * w_reb
    assert np.ptp(x[stopped[0]:]) < 2.0 * R * mu_r * R * fn / kr
