"""Contact laws against their formulas (PHYSICS.md sections 1-3, 6): pure kernel calls, no simulation.

Checked: Hertz elastic force and damping term, effective moduli for the paper's soil/steel,
the damping beta, the Rayleigh time, and the Mindlin spring, its Coulomb cap and the turning of
the stored displacement into a new tangent plane.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dem.contact.hertz import hertz_normal
from dem.contact.mindlin import mindlin_tangential
from dem.materials import (
    Material,
    damping_beta,
    effective_shear,
    effective_youngs,
    rayleigh_time,
)

SOIL = Material("soil", 1250.0, 1e8, 0.36)
STEEL = Material("steel", 7850.0, 7.9e10, 0.3)
SQ56 = math.sqrt(5.0 / 6.0)


def test_effective_moduli_paper_numbers():
    """E*, G* of PHYSICS.md section 1 (soil G = 1e8 Pa, nu = 0.36; 65Mn G = 7.9e10, nu = 0.3):
    soil-soil E* = 1.5625e8, G* = 3.049e7; soil-steel E* = 3.12e8, G* = 6.09e7 (to the printed
    digits, rel 1e-3), and the exact closed forms to 1e-12."""
    assert effective_youngs(SOIL, SOIL) == pytest.approx(1.5625e8, rel=1e-12)  # E/(2(1-nu^2)) exactly
    assert effective_shear(SOIL, SOIL) == pytest.approx(3.049e7, rel=1e-3)
    assert effective_shear(SOIL, SOIL) == pytest.approx(1e8 / (2 * (2 - 0.36)), rel=1e-12)
    assert effective_youngs(SOIL, STEEL) == pytest.approx(3.12e8, rel=1e-3)
    assert effective_shear(SOIL, STEEL) == pytest.approx(6.09e7, rel=1e-3)
    e_soil, e_steel = 2 * 1e8 * 1.36, 2 * 7.9e10 * 1.3
    assert effective_youngs(SOIL, STEEL) == pytest.approx(
        1.0 / ((1 - 0.36**2) / e_soil + (1 - 0.3**2) / e_steel), rel=1e-12
    )
    assert effective_shear(SOIL, STEEL) == pytest.approx(1.0 / (1.64 / 1e8 + 1.7 / 7.9e10), rel=1e-12)
    # symmetric in the pair
    assert effective_youngs(STEEL, SOIL) == effective_youngs(SOIL, STEEL)
    assert effective_shear(STEEL, SOIL) == effective_shear(SOIL, STEEL)


def test_damping_beta():
    """beta = ln e / sqrt(ln^2 e + pi^2): beta(0.48) = -0.22750 (5 digits), beta(1) = 0, beta < 0
    and increasing in e."""
    assert damping_beta(0.48) == pytest.approx(-0.22750, abs=5e-6)
    assert damping_beta(1.0) == 0.0
    es = np.linspace(0.05, 0.99, 20)
    b = np.array([damping_beta(e) for e in es])
    assert np.all(b < 0) and np.all(np.diff(b) > 0)


def test_rayleigh_time_paper_soil():
    """T_R = pi R sqrt(rho/G)/(0.1631 nu + 0.8766) = 2.375e-5 s for R = 2 mm soil (rel 1e-3); the
    paper's step 5.936e-6 s is 25 % of it (rel 2e-3)."""
    t = rayleigh_time(0.002, SOIL)
    assert t == pytest.approx(2.375e-5, rel=1e-3)
    assert 0.25 * t == pytest.approx(5.936e-6, rel=2e-3)
    assert rayleigh_time(0.004, SOIL) == pytest.approx(2 * t, rel=1e-12)


@pytest.mark.parametrize("rstar", [1e-3, 2e-3, 0.05])
def test_hertz_elastic_force_over_decades(rstar):
    """F_el = 4/3 E* sqrt(R*) delta^1.5 to 1e-10 relative for delta from 1e-10 to 1e-3 m (7
    decades); the third return value is the contact radius sqrt(R* delta); with vn = 0 the total
    equals the elastic part; the force scales as delta^1.5 (log-log slope 1.5 to 1e-9)."""
    es = effective_youngs(SOIL, STEEL)
    deltas = np.logspace(-10, -3, 29)
    forces = []
    for d in deltas:
        ft, fe, a = hertz_normal(d, 0.0, es, rstar, 1e-4, damping_beta(0.5))
        ref = 4.0 / 3.0 * es * math.sqrt(rstar) * d**1.5
        assert fe == pytest.approx(ref, rel=1e-10)
        assert ft == pytest.approx(fe, rel=1e-14)
        assert a == pytest.approx(math.sqrt(rstar * d), rel=1e-12)
        forces.append(fe)
    slope = np.diff(np.log(forces)) / np.diff(np.log(deltas))
    assert np.allclose(slope, 1.5, atol=1e-9)


@pytest.mark.parametrize("e", [0.1, 0.48, 0.9, 1.0])
def test_hertz_damping_term(e):
    """F_d = F_total - F_el = -2 sqrt(5/6) beta sqrt(S_n m*) v_n with S_n = 2 E* sqrt(R* delta), to
    1e-10 relative; it opposes the normal relative motion (F_d v_n < 0, v_n > 0 separating) and
    vanishes for e = 1."""
    es, rstar, mstar, delta = 1.5625e8, 1e-3, 3e-5, 2e-6
    beta = damping_beta(e)
    for vn in (-2.0, -0.3, 0.05, 1.0):
        ft, fe, _ = hertz_normal(delta, vn, es, rstar, mstar, beta)
        sn = 2.0 * es * math.sqrt(rstar * delta)
        fd = ft - fe
        gamma = -2.0 * SQ56 * beta * math.sqrt(sn * mstar)  # gamma_n >= 0
        assert gamma >= 0
        assert fd == pytest.approx(-gamma * vn, rel=1e-10, abs=1e-300)
        if e < 1:
            assert fd * vn < 0
        else:
            assert fd == 0.0


def _mindlin(s, vt, n, dt, gstar, a, mstar, beta, mu, fn):
    out = mindlin_tangential(s[0], s[1], s[2], vt[0], vt[1], vt[2], n[0], n[1], n[2], dt, gstar, a, mstar, beta, mu, fn)
    return np.array(out[:3]), np.array(out[3:])


def test_mindlin_spring_below_cap():
    """Without damping (e = 1) and below the Coulomb cap: s_new = s + v_t dt and
    F_t = -8 G* a s_new (a = sqrt(R* delta)) to 1e-12; with damping the extra term is
    -2 sqrt(5/6) beta sqrt(8 G* a m*) v_t."""
    gstar, a, mstar, dt = 3.049e7, 4e-5, 3e-5, 1e-6
    n = np.array([0.0, 0.0, 1.0])
    s = np.array([2e-8, -1e-8, 0.0])
    vt = np.array([0.01, 0.02, 0.0])
    ft, s_new = _mindlin(s, vt, n, dt, gstar, a, mstar, 0.0, 0.5, 10.0)
    assert np.allclose(s_new, s + vt * dt, rtol=1e-12, atol=0)
    assert np.allclose(ft, -8.0 * gstar * a * s_new, rtol=1e-12, atol=0)
    beta = damping_beta(0.5)
    ft_d, s_d = _mindlin(s, vt, n, dt, gstar, a, mstar, beta, 0.5, 10.0)
    kt = 8.0 * gstar * a
    ref = -kt * s_d + 2.0 * SQ56 * beta * math.sqrt(kt * mstar) * vt
    assert np.allclose(s_d, s_new, rtol=1e-12, atol=0)
    assert np.allclose(ft_d, ref, rtol=1e-12, atol=0)


@pytest.mark.parametrize("fn", [0.02, -0.02])
def test_mindlin_coulomb_cap(fn):
    """Above the cap: |F_t| = mu |F_n| (rel 1e-12), F_t opposes the stored displacement, and the
    stored displacement is reset to -F_t / (8 G* a) (same direction, length mu |F_n| / k_t); no
    damping is added while sliding."""
    gstar, a, mstar, dt, mu = 3.049e7, 4e-5, 3e-5, 1e-6, 0.3
    kt = 8.0 * gstar * a
    n = np.array([0.0, 0.0, 1.0])
    s = np.array([3e-6, 4e-6, 0.0])  # |k_t s| = 4.9 N >> mu |F_n|
    vt = np.array([0.5, -0.2, 0.0])
    ft, s_new = _mindlin(s, vt, n, dt, gstar, a, mstar, damping_beta(0.3), mu, fn)
    assert np.linalg.norm(ft) == pytest.approx(mu * abs(fn), rel=1e-12)
    s_trial = s + vt * dt
    assert np.allclose(ft / np.linalg.norm(ft), -s_trial / np.linalg.norm(s_trial), rtol=0, atol=1e-12)
    assert np.allclose(s_new, -ft / kt, rtol=1e-12, atol=0)
    assert np.linalg.norm(s_new) == pytest.approx(mu * abs(fn) / kt, rel=1e-12)
    # the next step with v_t = 0 starts exactly at the cap: spring force = mu |F_n|, no slip growth
    ft2, s2 = _mindlin(s_new, np.zeros(3), n, dt, gstar, a, mstar, 0.0, mu, fn)
    assert np.linalg.norm(ft2) == pytest.approx(mu * abs(fn), rel=1e-12)
    assert np.allclose(s2, s_new, rtol=1e-12, atol=0)


def test_mindlin_displacement_turned_into_new_tangent_plane():
    """A stored displacement that has a component along a new normal is turned into the tangent
    plane keeping its length (rel 1e-12), in the direction of its projection; the spring force is
    then -k_t s_new (perpendicular to n)."""
    gstar, a, mstar, dt = 3.049e7, 4e-5, 3e-5, 1e-6
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        s = rng.normal(size=3) * 1e-7
        ft, s_new = _mindlin(s, np.zeros(3), n, dt, gstar, a, mstar, 0.0, 0.5, 1e3)
        proj = s - np.dot(s, n) * n
        assert np.linalg.norm(s_new) == pytest.approx(np.linalg.norm(s), rel=1e-12)
        assert abs(np.dot(s_new, n)) < 1e-12 * np.linalg.norm(s)
        assert np.allclose(s_new / np.linalg.norm(s_new), proj / np.linalg.norm(proj), atol=1e-12)
        assert np.allclose(ft, -8.0 * gstar * a * s_new, rtol=1e-12, atol=0)


def test_every_sub_model_declares_its_history_and_coefficients():
    """The declarations in dem/contact/models.py cover every registered sub-model, name only real
    interaction coefficients, and give the history width the kernels use (type C: 6 columns)."""
    import dataclasses

    from dem.contact import models
    from dem.materials import Interaction

    fields = {f.name for f in dataclasses.fields(Interaction)}
    for key, table in (("normal", models.NORMAL_MODELS), ("tangential", models.TANGENTIAL_MODELS),
                       ("rolling", models.ROLLING_MODELS)):
        for name in table:
            sub = models.SUB_MODELS[(key, name)]
            assert set(sub.coefficients) <= fields
    assert models.ContactModel(rolling="type_c").history_width == 6
    assert {models.ContactModel(rolling=r).history_width for r in ("none", "type_a", "cdt")} == {3}
    assert "rolling_damping" in models.ContactModel(rolling="type_c").coefficients
    assert "rolling_damping" not in models.ContactModel(rolling="cdt").coefficients
