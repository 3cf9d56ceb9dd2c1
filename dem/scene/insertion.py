"""Where and how particles are inserted: the regions (box, cylinder) and the insertion specs."""

from __future__ import annotations

from typing import Annotated, Literal, Optional, Union

from pydantic import Field, field_validator, model_validator

from core.validation import Bool, Fraction, Int, Model, Real, Vec3, check_fractions, fail, register_union_word
from .common import check_corners


class BoxRegionSpec(Model):
    kind: Literal["box"]
    lower: Vec3 = Field(description="lower corner (m)")
    upper: Vec3 = Field(description="upper corner (m)")

    @model_validator(mode="after")
    def _check_order(self) -> BoxRegionSpec:
        check_corners(self.lower, self.upper)
        return self

    def bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return self.lower, self.upper


class CylinderRegionSpec(Model):
    """Vertical cylinder (axis along z) from center[2] up to center[2] + height."""

    kind: Literal["cylinder"]
    center: Vec3 = Field(description="centre of the bottom face (m)")
    radius: Real = Field(gt=0, description="radius (m)")
    height: Real = Field(gt=0, description="height along z (m)")

    def bounds(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        c, r = self.center, self.radius
        return (c[0] - r, c[1] - r, c[2]), (c[0] + r, c[1] + r, c[2] + self.height)


Region = Annotated[Union[BoxRegionSpec, CylinderRegionSpec], Field(discriminator="kind")]
register_union_word(Region, "region")


class InsertionSpec(Model):
    """Particles placed at random, non-overlapping, inside a region (particle centres in it)."""

    name: str = Field(description="unique insertion name")
    material: str = Field(description="material name")
    mixture: dict[str, Fraction] = Field(
        min_length=1, description="template name -> mass fraction (-), summing to 1"
    )
    count: Optional[Int] = Field(None, gt=0, description="number of particles")
    mass: Optional[Real] = Field(None, gt=0, description="total particle mass (kg)")
    region: Region = Field(description="where particle centres are placed")
    rate: Optional[Real] = Field(None, gt=0, description="particles per second (1/s); null = all at once")
    start: Real = Field(0.0, ge=0, description="time of the first batch (s)")
    interval: Real = Field(0.01, gt=0, description="time between batches when rate is given (s)")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="initial velocity (m/s)")
    random_orientation: Bool = Field(True, description="random initial orientation of each particle")
    max_attempts: Int = Field(1000, gt=0, description="placement attempts per particle")

    _sums_to_one = field_validator("mixture")(classmethod(lambda cls, m: check_fractions(m)))

    @model_validator(mode="after")
    def _count_or_mass(self) -> InsertionSpec:
        if (self.count is None) == (self.mass is None):
            fail(
                "give exactly one of count and mass",
                got={"count": self.count, "mass": self.mass},
                allowed="count: number of particles (> 0), or mass: total mass in kg (> 0)",
                fix="keep one of the two keys (or set the other to null)",
            )
        return self
