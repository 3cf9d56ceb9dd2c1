"""Registry of contact sub-models: user-facing names -> integer codes the compiled pair function reads.

The contact law (`dem.contact.law.contact_law`) is one compiled function, for sphere pairs and
walls alike, that combines the chosen normal, tangential and rolling sub-models; each sub-model is
a pure ``@kernel`` function of overlap, relative velocities and parameters in its own module
(hertz.py, mindlin.py, rolling.py). Choosing by integer code keeps every combination in one cached
binary (numba cannot cache closures built at run time); the branch costs nothing measurable
because it is the same for every contact. Adding a sub-model = one kernel module + one entry here +
one branch in law.py.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

from core.errors import ConfigError

# kernel constants: compiled code reads the values below (see dem/jit.py, cache key)
NORMAL_MODELS = {"hertz": 0}
TANGENTIAL_MODELS = {"mindlin": 0, "none": 1}
ROLLING_MODELS = {"none": 0, "type_a": 1, "cdt": 2, "type_c": 3}


@dataclass(frozen=True)
class SubModel:
    """What a sub-model needs: the per-contact history columns it keeps and the interaction
    coefficients it reads (`dem.materials.Interaction` field names)."""

    history: int
    coefficients: tuple[str, ...]


# Declared once; the history layout follows from it: the tangential displacement in columns 0-2
# (kept even with `none`, which never writes it), then the rolling model's own columns.
TANGENTIAL_HISTORY = 3
SUB_MODELS = {
    ("normal", "hertz"): SubModel(0, ("restitution",)),
    ("tangential", "mindlin"): SubModel(3, ("static_friction",)),
    ("tangential", "none"): SubModel(0, ()),
    ("rolling", "none"): SubModel(0, ()),
    ("rolling", "type_a"): SubModel(0, ("rolling_friction",)),
    ("rolling", "cdt"): SubModel(0, ("rolling_friction",)),
    ("rolling", "type_c"): SubModel(3, ("rolling_friction", "rolling_damping")),
}

ROLL_NONE = 0
ROLL_TYPE_A = 1
ROLL_CDT = 2
ROLL_TYPE_C = 3
TANG_MINDLIN = 0
TANG_NONE = 1


@dataclass(frozen=True)
class ContactModel:
    """Names of the sub-models a simulation uses.

    Parameters
    ----------
    normal : {'hertz'}
    tangential : {'mindlin', 'none'}
    rolling : {'type_a', 'cdt', 'type_c', 'none'}
        'type_a' is EDEM's standard rolling friction (default); 'cdt' is LIGGGHTS-compatible;
        'type_c' the elastic-plastic spring-dashpot (EPSD, LIGGGHTS epsd), damping ratio from the
        interaction's ``rolling_damping``.
    """

    normal: str = "hertz"
    tangential: str = "mindlin"
    rolling: str = "type_a"

    def __post_init__(self):
        for key, table in (
            ("normal", NORMAL_MODELS),
            ("tangential", TANGENTIAL_MODELS),
            ("rolling", ROLLING_MODELS),
        ):
            _check_name(f"contact.{key}", getattr(self, key), table)

    @property
    def history_width(self) -> int:
        """Columns of per-contact history the kernels keep: 3 (tangential displacement) plus the
        rolling model's own (type C: its stored moment, columns 3-5)."""
        return TANGENTIAL_HISTORY + SUB_MODELS[("rolling", self.rolling)].history

    @property
    def coefficients(self) -> tuple[str, ...]:
        """The interaction coefficients the chosen sub-models read (cohesion and surface_energy
        act whenever they are non-zero, whatever the model)."""
        out = []
        for key in ("normal", "tangential", "rolling"):
            out += [c for c in SUB_MODELS[(key, getattr(self, key))].coefficients if c not in out]
        return tuple(out + ["cohesion", "surface_energy"])

    @property
    def codes(self) -> tuple[int, int, int]:
        """(normal, tangential, rolling) integer codes for the kernels."""
        return (
            NORMAL_MODELS[self.normal],
            TANGENTIAL_MODELS[self.tangential],
            ROLLING_MODELS[self.rolling],
        )


def _check_name(key: str, value: str, table: dict[str, int]) -> None:
    if value not in table:
        close = difflib.get_close_matches(str(value), list(table), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"{key}: unknown model {value!r}; allowed: {sorted(table)}.{hint}")
