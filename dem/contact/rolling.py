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
rotation within a step but never reverse it (../shared/PHYSICS.md section 4, point 5); and a body
at rest is held at rest while its other torques need less than M_i (EDEM's formula is undefined
at omega = 0, where a naive implementation lets bodies creep at omega ~ T dt / I). F_n is the elastic (Hertz) normal
force, as LIGGGHTS uses; EDEM's help does not say whether damping is included.

``cdt`` (LIGGGHTS ``rolling_friction cdt``, for cross-checks with LIGGGHTS)::

    w_r   = omega_i - omega_j
    tau   = mu_r F_n^el R* w_r/|w_r|,  then its normal (torsion) component removed
    torque_i -= tau; torque_j += tau

For equal spheres this is half EDEM's type A torque at the same coefficient. The magnitude is
capped by I_red |w_r| / dt (I_red = I_i I_j / (I_i + I_j); wall: I_i) so that one contact cannot
reverse the relative rotation within a step.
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
def cdt_torque(wx, wy, wz, nx, ny, nz, mu_r, fn_elastic, rstar, i_red, dt):
    """LIGGGHTS cdt torque (to be subtracted from body i and added to body j).

    Parameters
    ----------
    wx, wy, wz : relative angular velocity omega_i - omega_j (rad/s)
    nx, ny, nz : unit contact normal
    mu_r : rolling friction coefficient
    fn_elastic : elastic normal force (N)
    rstar : effective radius (m)
    i_red : reduced moment of inertia of the pair (kg m2), for the no-reversal cap
    dt : time step (s)

    Returns
    -------
    (tx, ty, tz) : the torque tau (N m)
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
    tx -= tn * nx
    ty -= tn * ny
    tz -= tn * nz
    # cap: no more than what stops the rolling part of the relative rotation in one step
    wn = wx * nx + wy * ny + wz * nz
    w_roll2 = w * w - wn * wn
    t2 = tx * tx + ty * ty + tz * tz
    cap = i_red * math.sqrt(max(w_roll2, 0.0)) / dt
    if t2 > cap * cap:
        s = cap / math.sqrt(t2)
        tx *= s
        ty *= s
        tz *= s
    return tx, ty, tz
