"""Prescribed rigid motion of walls: piecewise segments of translation and rotation about an axis.

A segment [start, end) moves the wall with a constant velocity v (m/s) and angular velocity
omega (rad/s) about an axis through ``center`` (a point given at ``start``, carried along with v).
Outside every segment the wall rests. The wall's pose is x = R x_local + t; each step

    Q = rotation by omega dt,  p = center + v (t_mid - start)
    R <- Q R,  t <- Q (t - p) + p + v dt

with t_mid the middle of the step, so a segment boundary is honoured to within half a step.
The wall velocity field used by the contacts is v + omega x (x - p').
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from core.errors import ConfigError
from ..integrate_math import quat_matrix, quat_mul, quat_rotate_vec, quat_turn
from ..jit import kernel, parallel_kernel
from .elements import DIR_SLOTS, POINT_SLOTS
from .geometry import transform_element


@dataclass(frozen=True)
class MotionSegment:
    """One piece of prescribed wall motion (SI units; angular velocity in rad/s)."""

    start: float
    end: float
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    angular_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if not (self.end > self.start):
            raise ConfigError(
                f"motion segment: end {self.end!r} s must be later than start {self.start!r} s"
            )


def check_segments(wall: str, segments: list[MotionSegment]) -> None:
    """Segments must be in time order and must not overlap."""
    for a, b in zip(segments, segments[1:]):
        if b.start < a.end:
            raise ConfigError(
                f"walls.{wall}.motion: segment [{b.start}, {b.end}) starts before the previous "
                f"segment [{a.start}, {a.end}) ends; segments must be in time order without overlap"
            )


def segment_arrays(per_wall: list[list[MotionSegment]]):
    """Flatten segments to arrays: (mstart (nw+1,), t (m, 2), v (m, 3), w (m, 3), c (m, 3))."""
    mstart = np.zeros(len(per_wall) + 1, dtype=np.int64)
    rows = []
    for w, segs in enumerate(per_wall):
        mstart[w + 1] = mstart[w] + len(segs)
        rows.extend(segs)
    m = len(rows)
    times = np.zeros((m, 2))
    vel = np.zeros((m, 3))
    omg = np.zeros((m, 3))
    ctr = np.zeros((m, 3))
    for k, s in enumerate(rows):
        times[k] = (s.start, s.end)
        vel[k] = s.velocity
        omg[k] = s.angular_velocity
        ctr[k] = s.center
    return mstart, times, vel, omg, ctr


@kernel
def advance_walls(
    t_begin, dt, mstart, mtimes, mvel, momg, mctr, wq, wt, wvel, wom, wpivot, wref_local, wref,
    estart, etype, geo_local, geo,
):
    """Advance every moving wall from t_begin to t_begin + dt and move its elements.

    wq (nw, 4) orientation quaternion, wt (nw, 3) translation, wvel/wom/wpivot (nw, 3) the current
    velocity field (set to zero for resting walls), wref (nw, 3) the moved reference points.
    """
    t_mid = t_begin + 0.5 * dt
    rot = np.empty((3, 3))
    for w in range(wq.shape[0]):
        if mstart[w + 1] == mstart[w]:
            continue
        active = -1
        for k in range(mstart[w], mstart[w + 1]):
            if mtimes[k, 0] <= t_mid < mtimes[k, 1]:
                active = k
                break
        if active < 0:
            for c in range(3):
                wvel[w, c] = 0.0
                wom[w, c] = 0.0
            continue
        vx, vy, vz = mvel[active, 0], mvel[active, 1], mvel[active, 2]
        ox, oy, oz = momg[active, 0], momg[active, 1], momg[active, 2]
        el = t_mid - mtimes[active, 0]
        px = mctr[active, 0] + vx * el
        py = mctr[active, 1] + vy * el
        pz = mctr[active, 2] + vz * el
        # rotation quaternion of this step
        a0, a1, a2, a3 = quat_turn(1.0, 0.0, 0.0, 0.0, ox * dt, oy * dt, oz * dt)
        q0, q1, q2, q3 = quat_mul(a0, a1, a2, a3, wq[w, 0], wq[w, 1], wq[w, 2], wq[w, 3])
        n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
        wq[w, 0], wq[w, 1], wq[w, 2], wq[w, 3] = q0 / n, q1 / n, q2 / n, q3 / n
        rx, ry, rz = quat_rotate_vec(a0, a1, a2, a3, wt[w, 0] - px, wt[w, 1] - py, wt[w, 2] - pz)
        wt[w, 0] = rx + px + vx * dt
        wt[w, 1] = ry + py + vy * dt
        wt[w, 2] = rz + pz + vz * dt
        wvel[w, 0], wvel[w, 1], wvel[w, 2] = vx, vy, vz
        wom[w, 0], wom[w, 1], wom[w, 2] = ox, oy, oz
        wpivot[w, 0] = px + 0.5 * vx * dt
        wpivot[w, 1] = py + 0.5 * vy * dt
        wpivot[w, 2] = pz + 0.5 * vz * dt
        quat_matrix(wq[w, 0], wq[w, 1], wq[w, 2], wq[w, 3], rot)
        for c in range(3):
            wref[w, c] = (
                rot[c, 0] * wref_local[w, 0] + rot[c, 1] * wref_local[w, 1] + rot[c, 2] * wref_local[w, 2]
                + wt[w, c]
            )
        _move_elements(estart[w], estart[w + 1], etype, geo_local, geo, rot, wt[w])


@parallel_kernel
def _move_elements(e0, e1, etype, geo_local, geo, rot, trans):
    for e in prange(e0, e1):
        transform_element(etype[e], geo_local[e], rot, trans, POINT_SLOTS, DIR_SLOTS, geo[e])


@kernel
def max_wall_displacement(wq, wt, wq_ref, wt_ref, wradius, lower, upper, mstart):
    """Upper bound (m) of how far any wall point inside the domain moved since the last build.

    |dx| <= |t - t_ref| + 2 sin(theta/2) rho, theta the rotation between the poses and rho a bound
    of |x_local| (the wall's own extent, or the domain seen from t_ref for unbounded planes).
    """
    worst = 0.0
    for w in range(wq.shape[0]):
        if mstart[w + 1] == mstart[w]:
            continue
        dtr = math.sqrt((wt[w, 0] - wt_ref[w, 0]) ** 2 + (wt[w, 1] - wt_ref[w, 1]) ** 2 + (wt[w, 2] - wt_ref[w, 2]) ** 2)
        # relative rotation q q_ref^-1: its scalar part is cos(theta/2)
        c = abs(wq[w, 0] * wq_ref[w, 0] + wq[w, 1] * wq_ref[w, 1] + wq[w, 2] * wq_ref[w, 2] + wq[w, 3] * wq_ref[w, 3])
        sin_half = math.sqrt(max(0.0, 1.0 - min(c, 1.0) ** 2))
        rho_dom = 0.0
        for ix in range(2):
            for iy in range(2):
                for iz in range(2):
                    x = (upper[0] if ix else lower[0]) - wt_ref[w, 0]
                    y = (upper[1] if iy else lower[1]) - wt_ref[w, 1]
                    z = (upper[2] if iz else lower[2]) - wt_ref[w, 2]
                    rho_dom = max(rho_dom, math.sqrt(x * x + y * y + z * z))
        rho = min(wradius[w], rho_dom)
        worst = max(worst, dtr + 2.0 * sin_half * rho)
    return worst
