"""Tests of experiments.opener (the furrow opener mesh) and experiments.earth_pressure (passive draft).

Fast (well under a second): no DEM runs. The earth-pressure closed forms are checked against an
independent limit-equilibrium evaluation of the Coulomb wedge, minimised over the failure plane.
"""

from __future__ import annotations

import math
from collections import Counter

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from core.errors import ConfigError
from dem.walls.primitives import mesh
from dem.walls.stl import read_stl, triangle_areas, triangle_normals, write_stl
from experiments.earth_pressure import coulomb_kp, horizontal_draft, passive_force, rankine_kp
from experiments.opener import OpenerGeometry, frontal_area, opener_mesh, place

W, L, H = 0.02, 0.06, 0.25

GEOMETRIES = {
    "vertical": dict(),
    "raked60": dict(rake_angle_deg=60.0),
    "raked30": dict(rake_angle_deg=30.0),
    "wedge": dict(point="wedge", wedge_half_angle_deg=25.0),
    "wedge_raked": dict(point="wedge", wedge_half_angle_deg=25.0, rake_angle_deg=55.0),
    "wings": dict(wing_span=0.1, wing_thickness=0.004, wing_length=0.06),
    "wings_long": dict(wing_span=0.1, wing_thickness=0.004, wing_length=0.09),
    "wings_raked": dict(wing_span=0.12, rake_angle_deg=45.0, wing_length=0.07),
    "wings_raked_flush": dict(wing_span=0.12, rake_angle_deg=45.0, wing_length=0.064),
    "wings_wedge": dict(point="wedge", wing_span=0.1, wing_length=0.08),
    "wings_wedge_raked": dict(point="wedge", wing_span=0.1, rake_angle_deg=70.0, wing_length=0.08),
}


def _geom(**kw) -> OpenerGeometry:
    return OpenerGeometry(**{"shank_width": W, "shank_length": L, "height": H, **kw})


def _signed_volume(tris: np.ndarray) -> float:
    """Divergence theorem: sum of v0 . (v1 x v2) / 6; positive for an outward-oriented closed mesh."""
    return float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0)


def _directed_edges(tris: np.ndarray) -> Counter:
    keys = [[tuple(np.round(v, 12)) for v in t] for t in tris]
    return Counter((k[i], k[(i + 1) % 3]) for k in keys for i in range(3))


# ----------------------------------------------------------------------------------------------
# opener mesh
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(GEOMETRIES))
def test_mesh_is_closed_outward_and_has_the_analytic_volume(name):
    g = _geom(**GEOMETRIES[name])
    tris = opener_mesh(g)
    assert tris.dtype == np.float64 and tris.ndim == 3 and tris.shape[1:] == (3, 3)
    assert np.all(triangle_areas(tris) > 1e-9)  # no slivers (read_stl would drop them)
    edges = _directed_edges(tris)
    # closed: each directed edge once, and its reverse once (two triangles, opposite orientation)
    assert all(n == 1 for n in edges.values())
    assert all(edges.get((b, a), 0) == 1 for (a, b) in edges)
    vol = _signed_volume(tris)
    assert vol > 0.0
    assert vol == pytest.approx(g.volume, rel=1e-9)
    # the tip is the lowest leading point, at the origin
    pts = tris.reshape(-1, 3)
    assert pts[:, 2].min() == 0.0 and pts[:, 0].max() == 0.0
    if g.point == "wedge" and g.wing_span == 0.0:  # the nose's lowest vertex
        assert np.any(np.all(pts == 0.0, axis=1))


def test_plain_vertical_blade_volume_and_bounding_box():
    tris = opener_mesh(_geom())
    assert _signed_volume(tris) == pytest.approx(W * L * H, rel=1e-9)
    pts = tris.reshape(-1, 3)
    np.testing.assert_allclose(pts.min(axis=0), [-L, -W / 2, 0.0], atol=1e-15)
    np.testing.assert_allclose(pts.max(axis=0), [0.0, W / 2, H], atol=1e-15)


@pytest.mark.parametrize("rake", [30.0, 45.0, 60.0, 75.0, 90.0])
def test_raked_blade_bounding_box_and_leading_face_angle(rake):
    tris = opener_mesh(_geom(rake_angle_deg=rake))
    r = math.radians(rake)
    back = 0.0 if rake == 90.0 else H / math.tan(r)
    pts = tris.reshape(-1, 3)
    np.testing.assert_allclose(pts.min(axis=0), [-L - back, -W / 2, 0.0], atol=1e-15)
    np.testing.assert_allclose(pts.max(axis=0), [0.0, W / 2, H], atol=1e-15)
    assert _signed_volume(tris) == pytest.approx(W * L * H, rel=1e-9)  # shear keeps the volume
    n = triangle_normals(tris)
    front = n[:, 0] > 1e-6
    assert np.count_nonzero(front) == 2  # the leading face
    # the face makes the rake angle with the horizontal: its normal is (sin r, 0, cos r), i.e. the
    # normal makes 90 - rake with the horizontal
    np.testing.assert_allclose(n[front], np.tile([math.sin(r), 0.0, math.cos(r)], (2, 1)), atol=1e-12)
    face_angle = np.degrees(np.arccos(n[front, 2]))
    np.testing.assert_allclose(face_angle, rake, atol=1e-9)
    # the leading face's vertices lie on the plane through the tip
    verts = tris[front].reshape(-1, 3)
    np.testing.assert_allclose(verts @ np.array([math.sin(r), 0.0, math.cos(r)]), 0.0, atol=1e-15)


@pytest.mark.parametrize("rake", [90.0, 60.0])
@pytest.mark.parametrize("half", [15.0, 30.0, 60.0])
def test_wedge_point_has_the_stated_half_angle(rake, half):
    g = _geom(point="wedge", wedge_half_angle_deg=half, rake_angle_deg=rake)
    tris = opener_mesh(g)
    n = triangle_normals(tris)
    wedge = (n[:, 0] > 1e-6) & (np.abs(n[:, 1]) > 1e-6)
    assert np.count_nonzero(wedge) == 4  # two faces, two triangles each
    assert np.count_nonzero(n[:, 0] > 1e-6) == 4  # nothing else faces forward
    # horizontal trace of each face (n x z) makes the half-angle with the travel direction
    trace = np.cross(n[wedge], [0.0, 0.0, 1.0])
    ang_to_x = np.degrees(np.arccos(np.abs(trace[:, 0]) / np.linalg.norm(trace, axis=1)))
    np.testing.assert_allclose(ang_to_x, half, atol=1e-9)
    if rake == 90.0:  # vertical faces: the normal itself is at 90 - half to the travel direction
        np.testing.assert_allclose(np.degrees(np.arccos(n[wedge, 0])), 90.0 - half, atol=1e-9)
    # the two faces are mirror images across y = 0
    left, right = n[wedge][n[wedge, 1] > 0], n[wedge][n[wedge, 1] < 0]
    assert left.shape == right.shape == (2, 3)
    np.testing.assert_allclose(left, right * [1.0, -1.0, 1.0], atol=1e-12)
    a = 0.5 * W / math.tan(math.radians(half))
    assert _signed_volume(tris) == pytest.approx(W * (L - 0.5 * a) * H, rel=1e-9)


@pytest.mark.parametrize("kw", [dict(), dict(rake_angle_deg=50.0), dict(point="wedge"),
                                dict(point="wedge", rake_angle_deg=65.0)])
def test_wings_add_exactly_their_volume(kw):
    plain = _geom(**kw)
    span, t, lw = 0.11, 0.005, 0.09
    winged = _geom(wing_span=span, wing_thickness=t, wing_length=lw, **kw)
    added = _signed_volume(opener_mesh(winged)) - _signed_volume(opener_mesh(plain))
    # the plate [-lw, 0] x [-span/2, span/2] x [0, t] less the shank's foot it replaces
    assert added == pytest.approx((span * lw - plain.section_area) * t, rel=1e-9)


def test_wings_of_a_vertical_flat_blade_add_two_plates():
    span, t = 0.1, 0.004
    added = (_signed_volume(opener_mesh(_geom(wing_span=span, wing_thickness=t, wing_length=L)))
             - _signed_volume(opener_mesh(_geom())))
    assert added == pytest.approx(2 * (0.5 * (span - W)) * L * t, rel=1e-9)
    pts = opener_mesh(_geom(wing_span=span, wing_thickness=t, wing_length=L)).reshape(-1, 3)
    np.testing.assert_allclose(pts.min(axis=0), [-L, -span / 2, 0.0], atol=1e-15)
    np.testing.assert_allclose(pts.max(axis=0), [0.0, span / 2, H], atol=1e-15)


@pytest.mark.parametrize("depth", [0.05, 0.1, 0.2])
@pytest.mark.parametrize("kw", [dict(), dict(rake_angle_deg=40.0), dict(point="wedge"),
                                dict(point="wedge", rake_angle_deg=60.0)])
def test_frontal_area_of_a_blade_is_width_times_depth(depth, kw):
    tris = opener_mesh(_geom(**kw))
    assert frontal_area(tris, surface_z=depth) == pytest.approx(W * depth, rel=1e-12)
    placed = place(tris, depth=depth, x0=0.3, y0=-0.1, surface_z=0.05)
    assert frontal_area(placed, surface_z=0.05) == pytest.approx(W * depth, rel=1e-12)


def test_frontal_area_with_wings_and_limits():
    span, t = 0.1, 0.004
    tris = opener_mesh(_geom(wing_span=span, wing_thickness=t, wing_length=0.08, rake_angle_deg=70.0))
    assert frontal_area(tris, 0.1) == pytest.approx(W * 0.1 + (span - W) * t, rel=1e-12)
    assert frontal_area(tris, 0.002) == pytest.approx(span * 0.002, rel=1e-12)  # only the plate
    assert frontal_area(tris, 0.0) == 0.0 and frontal_area(tris, -1.0) == 0.0
    assert frontal_area(tris, 10.0) == pytest.approx(W * H + (span - W) * t, rel=1e-12)


def _cube(R: np.ndarray) -> np.ndarray:
    """Unit cube centred on the origin, rotated by R (12 triangles)."""
    c = np.array(list(np.ndindex(2, 2, 2)), dtype=float) - 0.5
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [[c[q[0]], c[q[i]], c[q[i + 1]]] for q in faces for i in (1, 2)]
    return np.array(tris) @ R.T


def test_frontal_area_is_exact_for_tilted_shapes():
    s = math.sqrt(0.5)
    about_x = np.array([[1, 0, 0], [0, s, -s], [0, s, s]])  # the y-z shadow is a diamond of area 1
    assert frontal_area(_cube(about_x), 10.0) == pytest.approx(1.0, rel=1e-12)
    assert frontal_area(_cube(about_x), 0.0) == pytest.approx(0.5, rel=1e-12)
    assert frontal_area(_cube(about_x), -0.5) == pytest.approx((s - 0.5) ** 2, rel=1e-12)
    about_z = np.array([[s, -s, 0], [s, s, 0], [0, 0, 1]])  # shadow sqrt(2) wide, 1 high
    assert frontal_area(_cube(about_z), 0.25) == pytest.approx(math.sqrt(2) * 0.75, rel=1e-12)
    # one triangle, not closed, clipped through its middle: a trapezoid
    tri = np.array([[[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]])
    assert frontal_area(tri, 1.0) == pytest.approx(2.0 - 0.5, rel=1e-12)


def test_place_puts_the_tip_at_depth():
    tris = opener_mesh(_geom(rake_angle_deg=60.0))
    placed = place(tris, depth=0.1, x0=0.4, y0=0.05, surface_z=0.3)
    np.testing.assert_allclose(placed - tris, np.broadcast_to([0.4, 0.05, 0.2], tris.shape), atol=1e-15)
    pts = placed.reshape(-1, 3)
    assert pts[:, 2].min() == pytest.approx(0.2) and pts[:, 0].max() == pytest.approx(0.4)
    with pytest.raises(ConfigError, match=r"experiments\.draft\.depth: .*allowed"):
        place(tris, depth=0.3, x0=0.0)
    with pytest.raises(ConfigError, match=r"experiments\.draft\.depth"):
        place(tris, depth=-0.01, x0=0.0)
    with pytest.raises(ConfigError, match=r"experiments\.draft\.x0"):
        place(tris, depth=0.1, x0=float("nan"))


def test_mesh_makes_a_wall_and_round_trips_through_stl(tmp_path):
    tris = opener_mesh(_geom(point="wedge", rake_angle_deg=70.0, wing_span=0.1, wing_length=0.08))
    wall = mesh("opener", "steel_65mn", place(tris, 0.1, 0.2))
    assert wall.name == "opener" and wall.etype.shape[0] == tris.shape[0]
    write_stl(tmp_path / "opener.stl", tris, binary=True, name="opener")
    back = read_stl(tmp_path / "opener.stl")
    assert back.shape == tris.shape
    np.testing.assert_allclose(back, tris, rtol=0, atol=1e-7 * float(np.abs(tris).max()))
    write_stl(tmp_path / "opener_ascii.stl", tris, binary=False)
    np.testing.assert_array_equal(read_stl(tmp_path / "opener_ascii.stl"), tris)


@pytest.mark.parametrize(
    "kw, key",
    [
        (dict(shank_width=0.0), "shank_width"),
        (dict(shank_width=-0.02), "shank_width"),
        (dict(shank_length=float("nan")), "shank_length"),
        (dict(height="tall"), "height"),
        (dict(height=True), "height"),
        (dict(rake_angle_deg=95.0), "rake_angle_deg"),
        (dict(rake_angle_deg=29.9), "rake_angle_deg"),
        (dict(point="chisel"), "point"),
        (dict(point="wedge", wedge_half_angle_deg=0.0), "wedge_half_angle_deg"),
        (dict(point="wedge", wedge_half_angle_deg=90.0), "wedge_half_angle_deg"),
        (dict(point="wedge", wedge_half_angle_deg=5.0), "wedge_half_angle_deg"),  # longer than the chord
        (dict(wing_span=-0.1), "wing_span"),
        (dict(wing_span=0.01), "wing_span"),  # narrower than the shank
        (dict(wing_span=0.1, wing_thickness=0.3), "wing_thickness"),
        (dict(wing_span=0.1, wing_thickness=0.0), "wing_thickness"),
        (dict(wing_span=0.1, wing_length=0.05), "wing_length"),  # does not cover the foot
        (dict(wing_span=0.1, rake_angle_deg=45.0, wing_length=0.062), "wing_length"),
    ],
)
def test_bad_geometry_raises_config_error_naming_the_key(kw, key):
    with pytest.raises(ConfigError) as err:
        _geom(**kw)
    msg = str(err.value)
    assert msg.startswith(f"experiments.draft.tool.{key}: ")
    assert repr(kw[key])[:4] in msg or str(kw[key])[:4] in msg
    assert "allowed:" in msg and "fix:" in msg


def test_geometry_defaults_are_valid_and_unused_wing_fields_are_not_cross_checked():
    OpenerGeometry()
    g = _geom(wing_span=0.0, wing_length=0.001)  # no wings: the short chord is not an error
    assert g.volume == pytest.approx(W * L * H)
    with pytest.raises(ConfigError, match="OpenerGeometry"):
        opener_mesh({"shank_width": W})


# ----------------------------------------------------------------------------------------------
# earth pressure
# ----------------------------------------------------------------------------------------------


def _wedge_force(rho, phi, delta, alpha, beta, h=1.0, gamma=1.0):
    """Force P (per unit width) on the wall from the equilibrium of a planar Coulomb wedge.

    Wall from the tip A = (0, 0) to B = (-h / tan(alpha), h), soil at larger x, surface through B at
    slope beta, failure plane through A at rho. Forces on the wedge: its weight, the wall's push P at
    delta below the face normal, the reaction R of the ground at phi to the plane's normal
    (friction resisting the wedge rising along both). Returns (P, R, horizontal component of P).
    """
    b = np.array([-h / math.tan(alpha), h])
    v = np.array([math.cos(rho), math.sin(rho)])
    s = np.array([math.cos(beta), math.sin(beta)])
    t, q = np.linalg.solve(np.column_stack([v, -s]), b)
    c = t * v
    if t <= 0.0 or q < 0.0:
        return math.inf, math.inf, math.inf
    weight = gamma * 0.5 * abs(b[0] * c[1] - b[1] * c[0])
    up_face = np.array([-math.cos(alpha), math.sin(alpha)])
    n_face = np.array([math.sin(alpha), math.cos(alpha)])
    p_dir = math.cos(delta) * n_face - math.sin(delta) * up_face
    n_plane = np.array([-math.sin(rho), math.cos(rho)])
    r_dir = math.cos(phi) * n_plane - math.sin(phi) * v
    p, r = np.linalg.solve(np.column_stack([p_dir, r_dir]), [0.0, weight])
    return p, r, p * p_dir[0]


def _wedge_kp(phi_deg, delta_deg, alpha_deg=90.0, beta_deg=0.0):
    """Kp = 2 min_rho P / (gamma h^2) over the physically admissible failure planes (P, R > 0)."""
    phi, delta, alpha, beta = (math.radians(x) for x in (phi_deg, delta_deg, alpha_deg, beta_deg))

    def force(rho):
        p, r, _ = _wedge_force(rho, phi, delta, alpha, beta)
        return p if (p > 0.0 and r > 0.0) else math.inf

    grid = np.linspace(beta, math.pi - alpha, 4002)[1:-1]  # planes between the surface and the face
    vals = np.array([force(x) for x in grid])
    i = int(np.argmin(vals))
    assert np.isfinite(vals[i]) and 0 < i < grid.size - 1, "minimum not bracketed"
    res = minimize_scalar(force, bounds=(grid[i - 1], grid[i + 1]), method="bounded",
                          options={"xatol": 1e-12})
    return 2.0 * res.fun, res.x


def test_rankine_known_values_and_coulomb_reduces_to_it():
    assert rankine_kp(30.0) == pytest.approx(3.0, rel=1e-12)
    assert rankine_kp(0.001) == pytest.approx(1.0, rel=1e-4)
    for phi in (5.0, 20.0, 30.0, 37.5, 45.0, 60.0):
        s = math.sin(math.radians(phi))
        assert rankine_kp(phi) == pytest.approx((1 + s) / (1 - s), rel=1e-12)
        assert coulomb_kp(phi, 0.0, 90.0, 0.0) == pytest.approx(rankine_kp(phi), rel=1e-12)
        assert coulomb_kp(phi, 0.0) == pytest.approx(rankine_kp(phi), rel=1e-12)


def test_coulomb_textbook_value_phi30_delta20():
    # by hand: cos^2 30 / (cos 20 (1 - sqrt(sin 50 sin 30 / cos 20))^2) = 6.1054
    kp = coulomb_kp(30.0, 20.0)
    assert kp == pytest.approx(6.1054, abs=5e-4)
    by_hand = math.cos(math.radians(30)) ** 2 / (math.cos(math.radians(20)) * (
        1 - math.sqrt(math.sin(math.radians(50)) * math.sin(math.radians(30)) / math.cos(math.radians(20)))) ** 2)
    assert kp == pytest.approx(by_hand, rel=1e-12)


@pytest.mark.parametrize(
    "phi, delta, alpha, beta",
    [
        (30.0, 0.0, 90.0, 0.0),
        (30.0, 20.0, 90.0, 0.0),
        (30.0, 30.0, 90.0, 0.0),
        (30.0, 20.0, 60.0, 0.0),
        (35.0, 20.0, 45.0, 0.0),
        (40.0, 10.0, 75.0, 15.0),
        (30.0, 10.0, 90.0, -10.0),
        (25.0, 12.5, 110.0, 5.0),
        (20.0, 10.0, 30.0, 0.0),
    ],
)
def test_coulomb_matches_the_minimised_wedge(phi, delta, alpha, beta):
    kp_wedge, rho = _wedge_kp(phi, delta, alpha, beta)
    assert coulomb_kp(phi, delta, alpha, beta) == pytest.approx(kp_wedge, rel=1e-6)
    if delta == 0.0 and alpha == 90.0 and beta == 0.0:  # Rankine's plane at 45 - phi/2
        assert math.degrees(rho) == pytest.approx(45.0 - phi / 2, abs=1e-4)
    # the draft is the horizontal component of the wall's force on that wedge
    _, _, horiz = _wedge_force(rho, *(math.radians(x) for x in (phi, delta, alpha, beta)), h=0.2, gamma=15000.0)
    assert horizontal_draft(15000.0, 0.2, 1.0, phi, delta, alpha, beta) == pytest.approx(horiz, rel=1e-6)


def test_passive_force_scaling_and_components():
    gamma, kp = 1600 * 9.81, 3.0
    f = passive_force(gamma, 0.1, 0.5, kp)
    assert f == pytest.approx(0.5 * gamma * 0.01 * kp * 0.5, rel=1e-12)
    assert passive_force(gamma, 0.2, 0.5, kp) == pytest.approx(4 * f, rel=1e-12)  # depth^2
    assert passive_force(gamma, 0.3, 0.5, kp) == pytest.approx(9 * f, rel=1e-12)
    assert passive_force(gamma, 0.1, 1.5, kp) == pytest.approx(3 * f, rel=1e-12)  # width
    assert passive_force(gamma, 0.0, 0.5, kp) == 0.0
    assert passive_force(gamma, 0.1, 0.5, kp, cohesion=1000.0) == pytest.approx(
        f + 2 * 1000.0 * math.sqrt(kp) * 0.1 * 0.5, rel=1e-12)
    p = passive_force(gamma, 0.1, 0.5, coulomb_kp(30.0, 20.0))
    assert horizontal_draft(gamma, 0.1, 0.5, 30.0, 20.0) == pytest.approx(p * math.cos(math.radians(20)), rel=1e-12)
    assert horizontal_draft(gamma, 0.1, 0.5, 30.0) == pytest.approx(passive_force(gamma, 0.1, 0.5, 3.0), rel=1e-12)
    p60 = passive_force(gamma, 0.1, 0.5, coulomb_kp(30.0, 20.0, 60.0))
    assert horizontal_draft(gamma, 0.1, 0.5, 30.0, 20.0, 60.0) == pytest.approx(p60 * math.sin(math.radians(80)))


@pytest.mark.parametrize(
    "call, key",
    [
        (lambda: rankine_kp(0.0), "phi_deg"),
        (lambda: rankine_kp(-5.0), "phi_deg"),
        (lambda: rankine_kp(90.0), "phi_deg"),
        (lambda: rankine_kp("30"), "phi_deg"),
        (lambda: coulomb_kp(0.0, 0.0), "phi_deg"),
        (lambda: coulomb_kp(30.0, 31.0), "delta_deg"),
        (lambda: coulomb_kp(30.0, -1.0), "delta_deg"),
        (lambda: coulomb_kp(30.0, 10.0, alpha_deg=30.0), "alpha_deg"),
        (lambda: coulomb_kp(30.0, 10.0, alpha_deg=180.0), "alpha_deg"),
        (lambda: coulomb_kp(30.0, 10.0, beta_deg=31.0), "beta_deg"),
        (lambda: coulomb_kp(30.0, 10.0, beta_deg=float("inf")), "beta_deg"),
        (lambda: passive_force(0.0, 0.1, 1.0, 3.0), "gamma"),
        (lambda: passive_force(15000.0, -0.1, 1.0, 3.0), "depth"),
        (lambda: passive_force(15000.0, 0.1, 0.0, 3.0), "width"),
        (lambda: passive_force(15000.0, 0.1, 1.0, 0.0), "kp"),
        (lambda: passive_force(15000.0, 0.1, 1.0, 3.0, cohesion=-1.0), "cohesion"),
        (lambda: horizontal_draft(15000.0, 0.1, 1.0, 30.0, 40.0), "delta_deg"),
    ],
)
def test_bad_earth_pressure_input_raises_config_error(call, key):
    with pytest.raises(ConfigError) as err:
        call()
    msg = str(err.value)
    assert msg.startswith(f"experiments.draft.analytic.{key}: ")
    assert "allowed:" in msg


def test_no_planar_passive_wedge_is_reported():
    # sin(phi + delta) sin(phi + beta) >= sin(alpha + delta) sin(alpha + beta): the force has no minimum
    with pytest.raises(ConfigError, match=r"experiments\.draft\.analytic: .*no Coulomb passive wedge.*allowed:"):
        coulomb_kp(45.0, 22.5, 90.0, 22.5)
    with pytest.raises(ConfigError, match="no Coulomb passive wedge"):
        coulomb_kp(30.0, 20.0, 120.0, 15.0)
