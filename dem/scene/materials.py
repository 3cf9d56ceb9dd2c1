"""Materials, their pairwise interactions (one field per coefficient of `dem.coefficients`) and particle templates."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Optional

from pydantic import Field, create_model, field_validator, model_validator

from core.errors import ConfigError
from core.validation import Model, NamePair, Real, Sphere4, fail
from .. import coefficients as _coefficients
from .. import plausible as pl
from .common import BUILTIN_TEMPLATES


class MaterialSpec(Model):
    density: Annotated[Real, pl.DENSITY] = Field(gt=0, description="density (kg/m3)")
    shear_modulus: Annotated[Real, pl.SHEAR_MODULUS] = Field(gt=0, description="shear modulus G (Pa)")
    poisson_ratio: Real = Field(gt=-1, lt=0.5, description="Poisson's ratio (-)")


class _InteractionBase(Model):
    """Contact coefficients of one unordered material pair."""

    materials: NamePair = Field(description="the two material names (order does not matter)")

    def key(self) -> frozenset[str]:
        return frozenset(self.materials)


def _coefficient_field(c: _coefficients.Coefficient):
    """The schema field of a declared coefficient: its type with plausible range, bounds, default
    and description with the unit."""
    typ = Real if c.plausible is None else Annotated[Real, getattr(pl, c.plausible)]
    bounds = {("gt" if c.low_open else "ge"): c.low}
    if math.isfinite(c.high):
        bounds["le"] = c.high
    text = f"{c.description} ({c.unit})"
    if c.default is None:
        return typ, Field(description=text, **bounds)
    return typ, Field(c.default, description=text, **bounds)


# one field per coefficient of dem.coefficients.COEFFICIENTS, after ``materials``
InteractionSpec = create_model(
    "InteractionSpec", __base__=_InteractionBase, __module__=__name__,
    **{c.name: _coefficient_field(c) for c in _coefficients.COEFFICIENTS},
)


class TemplateSpec(Model):
    """A rigid multi-sphere particle shape: explicit spheres or a builtin, times `scale`.

    Positions and radii are both multiplied by `scale`.
    """

    spheres: Optional[list[Sphere4]] = Field(
        None, min_length=1, description="spheres as [x, y, z, radius] in the body frame (m), radius > 0"
    )
    builtin: Optional[Literal[BUILTIN_TEMPLATES]] = Field(None, description="name of a builtin shape")
    scale: Real = Field(1.0, gt=0, description="length scale factor (-)")

    @field_validator("spheres")
    @classmethod
    def _radii_positive(cls, spheres):
        for i, s in enumerate(spheres or ()):
            if s[3] <= 0:
                fail(
                    "radius (4th number) must be > 0",
                    got=list(s),
                    allowed="[x, y, z, radius] with radius > 0 (m)",
                    fix="give a positive radius in m",
                    sub=f"[{i}]",
                )
        return spheres

    def plausible_items(self):
        """Each sphere's radius times `scale` against the plausible particle size (`dem.plausible`)."""
        return [(f"spheres[{i}] (radius x scale)", s[3] * self.scale, pl.PARTICLE_RADIUS)
                for i, s in enumerate(self.spheres or ())]

    @model_validator(mode="after")
    def _one_source(self) -> TemplateSpec:
        if (self.spheres is None) == (self.builtin is None):
            fail(
                "give exactly one of spheres and builtin",
                got={"spheres": self.spheres, "builtin": self.builtin},
                allowed=f"spheres: [[x, y, z, r], ...] or builtin: one of {', '.join(BUILTIN_TEMPLATES)}",
                fix="keep one of the two keys",
            )
        return self


def template_named(templates: dict[str, TemplateSpec], name: str) -> TemplateSpec:
    """The template called ``name`` in ``templates``; a builtin shape that is not listed there has
    scale 1 (ConfigError listing the allowed names otherwise)."""
    if name in templates:
        return templates[name]
    if name in BUILTIN_TEMPLATES:
        return TemplateSpec(builtin=name)
    raise ConfigError(
        f"templates: no template {name!r}; allowed: {', '.join(list(templates) + list(BUILTIN_TEMPLATES))}"
    )
