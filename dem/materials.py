"""Materials, material-pair interactions and the effective contact properties derived from them.

Effective values follow Hertz-Mindlin as in EDEM and LIGGGHTS (docs/engine.md, "Physics"):

    E = 2 G (1 + nu)
    1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j
    1/G* = 2 (2 - nu_i)(1 + nu_i)/E_i + 2 (2 - nu_j)(1 + nu_j)/E_j   (= (2 - nu_i)/G_i + (2 - nu_j)/G_j)
    beta = ln(e) / sqrt(ln(e)^2 + pi^2)

Per-contact values (R*, m*) are formed in the kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, make_dataclass

import numpy as np

from .coefficients import COEFFICIENTS, COLUMNS, damping_beta  # noqa: F401 (damping_beta: re-exported)
from core.errors import ConfigError


@dataclass(frozen=True)
class Material:
    """An isotropic elastic material.

    Parameters
    ----------
    name : str
    density : float
        kg/m3, > 0.
    shear_modulus : float
        Pa, > 0.
    poisson_ratio : float
        In (-1, 0.5).
    """

    name: str
    density: float
    shear_modulus: float
    poisson_ratio: float

    def __post_init__(self):
        _positive(f"materials.{self.name}.density", self.density, "kg/m3")
        _positive(f"materials.{self.name}.shear_modulus", self.shear_modulus, "Pa")
        nu = self.poisson_ratio
        if not (math.isfinite(nu) and -1.0 < nu < 0.5):
            raise ConfigError(
                f"materials.{self.name}.poisson_ratio: {nu!r} is not allowed; allowed: -1 < nu < 0.5 "
                "(soils and steels lie near 0.25-0.4)"
            )

    @property
    def youngs_modulus(self) -> float:
        """E = 2 G (1 + nu), Pa."""
        return 2.0 * self.shear_modulus * (1.0 + self.poisson_ratio)


def _check_interaction(self) -> None:
    key = f"interactions[{self.materials[0]}-{self.materials[1]}]"
    for c in COEFFICIENTS:
        v = getattr(self, c.name)
        if not (isinstance(v, (int, float)) and c.allows(v)):
            raise ConfigError(f"{key}.{c.name}: {v!r} is not allowed; allowed: {c.allowed_text()}")


def _beta(self) -> float:
    """Damping ratio term ln(e)/sqrt(ln^2 e + pi^2) (<= 0; 0 for e = 1)."""
    return damping_beta(self.restitution)


# The contact coefficients of one unordered material pair: ``materials`` (two names), then one field
# per coefficient of `dem.coefficients.COEFFICIENTS`, in that order (positional use follows it:
# Interaction(("soil", "steel"), restitution, static_friction, rolling_friction, cohesion, ...)),
# with its default and its allowed range checked on creation.
Interaction = make_dataclass(
    "Interaction",
    [("materials", tuple)]
    + [(c.name, float) if c.default is None else (c.name, float, field(default=c.default)) for c in COEFFICIENTS],
    frozen=True,
    namespace={"__post_init__": _check_interaction, "beta": property(_beta), "__module__": __name__,
               "__doc__": "Contact coefficients of one unordered material pair (dem.coefficients)."},
)


def effective_youngs(a: Material, b: Material) -> float:
    """E* (Pa) of a pair: 1/E* = (1-nu_a^2)/E_a + (1-nu_b^2)/E_b."""
    return 1.0 / ((1 - a.poisson_ratio**2) / a.youngs_modulus + (1 - b.poisson_ratio**2) / b.youngs_modulus)


def effective_shear(a: Material, b: Material) -> float:
    """G* (Pa) of a pair: 1/G* = (2-nu_a)/G_a + (2-nu_b)/G_b."""
    return 1.0 / ((2 - a.poisson_ratio) / a.shear_modulus + (2 - b.poisson_ratio) / b.shear_modulus)


# kernel constants: compiled code reads the values below (see dem/jit.py, cache key)
# Columns of the interaction table used by the kernels: positions in dem.coefficients.COLUMNS.
P_ESTAR = COLUMNS.index("ESTAR")  # effective Young's modulus E*, Pa
P_GSTAR = COLUMNS.index("GSTAR")  # effective shear modulus G*, Pa
P_BETA = COLUMNS.index("BETA")  # damping beta (<= 0), from the restitution
P_MU_S = COLUMNS.index("MU_S")  # static friction
P_MU_R = COLUMNS.index("MU_R")  # rolling friction
P_COH = COLUMNS.index("COH")  # linear cohesion energy density k, J/m3
P_ETA_R = COLUMNS.index("ETA_R")  # type C rolling damping ratio
P_GAMMA = COLUMNS.index("GAMMA")  # JKR surface energy gamma, J/m2
N_PAIR_PARAMS = len(COLUMNS)


def interaction_table(materials: list[Material], interactions: list[Interaction]) -> np.ndarray:
    """Build the symmetric (n_mat, n_mat, N_PAIR_PARAMS) float64 table the kernels index: per
    pair, its effective moduli, then each coefficient's column value (dem.coefficients).

    Pairs without an interaction are filled with NaN; the simulation refuses to start if a
    pair that can touch has none.
    """
    index = {m.name: k for k, m in enumerate(materials)}
    n = len(materials)
    table = np.full((n, n, N_PAIR_PARAMS), np.nan)
    for inter in interactions:
        for name in inter.materials:
            if name not in index:
                raise ConfigError(
                    f"interactions: material {name!r} is not defined; defined: {sorted(index)}"
                )
        i, j = index[inter.materials[0]], index[inter.materials[1]]
        a, b = materials[i], materials[j]
        row = np.zeros(N_PAIR_PARAMS)
        row[P_ESTAR] = effective_youngs(a, b)
        row[P_GSTAR] = effective_shear(a, b)
        for c in COEFFICIENTS:
            row[COLUMNS.index(c.column)] = c.to_column(getattr(inter, c.name))
        table[i, j] = row
        table[j, i] = row
    return table


def rayleigh_time(radius: float, material: Material) -> float:
    """Rayleigh time step T_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766) (s)."""
    return (
        math.pi
        * radius
        * math.sqrt(material.density / material.shear_modulus)
        / (0.1631 * material.poisson_ratio + 0.8766)
    )


def _positive(key: str, value: float, unit: str) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ConfigError(f"{key}: {value!r} is not allowed; allowed: a finite value > 0 ({unit})")
