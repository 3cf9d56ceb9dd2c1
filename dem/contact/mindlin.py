"""Mindlin no-slip tangential spring with history, damping and the Coulomb cap.

    S_t    = 8 G* sqrt(R* delta)
    F_t    = -S_t s - 2 sqrt(5/6) beta sqrt(S_t m*) v_t        (s: accumulated tangential displacement)
    |F_t| <= mu_s |F_n|

As in LIGGGHTS ``tangential_model_history.h`` (the choice LIGGGHTS users calibrate against, and
compatible with EDEM's description): the stored displacement s is first turned into the current
tangent plane (here rotated, keeping its length, as EDEM describes), then incremented by
v_t dt; the spring force alone is compared with the Coulomb limit; when it exceeds it the force is
scaled to mu_s |F_n| and s is reset to -F_t / S_t (no damping while sliding).
"""

from __future__ import annotations

import math

from ..jit import kernel
from .hertz import SQRT_5_6


@kernel
def mindlin_tangential(sx, sy, sz, vtx, vty, vtz, nx, ny, nz, dt, gstar, a, mstar, beta, mu, fn):
    """One step of the tangential model.

    Parameters
    ----------
    sx, sy, sz : stored tangential displacement (m) from the previous step
    vtx, vty, vtz : tangential relative velocity at the contact point (m/s), v_i - v_j
    nx, ny, nz : unit normal (from j to i)
    dt : time step (s)
    gstar : effective shear modulus G* (Pa)
    a : sqrt(R* delta) (m)
    mstar : effective mass (kg)
    beta : damping beta (<= 0)
    mu : static friction coefficient
    fn : normal force used for the Coulomb limit (N)

    Returns
    -------
    (ftx, fty, ftz, sx, sy, sz) : tangential force on i (N) and the updated displacement (m)
    """
    # turn the stored displacement into the tangent plane, keeping its length; a displacement that
    # has decayed below 1e-30 m is dropped before its square becomes subnormal
    s_len2 = sx * sx + sy * sy + sz * sz
    if s_len2 < 1e-60:
        sx = sy = sz = 0.0
        s_len2 = 0.0
    sn = sx * nx + sy * ny + sz * nz
    sx -= sn * nx
    sy -= sn * ny
    sz -= sn * nz
    if s_len2 > 0.0:
        p_len2 = sx * sx + sy * sy + sz * sz
        if p_len2 > 0.0:
            scale = math.sqrt(s_len2 / p_len2)
            sx *= scale
            sy *= scale
            sz *= scale
    sx += vtx * dt
    sy += vty * dt
    sz += vtz * dt
    kt = 8.0 * gstar * a
    ftx = -kt * sx
    fty = -kt * sy
    ftz = -kt * sz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    fmax = mu * abs(fn)
    if ft2 > fmax * fmax:
        if ft2 > 0.0:
            scale = fmax / math.sqrt(ft2)
            ftx *= scale
            fty *= scale
            ftz *= scale
        if kt > 0.0:
            sx = -ftx / kt
            sy = -fty / kt
            sz = -ftz / kt
    else:
        gt = -2.0 * SQRT_5_6 * beta * math.sqrt(kt * mstar)
        ftx -= gt * vtx
        fty -= gt * vty
        ftz -= gt * vtz
    return ftx, fty, ftz, sx, sy, sz
