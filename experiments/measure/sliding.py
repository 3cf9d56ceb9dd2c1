"""Sliding friction angle of a tilting-plate test, read as a lab person reads it.

The plate tilts slowly about a horizontal axis; the lab person watches the soil and notes the plate
angle at which it "starts to slide". Automated: the sliding angle is the plate angle at which the
soil's displacement *relative to the plate* (the displacement of the soil's centre of mass in the
plate's own frame since the tilt began; pass its magnitude, or its down-slope component) first
exceeds a threshold, interpolated linearly between the two samples that bracket the crossing.

The threshold
-------------
Default choice (`default_threshold`): one median particle diameter. A person sees "it slid" when
the grains have moved by about a grain size; much below that, the elastic creep and settling of the
sample before any sliding (a small fraction of a grain size) would trigger it, and far above it the
sample may have reached the edge of the plate. The result is insensitive to the exact value,
because past the onset the slip grows very steeply with the plate angle: even in the worst case of
equal static and kinetic friction (no stick-slip jump), a block past its onset angle accelerates at
a ~ g sqrt(1 + mu^2) omega t, so it slips s = g sqrt(1 + mu^2) omega t^3 / 6. At a tilt rate
omega = 1 deg/s and mu = 0.6 the plate turns a further ~0.39, 0.49 and 0.62 deg while s reaches
2, 4 and 8 mm: halving or doubling a 4 mm threshold moves the angle by ~0.1 deg (it scales with
omega^(2/3); a slower tilt makes it smaller still). With mu_kinetic < mu_static the soil jumps and
the sensitivity is smaller still.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.figures import pyplot, save_png


@dataclass(frozen=True)
class SlidingMeasurement:
    """The sliding angle and how it was found.

    ``angle_deg``: plate angle at the crossing (NaN if the threshold was never passed);
    ``crossing_index``: index of the first sample above the threshold (None if none);
    ``bracket_deg``: the plate angles of the two samples that bracket the crossing (None if none).
    """

    angle_deg: float
    threshold_m: float
    crossing_index: int | None
    bracket_deg: tuple[float, float] | None
    n_samples: int
    max_displacement_m: float
    warnings: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        return {"angle_deg": self.angle_deg if math.isfinite(self.angle_deg) else None,
                "threshold_m": self.threshold_m, "crossing_index": self.crossing_index,
                "bracket_deg": None if self.bracket_deg is None else list(self.bracket_deg),
                "n_samples": self.n_samples, "max_displacement_m": self.max_displacement_m,
                "warnings": list(self.warnings)}


def default_threshold(radii) -> float:
    """One median particle diameter (m) of the given sphere radii (see the module docstring).

    For clumps pass the radii of the clumps' bounding spheres (or their volume-equivalent radii) if a
    grain-size threshold is wanted, not the radii of the component spheres.
    """
    r = np.asarray(radii, dtype=float)
    if r.size == 0 or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValueError("radii must be a non-empty array of positive finite values")
    return 2.0 * float(np.median(r))


def sliding_angle(plate_angle_deg, displacement_m, threshold_m: float) -> SlidingMeasurement:
    """Plate angle (deg) at which ``displacement_m`` first exceeds ``threshold_m``.

    plate_angle_deg: (m,) plate angles, non-decreasing (the plate tilts one way); displacement_m:
    (m,) the soil's displacement relative to the plate at those angles, m; threshold_m > 0 (see the
    module docstring; `default_threshold` gives one median diameter). The angle is interpolated
    linearly between the last sample at or below the threshold and the first above it. Never
    crossing gives NaN and a warning; being above the threshold already at the first sample gives the
    first angle and a warning.
    """
    a = np.asarray(plate_angle_deg, dtype=float)
    s = np.asarray(displacement_m, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"plate_angle_deg must be 1-D; got shape {a.shape}")
    if s.ndim != 1:
        raise ValueError(f"displacement_m must be 1-D; got shape {s.shape}")
    if len(a) != len(s):
        raise ValueError(f"plate_angle_deg and displacement_m must have the same length; got {len(a)} and {len(s)}")
    if len(a) < 2:
        raise ValueError(f"plate_angle_deg needs at least 2 samples; got {len(a)}")
    if not np.all(np.isfinite(a)):
        raise ValueError("plate_angle_deg must be finite")
    if not np.all(np.isfinite(s)):
        raise ValueError("displacement_m must be finite")
    if np.any(np.diff(a) < 0):
        k = int(np.nonzero(np.diff(a) < 0)[0][0])
        raise ValueError(f"plate_angle_deg must be non-decreasing; it falls from {a[k]:g} to {a[k + 1]:g} "
                         f"at index {k + 1}")
    thr = float(threshold_m)
    if not (math.isfinite(thr) and thr > 0):
        raise ValueError(f"threshold_m must be positive and finite; got {threshold_m}")
    warnings: list[str] = []
    smax = float(s.max())
    above = np.nonzero(s > thr)[0]
    if len(above) == 0:
        warnings.append(f"the displacement never exceeds the threshold {thr:g} m (max {smax:g} m) up to "
                        f"{a[-1]:g} deg: no sliding angle (NaN); tilt further or check the threshold")
        return SlidingMeasurement(float("nan"), thr, None, None, len(a), smax, tuple(warnings))
    i = int(above[0])
    if i == 0:
        warnings.append(f"the displacement {s[0]:g} m is above the threshold {thr:g} m already at the first "
                        f"sample ({a[0]:g} deg): the sliding angle is at most that")
        return SlidingMeasurement(float(a[0]), thr, 0, (float(a[0]), float(a[0])), len(a), smax, tuple(warnings))
    a0, a1, s0, s1 = a[i - 1], a[i], s[i - 1], s[i]
    ang = float(a0 + (thr - s0) / (s1 - s0) * (a1 - a0))  # s0 <= thr < s1, so s1 > s0
    return SlidingMeasurement(ang, thr, i, (float(a0), float(a1)), len(a), smax, tuple(warnings))


def plot_sliding(measurement: SlidingMeasurement, plate_angle_deg, displacement_m, path,
                 slow_from_deg: float | None = None) -> Path:
    """Slip vs plate angle PNG with the threshold line and the detected angle marked; with
    ``slow_from_deg`` the slow part of a two-speed tilt is shaded. Returns path."""
    plt = pyplot()

    a = np.asarray(plate_angle_deg, dtype=float)
    s = np.asarray(displacement_m, dtype=float)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    if slow_from_deg is not None and len(a):
        ax.axvspan(slow_from_deg, max(float(a[-1]), slow_from_deg), color="0.9", lw=0,
                   label=f"slow tilt from {slow_from_deg:.1f}\N{DEGREE SIGN}")
    ax.plot(a, s * 1e3, ".-", ms=3, lw=1, label="soil displacement relative to the plate")
    ax.axhline(measurement.threshold_m * 1e3, color="tab:red", ls="--", lw=1,
               label=f"threshold {measurement.threshold_m * 1e3:.3g} mm")
    if math.isfinite(measurement.angle_deg):
        ax.axvline(measurement.angle_deg, color="k", lw=1)
        ax.plot([measurement.angle_deg], [measurement.threshold_m * 1e3], "o", color="tab:red")
        title = f"sliding angle {measurement.angle_deg:.2f}\N{DEGREE SIGN}"
    else:
        title = "sliding angle: threshold not reached"
    ax.set_xlabel("plate angle (deg)")
    ax.set_ylabel("displacement (mm)")
    ax.set_title(title)
    ax.legend(loc="upper left", fontsize=8)
    return save_png(fig, path)
