"""Angle of repose of a settled pile of spheres, read as a lab person reads it.

Procedure (`measure_repose`)
----------------------------
1. Spheres on the pile: those with centre ``z <= base_z_max`` (spheres still in the funnel above it
   are left out) and not wholly below the floor (``z + r >= floor_z``; spheres that fell off the
   plate). The pile height is ``H = max(z + r) - floor_z`` over those spheres.
2. Directions: ``n_directions`` (>= 4) vertical half-planes through the pile axis (the vertical
   line through ``axis_point``), ``360 / n_directions`` degrees apart, the first at azimuth
   ``first_direction_deg`` (0 = +x, 90 = +y).
3. Spheres of one direction: those whose centre lies within ``plane_half_width`` (default two
   median diameters) of the half-plane (on its side of the axis), *and* within +-45 degrees of it
   (the sector of one of 4 directions). The strip is what a lab person looks at (a
   vertical slice through the pile); the 45-degree clip only matters near the axis (within
   ``plane_half_width`` of it). It is not narrowed to the direction's own sector when more
   directions are read: on a pile of a few thousand spheres a narrower sector leaves too few
   spheres per bin, the bins' tops fall below the free surface and the angle with it (sparse test
   cone of 30 deg: -9.9 deg at 16 directions, -16.7 at 36, when the sector was +-180/n; -0.5 and
   -0.2 now), so near the axis a sphere may serve two directions. More directions then read the
   same mean angle with less scatter (fast-preset 200 g piles, 8 seeds: sd 1.81 deg at 4
   directions, 1.09 at 16). The horizontal coordinate
   of a sphere is its true distance from the axis, ``rho = hypot(dx, dy)`` (not its projection on
   the half-plane): the free surface of a pile is a function of the distance from the axis, and a
   projection would lower spheres off the plane and bend the profile near the axis.
4. Free-surface profile: radial bins of ``bin_width`` (default one median diameter); the surface
   height of a bin is the largest ``z + r`` of its spheres, plotted at the bin centre.
5. The flank: the *continuous* run of bins from the outermost bin higher than
   ``floor_z + fit_hi * H`` outwards, over consecutive non-empty bins, down to the last bin at or
   above ``floor_z + fit_lo * H`` (the toe). Simply taking every bin whose height lies in the
   window is not robust on real DEM piles: the pile has a flat top about the size of the funnel
   outlet, its few-sphere bins near the axis can dip below ``fit_hi * H`` and drag the fit flat, and
   single spheres scattered beyond the toe would pull it too. (The same rule as
   `tools/liggghts_pile_compare.py` `measure_pile`, which works on real DEM piles.)
6. A least-squares line ``z = slope * rho + intercept`` through those bins; the angle is
   ``atan(-slope)`` in degrees.

A direction with fewer than ``MIN_FLANK_BINS`` flank bins gives NaN and an entry in ``warnings``;
if no direction gives an angle, or the pile is not a pile (no spheres, height below
``MIN_HEIGHT_DIAMETERS`` median diameters), `measure_repose` raises ValueError saying why.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from core.figures import pyplot, save_png

MIN_FLANK_BINS = 3
MIN_HEIGHT_DIAMETERS = 3.0


@dataclass(frozen=True, eq=False)
class DirectionResult:
    """The read-out in one vertical half-plane.

    ``profile_r`` / ``profile_z``: the free-surface profile (bin centre distance from the axis, m;
    surface height ``max(z + r)``, m, absolute, same frame as the input); ``fitted``: which profile
    points are the flank that was fitted. ``slope``/``intercept``: the flank line
    ``z = slope * rho + intercept`` (absolute z); ``r_min``/``r_max``: the rho range it was fitted
    over. Angle and line are NaN when the direction had too few flank bins.
    """

    azimuth_deg: float
    angle_deg: float
    slope: float
    intercept: float
    r_min: float
    r_max: float
    n_bins_fitted: int
    n_spheres: int
    profile_r: np.ndarray = field(repr=False)
    profile_z: np.ndarray = field(repr=False)
    fitted: np.ndarray = field(repr=False)

    @property
    def valid(self) -> bool:
        return bool(np.isfinite(self.angle_deg))

    def to_dict(self) -> dict:
        d = asdict(self)
        for k in ("profile_r", "profile_z", "fitted"):
            d[k] = np.asarray(d[k]).tolist()
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


@dataclass(frozen=True, eq=False)
class ReposeMeasurement:
    """Angle of repose of one pile: mean over the valid directions and the per-direction values."""

    angle_deg: float  # mean over valid directions
    angle_std_deg: float  # sample std (ddof=1) over valid directions; NaN with fewer than 2
    directions: tuple[DirectionResult, ...]
    pile_height_m: float  # above floor_z
    n_spheres: int  # spheres on the pile (after exclusions)
    n_excluded_above: int  # spheres with centre above base_z_max (e.g. still in the funnel)
    n_excluded_below: int  # spheres wholly below the floor (fell off the plate)
    axis_point: tuple[float, float]
    floor_z: float
    bin_width_m: float
    plane_half_width_m: float
    fit_lo: float
    fit_hi: float
    base_z_max: float | None = None
    warnings: tuple[str, ...] = ()

    @property
    def angles_deg(self) -> tuple[float, ...]:
        return tuple(d.angle_deg for d in self.directions)

    @property
    def directions_deg(self) -> tuple[float, ...]:
        return tuple(d.azimuth_deg for d in self.directions)

    @property
    def n_valid(self) -> int:
        return sum(d.valid for d in self.directions)

    def to_dict(self, profiles: bool = False) -> dict:
        """JSON-ready dict (NaN -> None); the profile points only with ``profiles=True``."""
        def clean(v):
            return None if isinstance(v, float) and not math.isfinite(v) else v
        dirs = []
        for d in self.directions:
            dd = d.to_dict()
            if not profiles:
                for k in ("profile_r", "profile_z", "fitted"):
                    dd.pop(k)
            dirs.append(dd)
        return {
            "angle_deg": clean(self.angle_deg), "angle_std_deg": clean(self.angle_std_deg),
            "angles_deg": [clean(a) for a in self.angles_deg],
            "directions_deg": list(self.directions_deg), "directions": dirs,
            "pile_height_m": self.pile_height_m, "n_spheres": self.n_spheres,
            "n_excluded_above": self.n_excluded_above, "n_excluded_below": self.n_excluded_below,
            "axis_point": list(self.axis_point), "floor_z": self.floor_z,
            "bin_width_m": self.bin_width_m, "plane_half_width_m": self.plane_half_width_m,
            "fit_lo": self.fit_lo, "fit_hi": self.fit_hi, "base_z_max": self.base_z_max,
            "warnings": list(self.warnings),
        }


def _flank(bins: np.ndarray, surf: np.ndarray, h_lo: float, h_hi: float) -> np.ndarray:
    """Mask of the continuous flank bins (see the module docstring, step 5)."""
    sel = np.zeros(len(bins), dtype=bool)
    if len(bins) == 0:
        return sel
    above = np.nonzero(surf > h_hi)[0]
    j = (above[-1] if len(above) else int(np.argmax(surf))) + 1
    while j < len(bins) and surf[j] >= h_lo and bins[j] == bins[j - 1] + 1:
        sel[j] = True
        j += 1
    return sel


def _refine(bins, rc, surf, sel, slope, icpt, h_lo, h_hi, n_iter: int = 3):
    """Re-select the flank by radius, not by height, and refit (module docstring, step 6).

    Selecting bins by their own (noisy) heights truncates the noise at both ends of the window
    (bins that happen to lie high are kept at the toe and dropped at the top), which flattens the
    fitted line: about -0.3 deg on rough synthetic cones. So, once a first line is known, the flank is
    the bins whose centre lies where that line is between the two heights, kept within the run of
    consecutive non-empty bins that holds the first selection (so the plateau, gaps and strays beyond
    the toe stay out), and the line is refitted; repeated until the selection is stable.
    """
    idx = np.nonzero(sel)[0]
    lo_i, hi_i = idx[0], idx[-1]
    while lo_i > 0 and bins[lo_i - 1] == bins[lo_i] - 1:
        lo_i -= 1
    while hi_i < len(bins) - 1 and bins[hi_i + 1] == bins[hi_i] + 1:
        hi_i += 1
    run = np.zeros(len(bins), dtype=bool)
    run[lo_i:hi_i + 1] = True
    for _ in range(n_iter):
        if not slope < 0:
            break
        r_top, r_toe = (h_hi - icpt) / slope, (h_lo - icpt) / slope
        new = run & (rc >= r_top) & (rc <= r_toe)
        if new.sum() < MIN_FLANK_BINS or np.array_equal(new, sel):
            break
        sel = new
        slope, icpt = (float(v) for v in np.polyfit(rc[sel], surf[sel], 1))
    return sel, slope, icpt


def _checked(positions, radii) -> tuple[np.ndarray, np.ndarray]:
    pos = np.asarray(positions, dtype=float)
    rad = np.asarray(radii, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3); got {pos.shape}")
    if rad.shape != (pos.shape[0],):
        raise ValueError(f"radii must have shape ({pos.shape[0]},) to match positions; got {rad.shape}")
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rad))):
        raise ValueError("positions and radii must be finite")
    if np.any(rad <= 0):
        raise ValueError("radii must be positive")
    return pos, rad


def _on_pile(pos: np.ndarray, rad: np.ndarray, floor_z: float, base_z_max: float | None):
    """The spheres on the pile (module docstring, step 1): (positions, radii, count left out above
    ``base_z_max``, count wholly below the floor, warnings); ValueError when none is left."""
    keep = rad > 0
    n_above = 0
    if base_z_max is not None:
        above = pos[:, 2] > base_z_max
        n_above = int(above.sum())
        keep &= ~above
    below = pos[:, 2] + rad < floor_z
    n_below = int((below & keep).sum())
    keep &= ~below
    warnings: list[str] = []
    if n_above:
        warnings.append(f"{n_above} spheres with centre above base_z_max={base_z_max:g} m left out (not on the pile)")
    if n_below:
        warnings.append(f"{n_below} spheres wholly below the floor z={floor_z:g} m left out (fell off the plate)")
    if not keep.any():
        raise ValueError("no spheres on the pile (all excluded by base_z_max / floor_z, or none given)")
    return pos[keep], rad[keep], n_above, n_below, warnings


def measure_repose(positions, radii, *, axis_point=(0.0, 0.0), floor_z: float = 0.0,
                   n_directions: int = 4, first_direction_deg: float = 0.0,
                   plane_half_width: float | None = None, bin_width: float | None = None,
                   fit_lo: float = 0.2, fit_hi: float = 0.8,
                   base_z_max: float | None = None) -> ReposeMeasurement:
    """Angle of repose of a settled pile of spheres (procedure: module docstring).

    positions: (n, 3) sphere centres, m; radii: (n,) m. ``axis_point``: (x, y) of the pile axis
    (the funnel axis). ``floor_z``: height of the plate surface. ``base_z_max``: spheres with centre
    above it are not on the pile (None: keep all). Returns a `ReposeMeasurement`.
    """
    pos, rad = _checked(positions, radii)
    n_directions = int(n_directions)
    if n_directions < 4:
        raise ValueError(f"n_directions must be >= 4 (the lab reads 4 directions 90 deg apart); got {n_directions}")
    if not (0.0 <= fit_lo < fit_hi <= 1.0):
        raise ValueError(f"need 0 <= fit_lo < fit_hi <= 1; got fit_lo={fit_lo}, fit_hi={fit_hi}")
    ax, ay = (float(v) for v in axis_point)
    p, r, n_above, n_below, warnings = _on_pile(pos, rad, floor_z, base_z_max)
    d_med = 2.0 * float(np.median(r))
    bw = d_med if bin_width is None else float(bin_width)
    hw = 2.0 * d_med if plane_half_width is None else float(plane_half_width)
    if bw <= 0 or hw <= 0:
        raise ValueError(f"bin_width and plane_half_width must be positive; got {bw}, {hw}")

    top = p[:, 2] + r
    height = float(top.max()) - floor_z
    if height < MIN_HEIGHT_DIAMETERS * d_med:
        raise ValueError(f"pile height {height * 1e3:.3g} mm is below {MIN_HEIGHT_DIAMETERS:g} sphere diameters "
                         f"({MIN_HEIGHT_DIAMETERS * d_med * 1e3:.3g} mm): no flank to read an angle from")
    h_lo, h_hi = floor_z + fit_lo * height, floor_z + fit_hi * height

    dx, dy = p[:, 0] - ax, p[:, 1] - ay
    rho = np.hypot(dx, dy)
    phi = np.arctan2(dy, dx)
    rbin = np.floor(rho / bw).astype(np.int64)
    half_sector = math.pi / 4  # every direction's clip, whatever n_directions (>= 4): see step 3

    results = []
    for k in range(n_directions):
        az = first_direction_deg + 360.0 * k / n_directions
        a = math.radians(az)
        ux, uy = math.cos(a), math.sin(a)
        along = dx * ux + dy * uy
        perp = -dx * uy + dy * ux
        dphi = np.abs(np.angle(np.exp(1j * (phi - a))))
        m = (along >= 0) & (np.abs(perp) <= hw) & ((dphi <= half_sector) | (rho < 1e-12))
        bins = np.unique(rbin[m])
        if len(bins):
            order = np.argsort(rbin[m], kind="stable")
            rb, tp = rbin[m][order], top[m][order]
            starts = np.searchsorted(rb, bins)
            surf = np.maximum.reduceat(tp, starts)
        else:
            surf = np.zeros(0)
        rc = (bins + 0.5) * bw
        sel = _flank(bins, surf, h_lo, h_hi)
        nb = int(sel.sum())
        if nb >= MIN_FLANK_BINS and np.ptp(rc[sel]) > 0:
            slope, icpt = (float(v) for v in np.polyfit(rc[sel], surf[sel], 1))
            sel, slope, icpt = _refine(bins, rc, surf, sel, slope, icpt, h_lo, h_hi)
            nb = int(sel.sum())
            ang = math.degrees(math.atan(-slope))
            rmin, rmax = float(rc[sel].min()), float(rc[sel].max())
        else:
            slope = icpt = ang = rmin = rmax = float("nan")
            warnings.append(f"direction {az:g} deg: only {nb} flank bins between {fit_lo:g} H and {fit_hi:g} H "
                            f"({int(m.sum())} spheres in the slice); need {MIN_FLANK_BINS}, angle is NaN")
        results.append(DirectionResult(az, ang, slope, icpt, rmin, rmax, nb, int(m.sum()),
                                       rc, surf, sel))

    angles = np.array([d.angle_deg for d in results])
    ok = np.isfinite(angles)
    if not ok.any():
        raise ValueError(f"no direction gave an angle: {'; '.join(warnings)}")
    mean = float(angles[ok].mean())
    std = float(angles[ok].std(ddof=1)) if ok.sum() > 1 else float("nan")
    return ReposeMeasurement(mean, std, tuple(results), height, int(len(r)), n_above, n_below,
                             (ax, ay), float(floor_z), bw, hw, float(fit_lo), float(fit_hi),
                             None if base_z_max is None else float(base_z_max), tuple(warnings))


def fixed_base_angle(positions, radii, base_radius: float, *, axis_point=(0.0, 0.0), floor_z: float = 0.0,
                     base_z_max: float | None = None) -> tuple[float, float]:
    """The fixed-base method's read-out: ``atan(H / R_base)`` in degrees, with ``H`` the heap height
    above the base, taken as the tallest sphere top (``max(z + r)``) over the spheres on the pile whose
    centre lies above the disc (within ``base_radius`` of the axis), and ``R_base`` the disc radius.
    Defined for any heap on the disc, however low (2-4 diameters, where a flank has too few bins).
    Returns (angle_deg, H in m); ValueError when no sphere lies on the disc."""
    pos, rad = _checked(positions, radii)
    if not base_radius > 0:
        raise ValueError(f"base_radius must be positive; got {base_radius}")
    p, r, *_ = _on_pile(pos, rad, floor_z, base_z_max)
    ax, ay = (float(v) for v in axis_point)
    on = np.hypot(p[:, 0] - ax, p[:, 1] - ay) <= base_radius
    if not on.any():
        raise ValueError(f"no sphere lies on the base disc (radius {base_radius:g} m)")
    height = float(np.max(p[on, 2] + r[on])) - floor_z
    return math.degrees(math.atan2(height, base_radius)), height


MIN_CONE_CELLS = 6


@dataclass(frozen=True)
class ConeFit:
    """The whole-surface cone fit (`cone_fit`): angle, the line ``z = slope * rho + intercept`` of
    the surface cells, how many cells it used and over which distances from the axis."""

    angle_deg: float
    slope: float
    intercept: float
    n_cells: int
    r_min: float
    r_max: float
    pile_height_m: float


def cone_fit(positions, radii, *, axis_point=(0.0, 0.0), floor_z: float = 0.0, cell: float | None = None,
             fit_lo: float = 0.2, fit_hi: float = 0.8, base_z_max: float | None = None,
             r_limit: float | None = None) -> ConeFit:
    """Angle of repose from the whole free surface at once, over every azimuth: a lower-noise
    alternative to the per-direction flank fits.

    The plane is cut into square cells of side ``cell`` (default one median sphere diameter); a
    cell's surface height is the largest ``z + r`` of its spheres on the pile (a height map, as a
    laser scan of the heap would give), at the cell centre's distance ``rho`` from the axis. Cells
    beyond ``r_limit`` (a fixed base's rim) are left out. A line ``z = slope * rho + intercept``
    is fitted by least squares to the cells between ``fit_lo`` and ``fit_hi`` of the pile height,
    then re-selected by radius where that line lies between the two heights and refitted (as the
    flank fit does, so the noise of a cell's own height does not truncate the window); the angle is
    ``atan(-slope)``. ValueError with fewer than `MIN_CONE_CELLS` cells."""
    pos, rad = _checked(positions, radii)
    if not (0.0 <= fit_lo < fit_hi <= 1.0):
        raise ValueError(f"need 0 <= fit_lo < fit_hi <= 1; got fit_lo={fit_lo}, fit_hi={fit_hi}")
    p, r, *_ = _on_pile(pos, rad, floor_z, base_z_max)
    ax, ay = (float(v) for v in axis_point)
    size = 2.0 * float(np.median(r)) if cell is None else float(cell)
    if not size > 0:
        raise ValueError(f"cell must be positive; got {size}")
    top = p[:, 2] + r
    height = float(top.max()) - floor_z
    ij = np.floor((p[:, :2] - (ax, ay)) / size).astype(np.int64)
    keys, inverse = np.unique(ij, axis=0, return_inverse=True)
    surf = np.full(len(keys), -np.inf)
    np.maximum.at(surf, inverse.ravel(), top)
    rho = np.hypot(*(((keys + 0.5) * size).T))
    inside = np.ones(len(keys), bool) if r_limit is None else rho <= r_limit
    h_lo, h_hi = floor_z + fit_lo * height, floor_z + fit_hi * height
    sel = inside & (surf >= h_lo) & (surf <= h_hi)
    if sel.sum() < MIN_CONE_CELLS or np.ptp(rho[sel]) <= 0:
        raise ValueError(f"only {int(sel.sum())} surface cells between {fit_lo:g} H and {fit_hi:g} H (H = "
                         f"{height * 1e3:.3g} mm); need {MIN_CONE_CELLS}")
    slope, icpt = (float(v) for v in np.polyfit(rho[sel], surf[sel], 1))
    for _ in range(3):
        if not slope < 0:
            break
        new = inside & (rho >= (h_hi - icpt) / slope) & (rho <= (h_lo - icpt) / slope)
        if new.sum() < MIN_CONE_CELLS or np.array_equal(new, sel):
            break
        sel = new
        slope, icpt = (float(v) for v in np.polyfit(rho[sel], surf[sel], 1))
    return ConeFit(math.degrees(math.atan(-slope)), slope, icpt, int(sel.sum()), float(rho[sel].min()),
                   float(rho[sel].max()), height)


def _slice_mask(m: ReposeMeasurement, pos: np.ndarray, rad: np.ndarray, d: DirectionResult) -> np.ndarray:
    ax, ay = m.axis_point
    a = math.radians(d.azimuth_deg)
    dx, dy = pos[:, 0] - ax, pos[:, 1] - ay
    along = dx * math.cos(a) + dy * math.sin(a)
    perp = -dx * math.sin(a) + dy * math.cos(a)
    dphi = np.abs(np.angle(np.exp(1j * (np.arctan2(dy, dx) - a))))
    keep = (along >= 0) & (np.abs(perp) <= m.plane_half_width_m) & (pos[:, 2] + rad >= m.floor_z)
    keep &= (dphi <= math.pi / len(m.directions)) | (np.hypot(dx, dy) < 1e-12)
    if m.base_z_max is not None:
        keep &= pos[:, 2] <= m.base_z_max
    return keep


def plot_repose(measurement: ReposeMeasurement, positions, radii, path) -> Path:
    """Side view of the pile (like the paper's Fig. 5a) written as a PNG to ``path``.

    The spheres of direction 0 and of the direction opposite it (the one nearest 180 deg away) are
    drawn at their true size on the vertical plane (horizontal: signed distance from the axis,
    direction 0 to the right), with the two fitted flank lines and their angles. Returns the path.
    """
    plt = pyplot()
    from matplotlib.collections import EllipseCollection

    pos = np.asarray(positions, dtype=float)
    rad = np.asarray(radii, dtype=float)
    dirs = measurement.directions
    n = len(dirs)
    d0 = dirs[0]
    d1 = dirs[min(range(n), key=lambda k: abs(((dirs[k].azimuth_deg - d0.azimuth_deg) % 360.0) - 180.0))]
    fig, axp = plt.subplots(figsize=(8, 4), dpi=120)
    fz = measurement.floor_z
    xmax = 0.0
    for d, sign, colour in ((d0, 1.0, "tab:blue"), (d1, -1.0, "tab:orange")):
        m = _slice_mask(measurement, pos, rad, d)
        ax, ay = measurement.axis_point
        rho = np.hypot(pos[m, 0] - ax, pos[m, 1] - ay)
        x = sign * rho
        if len(x):
            xmax = max(xmax, float(np.abs(x).max() + rad[m].max()))
            w = 2 * rad[m]
            coll = EllipseCollection(w, w, np.zeros_like(w), units="xy", offsets=np.column_stack([x, pos[m, 2]]),
                                     offset_transform=axp.transData, facecolors="0.75", edgecolors="0.45",
                                     linewidths=0.3)
            axp.add_collection(coll)
        axp.plot(sign * d.profile_r, d.profile_z, ".", color=colour, ms=3, alpha=0.6)
        if d.valid:
            axp.plot(sign * d.profile_r[d.fitted], d.profile_z[d.fitted], "o", color=colour, ms=3)
            rr = np.array([d.r_min - 0.5 * measurement.bin_width_m, d.r_max + 0.5 * measurement.bin_width_m])
            axp.plot(sign * rr, d.slope * rr + d.intercept, "-", color=colour, lw=2)
            rm = 0.5 * (d.r_min + d.r_max)
            axp.annotate(f"{d.angle_deg:.1f}\N{DEGREE SIGN} ({d.azimuth_deg:g}\N{DEGREE SIGN})",
                         (sign * rm, d.slope * rm + d.intercept), xytext=(sign * 12, 12),
                         textcoords="offset points", color=colour, ha="left" if sign > 0 else "right")
    axp.axhline(fz, color="k", lw=1)
    top = fz + measurement.pile_height_m
    axp.set_xlim(-1.05 * max(xmax, 1e-9), 1.05 * max(xmax, 1e-9))
    axp.set_ylim(fz - 0.05 * measurement.pile_height_m, top + 0.25 * measurement.pile_height_m)
    axp.set_aspect("equal")
    axp.set_xlabel("distance from the pile axis (m)")
    axp.set_ylabel("z (m)")
    std = measurement.angle_std_deg
    axp.set_title(f"angle of repose {measurement.angle_deg:.2f}\N{DEGREE SIGN}"
                  + (f" \N{PLUS-MINUS SIGN} {std:.2f}\N{DEGREE SIGN}" if math.isfinite(std) else "")
                  + f" ({measurement.n_valid} of {n} directions), H = {measurement.pile_height_m * 1e3:.1f} mm")
    return save_png(fig, path)
