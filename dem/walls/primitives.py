"""Walls as the user sees them (plane, rectangle, disc, box, cylinder, cone, mesh) built from elements.

Each builder returns a `Wall`: a name, a material, an element type array and element rows in the
layout of `dem.walls.elements`, an optional prescribed motion, and the reference point about which
the recorded torque is taken. Coordinates are in m, in the world frame at t = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from core.errors import ConfigError
from .elements import DISC, FRUSTUM, GEO_WIDTH, PLANE, RECT, TRIANGLE
from .motion import MotionSegment, check_segments

BOX_FACES = ("x_min", "x_max", "y_min", "y_max", "z_min", "z_max")


@dataclass(frozen=True)
class Wall:
    """A rigid wall made of elements.

    Attributes
    ----------
    name, material : str
    etype : (m,) int64 element type codes
    geo : (m, GEO_WIDTH) float64 element rows (world frame at t = 0)
    motion : list of MotionSegment, in time order
    reference_point : (3,) point (m) about which the wall torque is reported; moves with the wall
    """

    name: str
    material: str
    etype: np.ndarray
    geo: np.ndarray
    motion: list = field(default_factory=list)
    reference_point: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.etype.shape[0] != self.geo.shape[0] or self.geo.shape[1:] != (GEO_WIDTH,):
            raise ConfigError(f"walls.{self.name}: element arrays have inconsistent shapes")
        if self.etype.shape[0] == 0:
            raise ConfigError(f"walls.{self.name}: the wall has no elements")
        if not np.all(np.isfinite(self.geo)):
            raise ConfigError(f"walls.{self.name}: non-finite coordinates in the geometry")
        check_segments(self.name, list(self.motion))

    def with_motion(self, motion: list[MotionSegment], reference_point=None) -> "Wall":
        """A copy with another motion (and reference point)."""
        ref = self.reference_point if reference_point is None else tuple(map(float, reference_point))
        return Wall(self.name, self.material, self.etype, self.geo, list(motion), ref)

    @property
    def extent_radius(self) -> float:
        """Bound of |x| over the wall's points (m); inf for unbounded planes."""
        if np.any(self.etype == PLANE):
            return math.inf
        pts = []
        for t, g in zip(self.etype, self.geo):
            if t == TRIANGLE:
                pts.extend([g[0:3], g[3:6], g[6:9]])
            elif t == RECT:
                pts.append(g[0:3])
                r = g[9] + g[10]
                pts.extend([g[0:3] + r, g[0:3] - r])
            elif t == DISC:
                pts.extend([g[0:3] + g[6], g[0:3] - g[6]])
            elif t == FRUSTUM:
                r = max(g[7], g[8])
                top = g[0:3] + g[6] * g[3:6]
                pts.extend([g[0:3] + r, g[0:3] - r, top + r, top - r])
        return float(max(np.linalg.norm(p) for p in pts)) * 1.0000001 + 1e-12


def _unit(name: str, key: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"walls.{name}.{key}: {v!r} is not a vector of 3 finite numbers")
    n = np.linalg.norm(a)
    if n == 0:
        raise ConfigError(f"walls.{name}.{key}: the zero vector has no direction; give a non-zero vector")
    return a / n


def _vec(name: str, key: str, v) -> np.ndarray:
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ConfigError(f"walls.{name}.{key}: {v!r} is not a vector of 3 finite numbers")
    return a


def _pos(name: str, key: str, v, allow_zero=False) -> float:
    v = float(v)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ConfigError(f"walls.{name}.{key}: {v!r} is not allowed; allowed: a finite length {'>=' if allow_zero else '>'} 0 m")
    return v


def _row(*parts) -> np.ndarray:
    r = np.zeros(GEO_WIDTH)
    flat = np.concatenate([np.atleast_1d(np.asarray(p, dtype=float)) for p in parts])
    r[: flat.size] = flat
    return r


def _wall(name, material, types, rows, motion=(), reference_point=(0.0, 0.0, 0.0)) -> Wall:
    return Wall(
        name, material, np.asarray(types, dtype=np.int64), np.vstack(rows), list(motion),
        tuple(map(float, reference_point)),
    )


def plane(name: str, material: str, point, normal, **kw) -> Wall:
    """Infinite one-sided plane; particles live on the side ``normal`` points to."""
    return _wall(name, material, [PLANE], [_row(_vec(name, "point", point), _unit(name, "normal", normal))], **kw)


def _in_plane_axis(name: str, normal: np.ndarray, u_axis) -> np.ndarray:
    u = _vec(name, "u_axis", u_axis)
    u = u - np.dot(u, normal) * normal
    if np.linalg.norm(u) < 1e-9:
        raise ConfigError(f"walls.{name}.u_axis: {list(u_axis)} is parallel to the normal; give an in-plane direction")
    return u / np.linalg.norm(u)


def rectangle(name: str, material: str, center, normal, u_axis, size, **kw) -> Wall:
    """Bounded two-sided rectangle of ``size`` = (a along u_axis, b along normal x u_axis) in m."""
    n = _unit(name, "normal", normal)
    u = _in_plane_axis(name, n, u_axis)
    a, b = (_pos(name, "size", s) for s in size)
    return _wall(name, material, [RECT], [_row(_vec(name, "center", center), n, u, 0.5 * a, 0.5 * b)], **kw)


def disc(name: str, material: str, center, normal, radius, **kw) -> Wall:
    """Two-sided disc."""
    return _wall(
        name, material, [DISC],
        [_row(_vec(name, "center", center), _unit(name, "normal", normal), _pos(name, "radius", radius))], **kw,
    )


def box(name: str, material: str, lower, upper, faces=BOX_FACES, **kw) -> Wall:
    """Axis-aligned box of rectangles (two-sided, so it holds particles inside or outside)."""
    lo, hi = _vec(name, "lower", lower), _vec(name, "upper", upper)
    if np.any(hi <= lo):
        raise ConfigError(f"walls.{name}: upper {list(hi)} must exceed lower {list(lo)} on every axis")
    bad = [f for f in faces if f not in BOX_FACES]
    if bad or not faces:
        raise ConfigError(f"walls.{name}.faces: {list(faces)} is not allowed; allowed: a non-empty subset of {list(BOX_FACES)}")
    c = 0.5 * (lo + hi)
    size = hi - lo
    rows = []
    for f in faces:
        axis = "xyz".index(f[0])
        p = c.copy()
        p[axis] = lo[axis] if f.endswith("min") else hi[axis]
        n = np.zeros(3)
        n[axis] = 1.0
        u = np.zeros(3)
        u[(axis + 1) % 3] = 1.0
        v_axis = (axis + 2) % 3
        rows.append(_row(p, n, u, 0.5 * size[(axis + 1) % 3], 0.5 * size[v_axis]))
    return _wall(name, material, [RECT] * len(rows), rows, **kw)


def cylinder(name: str, material: str, base_center, axis, radius, height, bottom=False, **kw) -> Wall:
    """Cylinder shell (two-sided), optionally closed by a disc at the base."""
    a = _unit(name, "axis", axis)
    p0 = _vec(name, "base_center", base_center)
    r = _pos(name, "radius", radius)
    types, rows = [FRUSTUM], [_row(p0, a, _pos(name, "height", height), r, r)]
    if bottom:
        types.append(DISC)
        rows.append(_row(p0, a, r))
    return _wall(name, material, types, rows, **kw)


def cone(name: str, material: str, base_center, axis, height, radius_bottom, radius_top, **kw) -> Wall:
    """Truncated cone shell (a funnel: radius_bottom is the outlet), two-sided."""
    rb = _pos(name, "radius_bottom", radius_bottom, allow_zero=True)
    rt = _pos(name, "radius_top", radius_top, allow_zero=True)
    if rb == 0 and rt == 0:
        raise ConfigError(f"walls.{name}: radius_bottom and radius_top cannot both be 0")
    return _wall(
        name, material, [FRUSTUM],
        [_row(_vec(name, "base_center", base_center), _unit(name, "axis", axis), _pos(name, "height", height), rb, rt)],
        **kw,
    )


def mesh(name: str, material: str, triangles: np.ndarray, **kw) -> Wall:
    """Triangle mesh (n, 3, 3) in m, two-sided."""
    tri = np.asarray(triangles, dtype=float)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3) or tri.shape[0] == 0:
        raise ConfigError(f"walls.{name}: a mesh needs an (n, 3, 3) array of triangles, got shape {tri.shape}")
    rows = np.zeros((tri.shape[0], GEO_WIDTH))
    rows[:, :9] = tri.reshape(-1, 9)
    return _wall(name, material, [TRIANGLE] * tri.shape[0], [rows], **kw)
