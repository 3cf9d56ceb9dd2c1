"""The orientation update `dem.integrate_math.quat_turn` against the closed form it replaces.

Small turns (every turn of a time step) take the Taylor series of sin(h) / (2 h) and cos(h) and a
Newton step for the normalisation; larger ones the closed form. Both must give the exact rotation
quaternion exp(r / 2) q to the rounding of a double, on either side of the switch, and a
quaternion turned a million times must stay of unit length.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from dem.integrate_math import omega_from_l, quat_rotate_vec, quat_turn

Q = np.array([0.9, 0.1, 0.3, -0.2]) / np.linalg.norm([0.9, 0.1, 0.3, -0.2])
AXIS = np.array([0.3, -0.8, 0.52]) / np.linalg.norm([0.3, -0.8, 0.52])


def _exact_turn(q, r):
    """exp(r / 2) q normalised, with sin and cos of the half angle from exact rational series."""
    ang = Fraction(math.sqrt(sum(x * x for x in r)))
    h = ang / 2
    # 40 terms of each series in exact arithmetic: exact far below a double's rounding for h < 2
    s = sum(((-1) ** k) * h ** (2 * k + 1) / math.factorial(2 * k + 1) for k in range(40))
    c = sum(((-1) ** k) * h ** (2 * k) / math.factorial(2 * k) for k in range(40))
    s, c = float(s), float(c)
    u = [x / float(ang) for x in r]
    a = np.array([c, s * u[0], s * u[1], s * u[2]])
    b = np.asarray(q)
    out = np.array([
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ])
    return out / np.linalg.norm(out)


# half angles across the series' range, its switch at h = 0.01, and the closed form beyond
@pytest.mark.parametrize("angle", [1e-14, 1e-9, 1e-6, 1e-4, 1e-3, 0.0199, 0.019999999, 0.02, 0.0200001, 0.05, 0.7, 3.0])
def test_turn_is_the_exact_rotation_to_rounding(angle):
    r = angle * AXIS
    got = np.array(quat_turn(*Q, *r))
    want = _exact_turn(Q, r)
    assert np.max(np.abs(got - want)) <= 4e-16
    assert abs(np.dot(got, got) - 1.0) <= 4e-16


def test_zero_turn_leaves_the_quaternion_as_it_is():
    assert quat_turn(*Q, 0.0, 0.0, 0.0) == tuple(Q)


def test_a_million_small_turns_keep_unit_length_and_add_up():
    """1e6 turns of 2e-6 rad about one axis: a unit quaternion, turned by 2 rad as one turn would.

    The million products round: 1.4e-12 away from the single turn with the series, 1.9e-12 with
    the closed form it replaced (both measured; a bias of half an ulp a product would be 1e-10)."""
    q = tuple(Q)
    step = 2e-6 * AXIS
    for _ in range(1_000_000):
        q = quat_turn(*q, *step)
    q = np.array(q)
    assert abs(np.dot(q, q) - 1.0) < 1e-15
    assert np.max(np.abs(q - _exact_turn(Q, 2.0 * AXIS))) < 1e-11


def test_omega_from_l_inverts_l_from_omega():
    """L = R I R^T omega for a body with principal moments I: omega_from_l gives omega back."""
    i = (2.0e-9, 3.5e-9, 5.0e-9)
    w_body = np.array([30.0, -20.0, 45.0])
    lx, ly, lz = quat_rotate_vec(*Q, *(w_body * i))
    w_world = np.array(quat_rotate_vec(*Q, *w_body))
    got = np.array(omega_from_l(*Q, *i, lx, ly, lz))
    np.testing.assert_allclose(got, w_world, rtol=0, atol=1e-13 * np.linalg.norm(w_world))
