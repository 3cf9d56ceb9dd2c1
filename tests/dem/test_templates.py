"""Tests of dem.templates, dem.mass_properties and dem.mixture: clump mass properties, paper templates
and the mass-fraction mixture."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from scipy import integrate
from scipy.spatial.transform import Rotation

from core.errors import ConfigError
from dem.mass_properties import mass_properties
from dem.mixture import Mixture
from dem.templates import BUILTIN_TEMPLATES, ClumpTemplate, builtin_template

RHO = 1250.0


def _coaxial_union_reference(centres_x, radii, density):
    """Volume, COM x, axial and perpendicular (about the COM) inertia of coaxial spheres on x.

    The cross-section of a union of spheres centred on one axis is the disc of the largest
    radius, rho(x) = max_i sqrt(r_i^2 - (x - x_i)^2), so 1-D quadrature (split at every kink) is
    an independent, near-exact reference.
    """
    centres_x = np.asarray(centres_x, float)
    radii = np.asarray(radii, float)

    def rho2(x):
        return max(0.0, float(np.max(radii**2 - (x - centres_x) ** 2)))

    lo, hi = float(np.min(centres_x - radii)), float(np.max(centres_x + radii))
    breaks = np.unique(np.concatenate([centres_x - radii, centres_x + radii]))
    # Kinks where two cross-sections are equal.
    for i in range(len(radii)):
        for j in range(i + 1, len(radii)):
            if centres_x[i] != centres_x[j]:
                xk = (radii[i] ** 2 - radii[j] ** 2 - centres_x[i] ** 2 + centres_x[j] ** 2) / (
                    2 * (centres_x[j] - centres_x[i])
                )
                breaks = np.append(breaks, xk)
    breaks = np.unique(np.clip(breaks, lo, hi))

    def q(f):
        return sum(
            integrate.quad(f, a, b, epsabs=0, epsrel=1e-11, limit=200)[0]
            for a, b in zip(breaks[:-1], breaks[1:])
        )

    vol = q(lambda x: math.pi * rho2(x))
    xc = q(lambda x: x * math.pi * rho2(x)) / vol
    axial = density * q(lambda x: math.pi * rho2(x) ** 2 / 2.0)
    perp = density * q(lambda x: math.pi * rho2(x) ** 2 / 4.0 + (x - xc) ** 2 * math.pi * rho2(x))
    return vol, xc, axial, perp


def _monte_carlo(template, density, n_points, seed):
    """Independent MC estimate of volume, COM (3,) and inertia tensor (3, 3) about the COM."""
    rng = np.random.default_rng(seed)
    lo = np.min(template.offsets - template.radii[:, None], axis=0)
    hi = np.max(template.offsets + template.radii[:, None], axis=0)
    p = lo + (hi - lo) * rng.random((n_points, 3))
    d2 = ((p[:, None, :] - template.offsets[None, :, :]) ** 2).sum(axis=2)
    inside = np.any(d2 < template.radii[None, :] ** 2, axis=1)
    q = p[inside]
    box = float(np.prod(hi - lo))
    vol = box * inside.mean()
    com = q.mean(axis=0)
    r = q - com
    second = density * vol * (r.T @ r) / len(q)
    inertia = np.trace(second) * np.eye(3) - second
    return vol, com, inertia


# -- exact cases --------------------------------------------------------------------------------


def test_single_sphere_exact():
    r = 2.5e-3
    mp = mass_properties(ClumpTemplate.sphere("ball", r), RHO)
    vol = 4.0 / 3.0 * math.pi * r**3
    assert mp.method == "exact"
    assert mp.volume == pytest.approx(vol, rel=1e-12)
    assert mp.mass == pytest.approx(RHO * vol, rel=1e-12)
    np.testing.assert_allclose(mp.principal_moments, 0.4 * mp.mass * r * r, rtol=1e-12)
    np.testing.assert_allclose(mp.inertia, 0.4 * mp.mass * r * r * np.eye(3), rtol=1e-12, atol=0)
    assert mp.equivalent_radius == pytest.approx(r, rel=1e-12)
    assert mp.bounding_radius == pytest.approx(r, rel=1e-12)
    assert mp.min_radius == r


def test_touching_spheres_parallel_axis():
    r1, r2 = 2e-3, 3e-3
    tpl = ClumpTemplate("touching", [[0, 0, 0], [r1 + r2, 0, 0]], [r1, r2])
    mp = mass_properties(tpl, RHO)
    m1 = RHO * 4 / 3 * math.pi * r1**3
    m2 = RHO * 4 / 3 * math.pi * r2**3
    xc = m2 * (r1 + r2) / (m1 + m2)
    axial = 0.4 * (m1 * r1**2 + m2 * r2**2)
    perp = axial + m1 * xc**2 + m2 * (r1 + r2 - xc) ** 2
    assert mp.method == "exact"
    assert mp.mass == pytest.approx(m1 + m2, rel=1e-12)
    np.testing.assert_allclose(mp.com, [xc, 0, 0], rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(mp.principal_moments, [axial, perp, perp], rtol=1e-12)


@pytest.mark.parametrize(
    "radii, distance",
    [((3e-3, 3e-3), 3e-3), ((2e-3, 3e-3), 2.2e-3), ((3e-3, 1e-3), 2.5e-3), ((3e-3, 3e-3), 5.9e-3)],
)
def test_two_overlapping_spheres_vs_lens(radii, distance):
    r1, r2 = radii
    tpl = ClumpTemplate("pair", [[0, 0, 0], [distance, 0, 0]], [r1, r2])
    mp = mass_properties(tpl, RHO)
    vol, xc, axial, perp = _coaxial_union_reference([0.0, distance], radii, RHO)
    # Volume also by spherical caps: heights of the caps that form the lens.
    a1 = (distance**2 + r1**2 - r2**2) / (2 * distance)
    h1, h2 = r1 - a1, r2 - (distance - a1)

    def cap(r, h):
        return math.pi * h * h * (3 * r - h) / 3

    vol_caps = 4 / 3 * math.pi * (r1**3 + r2**3) - cap(r1, h1) - cap(r2, h2)
    assert vol == pytest.approx(vol_caps, rel=1e-10)
    assert mp.volume == pytest.approx(vol_caps, rel=1e-10)
    assert mp.com[0] == pytest.approx(xc, rel=1e-9)
    np.testing.assert_allclose(mp.principal_moments, [axial, perp, perp], rtol=1e-9)
    assert mp.method == "exact"


def test_contained_sphere_warns_and_adds_nothing(caplog):
    with caplog.at_level(logging.WARNING, logger="dem.templates"):
        tpl = ClumpTemplate("nested", [[0, 0, 0], [0.5e-3, 0, 0]], [3e-3, 1e-3])
    assert "nested" in caplog.text and "inside" in caplog.text
    mp = mass_properties(tpl, RHO)
    big = mass_properties(ClumpTemplate.sphere("big", 3e-3), RHO)
    assert mp.volume == pytest.approx(big.volume, rel=1e-12)
    np.testing.assert_allclose(mp.principal_moments, big.principal_moments, rtol=1e-10)


# -- the numerical remainder (three or more mutually overlapping spheres) ---------------------


@pytest.mark.parametrize("rotate", [False, True])
def test_three_mutually_overlapping_coaxial_spheres(rotate):
    r, s = 2e-3, 1.2e-3  # every pair overlaps: the grid remainder is used
    xs = np.array([-s, 0.0, s])
    tpl = ClumpTemplate("triple", np.column_stack([xs, np.zeros(3), np.zeros(3)]), [r, r, r])
    if rotate:
        tpl = tpl.transformed(Rotation.from_euler("xyz", [0.3, 0.7, 1.1]).as_matrix(), [1, 2, 3])
    mp = mass_properties(tpl, RHO)
    vol, _, axial, perp = _coaxial_union_reference(xs, [r, r, r], RHO)
    assert mp.method == "grid"
    assert mp.volume == pytest.approx(vol, rel=1e-5)
    np.testing.assert_allclose(mp.principal_moments, [axial, perp, perp], rtol=1e-5)


def test_grid_converges():
    tpl = builtin_template("square_four")
    coarse = mass_properties(tpl, RHO)
    fine = mass_properties(tpl, RHO, grid_per_radius=400)
    assert coarse.volume == pytest.approx(fine.volume, rel=1e-6)
    np.testing.assert_allclose(coarse.principal_moments, fine.principal_moments, rtol=2e-6)


# -- paper templates ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUILTIN_TEMPLATES)
def test_paper_templates_vs_monte_carlo(name):
    tpl = builtin_template(name)
    mp = mass_properties(tpl, RHO)
    vol, com, inertia = _monte_carlo(tpl, RHO, 2_000_000, seed=12345)
    assert mp.volume == pytest.approx(vol, rel=1e-2)
    assert mp.mass == pytest.approx(RHO * vol, rel=1e-2)
    np.testing.assert_allclose(mp.com, com, atol=1e-2 * mp.bounding_radius)
    np.testing.assert_allclose(mp.inertia, inertia, atol=1e-2 * np.max(mp.principal_moments))


def test_paper_template_layouts():
    assert BUILTIN_TEMPLATES == ("dual_sphere", "square_four", "straight_four")
    d = builtin_template("dual_sphere")
    s = builtin_template("square_four")
    l4 = builtin_template("straight_four")
    assert d.n_spheres == 2 and np.all(d.radii == 3e-3)
    assert s.n_spheres == 4 and np.all(s.radii == 3e-3)
    assert l4.n_spheres == 4 and np.all(l4.radii == 2e-3)
    # Neighbouring centres one radius apart (assumed spacing).
    assert np.linalg.norm(d.offsets[1] - d.offsets[0]) == pytest.approx(3e-3)
    np.testing.assert_allclose(np.linalg.norm(np.diff(l4.offsets, axis=0), axis=1), 2e-3)
    sq = np.linalg.norm(s.offsets - np.roll(s.offsets, 1, axis=0), axis=1)
    np.testing.assert_allclose(sq, 3e-3)
    assert np.ptp(s.offsets[:, 2]) == 0.0  # planar
    wide = builtin_template("dual_sphere", spacing_ratio=2.0)
    assert np.linalg.norm(wide.offsets[1] - wide.offsets[0]) == pytest.approx(6e-3)


@pytest.mark.parametrize("name", BUILTIN_TEMPLATES)
def test_principal_frame_and_body_offsets(name):
    tpl = builtin_template(name).transformed(
        Rotation.from_euler("zyx", [0.4, -0.9, 2.0]).as_matrix(), [0.01, -0.02, 0.03]
    )
    mp = mass_properties(tpl, RHO)
    ax = mp.principal_axes
    np.testing.assert_allclose(ax.T @ ax, np.eye(3), atol=1e-12)
    assert np.linalg.det(ax) == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(mp.principal_moments) >= 0)
    body = ax.T @ mp.inertia @ ax
    off = body - np.diag(np.diag(body))
    assert np.max(np.abs(off)) <= 1e-9 * np.max(mp.principal_moments)
    np.testing.assert_allclose(np.diag(body), mp.principal_moments, rtol=1e-9)
    # The body-frame template reproduces the diagonal inertia about the origin.
    again = mass_properties(ClumpTemplate(name, mp.body_offsets, mp.radii), RHO)
    np.testing.assert_allclose(again.com, 0.0, atol=1e-9 * mp.bounding_radius)
    np.testing.assert_allclose(
        again.inertia, np.diag(mp.principal_moments), atol=1e-6 * np.max(mp.principal_moments)
    )
    assert mp.bounding_radius == pytest.approx(
        np.max(np.linalg.norm(mp.body_offsets, axis=1) + mp.radii)
    )


@pytest.mark.parametrize("name", BUILTIN_TEMPLATES)
def test_rigid_motion_invariance(name):
    tpl = builtin_template(name)
    ref = mass_properties(tpl, RHO)
    rot = Rotation.from_euler("xyz", [1.0, 0.2, -0.6]).as_matrix()
    moved = mass_properties(tpl.transformed(rot, [0.5, 0.1, -0.2], name="moved"), RHO)
    rtol = 1e-10 if ref.method == "exact" else 1e-5
    assert moved.volume == pytest.approx(ref.volume, rel=rtol)
    np.testing.assert_allclose(moved.principal_moments, ref.principal_moments, rtol=rtol)
    np.testing.assert_allclose(moved.com, rot @ ref.com + [0.5, 0.1, -0.2], atol=1e-9)


def test_results_are_read_only_and_templates_hashable():
    tpl = builtin_template("dual_sphere")
    mp = mass_properties(tpl, RHO)
    with pytest.raises(ValueError):
        mp.inertia[0, 0] = 1.0
    with pytest.raises(ValueError):
        tpl.offsets[0, 0] = 1.0
    assert tpl == builtin_template("dual_sphere")
    assert len({tpl, builtin_template("dual_sphere"), builtin_template("square_four")}) == 2
    assert mass_properties(tpl, 2 * RHO).mass == pytest.approx(2 * mp.mass, rel=1e-14)


# -- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "offsets, radii, fragment",
    [
        ([[0, 0, 0]], [-1e-3], "radii[0]"),
        ([[0, 0, 0], [1e-3, 0, 0]], [1e-3, 0.0], "radii[1]"),
        ([[0, 0, 0]], [float("nan")], "radii[0]"),
        ([[0, 0, float("inf")]], [1e-3], "offsets[0]"),
        ([[0, 0]], [1e-3], "shape"),
        ([[0, 0, 0], [1, 0, 0]], [1e-3], "radii"),
        (np.zeros((0, 3)), np.zeros(0), "at least one sphere"),
    ],
)
def test_bad_template_raises_naming_template(offsets, radii, fragment):
    with pytest.raises(ConfigError) as err:
        ClumpTemplate("clod", offsets, radii)
    assert "'clod'" in str(err.value) and fragment in str(err.value)


def test_bad_names_and_arguments():
    with pytest.raises(ConfigError, match="Did you mean 'square_four'"):
        builtin_template("square_for")
    with pytest.raises(ConfigError, match="dual_sphere, square_four, straight_four"):
        builtin_template("cube")
    with pytest.raises(ConfigError, match="spacing_ratio"):
        builtin_template("dual_sphere", spacing_ratio=0.0)
    with pytest.raises(ConfigError, match="density"):
        mass_properties(builtin_template("dual_sphere"), -1.0)
    with pytest.raises(ConfigError, match="rotation"):
        builtin_template("dual_sphere").transformed(np.diag([1.0, 1.0, -1.0]))


# -- mixture ------------------------------------------------------------------------------------


def test_mixture_realises_mass_fractions():
    fractions = {"dual_sphere": 0.3, "square_four": 0.5, "straight_four": 0.2}
    mix = Mixture.from_templates(fractions, RHO)
    masses = mix.masses
    target = np.array(list(fractions.values()))
    for _ in range(1000):
        k = mix.next_index()
        assert mix.next_index() == k  # no state change until recorded
        mix.record(k)
        per = mix.counts * masses
        assert np.all(np.abs(per - target * per.sum()) <= masses.max())
    np.testing.assert_allclose(mix.mass_fractions(), target, atol=masses.max() / mix.inserted_mass)
    n = mix.number_fractions()
    assert n.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(n, (target / masses) / np.sum(target / masses))
    np.testing.assert_allclose(mix.counts / mix.counts.sum(), n, atol=2e-3)


def test_mixture_skip_and_zero_fraction():
    mix = Mixture({"a": 0.0, "b": 1.0}, [1.0, 2.0])
    for _ in range(5):
        assert mix.next_index() == 1
        mix.record(1)
    mix2 = Mixture({"a": 0.5, "b": 0.5}, {"b": 1.0, "a": 1.0})
    assert mix2.next_index() == 0  # tie goes to the first
    mix2.record(0)
    assert mix2.next_index() == 1


@pytest.mark.parametrize(
    "fractions, masses, fragment",
    [
        ({"a": 0.6, "b": 0.6}, [1.0, 1.0], "sum to 1.2"),
        ({"a": -0.1, "b": 1.1}, [1.0, 1.0], "'a'"),
        ({}, [], "at least one"),
        ({"a": 1.0}, {"b": 1.0}, "missing ['a']"),
        ({"a": 0.5, "b": 0.5}, [1.0], "2 templates"),
        ({"a": 0.5, "b": 0.5}, [1.0, 0.0], "'b'"),
    ],
)
def test_mixture_rejects_bad_input(fractions, masses, fragment):
    with pytest.raises(ConfigError) as err:
        Mixture(fractions, masses)
    assert fragment in str(err.value)


def test_mixture_record_rejects_bad_index():
    mix = Mixture({"a": 1.0}, [1.0])
    with pytest.raises(ConfigError, match="index"):
        mix.record(3)
