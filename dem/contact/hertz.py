"""Hertz normal contact with velocity-dependent damping (EDEM "Hertz-Mindlin (no slip)" normal part).

    F_n^el = 4/3 E* sqrt(R*) delta^(3/2)
    S_n    = 2 E* sqrt(R* delta)
    F_n^d  = -2 sqrt(5/6) beta sqrt(S_n m*) v_n          (v_n > 0 when the surfaces separate)

References: Hertz (1882); Tsuji, Tanaka & Ishida, Powder Technol. 71 (1992) 239; EDEM help
"Hertz-Mindlin (no slip) model"; LIGGGHTS ``normal_model_hertz.h``. With this damping the
coefficient of restitution of a head-on collision equals the input e for any impact speed
(Antypov & Elliott, EPL 94 (2011) 50004), which tests/dem/test_physics_contact_laws.py checks.
"""

from __future__ import annotations

import math

from ..jit import kernel

SQRT_5_6 = math.sqrt(5.0 / 6.0)


@kernel
def hertz_normal(delta, vn, estar, rstar, mstar, beta):
    """Hertz normal force with damping.

    Parameters
    ----------
    delta : overlap (m, > 0)
    vn : normal relative velocity (m/s, positive = separating)
    estar, rstar, mstar : effective Young's modulus (Pa), radius (m), mass (kg)
    beta : ln(e)/sqrt(ln(e)^2 + pi^2) (<= 0)

    Returns
    -------
    f_total : elastic + damping force along the normal (N, positive = repulsive)
    f_elastic : elastic part (N)
    a : sqrt(R* delta), the contact radius (m), reused by the tangential and rolling models
    """
    a = math.sqrt(rstar * delta)
    f_el = (4.0 / 3.0) * estar * a * delta
    sn = 2.0 * estar * a
    gamma = -2.0 * SQRT_5_6 * beta * math.sqrt(sn * mstar)
    return f_el - gamma * vn, f_el, a
