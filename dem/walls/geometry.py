"""Distance, contact normal and bounding box of each wall element type (compiled).

The layout of an element row is documented in `dem.walls.elements`. Every two-sided element
returns the closest point on its surface; the contact normal points from that point to the
sphere centre. A PLANE is one-sided: its normal is the plane normal and the distance is signed,
so a sphere that has sunk through is pushed back out rather than through.
"""

from __future__ import annotations

import math

import numpy as np

from ..jit import kernel
from .elements import DISC, FRUSTUM, PLANE, RECT, TRIANGLE

# Closest-feature codes (for de-duplicating mesh edge contacts).
FEATURE_FACE = 0
FEATURE_EDGE = 1


@kernel
def _fallback_normal(ux, uy, uz):
    """A unit vector perpendicular to (ux, uy, uz) (unit)."""
    if abs(ux) < 0.9:
        px, py, pz = 0.0, -uz, uy  # u x (1,0,0)
    else:
        px, py, pz = uz, 0.0, -ux  # u x (0,1,0)
    ln = math.sqrt(px * px + py * py + pz * pz)
    return px / ln, py / ln, pz / ln


@kernel
def closest_point(etype, g, px, py, pz):
    """Closest point of element row ``g`` to the point p, and the contact normal.

    Returns
    -------
    (cx, cy, cz, nx, ny, nz, dist, feature)
        closest point (m), unit normal towards p, distance from p (m, signed for PLANE),
        FEATURE_FACE or FEATURE_EDGE (edge or vertex of a TRIANGLE).
    """
    feature = FEATURE_FACE
    if etype == PLANE:
        nx, ny, nz = g[3], g[4], g[5]
        d = (px - g[0]) * nx + (py - g[1]) * ny + (pz - g[2]) * nz
        return px - d * nx, py - d * ny, pz - d * nz, nx, ny, nz, d, feature
    if etype == RECT:
        nx, ny, nz = g[3], g[4], g[5]
        ux, uy, uz = g[6], g[7], g[8]
        vx = ny * uz - nz * uy
        vy = nz * ux - nx * uz
        vz = nx * uy - ny * ux
        rx, ry, rz = px - g[0], py - g[1], pz - g[2]
        cu = rx * ux + ry * uy + rz * uz
        cv = rx * vx + ry * vy + rz * vz
        cu = min(max(cu, -g[9]), g[9])
        cv = min(max(cv, -g[10]), g[10])
        cx = g[0] + cu * ux + cv * vx
        cy = g[1] + cu * uy + cv * vy
        cz = g[2] + cu * uz + cv * vz
    elif etype == DISC:
        nx, ny, nz = g[3], g[4], g[5]
        rx, ry, rz = px - g[0], py - g[1], pz - g[2]
        h = rx * nx + ry * ny + rz * nz
        qx, qy, qz = rx - h * nx, ry - h * ny, rz - h * nz
        q = math.sqrt(qx * qx + qy * qy + qz * qz)
        if q > g[6]:
            s = g[6] / q
            qx *= s
            qy *= s
            qz *= s
        cx, cy, cz = g[0] + qx, g[1] + qy, g[2] + qz
    elif etype == FRUSTUM:
        ax, ay, az = g[3], g[4], g[5]
        length, r0, r1 = g[6], g[7], g[8]
        rx, ry, rz = px - g[0], py - g[1], pz - g[2]
        h = rx * ax + ry * ay + rz * az
        ex, ey, ez = rx - h * ax, ry - h * ay, rz - h * az
        rho = math.sqrt(ex * ex + ey * ey + ez * ez)
        if rho > 0.0:
            ex /= rho
            ey /= rho
            ez /= rho
        else:
            ex, ey, ez = _fallback_normal(ax, ay, az)
        # closest point on the meridian segment (r0, 0) -> (r1, length) in (radial, axial) coords
        dr = r1 - r0
        seg2 = dr * dr + length * length
        t = ((rho - r0) * dr + h * length) / seg2
        t = min(max(t, 0.0), 1.0)
        qr = r0 + t * dr
        qh = t * length
        cx = g[0] + qh * ax + qr * ex
        cy = g[1] + qh * ay + qr * ey
        cz = g[2] + qh * az + qr * ez
        nx, ny, nz = ex * length - ax * dr, ey * length - ay * dr, ez * length - az * dr
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / ln, ny / ln, nz / ln
    else:  # TRIANGLE: closest point by Voronoi regions (Ericson, Real-Time Collision Detection 5.1.5)
        ax, ay, az = g[0], g[1], g[2]
        abx, aby, abz = g[3] - ax, g[4] - ay, g[5] - az
        acx, acy, acz = g[6] - ax, g[7] - ay, g[8] - az
        nx = aby * acz - abz * acy
        ny = abz * acx - abx * acz
        nz = abx * acy - aby * acx
        ln = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / ln, ny / ln, nz / ln
        apx, apy, apz = px - ax, py - ay, pz - az
        d1 = abx * apx + aby * apy + abz * apz
        d2 = acx * apx + acy * apy + acz * apz
        feature = FEATURE_EDGE
        if d1 <= 0.0 and d2 <= 0.0:
            cx, cy, cz = ax, ay, az
        else:
            bpx, bpy, bpz = px - g[3], py - g[4], pz - g[5]
            d3 = abx * bpx + aby * bpy + abz * bpz
            d4 = acx * bpx + acy * bpy + acz * bpz
            cpx, cpy, cpz = px - g[6], py - g[7], pz - g[8]
            d5 = abx * cpx + aby * cpy + abz * cpz
            d6 = acx * cpx + acy * cpy + acz * cpz
            vc = d1 * d4 - d3 * d2
            vb = d5 * d2 - d1 * d6
            va = d3 * d6 - d5 * d4
            if d3 >= 0.0 and d4 <= d3:
                cx, cy, cz = g[3], g[4], g[5]
            elif d6 >= 0.0 and d5 <= d6:
                cx, cy, cz = g[6], g[7], g[8]
            elif vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
                v = d1 / (d1 - d3)
                cx, cy, cz = ax + v * abx, ay + v * aby, az + v * abz
            elif vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
                w = d2 / (d2 - d6)
                cx, cy, cz = ax + w * acx, ay + w * acy, az + w * acz
            elif va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
                w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
                cx = g[3] + w * (g[6] - g[3])
                cy = g[4] + w * (g[7] - g[4])
                cz = g[5] + w * (g[8] - g[5])
            else:
                denom = 1.0 / (va + vb + vc)
                v = vb * denom
                w = vc * denom
                cx = ax + abx * v + acx * w
                cy = ay + aby * v + acy * w
                cz = az + abz * v + acz * w
                feature = FEATURE_FACE
    # two-sided elements: normal from the closest point to p (the face normal if p lies on it)
    dx, dy, dz = px - cx, py - cy, pz - cz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist > 0.0:
        return cx, cy, cz, dx / dist, dy / dist, dz / dist, dist, feature
    return cx, cy, cz, nx, ny, nz, 0.0, feature


@kernel
def element_aabb(etype, g, lower, upper, out):
    """Axis-aligned bounding box of an element (m), clipped to the domain [lower, upper].

    Writes (xmin, ymin, zmin, xmax, ymax, zmax) into ``out`` (6,).
    """
    for k in range(3):
        out[k] = lower[k]
        out[3 + k] = upper[k]
    if etype == PLANE:
        # an axis-aligned plane is a slab; any other plane may cross the whole domain
        for k in range(3):
            if abs(g[3 + k]) > 1.0 - 1e-12:
                out[k] = g[k]
                out[3 + k] = g[k]
    elif etype == RECT:
        nx, ny, nz = g[3], g[4], g[5]
        ux, uy, uz = g[6], g[7], g[8]
        v = (ny * uz - nz * uy, nz * ux - nx * uz, nx * uy - ny * ux)
        u = (ux, uy, uz)
        for k in range(3):
            ext = abs(u[k]) * g[9] + abs(v[k]) * g[10]
            out[k] = g[k] - ext
            out[3 + k] = g[k] + ext
    elif etype == DISC:
        for k in range(3):
            ext = g[6] * math.sqrt(max(0.0, 1.0 - g[3 + k] * g[3 + k]))
            out[k] = g[k] - ext
            out[3 + k] = g[k] + ext
    elif etype == FRUSTUM:
        for k in range(3):
            s = math.sqrt(max(0.0, 1.0 - g[3 + k] * g[3 + k]))
            c0 = g[k]
            c1 = g[k] + g[6] * g[3 + k]
            out[k] = min(c0 - g[7] * s, c1 - g[8] * s)
            out[3 + k] = max(c0 + g[7] * s, c1 + g[8] * s)
    else:  # TRIANGLE
        for k in range(3):
            out[k] = min(g[k], min(g[3 + k], g[6 + k]))
            out[3 + k] = max(g[k], max(g[3 + k], g[6 + k]))


@kernel
def transform_element(etype, local, rot, trans, point_slots, dir_slots, out):
    """Move an element row: points x' = R x + t, directions n' = R n, scalars copied.

    ``rot`` (3, 3) rotation matrix, ``trans`` (3,) translation (m), ``out`` (GEO_WIDTH,).
    """
    for c in range(local.shape[0]):
        out[c] = local[c]
    for s in range(3):
        o = point_slots[etype, s]
        if o >= 0:
            for r in range(3):
                out[o + r] = (
                    rot[r, 0] * local[o] + rot[r, 1] * local[o + 1] + rot[r, 2] * local[o + 2] + trans[r]
                )
        o = dir_slots[etype, s]
        if o >= 0:
            for r in range(3):
                out[o + r] = rot[r, 0] * local[o] + rot[r, 1] * local[o + 1] + rot[r, 2] * local[o + 2]


def closest_point_py(etype: int, geo_row: np.ndarray, point) -> tuple:
    """Python-friendly wrapper of `closest_point` (for tests and insertion checks)."""
    return closest_point(int(etype), np.ascontiguousarray(geo_row, dtype=np.float64), *map(float, point))
