"""JKR adhesion (Johnson, Kendall and Roberts 1971) with surface energy gamma, EDEM's form.

The JKR normal force at contact radius a, for surface energy gamma (J/m2; work of adhesion 2 gamma):

    F_JKR(a) = 4 E* a^3 / (3 R*) - 4 sqrt(pi gamma E*) a^(3/2)       (positive = repulsive)
    delta(a) = a^2 / R* - sqrt(4 pi gamma a / E*)

For an overlap delta >= 0 the contact radius is the root of delta(a) = delta above
a_0 = (4 pi gamma R*^2 / E*)^(1/3) (the radius at delta = 0; delta(a) is increasing and convex
there, so Newton's method from a_0 + sqrt(R* delta), an upper bound, converges monotonically).

The engine keeps its Hertz elastic force 4/3 E* sqrt(R*) delta^(3/2) (friction, damping and the
rolling models see it as for every contact) and adds the JKR attraction

    F_attr(delta) = F_Hertz(delta) - F_JKR(a(delta)) >= 0,

so the total elastic normal force is the JKR one. At delta = 0 the force is -8/3 pi gamma R*
(8/9 of JKR's pull-off force 3 pi gamma R*, which theory reaches at a small negative overlap); at
large delta the attraction tends to the constant 2 pi gamma R* (expanding a(delta), the first-order
terms cancel): under load JKR is Hertz less a constant pull.

Simplification (documented in docs/engine.md): the attraction acts while the surfaces overlap;
JKR's necking, the tension that holds a separating pair together down to a negative overlap,
is left out, so a pair releases at delta = 0 with the force above.
"""

from __future__ import annotations

import math

from ..jit import kernel


@kernel
def jkr_radius(delta, rstar, estar, gamma):
    """Contact radius a (m) of the JKR contact at overlap delta >= 0 (Newton, monotone)."""
    c = math.sqrt(4.0 * math.pi * gamma / estar)
    a0 = (4.0 * math.pi * gamma * rstar * rstar / estar) ** (1.0 / 3.0)
    a = a0 + math.sqrt(rstar * delta)
    for _ in range(50):
        sa = math.sqrt(a)
        g = a * a / rstar - c * sa - delta
        dg = 2.0 * a / rstar - 0.5 * c / sa
        step = g / dg
        a -= step
        if step <= 1e-13 * a:
            break
    return a


@kernel
def jkr_force(delta, rstar, estar, gamma):
    """The JKR elastic normal force (N, positive = repulsive) at overlap delta >= 0."""
    a = jkr_radius(delta, rstar, estar, gamma)
    return 4.0 * estar * a * a * a / (3.0 * rstar) - 4.0 * math.sqrt(math.pi * gamma * estar) * a ** 1.5


@kernel
def jkr_attraction(delta, rstar, estar, gamma):
    """F_Hertz(delta) - F_JKR(delta) (N, >= 0): what the engine subtracts from its Hertz force."""
    return (4.0 / 3.0) * estar * math.sqrt(rstar) * delta ** 1.5 - jkr_force(delta, rstar, estar, gamma)
