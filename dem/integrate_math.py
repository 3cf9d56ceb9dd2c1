"""Quaternion and rigid-body rotation helpers shared by the integrator, walls and forces.

Quaternions are (q0, q1, q2, q3) with q0 the scalar part; all are unit quaternions.
"""

from __future__ import annotations

import math

from .jit import kernel


@kernel
def quat_rotate_vec(q0, q1, q2, q3, x, y, z):
    """Rotate (x, y, z) by the unit quaternion (q0 scalar, q1..q3 vector)."""
    # t = 2 q_v x v ; v' = v + q0 t + q_v x t
    tx = 2.0 * (q2 * z - q3 * y)
    ty = 2.0 * (q3 * x - q1 * z)
    tz = 2.0 * (q1 * y - q2 * x)
    return (
        x + q0 * tx + (q2 * tz - q3 * ty),
        y + q0 * ty + (q3 * tx - q1 * tz),
        z + q0 * tz + (q1 * ty - q2 * tx),
    )


@kernel
def quat_mul(a0, a1, a2, a3, b0, b1, b2, b3):
    """Hamilton product a b."""
    return (
        a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
        a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
        a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
        a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
    )


@kernel
def quat_turn(q0, q1, q2, q3, rx, ry, rz):
    """Apply the world-frame rotation vector (rx, ry, rz) (rad) to q: exp(r/2) q, normalised.

    For a half angle h below 0.01 rad (every turn of a time step: |omega| dt / 2 stays under
    1e-3 in the lab tests) sin(h) / (2 h) and cos(h) come from their Taylor series to h^6 and h^8;
    the next terms are below 3e-22 relative, under the rounding of a double. The product is
    brought back to unit length by one Newton step for 1 / sqrt(n2) about 1 (its error is
    3/8 (n2 - 1)^2, 1e-31 for the 1e-16 a unit quaternion drifts in one product), so the usual
    turn costs no sine, cosine, square root or division. Larger turns take the closed form.
    """
    ang2 = rx * rx + ry * ry + rz * rz
    h2 = 0.25 * ang2
    if h2 < 1.0e-4:
        s = 0.5 * (1.0 - h2 * (1.0 / 6.0) * (1.0 - h2 * (1.0 / 20.0) * (1.0 - h2 * (1.0 / 42.0))))
        c = 1.0 - 0.5 * h2 * (1.0 - h2 * (1.0 / 12.0) * (1.0 - h2 * (1.0 / 30.0) * (1.0 - h2 * (1.0 / 56.0))))
    else:
        ang = math.sqrt(ang2)
        s = math.sin(0.5 * ang) / ang
        c = math.cos(0.5 * ang)
    a0, a1, a2, a3 = quat_mul(c, s * rx, s * ry, s * rz, q0, q1, q2, q3)
    n2 = a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3
    e = n2 - 1.0
    if -1.0e-8 < e < 1.0e-8:
        inv = 1.0 - 0.5 * e
    else:
        inv = 1.0 / math.sqrt(n2)
    return a0 * inv, a1 * inv, a2 * inv, a3 * inv


@kernel
def quat_rows(q0, q1, q2, q3):
    """The rotation matrix of a unit quaternion as nine values, row by row."""
    x2, y2, z2 = q1 * q1, q2 * q2, q3 * q3
    xy, xz, yz = q1 * q2, q1 * q3, q2 * q3
    wx, wy, wz = q0 * q1, q0 * q2, q0 * q3
    return (
        1.0 - 2.0 * (y2 + z2), 2.0 * (xy - wz), 2.0 * (xz + wy),
        2.0 * (xy + wz), 1.0 - 2.0 * (x2 + z2), 2.0 * (yz - wx),
        2.0 * (xz - wy), 2.0 * (yz + wx), 1.0 - 2.0 * (x2 + y2),
    )


@kernel
def omega_from_rows(r00, r01, r02, r10, r11, r12, r20, r21, r22, i1, i2, i3, lx, ly, lz):
    """omega = R I^-1 R^T L for the rotation matrix R (rows) and principal moments (i1, i2, i3)."""
    bx = (r00 * lx + r10 * ly + r20 * lz) / i1
    by = (r01 * lx + r11 * ly + r21 * lz) / i2
    bz = (r02 * lx + r12 * ly + r22 * lz) / i3
    return (
        r00 * bx + r01 * by + r02 * bz,
        r10 * bx + r11 * by + r12 * bz,
        r20 * bx + r21 * by + r22 * bz,
    )


@kernel
def omega_from_l(q0, q1, q2, q3, i1, i2, i3, lx, ly, lz):
    """omega = R I^-1 R^T L for principal moments (i1, i2, i3) in the body frame."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = quat_rows(q0, q1, q2, q3)
    return omega_from_rows(r00, r01, r02, r10, r11, r12, r20, r21, r22, i1, i2, i3, lx, ly, lz)


@kernel
def quat_matrix(q0, q1, q2, q3, out):
    """Rotation matrix (3, 3) of a unit quaternion, written into out."""
    out[0, 0] = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
    out[0, 1] = 2.0 * (q1 * q2 - q0 * q3)
    out[0, 2] = 2.0 * (q1 * q3 + q0 * q2)
    out[1, 0] = 2.0 * (q1 * q2 + q0 * q3)
    out[1, 1] = 1.0 - 2.0 * (q1 * q1 + q3 * q3)
    out[1, 2] = 2.0 * (q2 * q3 - q0 * q1)
    out[2, 0] = 2.0 * (q1 * q3 - q0 * q2)
    out[2, 1] = 2.0 * (q2 * q3 + q0 * q1)
    out[2, 2] = 1.0 - 2.0 * (q1 * q1 + q2 * q2)
