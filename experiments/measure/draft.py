"""Draft force and furrow of a soil-bin pass, read as a soil-bin lab reads them (pure numpy).

Draft force
-----------
The force the soil exerts on the tool is sampled as the mean over short intervals. The tool first
enters (a ramp down to the working depth), then travels at constant depth; the force needs some
travel to build up its failure wedge, and near the far end of the bin the end wall props the soil.
The draft is the mean of ``-F_x`` (the pull needed against the soil, positive) over a *steady
window* of travel that leaves out the entry and a stated build-up length at one end and an end
clearance at the other; the vertical force is the mean of ``F_z`` (positive: the soil pushes the
tool up; negative: it pulls the tool in, as an opener with a raked face does). The fluctuation is
the standard deviation of the samples in the window, and the uncertainty of the mean the standard
error from batch means (the window cut into ``batches`` equal blocks; neighbouring samples are
correlated, so the plain sd / sqrt(n) would understate it). A linear trend of the force over the
window larger than its fluctuation is reported as a warning (the window is not steady).

Furrow
------
A cross-section of the soil surface across the travel direction at a given x: in a slab of
``slab`` around it, the top of the soil per strip of width ``bin_width`` across y is the highest
sphere top (z + r) in that strip. The reference level is the median of the same profile before
the pass. Furrow depth: reference minus the lowest point of the profile after the pass; width: the
extent, around the tool's path, of the part of the profile lower than the reference by more than
``tolerance``; ridge: highest point after the pass above the reference.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from core.errors import MeasurementError

from core.figures import pyplot, save_png


@dataclass(frozen=True)
class DraftMeasurement:
    draft_N: float  # mean of -F_x over the window
    vertical_N: float  # mean of F_z over the window
    draft_sd_N: float  # fluctuation (sd of the samples)
    vertical_sd_N: float
    draft_sem_N: float  # standard error of the mean draft (batch means)
    vertical_sem_N: float
    window_s: tuple[float, float]
    n_samples: int
    trend_N: float  # change of the draft over the window by a linear fit
    warnings: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        return asdict(self)


def _batch_sem(x: np.ndarray, batches: int) -> float:
    b = min(batches, x.size)
    if b < 2:
        return float("nan")
    means = np.array([blk.mean() for blk in np.array_split(x, b)])
    return float(means.std(ddof=1) / math.sqrt(b))


def steady_force(t, fx, fz, window: tuple[float, float], batches: int = 8) -> DraftMeasurement:
    """Draft and vertical force over ``window`` (s, inclusive) of the samples ``t`` (s), ``fx``,
    ``fz`` (N, force of the soil on the tool). MeasurementError if fewer than 4 samples fall in it."""
    t, fx, fz = (np.asarray(a, dtype=float) for a in (t, fx, fz))
    lo, hi = float(window[0]), float(window[1])
    sel = (t >= lo) & (t <= hi)
    n = int(sel.sum())
    if n < 4:
        raise MeasurementError(
            f"draft: only {n} force samples lie in the steady window {lo:.4g}-{hi:.4g} s; the bin is too short "
            f"for the entry, build-up and end clearance, or the sampling too coarse; fix: lengthen "
            f"experiments.draft.bin.length or window_length, shorten experiments.draft.entry_length, or lower "
            f"experiments.draft.sample_interval")
    d = -fx[sel]
    v = fz[sel]
    ts = t[sel]
    slope = float(np.polyfit(ts - ts.mean(), d, 1)[0]) if np.ptp(ts) > 0 else 0.0
    trend = slope * (ts[-1] - ts[0])
    sd = float(d.std(ddof=1))
    warnings = []
    if abs(trend) > max(sd, 1e-12) and abs(trend) > 0.1 * abs(d.mean()):
        warnings.append(
            f"the draft changes by {trend:+.3g} N over the steady window ({lo:.3g}-{hi:.3g} s), more than its "
            f"fluctuation ({sd:.3g} N): the pass may not have reached a steady state; lengthen the bin or "
            f"experiments.draft.entry_length (or shorten window_length to the part you want)")
    return DraftMeasurement(float(d.mean()), float(v.mean()), sd, float(v.std(ddof=1)), _batch_sem(d, batches),
                            _batch_sem(v, batches), (lo, hi), n, trend, tuple(warnings))


@dataclass(frozen=True)
class Furrow:
    x: float  # where the section was taken (m)
    reference_z: float  # undisturbed surface (median of the profile before the pass)
    depth: float  # m below the reference
    width: float  # m
    ridge: float  # m above the reference
    y: np.ndarray  # strip centres (m)
    before: np.ndarray  # surface height per strip before the pass (m)
    after: np.ndarray  # after the pass

    def to_dict(self) -> dict:
        return {"x_m": self.x, "reference_z_m": self.reference_z, "depth_m": self.depth, "width_m": self.width,
                "ridge_m": self.ridge, "y_m": self.y, "before_z_m": self.before, "after_z_m": self.after}


def surface_profile(xs: np.ndarray, rs: np.ndarray, x: float, slab: float, y_edges: np.ndarray,
                    floor: float = 0.0) -> np.ndarray:
    """Top of the soil (max z + r, m) per strip between ``y_edges`` among spheres ``xs`` (n, 3)
    with radii ``rs`` whose centre lies within ``slab / 2`` of ``x``; ``floor`` where a strip is
    empty."""
    xs = np.asarray(xs, float)
    rs = np.asarray(rs, float)
    sel = np.abs(xs[:, 0] - x) <= 0.5 * slab
    top = np.full(len(y_edges) - 1, float(floor))
    if np.any(sel):
        k = np.searchsorted(y_edges, xs[sel, 1], side="right") - 1
        ok = (k >= 0) & (k < top.size)
        np.maximum.at(top, k[ok], xs[sel, 2][ok] + rs[sel][ok])
    return top


def furrow(y: np.ndarray, before: np.ndarray, after: np.ndarray, x: float, tolerance: float,
           path_y: float = 0.0) -> Furrow:
    """Depth, width and ridge of the furrow from the profiles ``before`` and ``after`` (m) at strip
    centres ``y`` (see the module docstring)."""
    y, before, after = (np.asarray(a, float) for a in (y, before, after))
    ref = float(np.median(before))
    low = after < ref - tolerance
    k0 = int(np.argmin(np.abs(y - path_y)))
    width = 0.0
    if low[k0] or np.any(low):
        if not low[k0]:  # the deepest point next to the path
            cand = np.nonzero(low)[0]
            k0 = int(cand[np.argmin(np.abs(y[cand] - path_y))])
        a = b = k0
        while a - 1 >= 0 and low[a - 1]:
            a -= 1
        while b + 1 < y.size and low[b + 1]:
            b += 1
        dy = float(np.median(np.diff(y))) if y.size > 1 else 0.0
        width = float(y[b] - y[a] + dy)
    return Furrow(float(x), ref, float(ref - after.min()), width, float(after.max() - ref), y, before, after)


# ----------------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------------


def plot_force(t, fx, fz, meas: DraftMeasurement, entry_end: float, path: Path, title: str) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.0))
    t = np.asarray(t)
    ax.plot(t, -np.asarray(fx), lw=0.9, label="draft (-F_x)")
    ax.plot(t, np.asarray(fz), lw=0.9, label="vertical (F_z, + up)")
    lo, hi = meas.window_s
    ax.axvspan(lo, hi, color="0.9", zorder=0, label="steady window")
    ax.axvline(entry_end, color="0.5", ls=":", lw=1, label="tip reaches the soil face")
    ax.hlines(meas.draft_N, lo, hi, colors="C0", linestyles="--", lw=1.5,
              label=f"mean draft {meas.draft_N:.3g} N (sd {meas.draft_sd_N:.2g})")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("force on the tool (N)")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="best")
    return save_png(fig, path)


def plot_views(xs, vs, tool_tris, path: Path, title: str, slab: float) -> Path:
    """Top view (x-y) and side view (x-z, spheres within ``slab / 2`` of y = 0) of the spheres,
    coloured by speed, with the tool's outline: the paper's Fig. 7."""
    plt = pyplot()
    xs = np.asarray(xs)
    speed = np.linalg.norm(np.asarray(vs), axis=1)
    vmax = max(float(np.percentile(speed, 99.5)) if speed.size else 1.0, 1e-6)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8.0, 6.5))
    order = np.argsort(xs[:, 2])  # top view: the highest drawn last
    sc = a1.scatter(xs[order, 0], xs[order, 1], c=speed[order], s=3, cmap="viridis", vmin=0, vmax=vmax)
    side = np.abs(xs[:, 1]) <= 0.5 * slab
    sc2 = a2.scatter(xs[side, 0], xs[side, 2], c=speed[side], s=4, cmap="viridis", vmin=0, vmax=vmax)
    if tool_tris is not None and len(tool_tris):
        T = np.asarray(tool_tris)
        for ax, (i, j) in ((a1, (0, 1)), (a2, (0, 2))):
            ax.fill([T[..., i].min(), T[..., i].max(), T[..., i].max(), T[..., i].min()],
                    [T[..., j].min(), T[..., j].min(), T[..., j].max(), T[..., j].max()],
                    facecolor="none", edgecolor="red", lw=1.2)
    a1.set_title(f"{title}: top view")
    a1.set_xlabel("x (m)")
    a1.set_ylabel("y (m)")
    a1.set_aspect("equal")
    a2.set_title(f"side view, |y| < {0.5 * slab * 1e3:.0f} mm")
    a2.set_xlabel("x (m)")
    a2.set_ylabel("z (m)")
    a2.set_aspect("equal")
    fig.colorbar(sc, ax=a1, label="speed (m/s)")
    fig.colorbar(sc2, ax=a2, label="speed (m/s)")
    return save_png(fig, path)


def plot_furrow(f: Furrow, path: Path, title: str) -> Path:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.5))
    ax.step(f.y, f.before * 1e3, where="mid", color="0.6", label="before the pass")
    ax.step(f.y, f.after * 1e3, where="mid", color="C3", label="after the pass")
    ax.axhline(f.reference_z * 1e3, color="0.4", ls=":", lw=1)
    ax.set_xlabel("y, across the travel (m)")
    ax.set_ylabel("soil surface (mm)")
    ax.set_title(f"{title}: furrow at x = {f.x:.3f} m, depth {f.depth * 1e3:.0f} mm, width {f.width * 1e3:.0f} mm")
    ax.legend(fontsize=8)
    return save_png(fig, path)
