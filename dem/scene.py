"""Scene files: the validated description of one whole DEM simulation, and its loader.

A scene is a YAML file that names everything a run needs: the simulated time, the domain, the
contact sub-models, the materials and their pairwise interactions, the particle templates, the
insertions and the walls with their motion, and what to write. It holds names and numbers only;
the engine builder turns a :class:`Scene` into arrays and compiled kernels.

All quantities are SI: m, s, kg, Pa, rad/s (angles given in degrees end in ``_deg``).

Public API
----------
load_scene(path) -> Scene
    Read and validate a YAML scene file; relative file paths inside it (STL meshes) are resolved
    against the folder of the scene file and stored absolute.
parse_scene(data, base_dir=None) -> Scene
    Validate an already-loaded mapping (not modified).
Scene.to_dict()
    A plain, YAML-safe dict that :func:`parse_scene` turns back into an equal scene.

Every problem found is reported at once in a single :class:`~core.errors.ConfigError`, one line per
problem in the form ``dotted.key.path: problem (got VALUE); allowed: ...; fix: ...``.

Stored forms the engine can rely on
-----------------------------------
- 3-vectors are tuples of 3 finite floats.
- Wall directions (``normal``, ``axis``) are unit vectors; a rectangle's ``u_axis`` is made
  orthogonal to its ``normal`` and unit (``RectangleWall.v_axis`` = normal x u_axis).
- A mesh wall's ``file`` is an absolute path of an existing file.
- Every material pair that can touch (particle-particle, particle-wall) has exactly one
  interaction; use :meth:`Scene.interaction` to look one up in either order.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union

import numpy as np
from pydantic import (
    Field,
    ValidationError,
    ValidationInfo,
    create_model,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from core.errors import ConfigError
from core.validation import (
    CONSISTENCY,
    Bool,
    Fraction,
    Int,
    Model,
    NamePair,
    Real,
    RealOrInf,
    Sphere4,
    Vec2,
    Vec3,
    check_fractions,
    convert_error,
    did_you_mean,
    fail,
    fmt_num,
    problem_line,
    raise_problems,
    read_yaml,
    register_union_word,
    show,
)
from . import coefficients as _coefficients
from . import plausible as pl

__all__ = [
    "BUILTIN_TEMPLATES",
    "BOX_FACES",
    "WALL_KINDS",
    "REGION_KINDS",
    "NORMAL_MODELS",
    "TANGENTIAL_MODELS",
    "ROLLING_MODELS",
    "Domain",
    "ContactSpec",
    "TimeStepSettings",
    "NeighborSettings",
    "SafetySettings",
    "MaterialSpec",
    "InteractionSpec",
    "TemplateSpec",
    "BoxRegionSpec",
    "CylinderRegionSpec",
    "InsertionSpec",
    "MotionSpec",
    "PlaneWall",
    "RectangleWall",
    "DiscWall",
    "BoxWall",
    "CylinderWall",
    "ConeWall",
    "MeshWall",
    "OutputSpec",
    "Scene",
    "load_scene",
    "parse_scene",
]

# Names the engine provides; the scene only refers to them.
# names come from the registries, so a new sub-model or builtin shape is accepted here at once
from .contact import models as _models
from . import templates as _templates
from .walls import primitives as _primitives

NORMAL_MODELS = tuple(_models.NORMAL_MODELS)
TANGENTIAL_MODELS = tuple(_models.TANGENTIAL_MODELS)
ROLLING_MODELS = tuple(_models.ROLLING_MODELS)
BUILTIN_TEMPLATES = tuple(_templates.BUILTIN_TEMPLATES)
BOX_FACES = _primitives.BOX_FACES
WALL_KINDS = ("plane", "rectangle", "disc", "box", "cylinder", "cone", "mesh")
REGION_KINDS = ("box", "cylinder")

_FRACTION_SUM_TOL = 1e-6
# A stored unit vector is left as it is, so that to_dict -> parse_scene gives back equal floats.
_UNIT_TOL = 1e-14


def _unit(v: tuple[float, float, float], what: str) -> tuple[float, float, float]:
    n = math.hypot(v[0], v[1], v[2])  # no overflow of the squares for huge components
    if n == 0.0:
        fail(
            f"{what} must not be the zero vector",
            got=v,
            allowed="any non-zero [x, y, z] (normalised on load)",
            fix="give a direction, e.g. [0, 0, 1]",
        )
    if abs(n - 1.0) <= _UNIT_TOL:
        return v
    return (v[0] / n, v[1] / n, v[2] / n)



# --------------------------------------------------------------------------------------------------
# Global settings
# --------------------------------------------------------------------------------------------------


class Domain(Model):
    """Axis-aligned simulation box; particles whose centre leaves it are removed."""

    lower: Vec3 = Field(description="lower corner (m)")
    upper: Vec3 = Field(description="upper corner (m), > lower on every axis")

    @model_validator(mode="after")
    def _check_order(self) -> Domain:
        bad = [ax for ax, lo, hi in zip("xyz", self.lower, self.upper) if hi <= lo]
        if bad:
            fail(
                f"upper must be > lower on every axis; not so on {', '.join(bad)}",
                got={"lower": list(self.lower), "upper": list(self.upper)},
                allowed="upper[i] > lower[i] for x, y and z",
                fix="swap or correct the corner coordinates",
                sub="upper",
            )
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


# --------------------------------------------------------------------------------------------------
# Materials, interactions, templates
# --------------------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------------------
# Insertions
# --------------------------------------------------------------------------------------------------


class BoxRegionSpec(Model):
    kind: Literal["box"]
    lower: Vec3 = Field(description="lower corner (m)")
    upper: Vec3 = Field(description="upper corner (m)")

    @model_validator(mode="after")
    def _check_order(self) -> BoxRegionSpec:
        bad = [ax for ax, lo, hi in zip("xyz", self.lower, self.upper) if hi <= lo]
        if bad:
            fail(
                f"upper must be > lower on every axis; not so on {', '.join(bad)}",
                got={"lower": list(self.lower), "upper": list(self.upper)},
                allowed="upper[i] > lower[i] for x, y and z",
                fix="correct the corner coordinates",
                sub="upper",
            )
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


# --------------------------------------------------------------------------------------------------
# Walls
# --------------------------------------------------------------------------------------------------


class MotionSpec(Model):
    """Rigid motion during [start, end): translation plus rotation about an axis through `center`.

    The axis point is `center` at time `start` and moves with `velocity`; the wall turns at
    `angular_velocity` (rad/s, the vector is the axis, right-hand rule).
    """

    start: Real = Field(ge=0, description="segment start (s)")
    end: RealOrInf = Field(description="segment end (s), > start; .inf = until the end of the run")
    velocity: Vec3 = Field((0.0, 0.0, 0.0), description="translation velocity (m/s)")
    angular_velocity: Vec3 = Field((0.0, 0.0, 0.0), description="angular velocity (rad/s)")
    center: Vec3 = Field((0.0, 0.0, 0.0), description="a point on the rotation axis at time start (m)")

    @model_validator(mode="after")
    def _end_after_start(self) -> MotionSpec:
        if not self.end > self.start:
            fail(
                f"must be > start ({fmt_num(self.start)} s)",
                got=self.end,
                allowed="end > start (s), or .inf",
                fix="correct start or end",
                sub="end",
            )
        return self


class _WallBase(Model):
    name: str = Field(description="unique wall name")
    material: str = Field(description="material name")
    reference_point: Vec3 = Field(
        (0.0, 0.0, 0.0), description="point the recorded wall torque is taken about (m); moves with the wall"
    )
    motion: list[MotionSpec] = Field(
        default_factory=list, description="motion segments in time order, non-overlapping"
    )

    @field_validator("motion")
    @classmethod
    def _in_order(cls, motion):
        for i in range(1, len(motion)):
            prev, seg = motion[i - 1], motion[i]
            if seg.start < prev.end:
                fail(
                    f"motion[{i}] ({fmt_num(seg.start)}-{fmt_num(seg.end)} s) overlaps or precedes "
                    f"motion[{i - 1}] ({fmt_num(prev.start)}-{fmt_num(prev.end)} s)",
                    got=seg.start,
                    allowed=f"motion[{i}].start >= motion[{i - 1}].end = {fmt_num(prev.end)} s "
                    "(segments in time order, not overlapping)",
                    fix=f"start motion[{i}] at or after {fmt_num(prev.end)} s, or reorder the segments",
                    sub=f"[{i}].start",
                )
        return motion


class PlaneWall(_WallBase):
    """Infinite one-sided plane; particles on the side `normal` points to are pushed out."""

    kind: Literal["plane"]
    point: Vec3 = Field(description="a point on the plane (m)")
    normal: Vec3 = Field(description="normal (-), stored as a unit vector")

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v):
        return _unit(v, "normal")


class RectangleWall(_WallBase):
    """Two-sided rectangle of size[0] along u_axis and size[1] along v_axis = normal x u_axis."""

    kind: Literal["rectangle"]
    center: Vec3 = Field(description="centre (m)")
    normal: Vec3 = Field(description="normal (-), stored as a unit vector")
    u_axis: Vec3 = Field(description="first in-plane axis (-), stored orthogonalised and unit")
    size: Vec2 = Field(description="side lengths [a, b] along u_axis and v_axis (m), > 0")

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v):
        return _unit(v, "normal")

    @field_validator("u_axis")
    @classmethod
    def _orthonormal(cls, u, info: ValidationInfo):
        u = _unit(u, "u_axis")
        n = info.data.get("normal")
        if n is None:  # normal itself is invalid and reported
            return u
        d = u[0] * n[0] + u[1] * n[1] + u[2] * n[2]
        if abs(d) <= _UNIT_TOL:
            return u
        w = (u[0] - d * n[0], u[1] - d * n[1], u[2] - d * n[2])
        if math.hypot(w[0], w[1], w[2]) < 1e-6:
            fail(
                "must not be parallel to normal",
                got=u,
                allowed="a direction in the plane of the rectangle",
                fix="give a u_axis perpendicular (or at least not parallel) to normal",
            )
        return _unit(w, "u_axis")

    @field_validator("size")
    @classmethod
    def _positive_size(cls, size):
        if min(size) <= 0:
            fail("both sides must be > 0", got=size, allowed="[a, b] with a, b > 0 (m)", fix="give positive lengths")
        return size

    @property
    def v_axis(self) -> tuple[float, float, float]:
        n, u = self.normal, self.u_axis
        return (n[1] * u[2] - n[2] * u[1], n[2] * u[0] - n[0] * u[2], n[0] * u[1] - n[1] * u[0])


class DiscWall(_WallBase):
    kind: Literal["disc"]
    center: Vec3 = Field(description="centre (m)")
    normal: Vec3 = Field(description="normal (-), stored as a unit vector")
    radius: Real = Field(gt=0, description="radius (m)")

    @field_validator("normal")
    @classmethod
    def _unit_normal(cls, v):
        return _unit(v, "normal")


class BoxWall(_WallBase):
    """Axis-aligned box made of the listed faces (rectangles); particles are kept inside."""

    kind: Literal["box"]
    lower: Vec3 = Field(description="lower corner (m)")
    upper: Vec3 = Field(description="upper corner (m)")
    faces: list[Literal[BOX_FACES]] = Field(
        default_factory=lambda: list(BOX_FACES), min_length=1, description="faces to build"
    )

    @field_validator("faces")
    @classmethod
    def _unique_faces(cls, faces):
        dup = sorted({f for f in faces if faces.count(f) > 1})
        if dup:
            fail(
                f"faces listed more than once: {', '.join(dup)}",
                got=faces,
                allowed=f"each of {', '.join(BOX_FACES)} at most once",
                fix="remove the repeated names",
            )
        return faces

    @model_validator(mode="after")
    def _check_order(self) -> BoxWall:
        bad = [ax for ax, lo, hi in zip("xyz", self.lower, self.upper) if hi <= lo]
        if bad:
            fail(
                f"upper must be > lower on every axis; not so on {', '.join(bad)}",
                got={"lower": list(self.lower), "upper": list(self.upper)},
                allowed="upper[i] > lower[i] for x, y and z",
                fix="correct the corner coordinates",
                sub="upper",
            )
        return self


class CylinderWall(_WallBase):
    """Lateral surface of a cylinder from base_center along axis, optionally closed at the base."""

    kind: Literal["cylinder"]
    base_center: Vec3 = Field(description="centre of the base circle (m)")
    axis: Vec3 = Field(description="axis direction (-), stored as a unit vector")
    radius: Real = Field(gt=0, description="radius (m)")
    height: Real = Field(gt=0, description="length along axis (m)")
    bottom: Bool = Field(False, description="add a closing disc at the base")

    @field_validator("axis")
    @classmethod
    def _unit_axis(cls, v):
        return _unit(v, "axis")


class ConeWall(_WallBase):
    """Lateral surface of a truncated cone (a funnel when radius_bottom is the outlet)."""

    kind: Literal["cone"]
    base_center: Vec3 = Field(description="centre of the bottom circle (m)")
    axis: Vec3 = Field(description="axis direction from bottom to top (-), stored as a unit vector")
    height: Real = Field(gt=0, description="length along axis (m)")
    radius_bottom: Real = Field(ge=0, description="radius at base_center (m)")
    radius_top: Real = Field(ge=0, description="radius at base_center + height * axis (m)")

    @field_validator("axis")
    @classmethod
    def _unit_axis(cls, v):
        return _unit(v, "axis")

    @model_validator(mode="after")
    def _not_degenerate(self) -> ConeWall:
        if self.radius_bottom == 0 and self.radius_top == 0:
            fail(
                "radius_bottom and radius_top must not both be 0",
                got={"radius_bottom": self.radius_bottom, "radius_top": self.radius_top},
                allowed="radii >= 0 (m), at least one > 0",
                fix="give the outlet and inlet radii",
            )
        return self


class MeshWall(_WallBase):
    """Triangle mesh from an STL file, placed by x_world = R(rotate_deg) (scale * x_file) + translate."""

    kind: Literal["mesh"]
    file: str = Field(description="STL file; stored as an absolute path")
    scale: Real = Field(1.0, gt=0, description="factor from file units to m (0.001 for mm)")
    translate: Vec3 = Field((0.0, 0.0, 0.0), description="translation applied last (m)")
    rotate_deg: Vec3 = Field(
        (0.0, 0.0, 0.0), description="intrinsic x-y-z Euler angles (degrees), applied before translate"
    )

    @field_validator("file")
    @classmethod
    def _resolve(cls, file, info: ValidationInfo):
        base = (info.context or {}).get("base_dir")
        p = Path(file).expanduser()
        if not p.is_absolute():
            p = Path(base if base is not None else os.getcwd()) / p
        p = Path(os.path.normpath(p.absolute()))
        if not p.is_file():
            fail(
                f"STL file not found: {p}",
                got=file,
                allowed="a path to an existing STL file, absolute or relative to the scene file's folder",
                fix=f"create {p} or correct the path",
            )
        return str(p)

    def rotation_matrix(self) -> np.ndarray:
        """R, shape (3, 3): intrinsic rotations about x, then the new y, then the new z.

        Equal to Rx(a) @ Ry(b) @ Rz(c) acting on column vectors.
        """
        a, b, c = (math.radians(t) for t in self.rotate_deg)
        ca, sa, cb, sb, cc, sc = math.cos(a), math.sin(a), math.cos(b), math.sin(b), math.cos(c), math.sin(c)
        rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
        ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
        rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
        return rx @ ry @ rz


Wall = Annotated[
    Union[PlaneWall, RectangleWall, DiscWall, BoxWall, CylinderWall, ConeWall, MeshWall],
    Field(discriminator="kind"),
]
register_union_word(Wall, "wall")
register_union_word(Region, "region")


# --------------------------------------------------------------------------------------------------
# Scene
# --------------------------------------------------------------------------------------------------


class Scene(Model):
    """A whole DEM simulation. See the module docstring and ``scenes/demo_pile.yaml``."""

    name: str = Field("scene", description="scene name, used for output folders")
    seed: Int = Field(0, ge=0, description="random seed")
    threads: Optional[Int] = Field(None, ge=1, description="worker threads; null = all cores")
    duration: Real = Field(gt=0, description="simulated time (s)")
    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="gravitational acceleration (m/s2)")
    domain: Domain = Field(description="simulation box (m)")
    contact: ContactSpec = Field(default_factory=ContactSpec, description="contact sub-models")
    time_step: TimeStepSettings = Field(default_factory=TimeStepSettings, description="time step")
    neighbor: NeighborSettings = Field(default_factory=NeighborSettings, description="neighbour list")
    safety: SafetySettings = Field(default_factory=SafetySettings, description="stability limits")
    materials: dict[str, MaterialSpec] = Field(min_length=1, description="material name -> properties")
    interactions: list[InteractionSpec] = Field(
        default_factory=list, description="one entry per unordered material pair that can touch"
    )
    templates: dict[str, TemplateSpec] = Field(default_factory=dict, description="template name -> shape")
    insertions: list[InsertionSpec] = Field(default_factory=list, description="particle insertions")
    walls: list[Wall] = Field(default_factory=list, description="walls")
    outputs: OutputSpec = Field(default_factory=OutputSpec, description="what to write")
    allow_implausible: list[str] = Field(
        default_factory=list, description="dotted keys whose values may lie outside their plausible range "
                                          "(dem.plausible); 'section.*' for a whole section")

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        problems = _cross_check(_View.from_scene(self)) + _placement_check(self)
        if problems:
            raise PydanticCustomError(
                CONSISTENCY,
                "{summary}",
                {"summary": "; ".join(problems), "problems": problems},
            )
        return self

    # ---- convenience -----------------------------------------------------------------------

    def particle_materials(self) -> tuple[str, ...]:
        """Materials of inserted particles, in order of first use."""
        return tuple(dict.fromkeys(ins.material for ins in self.insertions))

    def wall_materials(self) -> tuple[str, ...]:
        """Materials of walls, in order of first use."""
        return tuple(dict.fromkeys(w.material for w in self.walls))

    def materials_used(self) -> tuple[str, ...]:
        """Materials used by insertions or walls, in order of first use (insertions first)."""
        return tuple(dict.fromkeys(self.particle_materials() + self.wall_materials()))

    def required_pairs(self) -> tuple[tuple[str, str], ...]:
        """Unordered material pairs that can touch: particle-particle and particle-wall."""
        return _required_pairs(self.particle_materials(), self.wall_materials())

    def interaction(self, a: str, b: str) -> InteractionSpec:
        """The interaction of materials `a` and `b`, in either order."""
        key = frozenset((a, b))
        for it in self.interactions:
            if it.key() == key:
                return it
        raise ConfigError(
            f"interactions: no entry for the material pair ({a}, {b}); "
            f"fix: add {{materials: [{a}, {b}], restitution: ..., static_friction: ..., rolling_friction: ...}}"
        )

    def template(self, name: str) -> TemplateSpec:
        """The template called `name`; a builtin that is not listed under templates has scale 1."""
        if name in self.templates:
            return self.templates[name]
        if name in BUILTIN_TEMPLATES:
            return TemplateSpec(builtin=name)
        raise ConfigError(
            f"templates: no template {name!r}; allowed: {', '.join(list(self.templates) + list(BUILTIN_TEMPLATES))}"
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of lists, str, float, int, bool and None that parse_scene reads back."""
        return _yaml_safe(self.model_dump(mode="python"))


def _yaml_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _yaml_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_yaml_safe(v) for v in obj]
    return obj


# --------------------------------------------------------------------------------------------------
# Cross-reference checks. They run on the raw mapping too, so that they are reported together with
# the per-field problems instead of only after those are fixed.
# --------------------------------------------------------------------------------------------------


@dataclass
class _View:
    materials: Optional[list[str]]  # None: materials section unusable (reported elsewhere)
    templates: list[str]
    interactions: list[tuple[int, tuple[str, str]]]
    insertions: list[tuple[int, Optional[str], Optional[str], list[str]]]  # index, name, material, mixture
    walls: list[tuple[int, Optional[str], Optional[str]]]  # index, name, material

    @classmethod
    def from_scene(cls, s: Scene) -> _View:
        return cls(
            materials=list(s.materials),
            templates=list(s.templates),
            interactions=[(i, it.materials) for i, it in enumerate(s.interactions)],
            insertions=[(i, x.name, x.material, list(x.mixture)) for i, x in enumerate(s.insertions)],
            walls=[(i, w.name, w.material) for i, w in enumerate(s.walls)],
        )

    @classmethod
    def from_raw(cls, data: Mapping) -> _View:
        def seq(key):
            v = data.get(key)
            return list(enumerate(v)) if isinstance(v, list) else []

        def text(entry, key):
            v = entry.get(key) if isinstance(entry, Mapping) else None
            return v if isinstance(v, str) else None

        mats = data.get("materials")
        tmpl = data.get("templates")
        interactions = []
        for i, e in seq("interactions"):
            pair = e.get("materials") if isinstance(e, Mapping) else None
            if isinstance(pair, (list, tuple)) and len(pair) == 2 and all(isinstance(m, str) for m in pair):
                interactions.append((i, (pair[0], pair[1])))
        insertions = []
        for i, e in seq("insertions"):
            mix = e.get("mixture") if isinstance(e, Mapping) else None
            names = [k for k in mix if isinstance(k, str)] if isinstance(mix, Mapping) else []
            insertions.append((i, text(e, "name"), text(e, "material"), names))
        return cls(
            materials=[k for k in mats if isinstance(k, str)] if isinstance(mats, Mapping) else None,
            templates=[k for k in tmpl if isinstance(k, str)] if isinstance(tmpl, Mapping) else [],
            interactions=interactions,
            insertions=insertions,
            walls=[(i, text(e, "name"), text(e, "material")) for i, e in seq("walls")],
        )


def _required_pairs(particle: tuple[str, ...], wall: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    pairs: dict[frozenset, tuple[str, str]] = {}
    p_sorted = sorted(set(particle))
    for a, b in itertools.combinations_with_replacement(p_sorted, 2):
        pairs.setdefault(frozenset((a, b)), (a, b))
    for a in p_sorted:
        for w in sorted(set(wall)):
            pairs.setdefault(frozenset((a, w)), tuple(sorted((a, w))))
    return tuple(pairs.values())


def _cross_check(v: _View) -> list[str]:
    out: list[str] = []

    def unique(items, section):
        seen: dict[str, int] = {}
        for i, name in items:
            if name is None:
                continue
            if name in seen:
                out.append(
                    problem_line(
                        f"{section}[{i}].name",
                        f"duplicate name, already used by {section}[{seen[name]}]",
                        name,
                        f"a name not used by another entry of {section}",
                        "rename one of them",
                    )
                )
            else:
                seen[name] = i

    unique([(i, n) for i, n, _, _ in v.insertions], "insertions")
    unique([(i, n) for i, n, _ in v.walls], "walls")

    for name in v.templates:
        if name in BUILTIN_TEMPLATES:
            out.append(
                problem_line(
                    f"templates.{name}",
                    "this name is a builtin template",
                    name,
                    f"any name except {', '.join(BUILTIN_TEMPLATES)}",
                    "rename the template (a builtin can be used without listing it)",
                )
            )

    known_templates = list(BUILTIN_TEMPLATES) + [t for t in v.templates if t not in BUILTIN_TEMPLATES]
    for i, _, _, mixture in v.insertions:
        for t in mixture:
            if t not in known_templates:
                out.append(
                    problem_line(
                        f"insertions[{i}].mixture.{t}",
                        "unknown template",
                        t,
                        ", ".join(known_templates),
                        did_you_mean(t, known_templates) + "define it under templates or use a builtin",
                    )
                )

    if not v.materials:  # missing, malformed or empty: reported by the field checks
        return out
    mats = v.materials
    allowed_mats = ", ".join(mats)

    def known(name, path):
        if name is None:
            return False
        if name in mats:
            return True
        out.append(
            problem_line(
                path,
                f"unknown material {name!r}",
                name,
                f"a material defined under materials: {allowed_mats}",
                did_you_mean(name, mats) + "define it under materials or correct the name",
            )
        )
        return False

    particle = tuple(m for i, _, m, _ in v.insertions if known(m, f"insertions[{i}].material"))
    wall = tuple(m for i, _, m in v.walls if known(m, f"walls[{i}].material"))

    given: dict[frozenset, int] = {}
    for i, pair in v.interactions:
        ok = [known(m, f"interactions[{i}].materials") for m in dict.fromkeys(pair)]
        if not all(ok):
            continue
        key = frozenset(pair)
        if key in given:
            out.append(
                problem_line(
                    f"interactions[{i}].materials",
                    f"duplicate pair ({pair[0]}, {pair[1]}), already given by interactions[{given[key]}] "
                    "(pairs are unordered)",
                    list(pair),
                    "one entry per unordered material pair",
                    "delete one of the two entries",
                )
            )
        else:
            given[key] = i

    for a, b in _required_pairs(particle, wall):
        if frozenset((a, b)) not in given:
            out.append(
                problem_line(
                    "interactions",
                    f"missing interaction for the material pair ({a}, {b}), which can touch",
                    [sorted(k) if len(k) == 2 else sorted(k) * 2 for k in given],
                    "one entry for every particle-particle and particle-wall material pair",
                    f"add - {{materials: [{a}, {b}], restitution: ..., static_friction: ..., "
                    "rolling_friction: ...}",
                )
            )
    return out


def _placement_check(s: Scene) -> list[str]:
    out = []
    for i, ins in enumerate(s.insertions):
        lo, hi = ins.region.bounds()
        if not s.domain.contains_box(lo, hi):
            out.append(
                problem_line(
                    f"insertions[{i}].region",
                    "reaches outside the domain, so particles placed there would be removed at once",
                    {"lower": list(lo), "upper": list(hi)},
                    f"a region inside domain lower {list(s.domain.lower)}, upper {list(s.domain.upper)}",
                    "move or shrink the region, or enlarge the domain",
                )
            )
        if ins.start >= s.duration:
            out.append(
                problem_line(
                    f"insertions[{i}].start",
                    f"is not before the end of the run (duration = {fmt_num(s.duration)} s)",
                    ins.start,
                    f"0 <= start < {fmt_num(s.duration)} s",
                    "start earlier or raise duration",
                )
            )
    return out


# --------------------------------------------------------------------------------------------------
# Public entry points
# --------------------------------------------------------------------------------------------------


def parse_scene(
    data: Mapping[str, Any], base_dir: str | os.PathLike | None = None, *, _source: str = "scene"
) -> Scene:
    """Validate a scene mapping (as read from YAML).

    Parameters
    ----------
    data : mapping
        The scene; not modified.
    base_dir : path, optional
        Folder that relative file paths (STL meshes) are resolved against; the current working
        directory when None.

    Raises
    ------
    ConfigError
        Listing every problem found, one per line.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{_source}: the scene must be a mapping of keys to values (got {show(data)}); "
            "fix: start from scenes/demo_pile.yaml"
        )
    base = None if base_dir is None else str(Path(base_dir).expanduser().absolute())
    problems = _cross_check(_View.from_raw(data))
    try:
        scene = Scene.model_validate(dict(data), context={"base_dir": base})
    except ValidationError as exc:
        converted = []
        for err in exc.errors(include_url=False):
            converted.extend(convert_error(err, Scene, "scene"))
        raise_problems(converted + problems, _source)
    if problems:  # cannot happen when the model validated, but never hand back an unchecked scene
        raise_problems(problems, _source)
    pl.check([(scene, "")], scene.allow_implausible, _source)
    return scene


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a YAML scene file.

    Relative file paths inside (STL meshes) are resolved against the scene file's folder and
    stored absolute.

    Raises
    ------
    ConfigError
        For a missing or unreadable file, a YAML syntax error (with file and line) or any invalid
        content (all problems listed).
    """
    data, p = read_yaml(path, "scene")
    return parse_scene(data, base_dir=p.parent, _source=f"scene file {p}")
