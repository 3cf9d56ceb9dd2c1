"""Triangle meshes of analytic wall elements.

Used to draw analytic walls in ParaView (see :mod:`dem.output.vtk`) and to generate tool meshes
(e.g. a funnel as an STL). Every function returns float64 triangles of shape ``(m, 3, 3)``
(triangle, vertex, xyz) in m. Triangles are wound so that their right-handed normal
``(v1 - v0) x (v2 - v0)`` points along the element's normal (PLANE, RECT, DISC) or radially outward
(FRUSTUM).

The geometry row layout of each element type is documented in :mod:`dem.walls.elements`.
"""

from __future__ import annotations

import numpy as np

from core.errors import ConfigError
from dem.walls.elements import DISC, FRUSTUM, GEO_WIDTH, PLANE, RECT, TRIANGLE, TYPE_NAMES

__all__ = [
    "frustum_triangles",
    "disc_triangles",
    "rect_triangles",
    "plane_triangles",
    "element_triangles",
    "elements_triangles",
]

def _vec3(x, what: str) -> np.ndarray:
    v = np.asarray(x, dtype=np.float64)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ConfigError(f"{what} must be 3 finite numbers, got {x!r}")
    return v


def _unit(x, what: str) -> np.ndarray:
    v = _vec3(x, what)
    n = float(np.linalg.norm(v))
    if n == 0.0:
        raise ConfigError(f"{what} must be a non-zero direction, got {x!r}")
    return v / n


def _basis(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors u, v with (u, v, axis) right-handed orthonormal (u x v = axis)."""
    a = axis
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(helper, a)
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    return u, v


def _check_segments(n_segments: int) -> int:
    is_int = isinstance(n_segments, (int, np.integer)) and not isinstance(n_segments, bool)
    if not is_int or n_segments < 3:
        raise ConfigError(f"n_segments must be an integer >= 3, got {n_segments!r}")
    return int(n_segments)


def _nonneg(x, what: str) -> float:
    f = float(x)
    if not np.isfinite(f) or f < 0.0:
        raise ConfigError(f"{what} must be a finite number >= 0 (m), got {x!r}")
    return f


def frustum_triangles(
    base_center,
    axis,
    length: float,
    r0: float,
    r1: float,
    n_segments: int = 48,
) -> np.ndarray:
    """Lateral surface of a truncated cone (or cylinder, r0 == r1), open at both ends.

    Parameters
    ----------
    base_center : array_like, shape (3,)
        Centre of the base circle p0 (m).
    axis : array_like, shape (3,)
        Axis direction a (normalised here).
    length : float
        Distance L from p0 to the top circle centre p0 + L a (m), > 0.
    r0, r1 : float
        Radius at p0 and at p0 + L a (m), >= 0, not both 0.
    n_segments : int
        Number of segments around the axis (>= 3). The vertices lie exactly on the cone; the
        inscribed surface area approaches the analytic one with relative error ~ (pi/n)^2 / 6.

    Returns
    -------
    np.ndarray, shape (2 * n_segments, 3, 3)
        Two triangles per segment, normals pointing away from the axis. If r0 or r1 is 0 (a cone),
        one triangle of each pair has zero area; they are kept so the shape is fixed.
    """
    p0 = _vec3(base_center, "frustum base_center")
    a = _unit(axis, "frustum axis")
    L = _nonneg(length, "frustum length")
    r0 = _nonneg(r0, "frustum r0")
    r1 = _nonneg(r1, "frustum r1")
    n = _check_segments(n_segments)
    if L == 0.0 or (r0 == 0.0 and r1 == 0.0):
        raise ConfigError(
            f"frustum must have length > 0 and r0 or r1 > 0, got length={length!r}, r0={r0!r}, "
            f"r1={r1!r}"
        )
    u, v = _basis(a)
    t = 2.0 * np.pi * np.arange(n + 1) / n
    t[-1] = 0.0  # close the ring exactly
    ring = np.cos(t)[:, None] * u + np.sin(t)[:, None] * v  # (n+1, 3)
    bottom = p0 + r0 * ring
    top = p0 + L * a + r1 * ring
    tri = np.empty((2 * n, 3, 3))
    tri[0::2, 0] = bottom[:-1]
    tri[0::2, 1] = bottom[1:]
    tri[0::2, 2] = top[1:]
    tri[1::2, 0] = bottom[:-1]
    tri[1::2, 1] = top[1:]
    tri[1::2, 2] = top[:-1]
    return tri


def disc_triangles(center, normal, radius: float, n_segments: int = 48) -> np.ndarray:
    """Flat disc as a triangle fan around its centre.

    Parameters
    ----------
    center : array_like, shape (3,)
        Disc centre (m).
    normal : array_like, shape (3,)
        Disc normal (normalised here); triangles are wound counter-clockwise about it.
    radius : float
        Disc radius (m), > 0.
    n_segments : int
        Number of fan triangles (>= 3).

    Returns
    -------
    np.ndarray, shape (n_segments, 3, 3)
    """
    c = _vec3(center, "disc center")
    nrm = _unit(normal, "disc normal")
    r = _nonneg(radius, "disc radius")
    n = _check_segments(n_segments)
    if r == 0.0:
        raise ConfigError(f"disc radius must be > 0 (m), got {radius!r}")
    u, v = _basis(nrm)
    t = 2.0 * np.pi * np.arange(n + 1) / n
    t[-1] = 0.0
    rim = c + r * (np.cos(t)[:, None] * u + np.sin(t)[:, None] * v)
    tri = np.empty((n, 3, 3))
    tri[:, 0] = c
    tri[:, 1] = rim[:-1]
    tri[:, 2] = rim[1:]
    return tri


def rect_triangles(center, normal, u_axis, half_u: float, half_v: float) -> np.ndarray:
    """Rectangle as two triangles.

    Parameters
    ----------
    center : array_like, shape (3,)
        Rectangle centre c (m).
    normal : array_like, shape (3,)
        Unit normal n (normalised here).
    u_axis : array_like, shape (3,)
        In-plane axis u, perpendicular to n (normalised here); the second axis is v = n x u.
    half_u, half_v : float
        Half sizes along u and v (m), > 0.

    Returns
    -------
    np.ndarray, shape (2, 3, 3)
        Triangles (c-u-v, c+u-v, c+u+v) and (c-u-v, c+u+v, c-u+v) with u, v scaled by the half
        sizes; both normals equal n.

    Raises
    ------
    ConfigError
        If u is not perpendicular to n (|u.n| > 1e-6) or a half size is not > 0.
    """
    c = _vec3(center, "rect center")
    nrm = _unit(normal, "rect normal")
    u = _unit(u_axis, "rect u_axis")
    dot = float(u @ nrm)
    if abs(dot) > 1e-6:
        raise ConfigError(
            f"rect u_axis {u_axis!r} must be perpendicular to the normal {normal!r} "
            f"(u.n = {dot:.3g}); use an in-plane direction"
        )
    u = u - dot * nrm
    u /= np.linalg.norm(u)
    v = np.cross(nrm, u)
    hu = _nonneg(half_u, "rect half_u")
    hv = _nonneg(half_v, "rect half_v")
    if hu == 0.0 or hv == 0.0:
        raise ConfigError(
            f"rect half sizes must be > 0 (m), got half_u={half_u!r}, half_v={half_v!r}"
        )
    a = c - hu * u - hv * v
    b = c + hu * u - hv * v
    cc = c + hu * u + hv * v
    d = c - hu * u + hv * v
    return np.array([[a, b, cc], [a, cc, d]])


# The 12 edges of a box, as pairs of corner indices; corner k has bits (x, y, z) = (k&1, k&2, k&4).
_BOX_EDGES = np.array(
    [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]]
)


def plane_triangles(point, normal, lower, upper) -> np.ndarray:
    """The part of an infinite plane inside an axis-aligned box, as a triangle fan.

    Parameters
    ----------
    point : array_like, shape (3,)
        A point on the plane (m).
    normal : array_like, shape (3,)
        Plane normal (normalised here); triangles are wound counter-clockwise about it.
    lower, upper : array_like, shape (3,)
        Box corners (m), lower < upper in each coordinate (usually the simulation domain).

    Returns
    -------
    np.ndarray, shape (m, 3, 3)
        Fan triangulation of the convex cut polygon (3 to 6 corners -> 1 to 4 triangles); shape
        (0, 3, 3) if the plane misses the box or only touches it in an edge or a corner. A plane
        lying in a box face gives that face.
    """
    p = _vec3(point, "plane point")
    nrm = _unit(normal, "plane normal")
    lo = _vec3(lower, "domain lower corner")
    hi = _vec3(upper, "domain upper corner")
    if not np.all(hi > lo):
        raise ConfigError(
            f"domain corners must satisfy lower < upper in x, y and z, got lower={lower!r}, "
            f"upper={upper!r}"
        )
    k = np.arange(8)
    corners = np.stack([np.where(k & (1 << i), hi[i], lo[i]) for i in range(3)], axis=1)
    diag = float(np.linalg.norm(hi - lo))
    tol = 1e-12 * diag
    d = (corners - p) @ nrm
    d[np.abs(d) <= tol] = 0.0
    pts = []
    for i, j in _BOX_EDGES:
        di, dj = d[i], d[j]
        if di == 0.0:
            pts.append(corners[i])
        if dj == 0.0:
            pts.append(corners[j])
        if di * dj < 0.0:
            pts.append(corners[i] + (corners[j] - corners[i]) * (di / (di - dj)))
    empty = np.empty((0, 3, 3))
    if len(pts) < 3:
        return empty
    pts_arr = np.asarray(pts)
    # Merge duplicates (a corner on the plane is found from each of its edges).
    uniq: list[np.ndarray] = []
    for q in pts_arr:
        if not any(np.linalg.norm(q - w) <= 1e-9 * diag for w in uniq):
            uniq.append(q)
    if len(uniq) < 3:
        return empty
    poly = np.asarray(uniq)
    centroid = poly.mean(axis=0)
    e1, e2 = _basis(nrm)
    rel = poly - centroid
    order = np.argsort(np.arctan2(rel @ e2, rel @ e1))
    poly = poly[order]
    tri = np.empty((len(poly) - 2, 3, 3))
    tri[:, 0] = poly[0]
    tri[:, 1] = poly[1:-1]
    tri[:, 2] = poly[2:]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = 0.5 * np.linalg.norm(cross, axis=1).sum()
    if area <= 1e-12 * diag * diag:
        return empty  # touches the box in an edge only
    return tri


def element_triangles(
    etype: int,
    geo_row: np.ndarray,
    domain_lower=None,
    domain_upper=None,
    n_segments: int = 48,
) -> np.ndarray:
    """Triangle mesh of one wall element, from its type code and geometry row.

    Parameters
    ----------
    etype : int
        Type code from :mod:`dem.walls.elements` (PLANE, RECT, DISC, FRUSTUM, TRIANGLE).
    geo_row : np.ndarray, shape (GEO_WIDTH,)
        The element's geometry row in the layout documented in :mod:`dem.walls.elements`.
    domain_lower, domain_upper : array_like, shape (3,), optional
        Box the infinite PLANE is clipped to (m); required for PLANE, ignored otherwise.
    n_segments : int
        Segments around DISC and FRUSTUM elements.

    Returns
    -------
    np.ndarray, shape (m, 3, 3)
        PLANE: 0 to 4 triangles; RECT: 2; DISC: n_segments; FRUSTUM: 2 * n_segments;
        TRIANGLE: the triangle itself.
    """
    g = np.asarray(geo_row, dtype=np.float64)
    if g.ndim != 1 or g.shape[0] != GEO_WIDTH:
        raise ConfigError(f"geo_row must have shape ({GEO_WIDTH},), got {g.shape}")
    et = int(etype)
    if et == PLANE:
        if domain_lower is None or domain_upper is None:
            raise ConfigError(
                "a PLANE element is infinite: pass domain_lower and domain_upper (m) to clip it"
            )
        return plane_triangles(g[0:3], g[3:6], domain_lower, domain_upper)
    if et == RECT:
        return rect_triangles(g[0:3], g[3:6], g[6:9], g[9], g[10])
    if et == DISC:
        return disc_triangles(g[0:3], g[3:6], g[6], n_segments)
    if et == FRUSTUM:
        return frustum_triangles(g[0:3], g[3:6], g[6], g[7], g[8], n_segments)
    if et == TRIANGLE:
        return g[0:9].reshape(1, 3, 3).copy()
    allowed = ", ".join(f"{k} ({v})" for k, v in TYPE_NAMES.items())
    raise ConfigError(f"unknown wall element type code {etype!r}; allowed: {allowed}")


def elements_triangles(
    types: np.ndarray,
    geo: np.ndarray,
    domain_lower=None,
    domain_upper=None,
    n_segments: int = 48,
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of many wall elements at once (e.g. one wall, for VTK output).

    Parameters
    ----------
    types : np.ndarray, shape (k,), int
        Type codes.
    geo : np.ndarray, shape (k, GEO_WIDTH)
        Geometry rows.
    domain_lower, domain_upper : array_like, shape (3,), optional
        Clip box for PLANE elements (m).
    n_segments : int
        Segments around DISC and FRUSTUM elements.

    Returns
    -------
    triangles : np.ndarray, shape (m, 3, 3)
        All triangles, element by element.
    element_index : np.ndarray, shape (m,), int64
        Row of ``geo`` each triangle came from (useful as VTK cell data).
    """
    types = np.asarray(types).reshape(-1)
    geo = np.asarray(geo, dtype=np.float64).reshape(-1, GEO_WIDTH)
    if types.shape[0] != geo.shape[0]:
        raise ConfigError(
            f"types has {types.shape[0]} entries but geo has {geo.shape[0]} rows; they must match"
        )
    parts = [
        element_triangles(int(t), row, domain_lower, domain_upper, n_segments)
        for t, row in zip(types, geo)
    ]
    if not parts:
        return np.empty((0, 3, 3)), np.empty(0, dtype=np.int64)
    index = np.concatenate([np.full(len(p), i, dtype=np.int64) for i, p in enumerate(parts)])
    return np.concatenate(parts, axis=0), index
