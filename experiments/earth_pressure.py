"""Passive earth pressure on a wide blade pushed through a granular bed: a known answer for draft tests.

A wide blade (a retaining wall in soil-mechanics terms) of working depth d moves horizontally into
a bed of bulk unit weight gamma (N/m^3) and internal friction angle phi. At failure the soil in front
of it is in the passive state: classical limit equilibrium in plane strain gives the force per
unit width ``P = 0.5 * gamma * d^2 * Kp`` (+ ``2 c sqrt(Kp) d`` for a cohesion c), with the passive
coefficient Kp from

* Rankine (smooth vertical wall, level surface): ``Kp = tan^2(45 deg + phi/2) = (1 + sin phi) / (1 - sin phi)``.
* Coulomb (a planar failure surface through the blade's tip; wall friction angle delta, wall face
  at alpha from the horizontal, soil surface rising at beta away from the wall)::

      Kp = sin^2(alpha - phi) / ( sin^2(alpha) sin(alpha + delta)
             [1 - sqrt( sin(phi + delta) sin(phi + beta) / (sin(alpha + delta) sin(alpha + beta)) )]^2 )

  This is the minimum over the failure-plane angle of the wedge force. It is the formula of
  B. M. Das, *Principles of Geotechnical Engineering*, chapter "Lateral Earth Pressure" (Coulomb's
  passive pressure), written there with the wall angle from the vertical, theta = 90 deg - alpha
  (``cos^2(phi + theta) / (cos^2 theta cos(delta - theta) [1 - sqrt(sin(phi + delta) sin(phi + beta) /
  (cos(delta - theta) cos(beta - theta)))]^2)``, beta being Das's alpha); check the sign of theta in
  the edition's figure against the convention below. It reduces to Rankine at delta = 0,
  alpha = 90, beta = 0.

Conventions: alpha is measured on the blade's side, so alpha equals a tool's rake angle: 90 is a
vertical blade and alpha < 90 is a face whose top trails its tip, leaning back under the soil it
lifts. In the passive state the soil rises along the face, so the wall's force on the soil is
inclined delta below the face normal: its horizontal component (the draft) is ``P sin(alpha + delta)``
(``P cos(delta)`` for a vertical wall) and the soil pushes the tool down with ``P cos(alpha + delta)``
(up with ``P sin(delta)`` for a vertical wall).

Limits: plane strain (a blade much wider than deep; a narrow tine also moves soil sideways and needs
a 3D model such as Godwin & Spoor's or McKyes & Ali's), quasi-static, no inertia (speed) term, no
surcharge, rigid-plastic soil at failure. Coulomb's planar surface overestimates Kp for rough walls
(delta > phi/2 or so) compared with curved (log-spiral) surfaces. The cohesion term is Bell's
extension of Rankine, exact only for a smooth vertical wall with a level surface. A cohesionless DEM
bed is expected to approach these values only for a wide, slowly moving blade.
"""

from __future__ import annotations

import math

import numpy as np

from core.errors import ConfigError

__all__ = ["rankine_kp", "coulomb_kp", "passive_force", "horizontal_draft", "ANALYTIC_KEY"]

ANALYTIC_KEY = "experiments.draft.analytic"  # dotted config path that error messages name


def _real(name: str, value, allowed: str, ok) -> float:
    """``value`` as a float if it is a finite real number with ``ok(value)``, else a ConfigError."""
    key = f"{ANALYTIC_KEY}.{name}"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not math.isfinite(float(value)):
        raise ConfigError(f"{key}: {value!r} is not a finite number; allowed: {allowed}; "
                          f"fix: give {name} as a number")
    v = float(value)
    if not ok(v):
        raise ConfigError(f"{key}: {value!r} is out of range; allowed: {allowed}; fix: set {name} within that range")
    return v


def _phi(phi_deg) -> float:
    return _real("phi_deg", phi_deg, "0 < phi_deg < 90 (internal friction angle in degrees, e.g. 30)",
                 lambda v: 0.0 < v < 90.0)


def rankine_kp(phi_deg: float) -> float:
    """Rankine's passive earth pressure coefficient ``tan^2(45 + phi/2)`` (smooth vertical wall, level surface).

    Parameters
    ----------
    phi_deg : float
        Internal friction angle of the soil (degrees), 0 < phi_deg < 90.
    """
    phi = _phi(phi_deg)
    return math.tan(math.radians(45.0 + 0.5 * phi)) ** 2


def coulomb_kp(phi_deg: float, delta_deg: float, alpha_deg: float = 90.0, beta_deg: float = 0.0) -> float:
    """Coulomb's passive earth pressure coefficient (formula and conventions in the module docstring).

    Parameters
    ----------
    phi_deg : float
        Internal friction angle of the soil (degrees), 0 < phi_deg < 90.
    delta_deg : float
        Soil-wall friction angle (degrees), 0 <= delta_deg <= phi_deg.
    alpha_deg : float
        Angle of the wall face from the horizontal, on the wall's side (= a tool's rake angle; 90 =
        vertical), phi_deg < alpha_deg < 180.
    beta_deg : float
        Slope of the soil surface, rising away from the wall (degrees), -phi_deg <= beta_deg <= phi_deg.

    Returns
    -------
    float
        Kp, such that the passive force per unit width is ``0.5 gamma H^2 Kp`` with H the wall's
        vertical height.

    Raises
    ------
    ConfigError
        A value out of range, or a combination for which no planar wedge limits the force
        (``sin(phi + delta) sin(phi + beta) >= sin(alpha + delta) sin(alpha + beta)``).
    """
    phi = _phi(phi_deg)
    delta = _real("delta_deg", delta_deg, f"0 <= delta_deg <= phi_deg ({phi:g}) (wall friction angle in degrees)",
                  lambda v: 0.0 <= v <= phi)
    alpha = _real("alpha_deg", alpha_deg, f"phi_deg ({phi:g}) < alpha_deg < 180 (wall face from the horizontal, "
                  f"90 = vertical)", lambda v: phi < v < 180.0)
    beta = _real("beta_deg", beta_deg, f"-phi_deg <= beta_deg <= phi_deg ({phi:g}) (surface slope in degrees)",
                 lambda v: -phi <= v <= phi)
    p, d, a, b = (math.radians(x) for x in (phi, delta, alpha, beta))
    s_ad, s_ab = math.sin(a + d), math.sin(a + b)
    ratio = math.sin(p + d) * math.sin(p + b) / (s_ad * s_ab) if s_ad > 0.0 and s_ab > 0.0 else math.inf
    if not ratio < 1.0:
        raise ConfigError(
            f"{ANALYTIC_KEY}: phi_deg={phi:g}, delta_deg={delta:g}, alpha_deg={alpha:g}, beta_deg={beta:g} "
            f"admit no Coulomb passive wedge (sin(phi+delta) sin(phi+beta) / (sin(alpha+delta) sin(alpha+beta)) "
            f"= {ratio:.4g}); allowed: combinations where that ratio is < 1; fix: reduce delta_deg or beta_deg, "
            f"or use a wall face closer to vertical")
    return math.sin(a - p) ** 2 / (math.sin(a) ** 2 * s_ad * (1.0 - math.sqrt(ratio)) ** 2)


def passive_force(gamma: float, depth: float, width: float, kp: float, cohesion: float = 0.0) -> float:
    """Passive force on a blade, ``(0.5 gamma depth^2 kp + 2 cohesion sqrt(kp) depth) width`` (N).

    Parameters
    ----------
    gamma : float
        Bulk unit weight of the bed, density x g (N/m^3), > 0.
    depth : float
        Working depth, the blade's vertical height in the soil (m), >= 0.
    width : float
        Blade width across the travel direction (m), > 0.
    kp : float
        Passive coefficient (from :func:`rankine_kp` or :func:`coulomb_kp`), > 0.
    cohesion : float
        Soil cohesion (Pa), >= 0; 0 for a cohesionless bed.

    Returns
    -------
    float
        The force (N), inclined at the wall friction angle to the face normal.
    """
    g = _real("gamma", gamma, "gamma > 0 (bulk unit weight in N/m^3, e.g. 1600 * 9.81)", lambda v: v > 0.0)
    d = _real("depth", depth, "depth >= 0 (m)", lambda v: v >= 0.0)
    w = _real("width", width, "width > 0 (m)", lambda v: v > 0.0)
    k = _real("kp", kp, "kp > 0 (passive earth pressure coefficient)", lambda v: v > 0.0)
    c = _real("cohesion", cohesion, "cohesion >= 0 (Pa)", lambda v: v >= 0.0)
    return (0.5 * g * d * d * k + 2.0 * c * math.sqrt(k) * d) * w


def horizontal_draft(gamma: float, depth: float, width: float, phi_deg: float, delta_deg: float = 0.0,
                     alpha_deg: float = 90.0, beta_deg: float = 0.0, cohesion: float = 0.0) -> float:
    """Horizontal component of the Coulomb passive force on a blade, ``P sin(alpha + delta)`` (N).

    ``P = passive_force(gamma, depth, width, coulomb_kp(phi_deg, delta_deg, alpha_deg, beta_deg),
    cohesion)``; for a vertical wall this is ``P cos(delta)``. Arguments as in those functions.
    """
    kp = coulomb_kp(phi_deg, delta_deg, alpha_deg, beta_deg)
    p = passive_force(gamma, depth, width, kp, cohesion)
    return p * math.sin(math.radians(float(alpha_deg) + float(delta_deg)))
