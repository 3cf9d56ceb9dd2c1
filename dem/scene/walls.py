"""Walls (plane, rectangle, disc, box, cylinder, cone, STL mesh) and their prescribed motion."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Annotated, Literal, Union

import numpy as np
from pydantic import Field, ValidationInfo, field_validator, model_validator

from core.validation import Bool, Model, Real, RealOrInf, Vec2, Vec3, fail, fmt_num, register_union_word

from .common import BOX_FACES, UNIT_TOL, check_corners, unit_vector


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
        return unit_vector(v, "normal")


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
        return unit_vector(v, "normal")

    @field_validator("u_axis")
    @classmethod
    def _orthonormal(cls, u, info: ValidationInfo):
        u = unit_vector(u, "u_axis")
        n = info.data.get("normal")
        if n is None:  # normal itself is invalid and reported
            return u
        d = u[0] * n[0] + u[1] * n[1] + u[2] * n[2]
        if abs(d) <= UNIT_TOL:
            return u
        w = (u[0] - d * n[0], u[1] - d * n[1], u[2] - d * n[2])
        if math.hypot(w[0], w[1], w[2]) < 1e-6:
            fail(
                "must not be parallel to normal",
                got=u,
                allowed="a direction in the plane of the rectangle",
                fix="give a u_axis perpendicular (or at least not parallel) to normal",
            )
        return unit_vector(w, "u_axis")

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
        return unit_vector(v, "normal")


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
        check_corners(self.lower, self.upper)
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
        return unit_vector(v, "axis")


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
        return unit_vector(v, "axis")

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
        """R, shape (3, 3): intrinsic rotations about x, then the new y, then the new z (`euler_xyz`)."""
        return euler_xyz(self.rotate_deg)


def euler_xyz(rotate_deg) -> np.ndarray:
    """R, shape (3, 3), of intrinsic x-y-z Euler angles in degrees: about x, then the new y, then the
    new z; equal to Rx(a) @ Ry(b) @ Rz(c) acting on column vectors."""
    a, b, c = (math.radians(t) for t in rotate_deg)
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
