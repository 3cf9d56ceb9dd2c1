"""Rigid multi-sphere particle templates ("clumps"), their mass properties and mixtures.

A template is a set of spheres (centres ``offsets`` (n, 3) m and ``radii`` (n,) m) rigidly joined.
Its solid is the UNION of the spheres: where spheres overlap, the overlap is counted once.
`mass_properties` gives the volume, mass, centre of mass, inertia tensor and the body frame the
engine stores (principal axes, so the inertia is diagonal and the sphere offsets are expressed
relative to the centre of mass in that frame).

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

Paper templates (Song et al. 2021; EDEM library shapes "dual sphere", "square four", "straight
four"; see `PAPER_TEMPLATE_LAYOUTS`): the paper gives the sphere radii and the arrangement but not
the centre spacings. We ASSUME neighbouring centres are one sphere radius apart (spheres overlap by
half a diameter). Reasons: it is a common choice for EDEM soil clumps (not checked against
the geometry of EDEM's own library templates, which we do not have); it keeps the neck between
spheres at 0.87 r (a groove only 0.13 r deep, so grooves do not interlock artificially) while
still giving clearly non-spherical shapes (aspect ratios 1.5 for the dual sphere, 2.5 for the
straight four); and next-but-one spheres in a line then just touch, so the mass properties of two
of the three shapes are exact. The spacing is a parameter of
`builtin_template` (``spacing_ratio``) so its effect can be tested.

Mixtures
--------
`Mixture` chooses the template of the next inserted particle so that the inserted MASS fractions
follow target fractions (the paper mixes its three shapes; it does not give the fractions).
"""

from __future__ import annotations

import difflib
import functools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from core.errors import ConfigError

logger = logging.getLogger(__name__)

#: Default resolution of the (y, z) grid of the triple-overlap remainder: cells per sphere radius.
DEFAULT_GRID_PER_RADIUS = 200

#: Columns processed at once by the grid integration (bounds memory to a few MB per sphere).
_CHUNK_COLUMNS = 1 << 16


# --------------------------------------------------------------------------------------------
# Templates
# --------------------------------------------------------------------------------------------


def _as_readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=np.float64, copy=True, order="C")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ClumpTemplate:
    """A rigid multi-sphere particle shape.

    Parameters
    ----------
    name : str
        Template name (used in messages, configs and reports).
    offsets : np.ndarray, shape (n, 3)
        Sphere centres (m), in any frame; `mass_properties` finds the body frame.
    radii : np.ndarray, shape (n,)
        Sphere radii (m), positive and finite.

    Notes
    -----
    The arrays are copied and made read-only, so a template is immutable and hashable (by name
    and contents). A sphere lying entirely inside another is allowed (it changes nothing in the
    solid) but logged as a warning, since it is usually a mistake.
    """

    name: str
    offsets: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(
                f"clump template name {self.name!r} is not allowed: give a non-empty string"
            )
        where = f"clump template {self.name!r}"
        try:
            offsets = np.asarray(self.offsets, dtype=np.float64)
            radii = np.asarray(self.radii, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"{where}: offsets and radii must be numeric arrays (m); got offsets="
                f"{self.offsets!r}, radii={self.radii!r} ({exc})"
            ) from None
        if radii.ndim == 0:
            radii = radii.reshape(1)
        if offsets.ndim == 1 and offsets.shape[0] == 3:
            offsets = offsets.reshape(1, 3)
        if offsets.ndim != 2 or offsets.shape[1] != 3:
            raise ConfigError(
                f"{where}: offsets must have shape (n, 3) (sphere centres in m); got shape "
                f"{offsets.shape}. Give one [x, y, z] row per sphere."
            )
        if radii.ndim != 1:
            raise ConfigError(
                f"{where}: radii must have shape (n,) (m); got shape {radii.shape}"
            )
        n = offsets.shape[0]
        if n < 1:
            raise ConfigError(f"{where}: a template needs at least one sphere; got none")
        if radii.shape[0] != n:
            raise ConfigError(
                f"{where}: {n} sphere offsets but {radii.shape[0]} radii; give one radius per "
                f"sphere"
            )
        for i in range(n):
            if not np.all(np.isfinite(offsets[i])):
                raise ConfigError(
                    f"{where}: offsets[{i}] = {offsets[i].tolist()} is not finite; give finite "
                    f"coordinates in m"
                )
            if not (math.isfinite(radii[i]) and radii[i] > 0.0):
                raise ConfigError(
                    f"{where}: radii[{i}] = {radii[i]!r} is not allowed; radii must be positive "
                    f"and finite (m)"
                )
        object.__setattr__(self, "offsets", _as_readonly(offsets))
        object.__setattr__(self, "radii", _as_readonly(radii))
        for i, j in _contained_pairs(self.offsets, self.radii):
            logger.warning(
                "clump template %r: sphere %d (r=%.4g m) lies entirely inside sphere %d "
                "(r=%.4g m); it adds nothing to the solid or to contacts",
                self.name, i, float(self.radii[i]), j, float(self.radii[j]),
            )

    # -- construction helpers ---------------------------------------------------------------

    @classmethod
    def sphere(cls, name: str, radius: float) -> "ClumpTemplate":
        """A one-sphere template of ``radius`` (m) centred at the origin."""
        return cls(name, np.zeros((1, 3)), np.array([radius], dtype=np.float64))

    def transformed(
        self,
        rotation: np.ndarray | None = None,
        translation: np.ndarray | None = None,
        name: str | None = None,
    ) -> "ClumpTemplate":
        """The same shape moved rigidly: ``offsets' = offsets @ rotation.T + translation``.

        Parameters
        ----------
        rotation : np.ndarray, shape (3, 3), optional
            Proper rotation matrix (orthonormal, det +1). Default identity.
        translation : np.ndarray, shape (3,), optional
            Shift (m). Default zero.
        name : str, optional
            Name of the new template (default: this one's).
        """
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        shift = np.zeros(3) if translation is None else np.asarray(translation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-10) or (
            np.linalg.det(rot) < 0.0
        ):
            raise ConfigError(
                f"clump template {self.name!r}: rotation must be a proper 3x3 rotation matrix "
                f"(orthonormal, det +1); got {rot.tolist()}"
            )
        if shift.shape != (3,) or not np.all(np.isfinite(shift)):
            raise ConfigError(
                f"clump template {self.name!r}: translation must be 3 finite numbers (m); got "
                f"{shift.tolist()}"
            )
        return ClumpTemplate(
            self.name if name is None else name, self.offsets @ rot.T + shift, self.radii
        )

    # -- identity ---------------------------------------------------------------------------

    @property
    def n_spheres(self) -> int:
        """Number of spheres."""
        return int(self.radii.shape[0])

    def _key(self) -> tuple[str, bytes, bytes]:
        return (self.name, self.offsets.tobytes(), self.radii.tobytes())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ClumpTemplate):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (
            f"ClumpTemplate(name={self.name!r}, offsets={self.offsets.tolist()}, "
            f"radii={self.radii.tolist()})"
        )


def _contained_pairs(offsets: np.ndarray, radii: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (i, j) with sphere i entirely inside sphere j (identical spheres: the later one)."""
    out = []
    n = radii.shape[0]
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = float(np.linalg.norm(offsets[i] - offsets[j]))
            if d + radii[i] <= radii[j] and (radii[i] < radii[j] or i > j):
                out.append((i, j))
                break
    return out


# --------------------------------------------------------------------------------------------
# Mass properties
# --------------------------------------------------------------------------------------------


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
    com = _as_readonly(origin + com_local)
    return vol, com, _as_readonly(central), method, columns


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
        inertia=_as_readonly(inertia),
        principal_moments=_as_readonly(moments),
        principal_axes=_as_readonly(axes),
        body_offsets=_as_readonly(body),
        radii=template.radii,
        min_radius=float(template.radii.min()),
        bounding_radius=bounding,
        equivalent_radius=float((3.0 * vol / (4.0 * math.pi)) ** (1.0 / 3.0)),
        method=method,
        grid_columns=int(columns),
    )


# --------------------------------------------------------------------------------------------
# The paper's templates
# --------------------------------------------------------------------------------------------

#: Layout of the paper's templates: sphere radius (m), centres in units of (spacing_ratio * r).
#: The paper (Song et al. 2021) gives the radii and arrangement only; the spacing
#: (neighbouring centres 1 r apart by default) is our assumption, see the module docstring.
PAPER_TEMPLATE_LAYOUTS: dict[str, dict[str, object]] = {
    "dual_sphere": {
        "radius": 3.0e-3,
        "centres": ((-0.5, 0.0, 0.0), (0.5, 0.0, 0.0)),
        "description": "2 spheres r = 3 mm in a line along x",
    },
    "square_four": {
        "radius": 3.0e-3,
        "centres": ((-0.5, -0.5, 0.0), (0.5, -0.5, 0.0), (0.5, 0.5, 0.0), (-0.5, 0.5, 0.0)),
        "description": "4 spheres r = 3 mm at the corners of a square in the x-y plane",
    },
    "straight_four": {
        "radius": 2.0e-3,
        "centres": ((-1.5, 0.0, 0.0), (-0.5, 0.0, 0.0), (0.5, 0.0, 0.0), (1.5, 0.0, 0.0)),
        "description": "4 spheres r = 2 mm in a straight line along x",
    },
}

#: Names accepted by `builtin_template`.
BUILTIN_TEMPLATES: tuple[str, ...] = tuple(PAPER_TEMPLATE_LAYOUTS)

#: Default neighbouring-centre spacing of the paper templates, in sphere radii (assumed).
DEFAULT_SPACING_RATIO = 1.0


def builtin_template(name: str, spacing_ratio: float = DEFAULT_SPACING_RATIO) -> ClumpTemplate:
    """One of the paper's particle templates.

    Parameters
    ----------
    name : str
        One of `BUILTIN_TEMPLATES`: ``"dual_sphere"`` (2 spheres r = 3 mm in a line),
        ``"square_four"`` (4 spheres r = 3 mm at the corners of a square), ``"straight_four"``
        (4 spheres r = 2 mm in a line). The centre of the sphere centres is the origin.
    spacing_ratio : float, optional
        Distance between neighbouring sphere centres divided by the radius, in (0, 2]. Default 1.0
        (assumed; the paper does not give it): spheres overlap by half a diameter.

    Raises
    ------
    ConfigError
        Unknown name (the message lists the valid ones and suggests the closest), or a bad
        ``spacing_ratio``.
    """
    if name not in PAPER_TEMPLATE_LAYOUTS:
        close = difflib.get_close_matches(str(name), BUILTIN_TEMPLATES, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"particle template {name!r} is unknown; the built-in templates are "
            f"{', '.join(BUILTIN_TEMPLATES)}.{hint}"
        )
    try:
        ratio = float(spacing_ratio)
    except (TypeError, ValueError):
        ratio = float("nan")
    if not (math.isfinite(ratio) and 0.0 < ratio <= 2.0):
        raise ConfigError(
            f"particle template {name!r}: spacing_ratio = {spacing_ratio!r} is not allowed; give "
            f"a number in (0, 2] (centre spacing / radius; 2 = touching spheres; default "
            f"{DEFAULT_SPACING_RATIO})"
        )
    layout = PAPER_TEMPLATE_LAYOUTS[name]
    radius = float(layout["radius"])  # type: ignore[arg-type]
    centres = np.array(layout["centres"], dtype=np.float64) * (ratio * radius)
    return ClumpTemplate(name, centres, np.full(centres.shape[0], radius))


# --------------------------------------------------------------------------------------------
# Mixtures
# --------------------------------------------------------------------------------------------


class Mixture:
    """Deterministic choice of template per inserted particle to follow target MASS fractions.

    Rule: the next template is the one with the largest mass deficit after its own insertion,
    measured in particles of that template,
    ``(f_k * (M + m_k) - M_k) / m_k`` with f_k the target mass fraction, m_k the particle mass,
    M_k the mass inserted so far of template k and M the total; ties go to the first in order;
    templates with f_k = 0 are never chosen. In randomised trials (2-6 templates, masses spread
    over a factor 400) the realised ``|M_k - f_k M|`` stayed below the largest particle mass after
    every insertion.

    Parameters
    ----------
    fractions : Mapping[str, float]
        ``{template_name: target mass fraction}``; each >= 0, summing to 1 within 1e-6. The order
        of the mapping is the template index order.
    masses : Mapping[str, float] or Sequence[float]
        Mass of one particle of each template (kg), positive; a mapping with the same names, or a
        sequence in the order of ``fractions``.

    Notes
    -----
    `next_index` does not change the state; call `record` once the insertion succeeded, so a
    failed insertion (no room) is simply not recorded and the same template is proposed again.
    """

    def __init__(
        self, fractions: Mapping[str, float], masses: Mapping[str, float] | Sequence[float]
    ) -> None:
        if not isinstance(fractions, Mapping) or len(fractions) == 0:
            raise ConfigError(
                f"mixture fractions = {fractions!r} is not allowed; give a mapping "
                f"{{template_name: mass_fraction}} with at least one entry"
            )
        self.names: tuple[str, ...] = tuple(str(k) for k in fractions)
        fr = []
        for k, v in fractions.items():
            try:
                f = float(v)
            except (TypeError, ValueError):
                f = float("nan")
            if not (math.isfinite(f) and f >= 0.0):
                raise ConfigError(
                    f"mixture fraction of {k!r} = {v!r} is not allowed; mass fractions must be "
                    f"finite and >= 0. Got fractions {dict(fractions)}"
                )
            fr.append(f)
        total = math.fsum(fr)
        if abs(total - 1.0) > 1e-6:
            raise ConfigError(
                f"mixture mass fractions {dict(fractions)} sum to {total!r}; they must sum to 1 "
                f"(within 1e-6). Rescale them, e.g. divide each by {total!r}"
            )
        if isinstance(masses, Mapping):
            missing = [n for n in self.names if n not in masses]
            extra = [n for n in masses if n not in fractions]
            if missing or extra:
                raise ConfigError(
                    f"mixture masses must name the same templates as the fractions "
                    f"{list(self.names)}; missing {missing}, unknown {extra}"
                )
            raw = [masses[n] for n in self.names]
        else:
            raw = list(masses)
            if len(raw) != len(self.names):
                raise ConfigError(
                    f"mixture: {len(raw)} particle masses for {len(self.names)} templates "
                    f"{list(self.names)}; give one mass (kg) per template"
                )
        ms = []
        for n, v in zip(self.names, raw):
            try:
                m = float(v)
            except (TypeError, ValueError):
                m = float("nan")
            if not (math.isfinite(m) and m > 0.0):
                raise ConfigError(
                    f"mixture: particle mass of {n!r} = {v!r} is not allowed; give a positive "
                    f"finite mass in kg"
                )
            ms.append(m)
        self._fractions = np.array(fr) / total
        self._masses = np.array(ms)
        self._counts = np.zeros(len(self.names), dtype=np.int64)

    @classmethod
    def from_templates(
        cls,
        fractions: Mapping[str, float],
        density: float,
        templates: Mapping[str, ClumpTemplate] | None = None,
    ) -> "Mixture":
        """A mixture whose particle masses come from `mass_properties` at ``density`` (kg/m3).

        Names not in ``templates`` are looked up with `builtin_template`.
        """
        templates = {} if templates is None else templates
        masses = {}
        for n in fractions:
            tpl = templates[n] if n in templates else builtin_template(n)
            masses[n] = mass_properties(tpl, density).mass
        return cls(fractions, masses)

    @property
    def fractions(self) -> np.ndarray:
        """Target mass fractions, shape (k,)."""
        return self._fractions.copy()

    @property
    def masses(self) -> np.ndarray:
        """Particle mass of each template, shape (k,) (kg)."""
        return self._masses.copy()

    @property
    def counts(self) -> np.ndarray:
        """Recorded insertions per template, shape (k,)."""
        return self._counts.copy()

    @property
    def inserted_mass(self) -> float:
        """Total recorded mass (kg)."""
        return float(self._counts @ self._masses)

    def next_index(self) -> int:
        """Index (into `names`) of the template the next particle should get; state unchanged."""
        per = self._counts * self._masses
        total = per.sum()
        deficit = (self._fractions * (total + self._masses) - per) / self._masses
        deficit = np.where(self._fractions > 0.0, deficit, -np.inf)
        return int(np.argmax(deficit))  # first maximum: ties go to the first in order

    def record(self, index: int) -> None:
        """Record one successful insertion of template ``index``."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not (
            0 <= index < len(self.names)
        ):
            raise ConfigError(
                f"mixture: template index {index!r} is not allowed; give an integer in "
                f"[0, {len(self.names) - 1}] (templates {list(self.names)})"
            )
        self._counts[int(index)] += 1

    def record_many(self, indices) -> None:
        """Record a successful insertion of each template in ``indices`` (n,) int."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= len(self.names)):
            raise ConfigError(
                f"mixture: template indices {idx.min()}..{idx.max()} are not allowed; give integers in "
                f"[0, {len(self.names) - 1}] (templates {list(self.names)})"
            )
        self._counts += np.bincount(idx, minlength=len(self.names))

    def mass_fractions(self) -> np.ndarray:
        """Realised mass fractions of the recorded insertions, shape (k,) (zeros if none)."""
        per = self._counts * self._masses
        total = per.sum()
        return per / total if total > 0 else np.zeros_like(per)

    def number_fractions(self) -> np.ndarray:
        """Number fractions equivalent to the target mass fractions, shape (k,).

        ``n_k = (f_k / m_k) / sum_j (f_j / m_j)``.
        """
        w = self._fractions / self._masses
        return w / w.sum()

    def __repr__(self) -> str:
        parts = ", ".join(f"{n}: {f:.4g}" for n, f in zip(self.names, self._fractions))
        return f"Mixture({{{parts}}}, inserted {int(self._counts.sum())} particles)"
