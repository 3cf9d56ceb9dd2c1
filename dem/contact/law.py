"""The contact law: one function for every contact, between two spheres or a sphere and a wall.

As in LAMMPS' granular package (one ``calculate_forces`` for pairs and walls), the physics is
written once; the callers in `dem.forces` only supply the contact's geometry and kinematics:

    pair i-j : R* = R_i R_j / (R_i + R_j), m* = m_i m_j / (m_i + m_j), relative angular velocity
               w_i - w_j, cohesion area of the lens where the spheres intersect,
               type C inertia 1.4 I_i I_j / (I_i + I_j) with I = m R^2;
    wall     : R* = R, m* = m (the wall is infinitely stiff, heavy and flat), the sphere's angular
               velocity (cdt) or its angular velocity relative to the wall (type C), the area of
               the circle where the sphere cuts the wall, type C inertia 1.4 m R^2.

The sub-models (dem.contact.models: normal `hertz`, tangential `mindlin` or `none`, rolling
`type_a`, `cdt`, `type_c` or `none`; linear cohesion and JKR attraction switched on by a non-zero
coefficient) are pure kernels in their own modules, chosen by integer codes that are the same for
every contact of a simulation. The type A rolling moment needs each body's lever (contact point to
its centre of mass), which only the caller knows: the law returns the elastic normal force, and the
caller forms mu_r F_n^el lever (`dem.contact.rolling.type_a_magnitude`).
"""

from __future__ import annotations

from ..jit import inline_kernel
from ..materials import P_BETA, P_COH, P_ESTAR, P_ETA_R, P_GAMMA, P_GSTAR, P_MU_R, P_MU_S
from .hertz import hertz_normal
from .jkr import jkr_attraction
from .mindlin import mindlin_tangential
from .models import ROLL_CDT, ROLL_TYPE_C, TANG_MINDLIN
from .rolling import cdt_torque, type_c_torque


@inline_kernel
def contact_law(
    delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, rstar, mstar, area, inertia_c, p,
    h0, h1, h2, h3, h4, h5, tang_code, roll_code, dt,
):
    """Force and rolling torque of one contact, and its updated history.

    Parameters
    ----------
    delta : overlap (m, > 0)
    nx, ny, nz : unit normal, from the partner (sphere j or the wall) to sphere i
    vrx, vry, vrz : velocity of i's contact point relative to the partner's (m/s)
    wrx, wry, wrz : relative angular velocity for the rolling models (rad/s)
    rstar, mstar : effective radius (m) and mass (kg)
    area : cohesion area (m2): the lens or wall circle (used only with cohesion on)
    inertia_c : equivalent rolling inertia of type C (kg m2; unused otherwise)
    p : (N_PAIR_PARAMS,) the interaction row (dem.materials)
    h0, h1, h2 : stored tangential displacement (m); h3, h4, h5 : stored type C moment (N m)
    tang_code, roll_code : sub-model codes (dem.contact.models); dt : time step (s)

    Returns
    -------
    (fx, fy, fz, ftx, fty, ftz, fel, trx, try_, trz, h0, ..., h5) : total force on i (N), its
    tangential part (N), the elastic normal force (N, for type A), the cdt or type C rolling
    torque on i (N m; the partner gets the opposite) and the updated history.
    """
    vn = vrx * nx + vry * ny + vrz * nz
    vtx, vty, vtz = vrx - vn * nx, vry - vn * ny, vrz - vn * nz
    fn, fel, a = hertz_normal(delta, vn, p[P_ESTAR], rstar, mstar, p[P_BETA])
    ftx = fty = ftz = 0.0
    if tang_code == TANG_MINDLIN:
        ftx, fty, ftz, h0, h1, h2 = mindlin_tangential(
            h0, h1, h2, vtx, vty, vtz, nx, ny, nz, dt, p[P_GSTAR], a, mstar, p[P_BETA], p[P_MU_S], fn,
        )
    fnt = fn
    if p[P_COH] > 0.0:
        fnt -= p[P_COH] * area  # attraction; friction saw the repulsive fn
    if p[P_GAMMA] > 0.0:
        fnt -= jkr_attraction(delta, rstar, p[P_ESTAR], p[P_GAMMA])
    fx = fnt * nx + ftx
    fy = fnt * ny + fty
    fz = fnt * nz + ftz
    trx = try_ = trz = 0.0
    if roll_code == ROLL_CDT:
        rx, ry, rz = cdt_torque(wrx, wry, wrz, nx, ny, nz, p[P_MU_R], fel, rstar)
        trx, try_, trz = -rx, -ry, -rz
    elif roll_code == ROLL_TYPE_C:
        trx, try_, trz, h3, h4, h5 = type_c_torque(
            h3, h4, h5, wrx, wry, wrz, nx, ny, nz, dt, p[P_MU_R], fel, delta, rstar, inertia_c, p[P_ETA_R],
        )
    return fx, fy, fz, ftx, fty, ftz, fel, trx, try_, trz, h0, h1, h2, h3, h4, h5
