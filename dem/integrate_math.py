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
    """Apply the world-frame rotation vector (rx, ry, rz) (rad) to q: exp(r/2) q, normalised."""
    ang = math.sqrt(rx * rx + ry * ry + rz * rz)
    if ang <= 0.0:
        return q0, q1, q2, q3
    s = math.sin(0.5 * ang) / ang
    a0, a1, a2, a3 = quat_mul(math.cos(0.5 * ang), s * rx, s * ry, s * rz, q0, q1, q2, q3)
    n = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2 + a3 * a3)
    return a0 / n, a1 / n, a2 / n, a3 / n


@kernel
def omega_from_l(q0, q1, q2, q3, i1, i2, i3, lx, ly, lz):
    """omega = R I^-1 R^T L for principal moments (i1, i2, i3) in the body frame."""
    # R^T L: rotate by the conjugate
    bx, by, bz = quat_rotate_vec(q0, -q1, -q2, -q3, lx, ly, lz)
    return quat_rotate_vec(q0, q1, q2, q3, bx / i1, by / i2, bz / i3)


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
