"""Mass properties of a clump template: volume, mass, centre of mass, inertia and body frame.

The solid of a template is the UNION of its spheres (an overlap counted once). `mass_properties`
gives what the engine stores: the principal axes (so the inertia is diagonal) and the sphere
offsets relative to the centre of mass in that frame.

Integration method
------------------
Volume, first moments ``int p dV`` and second moments ``int p p^T dV`` of the union are found by
inclusion-exclusion, truncated after pairs, plus a numerical remainder:

1. every sphere, exactly (``V = 4/3 pi r^3``, ``int q q^T dV = V r^2/5 I`` about its centre);
2. minus every overlapping pair's intersection ("lens"), exactly: a lens is two spherical caps
   back to back, and a cap's volume and moments along and across its axis are polynomials in
   the cap's plane position (closed forms in `_cap_moments`). A sphere inside another gives a lens
   equal to the smaller sphere;
3. plus the remainder from points that lie in three or more spheres. It is zero, and the result is
   exact, when the overlap graph has no triangle (no three spheres pairwise overlap): this holds
   for a single sphere, for spheres that do not overlap, and for the paper's ``dual_sphere`` and
   ``straight_four`` (next-but-one neighbours only touch). Otherwise (``square_four``) the
   remainder is integrated numerically: along x exactly, column by column (in each (y, z) column the
   spheres' chords are 1-D intervals; their union is found by sorting and a running maximum, and
   the union's length and its first and second x-moments are exact), and over (y, z) by the
   midpoint rule on a square grid of cell size ``min_radius / grid_per_radius`` (default 200)
   that covers only the bounding box of the triple overlaps. The integrand is
   ``union - sum(single chords) + sum(pair overlaps)``, non-zero only where three or more chords
   overlap, so only that small region's discretisation error remains.

Measured accuracy (tests/dem/test_templates.py): for ``square_four`` the default grid (200 x 400 =
80 000 columns, about 50 ms uncached) differs from a grid 8 times finer by 8e-7 relative in volume
and 2e-7 to 5e-7 in the principal moments (the error falls as h^2 in this aligned case); its two
in-plane moments, equal by symmetry, agree to 6e-8 (the x-columns break the x/y symmetry). For
three mutually overlapping coaxial spheres in a general orientation, against a 1-D quadrature
reference, the error fluctuates between 1e-9 and 5e-6 for 150 to 1200 cells per radius (grid
points against curved edges). The three paper shapes agree with 2e6-point Monte Carlo to its
statistical error (0.1-0.2 %). The exact cases match the analytic single-sphere, parallel-axis and
two-sphere lens results to rounding (1e-12).
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass, field

import numpy as np

from core.errors import ConfigError
from dem.templates import ClumpTemplate, readonly_copy

logger = logging.getLogger(__name__)

#: Default resolution of the (y, z) grid of the triple-overlap remainder: cells per sphere radius.
DEFAULT_GRID_PER_RADIUS = 200

#: Columns processed at once by the grid integration (bounds memory to a few MB per sphere).
_CHUNK_COLUMNS = 1 << 16


@dataclass(frozen=True, eq=False)
class MassProperties:
    """Mass properties of a clump template at a given density.

    Attributes
    ----------
    template_name : str
        Name of the template.
    density : float
        Solid density (kg/m3).
    volume : float
        Volume of the union of the spheres (m3).
    mass : float
        ``density * volume`` (kg).
    com : np.ndarray, shape (3,)
        Centre of mass in the template frame (m).
    inertia : np.ndarray, shape (3, 3)
        Inertia tensor about the centre of mass, in the template frame (kg m2).
    principal_moments : np.ndarray, shape (3,)
        Eigenvalues of `inertia`, ascending (kg m2).
    principal_axes : np.ndarray, shape (3, 3)
        Columns are the principal axes in the template frame (orthonormal, det +1), in the order of
        `principal_moments`. A template-frame vector v has body-frame coordinates
        ``principal_axes.T @ v``.
    body_offsets : np.ndarray, shape (n, 3)
        Sphere centres relative to the centre of mass, in the body (principal-axes) frame (m).
    radii : np.ndarray, shape (n,)
        Sphere radii (m).
    min_radius : float
        Smallest sphere radius (m) (sets the Rayleigh time step).
    bounding_radius : float
        ``max(|body_offsets| + radii)`` (m): radius of the sphere about the COM enclosing the clump.
    equivalent_radius : float
        Volume-equivalent sphere radius ``(3 V / (4 pi))^(1/3)`` (m).
    method : str
        ``"exact"`` (closed forms only) or ``"grid"`` (closed forms plus a numerical remainder).
    grid_columns : int
        Number of (y, z) columns of the numerical remainder (0 when exact).
    """

    template_name: str
    density: float
    volume: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    body_offsets: np.ndarray
    radii: np.ndarray
    min_radius: float
    bounding_radius: float
    equivalent_radius: float
    method: str
    grid_columns: int = field(default=0)

    @property
    def body_inertia(self) -> np.ndarray:
        """Inertia tensor in the body frame, shape (3, 3) (kg m2): ``diag(principal_moments)``."""
        return np.diag(self.principal_moments)


def _cap_moments(r: float, a: float) -> tuple[float, float, float, float]:
    """Moments of the spherical cap ``{q : |q| <= r, q.u >= a}`` about the sphere centre.

    With x = q.u along the cap axis and A(x) = pi (r^2 - x^2) the cross-section:
    V = int A dx, M1 = int x A dx, Mxx = int x^2 A dx (along the axis) and
    Myy = int (pi/4)(r^2 - x^2)^2 dx (about one perpendicular direction, per disc
    ``int y^2 dA = pi rho^4 / 4``), all from x = a to r.

    Returns
    -------
    (V, M1, Mxx, Myy) : volumes in m3, m4, m5, m5.
    """
    a = min(max(a, -r), r)
    r2 = r * r

    def prim(x: float) -> tuple[float, float, float, float]:
        x2 = x * x
        return (
            r2 * x - x2 * x / 3.0,
            r2 * x2 / 2.0 - x2 * x2 / 4.0,
            r2 * x2 * x / 3.0 - x2 * x2 * x / 5.0,
            0.25 * (r2 * r2 * x - 2.0 * r2 * x2 * x / 3.0 + x2 * x2 * x / 5.0),
        )

    top, bot = prim(r), prim(a)
    return tuple(math.pi * (t - b) for t, b in zip(top, bot))  # type: ignore[return-value]


def _axial_moments(
    c: np.ndarray, u: np.ndarray, v: float, m1: float, mxx: float, myy: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, ``int p dV`` (3,) and ``int p p^T dV`` (3, 3) of an axisymmetric body.

    The body's moments about point ``c`` along unit axis ``u`` are (v, m1, mxx, myy) as returned by
    `_cap_moments`.
    """
    uu = np.outer(u, u)
    s1 = v * c + m1 * u
    s2_local = mxx * uu + myy * (np.eye(3) - uu)
    s2 = v * np.outer(c, c) + m1 * (np.outer(c, u) + np.outer(u, c)) + s2_local
    return v, s1, s2


def _sphere_moments(c: np.ndarray, r: float) -> tuple[float, np.ndarray, np.ndarray]:
    v = 4.0 / 3.0 * math.pi * r**3
    return v, v * c, v * np.outer(c, c) + v * r * r / 5.0 * np.eye(3)


def _lens_moments(
    c1: np.ndarray, r1: float, c2: np.ndarray, r2: float
) -> tuple[float, np.ndarray, np.ndarray]:
    """Exact volume and moments of the intersection of two spheres (zero if they do not overlap)."""
    delta = c2 - c1
    d = float(np.linalg.norm(delta))
    if d >= r1 + r2:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    if d <= abs(r1 - r2):
        return _sphere_moments(c1, r1) if r1 <= r2 else _sphere_moments(c2, r2)
    u = delta / d
    a1 = (d * d + r1 * r1 - r2 * r2) / (2.0 * d)  # plane of the intersection circle, from c1
    v1, s1a, s2a = _axial_moments(c1, u, *_cap_moments(r1, a1))
    v2, s1b, s2b = _axial_moments(c2, -u, *_cap_moments(r2, d - a1))
    return v1 + v2, s1a + s1b, s2a + s2b


def _overlap_pairs(offsets: np.ndarray, radii: np.ndarray) -> list[tuple[int, int]]:
    n = radii.shape[0]
    out = []
    for i in range(n):
        for j in range(i + 1, n):
            if float(np.linalg.norm(offsets[i] - offsets[j])) < radii[i] + radii[j]:
                out.append((i, j))
    return out


def _triangles(n: int, pairs: list[tuple[int, int]]) -> list[tuple[int, int, int]]:
    adj = set(pairs)
    return [
        (i, j, k)
        for i in range(n)
        for j in range(i + 1, n)
        for k in range(j + 1, n)
        if (i, j) in adj and (i, k) in adj and (j, k) in adj
    ]


def _interval_moments(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Length, int x dx, int x^2 dx of intervals [a, b] (same shapes), summed over the last axis."""
    return (
        (b - a).sum(axis=-1),
        0.5 * (b * b - a * a).sum(axis=-1),
        ((b * b * b - a * a * a) / 3.0).sum(axis=-1),
    )


def _grid_remainder(
    offsets: np.ndarray,
    radii: np.ndarray,
    pairs: list[tuple[int, int]],
    triangles: list[tuple[int, int, int]],
    grid_per_radius: int,
) -> tuple[float, np.ndarray, np.ndarray, int]:
    """Volume and moments of ``union - sum(spheres) + sum(pair lenses)`` (see module docstring).

    Only spheres in at least one triangle of the overlap graph contribute (a point in three or
    more spheres lies only in such spheres), and only inside the (y, z) bounding box of the
    triangles' sphere-box intersections.
    """
    members = sorted({i for t in triangles for i in t})
    local = {g: k for k, g in enumerate(members)}
    c = offsets[members]
    r = radii[members]
    lpairs = [(local[i], local[j]) for i, j in pairs if i in local and j in local]

    lo = np.full(2, np.inf)
    hi = np.full(2, -np.inf)
    for t in triangles:
        idx = list(t)
        box_lo = np.max(offsets[idx, 1:] - radii[idx, None], axis=0)
        box_hi = np.min(offsets[idx, 1:] + radii[idx, None], axis=0)
        lo = np.minimum(lo, box_lo)
        hi = np.maximum(hi, box_hi)
    h = float(r.min()) / grid_per_radius
    ny = max(1, int(math.ceil((hi[0] - lo[0]) / h)))
    nz = max(1, int(math.ceil((hi[1] - lo[1]) / h)))
    # Centre the grid on the box so symmetric shapes are integrated symmetrically.
    y = lo[0] + 0.5 * ((hi[0] - lo[0]) - ny * h) + (np.arange(ny) + 0.5) * h
    z = lo[1] + 0.5 * ((hi[1] - lo[1]) - nz * h) + (np.arange(nz) + 0.5) * h
    yy, zz = (g.ravel() for g in np.meshgrid(y, z, indexing="ij"))
    below = float(np.min(c[:, 0] - r)) - 1.0  # where empty chords are parked (below all chords)

    vol = 0.0
    s1 = np.zeros(3)
    s2 = np.zeros((3, 3))
    for start in range(0, yy.shape[0], _CHUNK_COLUMNS):
        ys = yy[start:start + _CHUNK_COLUMNS]
        zs = zz[start:start + _CHUNK_COLUMNS]
        h2 = r * r - (ys[:, None] - c[None, :, 1]) ** 2 - (zs[:, None] - c[None, :, 2]) ** 2
        active = h2 > 0.0
        half = np.sqrt(np.where(active, h2, 0.0))
        s = np.where(active, c[None, :, 0] - half, below)
        e = np.where(active, c[None, :, 0] + half, below)

        # Union of the chords: sort by start; piece k is [max(s_k, M), max(e_k, M)] with M the
        # running maximum of the previous ends; pieces are disjoint and cover the union.
        order = np.argsort(s, axis=1, kind="stable")
        ss = np.take_along_axis(s, order, axis=1)
        es = np.take_along_axis(e, order, axis=1)
        run = np.maximum.accumulate(es, axis=1)
        prev = np.concatenate([np.full((ss.shape[0], 1), below), run[:, :-1]], axis=1)
        u0, u1, u2 = _interval_moments(np.maximum(ss, prev), np.maximum(es, prev))
        i0, i1, i2 = _interval_moments(s, e)
        c0, c1, c2 = u0 - i0, u1 - i1, u2 - i2
        if lpairs:
            pi_ = np.array([p[0] for p in lpairs])
            pj_ = np.array([p[1] for p in lpairs])
            plo = np.maximum(s[:, pi_], s[:, pj_])
            phi = np.maximum(np.minimum(e[:, pi_], e[:, pj_]), plo)
            p0, p1, p2 = _interval_moments(plo, phi)
            c0, c1, c2 = c0 + p0, c1 + p1, c2 + p2
        vol += c0.sum()
        s1 += (c1.sum(), (ys * c0).sum(), (zs * c0).sum())
        sxy = (ys * c1).sum()
        sxz = (zs * c1).sum()
        syz = (ys * zs * c0).sum()
        s2 += np.array(
            [
                [c2.sum(), sxy, sxz],
                [sxy, (ys * ys * c0).sum(), syz],
                [sxz, syz, (zs * zs * c0).sum()],
            ]
        )
    area = h * h
    return vol * area, s1 * area, s2 * area, ny * nz


@functools.lru_cache(maxsize=256)
def _geometry(
    key: tuple[str, bytes, bytes], grid_per_radius: int
) -> tuple[float, np.ndarray, np.ndarray, str, int]:
    """Volume (m3), COM (3,) (m), central ``int q q^T dV`` (3, 3) (m5), method, grid columns."""
    offsets = np.frombuffer(key[1], dtype=np.float64).reshape(-1, 3)
    radii = np.frombuffer(key[2], dtype=np.float64)
    origin = offsets.mean(axis=0)
    c = offsets - origin  # work near the origin to keep rounding small
    n = radii.shape[0]

    vol = 0.0
    s1 = np.zeros(3)
    s2 = np.zeros((3, 3))
    for i in range(n):
        v, m1, m2 = _sphere_moments(c[i], float(radii[i]))
        vol, s1, s2 = vol + v, s1 + m1, s2 + m2
    pairs = _overlap_pairs(c, radii)
    for i, j in pairs:
        v, m1, m2 = _lens_moments(c[i], float(radii[i]), c[j], float(radii[j]))
        vol, s1, s2 = vol - v, s1 - m1, s2 - m2
    triangles = _triangles(n, pairs)
    method, columns = "exact", 0
    if triangles:
        v, m1, m2, columns = _grid_remainder(c, radii, pairs, triangles, grid_per_radius)
        vol, s1, s2 = vol + v, s1 + m1, s2 + m2
        method = "grid"
    com_local = s1 / vol
    central = s2 - vol * np.outer(com_local, com_local)
    central = 0.5 * (central + central.T)
    com = readonly_copy(origin + com_local)
    return vol, com, readonly_copy(central), method, columns


def _principal_frame(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ascending principal moments and right-handed principal axes (columns) of a 3x3 tensor.

    Off-diagonal entries below 1e-13 of the trace are treated as zero, so a tensor that is
    diagonal up to rounding keeps the template's axes (chosen deterministically). Each axis is
    signed so its largest component is positive; the third is then flipped if needed for det +1.
    """
    tens = np.array(inertia, dtype=np.float64)
    scale = float(np.trace(tens))
    off = ~np.eye(3, dtype=bool)
    tens[off & (np.abs(tens) <= 1e-13 * scale)] = 0.0
    moments, axes = np.linalg.eigh(tens)
    for k in range(3):
        if axes[np.argmax(np.abs(axes[:, k])), k] < 0.0:
            axes[:, k] = -axes[:, k]
    if np.linalg.det(axes) < 0.0:
        axes[:, 2] = -axes[:, 2]
    return moments, axes


def mass_properties(
    template: ClumpTemplate,
    density: float,
    *,
    grid_per_radius: int = DEFAULT_GRID_PER_RADIUS,
) -> MassProperties:
    """Mass properties of a clump template (union of its spheres) at a solid density.

    Parameters
    ----------
    template : ClumpTemplate
        The shape.
    density : float
        Solid density (kg/m3), positive and finite.
    grid_per_radius : int, optional
        Resolution of the numerical remainder (cells per smallest sphere radius, >= 8); used only
        when three or more spheres pairwise overlap (see the module docstring). Default 200.

    Returns
    -------
    MassProperties
        Frozen; its arrays are read-only. The density-independent geometry is cached per template.

    Raises
    ------
    ConfigError
        If ``density`` or ``grid_per_radius`` is not allowed.
    """
    if not isinstance(template, ClumpTemplate):
        raise ConfigError(
            f"mass_properties: template must be a ClumpTemplate; got {type(template).__name__}"
        )
    try:
        rho = float(density)
    except (TypeError, ValueError):
        rho = float("nan")
    if not (math.isfinite(rho) and rho > 0.0):
        raise ConfigError(
            f"clump template {template.name!r}: density = {density!r} is not allowed; give a "
            f"positive finite solid density in kg/m3 (soil in the paper: 1250)"
        )
    if isinstance(grid_per_radius, bool) or not isinstance(grid_per_radius, (int, np.integer)) or (
        grid_per_radius < 8
    ):
        raise ConfigError(
            f"clump template {template.name!r}: grid_per_radius = {grid_per_radius!r} is not "
            f"allowed; give an integer >= 8 (default {DEFAULT_GRID_PER_RADIUS})"
        )
    vol, com, central, method, columns = _geometry(template._key(), int(grid_per_radius))
    second = rho * central
    inertia = np.trace(second) * np.eye(3) - second
    moments, axes = _principal_frame(inertia)
    body = (template.offsets - com) @ axes
    bounding = float(np.max(np.linalg.norm(body, axis=1) + template.radii))
    logger.debug(
        "mass properties of %r: V=%.6g m3, m=%.6g kg, moments=%s kg m2 (%s, %d columns)",
        template.name, vol, rho * vol, moments, method, columns,
    )
    return MassProperties(
        template_name=template.name,
        density=rho,
        volume=float(vol),
        mass=float(rho * vol),
        com=com,
        inertia=readonly_copy(inertia),
        principal_moments=readonly_copy(moments),
        principal_axes=readonly_copy(axes),
        body_offsets=readonly_copy(body),
        radii=template.radii,
        min_radius=float(template.radii.min()),
        bounding_radius=bounding,
        equivalent_radius=float((3.0 * vol / (4.0 * math.pi)) ** (1.0 / 3.0)),
        method=method,
        grid_columns=int(columns),
    )
