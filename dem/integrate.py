"""Time integration: velocity Verlet for translation, angular momentum + quaternions for rotation.

Per step (as LIGGGHTS/LAMMPS ``nve``): half kick v += F/m dt/2, L += T dt/2; drift x += v dt and
turn the orientation; forces at the new positions with the half-step velocities; half kick again.
Rotation of a clump keeps the angular momentum L in the world frame and its principal moments I
in the body frame: omega = R(q) I^-1 R(q)^T L. The orientation is advanced by the exact rotation
quaternion of the mid-step angular velocity (a predictor half step first), so a free body keeps
L exactly (no torque, no change) and its energy to second order. Single spheres skip the
quaternion (their orientation does not enter any force).
"""

from __future__ import annotations

from numba import prange

from .forces import ERR_NAN, ERR_SPEED
from .integrate_math import omega_from_l, quat_rotate_vec, quat_turn
from .jit import parallel_kernel


@parallel_kernel
def kick(vb, lb, wb, fb, tb, bmass, bprin, bq, bclump, balive, half_dt):
    """Half kick of velocities and angular momenta, then omega from L."""
    for b in prange(vb.shape[0]):
        if not balive[b]:
            continue
        im = half_dt / bmass[b]
        for c in range(3):
            vb[b, c] += fb[b, c] * im
            lb[b, c] += tb[b, c] * half_dt
        if bclump[b]:
            wb[b, 0], wb[b, 1], wb[b, 2] = omega_from_l(
                bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], bprin[b, 0], bprin[b, 1], bprin[b, 2],
                lb[b, 0], lb[b, 1], lb[b, 2],
            )
        else:
            for c in range(3):
                wb[b, c] = lb[b, c] / bprin[b, 0]


@parallel_kernel
def drift(
    xb, vb, lb, wb, bq, bprin, bclump, balive, bstart, boff, xs, vs, ws, salive, xs_ref, disp2,
    dt, lower, upper, max_speed2, err,
):
    """Move bodies, turn clumps, update sphere kinematics; remove bodies that left the domain.

    disp2 (ns,) receives each sphere's squared displacement since the last neighbour build
    (positions in xs_ref). Returns the number of bodies removed in this call.
    """
    removed = 0
    for b in prange(xb.shape[0]):
        if not balive[b]:
            continue
        v2 = vb[b, 0] ** 2 + vb[b, 1] ** 2 + vb[b, 2] ** 2
        if not (v2 <= max_speed2):
            if v2 != v2:
                err[0] |= ERR_NAN
            else:
                err[0] |= ERR_SPEED
            err[1] = bstart[b]
        for c in range(3):
            xb[b, c] += vb[b, c] * dt
        out = False
        for c in range(3):
            if not (lower[c] <= xb[b, c] <= upper[c]):
                out = True
        if out:
            balive[b] = False
            for s in range(bstart[b], bstart[b + 1]):
                salive[s] = False
                disp2[s] = 0.0
            removed += 1
            continue
        if bclump[b]:
            q0, q1, q2, q3 = bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3]
            i1, i2, i3 = bprin[b, 0], bprin[b, 1], bprin[b, 2]
            lx, ly, lz = lb[b, 0], lb[b, 1], lb[b, 2]
            h = 0.5 * dt
            # predictor half turn, then the full turn with the mid-step omega
            p0, p1, p2, p3 = quat_turn(q0, q1, q2, q3, wb[b, 0] * h, wb[b, 1] * h, wb[b, 2] * h)
            mx, my, mz = omega_from_l(p0, p1, p2, p3, i1, i2, i3, lx, ly, lz)
            q0, q1, q2, q3 = quat_turn(q0, q1, q2, q3, mx * dt, my * dt, mz * dt)
            bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3] = q0, q1, q2, q3
            wx, wy, wz = omega_from_l(q0, q1, q2, q3, i1, i2, i3, lx, ly, lz)
            wb[b, 0], wb[b, 1], wb[b, 2] = wx, wy, wz
            for s in range(bstart[b], bstart[b + 1]):
                ox, oy, oz = quat_rotate_vec(q0, q1, q2, q3, boff[s, 0], boff[s, 1], boff[s, 2])
                xs[s, 0] = xb[b, 0] + ox
                xs[s, 1] = xb[b, 1] + oy
                xs[s, 2] = xb[b, 2] + oz
                vs[s, 0] = vb[b, 0] + wy * oz - wz * oy
                vs[s, 1] = vb[b, 1] + wz * ox - wx * oz
                vs[s, 2] = vb[b, 2] + wx * oy - wy * ox
                ws[s, 0], ws[s, 1], ws[s, 2] = wx, wy, wz
                # a clump spinning up (its spheres fast, its centre not) is as unstable
                if not (vs[s, 0] ** 2 + vs[s, 1] ** 2 + vs[s, 2] ** 2 <= max_speed2):
                    err[0] |= ERR_SPEED
                    err[1] = s
                d2 = 0.0
                for c in range(3):
                    d2 += (xs[s, c] - xs_ref[s, c]) ** 2
                disp2[s] = d2
        else:
            s = bstart[b]
            d2 = 0.0
            for c in range(3):
                xs[s, c] = xb[b, c]
                vs[s, c] = vb[b, c]
                ws[s, c] = wb[b, c]
                d2 += (xs[s, c] - xs_ref[s, c]) ** 2
            disp2[s] = d2
    return removed


@parallel_kernel
def sphere_kinematics(xb, vb, wb, bq, bclump, balive, bstart, boff, xs, vs, ws, salive):
    """Sphere positions and velocities from their bodies (used after insertion and at start)."""
    for b in prange(xb.shape[0]):
        alive = balive[b]
        for s in range(bstart[b], bstart[b + 1]):
            salive[s] = alive
            if bclump[b]:
                ox, oy, oz = quat_rotate_vec(bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], boff[s, 0], boff[s, 1], boff[s, 2])
            else:
                ox = oy = oz = 0.0
            xs[s, 0] = xb[b, 0] + ox
            xs[s, 1] = xb[b, 1] + oy
            xs[s, 2] = xb[b, 2] + oz
            vs[s, 0] = vb[b, 0] + wb[b, 1] * oz - wb[b, 2] * oy
            vs[s, 1] = vb[b, 1] + wb[b, 2] * ox - wb[b, 0] * oz
            vs[s, 2] = vb[b, 2] + wb[b, 0] * oy - wb[b, 1] * ox
            for c in range(3):
                ws[s, c] = wb[b, c]
