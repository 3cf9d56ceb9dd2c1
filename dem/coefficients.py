"""The contact coefficients of a material pair, declared once.

Every coefficient a user sets per interaction (``interactions.<pair>.<name>`` in a scene or a
config, the parameter ``<pair>.<name>`` of a calibration) is one `Coefficient` in `COEFFICIENTS`.
Everything else follows from this list:

- the interaction table the kernels read (`dem.materials.interaction_table`): the columns are
  `COLUMNS`, the effective moduli of the two materials first, then one column per coefficient in
  the order declared, holding ``to_column(value)`` (e.g. the damping beta of a restitution); the
  kernels' column indices ``P_*`` (`dem.materials`) are positions in `COLUMNS`;
- the engine's record `dem.materials.Interaction` (fields, defaults, positional order, checks);
- the scene and config schema `dem.scene.InteractionSpec` (fields, defaults, bounds, units,
  descriptions, plausible ranges);
- the calibration parameter names (`experiments.config.COEFFICIENTS`).

A new coefficient is one entry here plus the kernel that reads its column (and the sub-model that
declares it in `dem.contact.models.SUB_MODELS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional

# kernel constants: the column layout below is compiled into the kernels (dem/jit.py, cache key)


def damping_beta(restitution: float) -> float:
    """beta = ln(e) / sqrt(ln(e)^2 + pi^2); e = 0.48 gives -0.22750."""
    le = math.log(restitution)
    return le / math.sqrt(le * le + math.pi * math.pi)


def _same(value: float) -> float:
    return float(value)


@dataclass(frozen=True)
class Coefficient:
    """One interaction coefficient.

    name : the key in a config and the field of `dem.materials.Interaction`
    column : the name of its interaction-table column (``P_<COLUMN>`` in `dem.materials`)
    symbol : its symbol in formulas and messages
    unit : "-" for a dimensionless coefficient
    description : what it is (the schema's description, with the unit appended)
    default : None = required
    low, low_open, high : the allowed range: value > low (low_open) or >= low, and <= high
    plausible : the name of its plausible range in `dem.plausible` (None: none)
    to_column : the value the kernels read (default: the coefficient itself)
    """

    name: str
    column: str
    symbol: str
    unit: str
    description: str
    default: Optional[float] = None
    low: float = 0.0
    low_open: bool = False
    high: float = math.inf
    plausible: Optional[str] = None
    to_column: Callable[[float], float] = _same

    def allows(self, value: float) -> bool:
        if not math.isfinite(value) or value > self.high:
            return False
        return value > self.low if self.low_open else value >= self.low

    def allowed_text(self) -> str:
        lo = f"{self.low:g} < {self.symbol}" if self.low_open else f"{self.symbol} >= {self.low:g}"
        return f"{lo} <= {self.high:g}" if math.isfinite(self.high) else f"a finite {lo}"


COEFFICIENTS: tuple[Coefficient, ...] = (
    Coefficient("restitution", "BETA", "e", "-", "coefficient of restitution", low=0.0, low_open=True, high=1.0,
                to_column=damping_beta),
    Coefficient("static_friction", "MU_S", "mu_s", "-", "coefficient of static (sliding) friction", plausible="FRICTION"),
    Coefficient("rolling_friction", "MU_R", "mu_r", "-", "coefficient of rolling friction (EDEM convention)",
                plausible="FRICTION"),
    Coefficient("cohesion", "COH", "k", "J/m3", "linear cohesion energy density k: attractive F = k A while in "
                "contact; 0 = none (particle-wall: adhesion)", default=0.0, plausible="COHESION_ENERGY"),
    Coefficient("rolling_damping", "ETA_R", "eta_r", "-", "viscous damping ratio of the type C rolling model",
                default=0.3),
    Coefficient("surface_energy", "GAMMA", "gamma", "J/m2", "JKR surface energy gamma: the JKR attraction while in "
                "contact (dem.contact.jkr); 0 = none", default=0.0, plausible="SURFACE_ENERGY"),
)

# the interaction table's columns: the pair's effective Young's and shear moduli (Pa, from the two
# materials), then one per coefficient
COLUMNS: tuple[str, ...] = ("ESTAR", "GSTAR") + tuple(c.column for c in COEFFICIENTS)
NAMES: tuple[str, ...] = tuple(c.name for c in COEFFICIENTS)
BY_NAME: dict[str, Coefficient] = {c.name: c for c in COEFFICIENTS}
