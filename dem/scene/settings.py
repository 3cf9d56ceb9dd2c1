"""The global settings of a scene: domain, contact sub-models, time step, neighbour list, safety limits, outputs."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from core.validation import Bool, Model, Real, Vec3, fail, fmt_num
from .. import plausible as pl
from .common import NORMAL_MODELS, ROLLING_MODELS, TANGENTIAL_MODELS, check_corners


class Domain(Model):
    """Axis-aligned simulation box; particles whose centre leaves it are removed."""

    lower: Vec3 = Field(description="lower corner (m)")
    upper: Vec3 = Field(description="upper corner (m), > lower on every axis")

    @model_validator(mode="after")
    def _check_order(self) -> Domain:
        check_corners(self.lower, self.upper, fix="swap or correct the corner coordinates")
        return self

    def contains_box(self, lower: tuple[float, ...], upper: tuple[float, ...]) -> bool:
        return all(self.lower[i] <= lower[i] and upper[i] <= self.upper[i] for i in range(3))


class ContactSpec(Model):
    """Contact sub-models chosen by name; the engine combines them into one pair function."""

    normal: Literal[NORMAL_MODELS] = Field("hertz", description="normal force law")
    tangential: Literal[TANGENTIAL_MODELS] = Field("mindlin", description="tangential force law")
    rolling: Literal[ROLLING_MODELS] = Field(
        "type_a", description="rolling resistance: type_a = EDEM standard, cdt = LIGGGHTS-compatible"
    )


class TimeStepSettings(Model):
    """Time step: an explicit `value` or a fraction of the Rayleigh step."""

    rayleigh_fraction: Real = Field(
        0.25, gt=0, le=1, description="step as a fraction of the Rayleigh step (-), used when value is null"
    )
    value: Annotated[Optional[Real], pl.TIME_STEP] = Field(None, gt=0, description="explicit time step (s)")
    max_rayleigh_fraction: Real = Field(
        0.4, gt=0, le=1, description="largest accepted step as a fraction of the Rayleigh step (-)"
    )

    @model_validator(mode="after")
    def _check_fraction(self) -> TimeStepSettings:
        if self.value is None and self.rayleigh_fraction > self.max_rayleigh_fraction:
            fail(
                "must not exceed max_rayleigh_fraction "
                f"({fmt_num(self.max_rayleigh_fraction)}): the engine would refuse that step",
                got=self.rayleigh_fraction,
                allowed=f"0 < rayleigh_fraction <= {fmt_num(self.max_rayleigh_fraction)}",
                fix="lower rayleigh_fraction (0.2-0.3 is usual) or raise max_rayleigh_fraction",
                sub="rayleigh_fraction",
            )
        return self


class NeighborSettings(Model):
    skin: Optional[Real] = Field(None, gt=0, description="neighbour-list skin distance (m); null = engine default")


class SafetySettings(Model):
    """Limits beyond which a run is stopped as unstable."""

    max_overlap_fraction: Real = Field(
        0.25, gt=0, lt=1, description="largest overlap as a fraction of the smaller radius (-)"
    )
    max_speed: Annotated[Real, pl.Plausible(1e-3, 1e3, "m/s", "a speed limit")] = Field(50.0, gt=0, description="largest particle speed (m/s)")


class OutputSpec(Model):
    interval: Optional[Real] = Field(
        None, gt=0, description="time between particle-state snapshots (s); null = final state only"
    )
    format: Literal["csv", "parquet"] = Field("csv", description="particle-state file format")
    vtk: Bool = Field(True, description="also write VTK files (particles and walls) at each snapshot")
    wall_force_interval: Optional[Real] = Field(
        None, gt=0, description="time between wall force samples (s); null = every 1e-3 s"
    )
