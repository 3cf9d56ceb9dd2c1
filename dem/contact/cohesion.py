"""Linear cohesion / adhesion: an attractive normal force F = k A while two surfaces overlap.

    F_coh = k A        (N, attractive, along the contact normal)

k is the cohesion energy density (J/m3) of the material pair (EDEM "Linear Cohesion", LIGGGHTS
``cohesion sjkr``). A is the geometric contact area, the circle where the two surfaces intersect:

- sphere-sphere (lens): A = pi a^2, a^2 = R_i^2 - ((d^2 - R_j^2 + R_i^2) / (2 d))^2, d the centre
  distance (LIGGGHTS sjkr's exact form; about pi R delta for equal spheres = 2 pi R* delta);
- sphere-wall: A = pi (R^2 - s^2), s the centre's distance from the wall.

It acts only while the surfaces overlap (no far field). Friction (the Coulomb cap) and the type A
rolling torque see the repulsive Hertz force only, as LIGGGHTS does by default and EDEM's JKR does
("friction uses only the positive part"). Particle-particle cohesion is k of the particle pair
(e.g. soil_soil.cohesion); particle-wall adhesion is k of the particle-wall pair
(soil_steel.cohesion). k = 0 switches it off.
"""

from __future__ import annotations

import math

from ..jit import kernel


@kernel
def lens_area(d2, ri, rj):
    """Area (m2) of the circle where two spheres of radii ri, rj at centre distance^2 d2 intersect."""
    t = d2 - rj * rj + ri * ri
    a2 = ri * ri - t * t / (4.0 * d2)
    return math.pi * a2 if a2 > 0.0 else 0.0


@kernel
def wall_area(r, s):
    """Area (m2) of the circle where a sphere of radius r at distance s < r cuts a flat wall."""
    a2 = r * r - s * s
    return math.pi * a2 if a2 > 0.0 else 0.0
