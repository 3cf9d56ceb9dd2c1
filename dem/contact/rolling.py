"""Rolling friction models.

``type_a`` (EDEM "Standard Rolling Friction", Ai et al. 2011 type A, constant directional torque)::

    tau_i = -mu_r F_n R_i omega_hat_i

R_i is the distance from the contact point to body i's centre of mass (for a clump this can be
much larger than the sphere radius) and omega_hat_i the unit vector of body i's own angular
velocity. Every contact of a body pushes along the same direction -omega_hat_i, so the kernels
only accumulate the magnitude M_i = sum(mu_r F_n R_i) per body, and `dem.forces.body_forces`
applies ``-min(M_i, (h . L_pred)/dt) h`` with L_pred = L + T dt the angular momentum the body
would have after the step without rolling resistance and h the unit vector of its angular
velocity: while a body turns h is omega_hat_i (to first order in dt); the torque can stop a
rotation within a step but never reverse it (docs/engine.md, "Physics"); and a body
at rest is held at rest while its other torques need less than M_i (EDEM's formula is undefined
at omega = 0, where a naive implementation lets bodies creep at omega ~ T dt / I). F_n is the elastic (Hertz) normal
force, as LIGGGHTS uses; EDEM's help does not say whether damping is included.

``cdt`` (LIGGGHTS ``rolling_friction cdt``, for cross-checks with LIGGGHTS)::

    w_r   = omega_i - omega_j
    tau   = mu_r F_n^el R* w_r/|w_r|,  then its normal (torsion) component removed
    torque_i -= tau; torque_j += tau

For equal spheres this is half EDEM's type A torque at the same coefficient.

No-reversal cap (both models): the rolling torques of all contacts of a body are summed, and
`dem.forces.body_forces` limits the total T_r so that it cannot reverse the body's rotation about
its own direction h = -T_r/|T_r| within the step: with omega_pred the angular velocity the body
would have after the step without rolling resistance, |T_r| <= (omega_pred . h) / (dt h.I^-1.h)
(for a sphere: I omega_pred . h / dt). A torque that does not oppose the body's own rotation
(cdt passing a neighbour's rotation on) is not capped. Capping per body rather than per contact
matters: several contacts each within their own cap still overshoot together (a clump resting on
a plane then rocks for ever).
"""

from __future__ import annotations

import math

from ..jit import kernel


@kernel
def type_a_magnitude(mu_r, fn_elastic, lever):
    """Magnitude mu_r F_n R_i (N m) of a type A torque; its direction is -omega_hat of the body."""
    if fn_elastic <= 0.0:
        return 0.0
    return mu_r * fn_elastic * lever


@kernel
def cdt_torque(wx, wy, wz, nx, ny, nz, mu_r, fn_elastic, rstar):
    """LIGGGHTS cdt torque tau (subtracted from body i, added to body j).

    Parameters
    ----------
    wx, wy, wz : relative angular velocity omega_i - omega_j (rad/s)
    nx, ny, nz : unit contact normal
    mu_r : rolling friction coefficient
    fn_elastic : elastic normal force (N)
    rstar : effective radius (m)

    Returns
    -------
    (tx, ty, tz) : tau (N m); the no-reversal cap is applied per body in `dem.forces.body_forces`
    """
    # LIGGGHTS order: unit vector of the full relative rotation, then the torsion part removed
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w <= 0.0 or fn_elastic <= 0.0:
        return 0.0, 0.0, 0.0
    mag = mu_r * fn_elastic * rstar / w
    tx = mag * wx
    ty = mag * wy
    tz = mag * wz
    tn = tx * nx + ty * ny + tz * nz
    return tx - tn * nx, ty - tn * ny, tz - tn * nz


@kernel
def type_c_torque(mx, my, mz, wx, wy, wz, nx, ny, nz, dt, mu_r, fn_elastic, delta, rstar, inertia_r, eta_r):
    """EPSD / type C rolling resistance (Ai et al. 2011; LIGGGHTS ``epsd``, EDEM "Type C").

    An elastic-plastic spring-dashpot on the relative rolling rotation::

        k_r = 2.25 k_n mu_r^2 R*^2,  k_n = F_n^el / delta (the secant Hertz stiffness)
        M_k <- M_k - k_r w_r dt,      |M_k| <= M_max = mu_r R* F_n^el (then fully mobilised)
        M_d = -C_r w_r while |M_k| < M_max, else 0;  C_r = eta_r 2 sqrt(I_r k_r)
        torque on i = M_k + M_d, on j the opposite

    w_r = omega_i - omega_j with its normal (torsion) component removed; the stored moment is
    turned into the current tangent plane each step, keeping its magnitude.

    Parameters: stored moment (mx, my, mz) (N m), relative angular velocity (rad/s), unit
    normal, step (s), mu_r, elastic normal force (N), overlap (m), R* (m), the equivalent
    rolling inertia I_r (kg m2) and the damping ratio eta_r.

    Returns (tx, ty, tz, mx, my, mz): the torque on i and the updated stored moment.
    """
    if fn_elastic <= 0.0 or delta <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    m2 = mx * mx + my * my + mz * mz
    if m2 < 1e-60:
        mx = my = mz = 0.0
        m2 = 0.0
    mn = mx * nx + my * ny + mz * nz
    mx -= mn * nx
    my -= mn * ny
    mz -= mn * nz
    if m2 > 0.0:
        p2 = mx * mx + my * my + mz * mz
        if p2 > 0.0:
            sc = math.sqrt(m2 / p2)
            mx *= sc
            my *= sc
            mz *= sc
    wn = wx * nx + wy * ny + wz * nz
    wx -= wn * nx
    wy -= wn * ny
    wz -= wn * nz
    kr = 2.25 * (fn_elastic / delta) * mu_r * mu_r * rstar * rstar
    mx -= kr * wx * dt
    my -= kr * wy * dt
    mz -= kr * wz * dt
    mmax = mu_r * rstar * fn_elastic
    mag = math.sqrt(mx * mx + my * my + mz * mz)
    if mag >= mmax:
        if mag > 0.0:
            sc = mmax / mag
            mx *= sc
            my *= sc
            mz *= sc
        return mx, my, mz, mx, my, mz
    cr = eta_r * 2.0 * math.sqrt(inertia_r * kr)
    return mx - cr * wx, my - cr * wy, mz - cr * wz, mx, my, mz
