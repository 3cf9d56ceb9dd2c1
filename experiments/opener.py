"""A parametric furrow opener (tine) for a soil-bin draft-force test, as a closed triangle mesh.

Meshes are float64 arrays of shape ``(n, 3, 3)`` (triangle, vertex, xyz) in m, the format of
:mod:`dem.walls.stl`; :func:`dem.walls.primitives.mesh` turns one into a wall. Every mesh made here
is closed (each edge is shared by exactly two triangles, traversed in opposite directions) and its
triangles are ordered so that their right-handed normals point out of the solid.

Frame and geometry
------------------
Travel is along +x, z is up, the tool is centred on y = 0 and its tip (the lowest, leading point) is
at the origin; the tool extends backwards (x <= 0) and upwards (0 <= z <= ``height``).

* Shank: a plate ``shank_width`` thick (w, across travel, along y) with a horizontal chord
  ``shank_length`` (L, along x). Every horizontal section is the same polygon, shifted back by
  ``z / tan(rake)``: the leading face makes ``rake_angle_deg`` with the horizontal (90 = vertical
  blade; below 90 the top trails the tip and the face leans back under the soil it lifts, as on a
  chisel tine). The shank's volume is section area x height whatever the rake.
* Point: ``"flat"`` (rectangular section ``[-L, 0] x [-w/2, w/2]``) or ``"wedge"``: the front of
  the section is sharpened to a symmetric wedge, nose at (0, 0), each face at
  ``wedge_half_angle_deg`` (theta) to the travel direction, meeting the sides at
  ``x = -a, a = (w/2) / tan(theta)`` (``a < L`` is required). The wedge runs the full height and the
  angle is measured in the horizontal section, the plane in which the moving tool splits the soil;
  in the plane normal to a raked leading edge it is ``atan(tan(theta) / sin(rake))``.
* Wings (``wing_span`` > 0): a horizontal plate ``wing_thickness`` (t) thick at the bottom,
  ``0 <= z <= t``, spanning ``|y| <= wing_span / 2`` and ``-wing_length <= x <= 0``: its straight
  leading edge runs across the tip. The plate and the shank are merged into one solid (the plate
  also fills the shank's foot, the part of the shank below z = t, and the space between the wings
  behind it: a flat-fronted boot), so the wings add ``(wing_span * wing_length - section area) * t``
  to the volume. The plate must cover the foot: ``wing_length >= L + t / tan(rake)``.

Limits: the tool is a rigid polyhedron with sharp edges (no fillets, no curved shank, no swept
wings); the wedge point is blunted to the plate's flat front below z = t when there are wings.

:func:`frontal_area` gives the area the tool presents to the soil (its projection on the y-z plane
below the soil surface); :func:`place` moves a tool mesh to its working position.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.errors import ConfigError

__all__ = ["OpenerGeometry", "opener_mesh", "place", "frontal_area", "TOOL_KEY"]

TOOL_KEY = "experiments.draft.tool"  # dotted config path that error messages name
PLACE_KEY = "experiments.draft"
POINTS = ("flat", "wedge")
RAKE_MIN_DEG, RAKE_MAX_DEG = 30.0, 90.0
_SNAP_REL = 1e-9  # wing_length within this fraction of the minimum is snapped to it


def _real(key: str, value, allowed: str, fix: str) -> float:
    """``value`` as a float, or a ConfigError if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(f"{key}: {value!r} is not a number; allowed: {allowed}; fix: {fix}")
    v = float(value)
    if not math.isfinite(v):
        raise ConfigError(f"{key}: {value!r} is not a finite number; allowed: {allowed}; fix: {fix}")
    return v


def _require(ok: bool, key: str, value, allowed: str, fix: str) -> None:
    if not ok:
        raise ConfigError(f"{key}: {value!r} is not allowed; allowed: {allowed}; fix: {fix}")


def _cot(deg: float) -> float:
    """1 / tan(deg), exactly 0 at 90 degrees (so a vertical blade has exactly vertical faces)."""
    return 0.0 if deg == 90.0 else 1.0 / math.tan(math.radians(deg))


@dataclass(frozen=True)
class OpenerGeometry:
    """Dimensions of a furrow opener (m and degrees); validated on construction.

    Attributes
    ----------
    shank_width : float
        Thickness of the shank plate across the travel direction (y), > 0.
    shank_length : float
        Horizontal chord of the shank along the travel direction (x), > 0.
    height : float
        Total vertical extent of the tool (z), > 0.
    rake_angle_deg : float
        Angle of the leading face from the horizontal, 30 to 90 (90 = vertical blade).
    point : str
        ``"flat"`` or ``"wedge"`` (leading edge sharpened to a wedge, see the module docstring).
    wedge_half_angle_deg : float
        Half-angle of the wedge point in the horizontal section, in (0, 90) and large enough for the
        wedge to fit the chord: ``atan(shank_width / (2 shank_length))`` < angle. Used by "wedge".
    wing_span : float
        0 for no wings, else the tip-to-tip span of the wings (y), > ``shank_width``.
    wing_thickness : float
        Thickness (z) of the wing plate, > 0 and < ``height``. Used when ``wing_span`` > 0.
    wing_length : float
        Chord (x) of the wing plate, >= ``shank_length + wing_thickness / tan(rake)``. Used when
        ``wing_span`` > 0.

    Raises
    ------
    ConfigError
        A field that is not a finite number (or not a point name), out of its range, or
        inconsistent with the others; the message names ``experiments.draft.tool.<field>``.
    """

    shank_width: float = 0.02
    shank_length: float = 0.06
    height: float = 0.25
    rake_angle_deg: float = 90.0
    point: str = "flat"
    wedge_half_angle_deg: float = 30.0
    wing_span: float = 0.0
    wing_thickness: float = 0.004
    wing_length: float = 0.08

    def __post_init__(self):
        k = TOOL_KEY
        pos = "a length > 0 in m"
        for name, example in (("shank_width", 0.02), ("shank_length", 0.06), ("height", 0.25),
                              ("wing_thickness", 0.004), ("wing_length", 0.08)):
            v = _real(f"{k}.{name}", getattr(self, name), pos, f"give it in m, e.g. {example}")
            _require(v > 0.0, f"{k}.{name}", getattr(self, name), pos, f"give it in m, e.g. {example}")
            object.__setattr__(self, name, v)

        rake = _real(f"{k}.rake_angle_deg", self.rake_angle_deg,
                     f"{RAKE_MIN_DEG:g} to {RAKE_MAX_DEG:g} degrees", "e.g. 90 for a vertical blade")
        _require(RAKE_MIN_DEG <= rake <= RAKE_MAX_DEG, f"{k}.rake_angle_deg", self.rake_angle_deg,
                 f"{RAKE_MIN_DEG:g} to {RAKE_MAX_DEG:g} degrees from the horizontal (90 = vertical blade)",
                 f"set it between {RAKE_MIN_DEG:g} and {RAKE_MAX_DEG:g}")
        object.__setattr__(self, "rake_angle_deg", rake)

        _require(isinstance(self.point, str) and self.point in POINTS, f"{k}.point", self.point,
                 " or ".join(repr(p) for p in POINTS), "use 'flat' for a blunt plate, 'wedge' for a sharpened one")

        half = _real(f"{k}.wedge_half_angle_deg", self.wedge_half_angle_deg, "0 < angle < 90 degrees", "e.g. 30")
        _require(0.0 < half < 90.0, f"{k}.wedge_half_angle_deg", self.wedge_half_angle_deg,
                 "0 < angle < 90 degrees", "e.g. 30")
        object.__setattr__(self, "wedge_half_angle_deg", half)
        if self.point == "wedge":
            min_half = math.degrees(math.atan(0.5 * self.shank_width / self.shank_length))
            _require(self.nose_length < self.shank_length, f"{k}.wedge_half_angle_deg", half,
                     f"> {min_half:.6g} degrees for shank_width {self.shank_width:g} m and shank_length "
                     f"{self.shank_length:g} m (the wedge, {self.nose_length:.4g} m long, must be shorter than "
                     f"the chord)", "increase the angle or shank_length, or reduce shank_width")

        span = _real(f"{k}.wing_span", self.wing_span, "0 (no wings) or a span > shank_width in m", "e.g. 0 or 0.1")
        object.__setattr__(self, "wing_span", span)
        if span != 0.0:
            _require(span > self.shank_width, f"{k}.wing_span", self.wing_span,
                     f"0 (no wings) or a tip-to-tip span > shank_width ({self.shank_width:g} m)",
                     f"set 0 for no wings or e.g. {max(0.1, 3 * self.shank_width):g}")
            _require(self.wing_thickness < self.height, f"{k}.wing_thickness", self.wing_thickness,
                     f"< height ({self.height:g} m)", "use a thin plate, e.g. 0.004")
            need = self.shank_length + self.wing_thickness * _cot(rake)
            _require(self.wing_length >= need * (1.0 - _SNAP_REL), f"{k}.wing_length", self.wing_length,
                     f">= shank_length + wing_thickness / tan(rake_angle_deg) = {need:.6g} m (the wing plate "
                     f"must cover the foot of the shank)", f"set wing_length >= {need:.6g}")

    # ------------------------------------------------------------------------------------------
    @property
    def nose_length(self) -> float:
        """Length along x of the wedge point, (w/2) / tan(half-angle); 0 for a flat point (m)."""
        if self.point != "wedge":
            return 0.0
        return 0.5 * self.shank_width / math.tan(math.radians(self.wedge_half_angle_deg))

    @property
    def section_area(self) -> float:
        """Area of the shank's horizontal section (m^2)."""
        return self.shank_width * (self.shank_length - 0.5 * self.nose_length)

    @property
    def volume(self) -> float:
        """Volume of the tool (m^3), analytic."""
        v = self.section_area * self.height
        if self.wing_span > 0.0:
            v += (self.wing_span * self.wing_length - self.section_area) * self.wing_thickness
        return v


# ----------------------------------------------------------------------------------------------
# Mesh building: convex planar faces -> T-junctions resolved -> triangles
# ----------------------------------------------------------------------------------------------


class _Surface:
    """Convex planar polygonal faces on a shared vertex list, triangulated into a closed mesh."""

    def __init__(self, scale: float):
        self.grid = 1e-12 * scale  # vertices closer than this are the same vertex
        self.points: list[np.ndarray] = []
        self.index: dict[tuple, int] = {}
        self.faces: list[tuple[list[int], np.ndarray]] = []

    def vid(self, p) -> int:
        p = np.asarray(p, dtype=np.float64)
        key = tuple(np.round(p / self.grid).astype(np.int64).tolist())
        if key not in self.index:
            self.index[key] = len(self.points)
            self.points.append(p)
        return self.index[key]

    def face(self, pts, outward) -> None:
        """Add a convex face given by its corners in cyclic order; orient it along ``outward``."""
        ids = [self.vid(p) for p in pts]
        ids = [v for i, v in enumerate(ids) if v != ids[i - 1]]  # drop repeated corners (cyclic)
        if len(ids) < 3:
            return
        P = np.array([self.points[i] for i in ids])
        n = np.sum(np.cross(P, np.roll(P, -1, axis=0)), axis=0)  # Newell normal (2 x area)
        if np.linalg.norm(n) <= self.grid * 1e-3:
            return
        if np.dot(n, outward) < 0.0:
            ids.reverse()
            n = -n
        self.faces.append((ids, n / np.linalg.norm(n)))

    def triangles(self) -> np.ndarray:
        V = np.array(self.points)
        tol = 1e3 * self.grid
        tris: list[tuple[int, int, int]] = []
        for ids, n in self.faces:
            loop = self._with_t_junctions(V, ids, tol)
            P = V[loop]
            e_in = P - np.roll(P, 1, axis=0)
            e_out = np.roll(P, -1, axis=0) - P
            turn = np.cross(e_in, e_out) @ n
            size = np.linalg.norm(e_in, axis=1) * np.linalg.norm(e_out, axis=1)
            if np.any(turn < -1e-9 * size):
                raise AssertionError("opener mesh: a face is not convex (internal error)")
            if np.all(turn > 1e-9 * size):  # strictly convex: fan from a corner
                tris.extend((loop[0], loop[i], loop[i + 1]) for i in range(1, len(loop) - 1))
            else:  # collinear points on its edges: fan from the centroid, no zero-area triangles
                c = len(self.points)
                self.points.append(P.mean(axis=0))
                tris.extend((c, loop[i], loop[(i + 1) % len(loop)]) for i in range(len(loop)))
        V = np.array(self.points)
        return V[np.array(tris)]

    @staticmethod
    def _with_t_junctions(V: np.ndarray, ids: list[int], tol: float) -> list[int]:
        """The loop with every vertex that lies inside one of its edges inserted there."""
        out: list[int] = []
        for i, a in enumerate(ids):
            b = ids[(i + 1) % len(ids)]
            out.append(a)
            seg = V[b] - V[a]
            L2 = float(seg @ seg)
            t = (V - V[a]) @ seg / L2
            dist = np.linalg.norm(V - V[a] - t[:, None] * seg, axis=1)
            inner = np.flatnonzero((t > tol / math.sqrt(L2)) & (t < 1.0 - tol / math.sqrt(L2)) & (dist < tol))
            out.extend(int(k) for k in inner[np.argsort(t[inner])])
        return out


def opener_mesh(geom: OpenerGeometry) -> np.ndarray:
    """Closed, outward-oriented triangle mesh of a furrow opener, tip at the origin.

    Parameters
    ----------
    geom : OpenerGeometry
        Validated dimensions; see the module docstring for the frame and the shapes.

    Returns
    -------
    np.ndarray, shape (n, 3, 3), float64
        Triangles (triangle, vertex, xyz) in m, right-handed normals pointing outwards; no
        zero-area triangles. Accepted by :func:`dem.walls.primitives.mesh` and
        :func:`dem.walls.stl.write_stl`.
    """
    if not isinstance(geom, OpenerGeometry):
        raise ConfigError(f"{TOOL_KEY}: expected an OpenerGeometry, got {type(geom).__name__}; "
                          "fix: build one with OpenerGeometry(...)")
    w, L, h = geom.shank_width, geom.shank_length, geom.height
    hw, c, a = 0.5 * w, _cot(geom.rake_angle_deg), geom.nose_length
    # horizontal section at z = 0, counter-clockwise seen from above
    if geom.point == "wedge":
        section = [(0.0, 0.0), (-a, hw), (-L, hw), (-L, -hw), (-a, -hw)]
    else:
        section = [(0.0, -hw), (0.0, hw), (-L, hw), (-L, -hw)]
    wings = geom.wing_span > 0.0
    t = geom.wing_thickness if wings else 0.0

    def ring(z):
        return [(x - z * c, y, z) for x, y in section]

    lo, hi = ring(t), ring(h)
    surf = _Surface(scale=max(h, L + h * c, geom.wing_span, geom.wing_length if wings else 0.0))
    ns = len(section)
    for i in range(ns):  # shank side faces, from z = t (0 without wings) to the top
        j = (i + 1) % ns
        (x0, y0), (x1, y1) = section[i], section[j]
        surf.face([lo[i], lo[j], hi[j], hi[i]], (y1 - y0, x0 - x1, 0.0))
    surf.face(hi, (0.0, 0.0, 1.0))
    if not wings:
        surf.face(lo, (0.0, 0.0, -1.0))
        return surf.triangles()

    # wing plate [xb, 0] x [-S/2, S/2] x [0, t], merged with the shank above it
    s2 = 0.5 * geom.wing_span
    x_rear = lo[2][0]  # the shank's trailing face at z = t (same index for both sections)
    xb = -geom.wing_length
    if xb > x_rear - _SNAP_REL * L:
        xb = x_rear  # within the snap tolerance of the minimum: flush with the shank's trailing face
    surf.face([(xb, -s2, 0.0), (0.0, -s2, 0.0), (0.0, s2, 0.0), (xb, s2, 0.0)], (0.0, 0.0, -1.0))
    surf.face([(0.0, -s2, 0.0), (0.0, s2, 0.0), (0.0, s2, t), (0.0, -s2, t)], (1.0, 0.0, 0.0))
    surf.face([(xb, -s2, 0.0), (xb, s2, 0.0), (xb, s2, t), (xb, -s2, t)], (-1.0, 0.0, 0.0))
    surf.face([(xb, s2, 0.0), (0.0, s2, 0.0), (0.0, s2, t), (xb, s2, t)], (0.0, 1.0, 0.0))
    surf.face([(xb, -s2, 0.0), (0.0, -s2, 0.0), (0.0, -s2, t), (xb, -s2, t)], (0.0, -1.0, 0.0))
    # top of the plate (z = t) around the shank's section there, as convex pieces
    up = (0.0, 0.0, 1.0)
    surf.face([(xb, hw, t), (0.0, hw, t), (0.0, s2, t), (xb, s2, t)], up)
    surf.face([(xb, -s2, t), (0.0, -s2, t), (0.0, -hw, t), (xb, -hw, t)], up)
    surf.face([(xb, -hw, t), lo[3], lo[2], (xb, hw, t)], up)  # behind the shank (if any room)
    if geom.point == "wedge":  # in front of the wedge's two faces
        surf.face([lo[0], (0.0, 0.0, t), (0.0, hw, t), lo[1]], up)
        surf.face([lo[0], lo[4], (0.0, -hw, t), (0.0, 0.0, t)], up)
    else:  # in front of the leading face (zero width, so skipped, for a vertical blade)
        surf.face([lo[0], (0.0, -hw, t), (0.0, hw, t), lo[1]], up)
    return surf.triangles()


def place(tris: np.ndarray, depth: float, x0: float, y0: float = 0.0, surface_z: float = 0.0) -> np.ndarray:
    """Move a tool mesh to its working position: tip at ``(x0, y0, surface_z - depth)``.

    Parameters
    ----------
    tris : np.ndarray, shape (n, 3, 3)
        A tool mesh with its tip at the origin, as made by :func:`opener_mesh`.
    depth : float
        Working depth (m) of the tip below the soil surface, 0 <= depth <= the tool's height.
    x0, y0 : float
        Horizontal position of the tip (m).
    surface_z : float
        Height of the soil surface (m).

    Returns
    -------
    np.ndarray, shape (n, 3, 3), float64
        A translated copy.
    """
    tri = _as_mesh(tris, "place")
    d = _real(f"{PLACE_KEY}.depth", depth, "a depth >= 0 in m", "e.g. 0.1")
    height = float(tri[..., 2].max() - tri[..., 2].min())
    _require(0.0 <= d <= height, f"{PLACE_KEY}.depth", depth,
             f"0 <= depth <= the tool's height ({height:g} m)", "use a smaller depth or a taller tool")
    offset = np.array([
        _real(f"{PLACE_KEY}.x0", x0, "a finite position in m", "e.g. 0.1"),
        _real(f"{PLACE_KEY}.y0", y0, "a finite position in m", "e.g. 0.0"),
        _real(f"{PLACE_KEY}.surface_z", surface_z, "a finite height in m", "e.g. 0.0") - d,
    ])
    return tri + offset


def frontal_area(tris: np.ndarray, surface_z: float = 0.0) -> float:
    """Area of the tool's projection on the y-z plane below ``surface_z`` (m^2).

    This is the cross-section the tool pushes through the soil when it moves along x. For a tool
    placed with :func:`place` at depth d the soil surface is at ``surface_z``; for an unplaced mesh
    (tip at the origin) pass ``surface_z = d``. A plain blade of width w gives ``w * d``.

    Method and accuracy: exact up to floating-point rounding (relative error ~1e-12). The shadow is
    the union of the triangles' projections. Cut into strips at every y where a projected vertex
    lies, two projected edges cross, or an edge crosses the line z = surface_z, the length of the
    shadow's section at y is linear in y within each strip, so it is integrated exactly by its
    value at the strip's middle. Cost grows as (number of edges)^2: meant for tool meshes of up to a
    few thousand triangles. The mesh need not be closed.

    Parameters
    ----------
    tris : np.ndarray, shape (n, 3, 3)
        Triangles (m).
    surface_z : float
        Height of the soil surface (m); only the part of the tool below it counts.
    """
    tri = _as_mesh(tris, "frontal_area")
    zs = _real(f"{PLACE_KEY}.surface_z", surface_z, "a finite height in m", "e.g. 0.0")
    P = tri[:, :, 1:3]  # (n, 3, [y, z])
    span = float(np.ptp(P.reshape(-1, 2), axis=0).max()) or 1.0
    d1, d2 = P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]
    P = P[np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) > 1e-14 * span * span]  # edge-on: no area
    if P.shape[0] == 0 or zs <= P[..., 1].min():
        return 0.0
    A = P.reshape(-1, 2)
    B = np.roll(P, -1, axis=1).reshape(-1, 2)  # edge k: A[k] -> B[k]
    cuts = [A[:, 0]]
    dz = B[:, 1] - A[:, 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = (zs - A[:, 1]) / dz
        ok = (dz != 0.0) & (u > 0.0) & (u < 1.0)
        cuts.append(A[ok, 0] + u[ok] * (B[ok, 0] - A[ok, 0]))
    D = B - A  # pairwise proper crossings A_i + s D_i = A_j + r D_j, in blocks of rows i
    rows = max(1, 1_000_000 // A.shape[0])
    for i0 in range(0, A.shape[0], rows):
        Ai, Di = A[i0:i0 + rows, None, :], D[i0:i0 + rows, None, :]
        den = Di[..., 0] * D[None, :, 1] - Di[..., 1] * D[None, :, 0]
        W = A[None, :, :] - Ai
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (W[..., 0] * D[None, :, 1] - W[..., 1] * D[None, :, 0]) / den
            r = (W[..., 0] * Di[..., 1] - W[..., 1] * Di[..., 0]) / den
        hit = (np.abs(den) > 1e-14 * span * span) & (s > 0.0) & (s < 1.0) & (r > 0.0) & (r < 1.0)
        ii = np.nonzero(hit)[0]
        cuts.append(Ai[ii, 0, 0] + s[hit] * Di[ii, 0, 0])
    y = np.unique(np.concatenate(cuts))
    y = y[np.concatenate(([True], np.diff(y) > 1e-12 * span))]
    if y.size < 2:
        return 0.0
    mid = 0.5 * (y[:-1] + y[1:])
    ya, za = P[:, :, 0], P[:, :, 1]
    yb, zb = np.roll(ya, -1, axis=1), np.roll(za, -1, axis=1)
    zfloor = float(za.min())
    total = 0.0
    step = max(1, 2_000_000 // (3 * P.shape[0]))
    for k in range(0, mid.size, step):
        m = mid[k:k + step, None, None]  # (K, 1, 1) against (n, 3) edges
        cross = (ya - m) * (yb - m) < 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            zc = za + (m - ya) * (zb - za) / (yb - ya)
        lo = np.where(cross, zc, np.inf).min(axis=2)
        hi = np.minimum(np.where(cross, zc, -np.inf).max(axis=2), zs)
        empty = ~(lo < hi)
        lo[empty] = zfloor
        hi[empty] = zfloor
        order = np.argsort(lo, axis=1)
        lo = np.take_along_axis(lo, order, axis=1)
        hi = np.take_along_axis(hi, order, axis=1)
        prev = np.concatenate([np.full((lo.shape[0], 1), zfloor), np.maximum.accumulate(hi, axis=1)[:, :-1]], axis=1)
        length = np.clip(hi - np.maximum(lo, prev), 0.0, None).sum(axis=1)
        total += float(np.sum(length * np.diff(y)[k:k + step]))
    return total


def _as_mesh(tris, who: str) -> np.ndarray:
    tri = np.asarray(tris, dtype=np.float64)
    if tri.ndim != 3 or tri.shape[1:] != (3, 3) or tri.shape[0] == 0:
        raise ConfigError(f"{who}: triangles must be a non-empty (n, 3, 3) array, got shape {tri.shape}; "
                          "fix: pass the output of opener_mesh or read_stl")
    if not np.all(np.isfinite(tri)):
        raise ConfigError(f"{who}: triangles contain non-finite coordinates; fix: repair the mesh")
    return tri
