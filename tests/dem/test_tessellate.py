"""Tests of dem.walls.tessellate: geometry, areas and orientation of element meshes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.errors import ConfigError
from dem.walls.elements import DISC, FRUSTUM, GEO_WIDTH, PLANE, RECT, TRIANGLE
from dem.walls.stl import triangle_areas, triangle_normals
from dem.walls.tessellate import (
    disc_triangles,
    element_triangles,
    elements_triangles,
    frustum_triangles,
    plane_triangles,
    rect_triangles,
)

P0 = np.array([0.1, -0.2, 0.3])
AXIS = np.array([1.0, 2.0, 2.0]) / 3.0
L, R0, R1 = 0.06, 0.015, 0.040


def _frustum_area(r0, r1, length):
    return math.pi * (r0 + r1) * math.hypot(length, r1 - r0)


def test_frustum_vertices_on_cone():
    tri = frustum_triangles(P0, AXIS, L, R0, R1, n_segments=24)
    assert tri.shape == (48, 3, 3)
    v = tri.reshape(-1, 3) - P0
    s = v @ AXIS
    radial = np.linalg.norm(v - s[:, None] * AXIS, axis=1)
    at_base = np.isclose(s, 0.0, atol=1e-12)
    at_top = np.isclose(s, L, atol=1e-12)
    assert np.all(at_base | at_top)
    np.testing.assert_allclose(radial[at_base], R0, rtol=1e-12)
    np.testing.assert_allclose(radial[at_top], R1, rtol=1e-12)
    # Every segment's pair covers one base edge and one top edge: 24 distinct points per ring.
    assert len(np.unique(np.round(v[at_base], 12), axis=0)) == 24
    assert len(np.unique(np.round(v[at_top], 12), axis=0)) == 24


def test_frustum_area_converges_and_normals_point_outward():
    exact = _frustum_area(R0, R1, L)
    errs = []
    for n in (12, 24, 96):
        tri = frustum_triangles(P0, AXIS, L, R0, R1, n_segments=n)
        errs.append(abs(triangle_areas(tri).sum() - exact) / exact)
    assert errs[2] < 0.005
    assert errs[0] > errs[1] > errs[2]  # converges (second order)
    tri = frustum_triangles(P0, AXIS, L, R0, R1, n_segments=96)
    centroid = tri.mean(axis=1) - P0
    outward = centroid - (centroid @ AXIS)[:, None] * AXIS
    assert np.all(np.einsum("ij,ij->i", triangle_normals(tri), outward) > 0)


def test_cylinder_area():
    tri = frustum_triangles([0, 0, 0], [0, 0, 1], 2.0, 0.5, 0.5, n_segments=96)
    exact = 2 * math.pi * 0.5 * 2.0
    assert abs(triangle_areas(tri).sum() - exact) / exact < 0.005


def test_disc_area_and_orientation():
    n = np.array([0.0, 1.0, 1.0]) / math.sqrt(2)
    tri = disc_triangles([1, 2, 3], n, 0.2, n_segments=96)
    assert tri.shape == (96, 3, 3)
    exact = math.pi * 0.2**2
    assert abs(triangle_areas(tri).sum() - exact) / exact < 0.005
    np.testing.assert_allclose(triangle_normals(tri), np.tile(n, (96, 1)), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(tri[:, 1] - [1, 2, 3], axis=1), 0.2)


def test_rect_area_corners_and_normal():
    n = np.array([0.0, 0.0, -1.0])
    u = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    tri = rect_triangles([0, 0, 1], n, u, 0.3, 0.1)
    assert tri.shape == (2, 3, 3)
    assert triangle_areas(tri).sum() == pytest.approx(4 * 0.3 * 0.1, rel=1e-12)
    np.testing.assert_allclose(triangle_normals(tri), [n, n], atol=1e-12)
    v = np.cross(n, u)
    rel = tri.reshape(-1, 3) - [0, 0, 1]
    np.testing.assert_allclose(np.abs(rel @ u), 0.3)
    np.testing.assert_allclose(np.abs(rel @ v), 0.1)


def test_rect_rejects_non_perpendicular_axis():
    with pytest.raises(ConfigError, match="perpendicular"):
        rect_triangles([0, 0, 0], [0, 0, 1], [1, 0, 1], 1, 1)


@pytest.mark.parametrize(
    "point, normal, area, corners",
    [
        ([0, 0, 0.5], [0, 0, 1], 1.0, 4),  # horizontal square
        ([0.5, 0.5, 0.5], [1, 0, 1], math.sqrt(2), 4),  # 45 deg diagonal rectangle
        ([0.5, 0.5, 0.5], [1, 1, 1], 3 * math.sqrt(3) / 4, 6),  # regular hexagon
        ([0.1, 0, 0], [1, 1, 1], math.sqrt(3) / 2 * 0.1**2, 3),  # corner triangle
        ([0, 0, 1], [0, 0, -1], 1.0, 4),  # lying in the top face
    ],
)
def test_plane_cut_area(point, normal, area, corners):
    tri = plane_triangles(point, normal, [0, 0, 0], [1, 1, 1])
    assert tri.shape == (corners - 2, 3, 3)
    assert triangle_areas(tri).sum() == pytest.approx(area, rel=1e-12)
    nrm = np.asarray(normal, float) / np.linalg.norm(normal)
    np.testing.assert_allclose(triangle_normals(tri), np.tile(nrm, (len(tri), 1)), atol=1e-12)
    d = (tri.reshape(-1, 3) - point) @ nrm
    np.testing.assert_allclose(d, 0.0, atol=1e-12)
    assert np.all(tri >= -1e-12) and np.all(tri <= 1 + 1e-12)


def test_plane_cut_non_unit_box():
    tri = plane_triangles([0, 0, 0.02], [0, 0, 1], [-0.05, -0.1, 0.0], [0.05, 0.1, 0.3])
    assert triangle_areas(tri).sum() == pytest.approx(0.1 * 0.2, rel=1e-12)


@pytest.mark.parametrize(
    "point, normal",
    [([0, 0, 2], [0, 0, 1]), ([0, 0, -0.1], [0, 0, 1]), ([2, 0, 0], [1, 0, 1])],
)
def test_plane_missing_box_is_empty(point, normal):
    tri = plane_triangles(point, normal, [0, 0, 0], [1, 1, 1])
    assert tri.shape == (0, 3, 3)


def test_plane_touching_edge_is_empty():
    tri = plane_triangles([1, 1, 0], [1, 1, 0], [0, 0, 0], [1, 1, 1])
    assert tri.shape == (0, 3, 3)


def _row(*vals):
    g = np.zeros(GEO_WIDTH)
    g[: len(vals)] = vals
    return g


def test_element_dispatch_uses_documented_columns():
    lo, hi = np.zeros(3), np.ones(3)
    plane = element_triangles(PLANE, _row(0, 0, 0.25, 0, 0, 1), lo, hi)
    assert triangle_areas(plane).sum() == pytest.approx(1.0)
    np.testing.assert_allclose(plane[:, :, 2], 0.25)

    rect = element_triangles(RECT, _row(0, 0, 0, 0, 0, 1, 1, 0, 0, 0.5, 0.25), lo, hi)
    np.testing.assert_allclose(rect[..., 0].max(), 0.5)
    np.testing.assert_allclose(rect[..., 1].max(), 0.25)

    disc = element_triangles(DISC, _row(0, 0, 0, 0, 0, 1, 0.3), n_segments=16)
    assert disc.shape == (16, 3, 3)
    np.testing.assert_allclose(np.linalg.norm(disc[:, 1, :2], axis=1), 0.3)

    fr = element_triangles(FRUSTUM, _row(0, 0, 0.1, 0, 0, 1, 0.06, 0.015, 0.04), n_segments=8)
    assert fr.shape == (16, 3, 3)
    v = fr.reshape(-1, 3)
    r = np.hypot(v[:, 0], v[:, 1])
    np.testing.assert_allclose(r[np.isclose(v[:, 2], 0.1)], 0.015)
    np.testing.assert_allclose(r[np.isclose(v[:, 2], 0.16)], 0.04)

    t = element_triangles(TRIANGLE, _row(0, 0, 0, 1, 0, 0, 0, 1, 0))
    np.testing.assert_array_equal(t, [[[0, 0, 0], [1, 0, 0], [0, 1, 0]]])


def test_element_errors():
    with pytest.raises(ConfigError, match="unknown wall element type code 9"):
        element_triangles(9, _row())
    with pytest.raises(ConfigError, match="domain_lower"):
        element_triangles(PLANE, _row(0, 0, 0, 0, 0, 1))
    with pytest.raises(ConfigError, match=r"shape \(12,\)"):
        element_triangles(DISC, np.zeros(7))


def test_elements_triangles_index():
    types = np.array([DISC, TRIANGLE])
    geo = np.stack([_row(0, 0, 0, 0, 0, 1, 0.3), _row(0, 0, 0, 1, 0, 0, 0, 1, 0)])
    tri, idx = elements_triangles(types, geo, n_segments=5)
    assert tri.shape == (6, 3, 3)
    np.testing.assert_array_equal(idx, [0, 0, 0, 0, 0, 1])
