"""Names the engine provides (sub-models, built-in templates, wall and region kinds) and the rules
every part of a scene shares: unit vectors, box corners."""

from __future__ import annotations

import math

from core.validation import fail

# Names the engine provides; the scene only refers to them. They come from the registries, so a
# new sub-model or builtin shape is accepted here at once.
from .. import templates as _templates
from ..contact import models as _models
from ..walls import primitives as _primitives

NORMAL_MODELS = tuple(_models.NORMAL_MODELS)
TANGENTIAL_MODELS = tuple(_models.TANGENTIAL_MODELS)
ROLLING_MODELS = tuple(_models.ROLLING_MODELS)
BUILTIN_TEMPLATES = tuple(_templates.BUILTIN_TEMPLATES)
BOX_FACES = _primitives.BOX_FACES
WALL_KINDS = ("plane", "rectangle", "disc", "box", "cylinder", "cone", "mesh")
REGION_KINDS = ("box", "cylinder")

# A stored unit vector is left as it is, so that to_dict -> parse_scene gives back equal floats.
UNIT_TOL = 1e-14


def unit_vector(v: tuple[float, float, float], what: str) -> tuple[float, float, float]:
    n = math.hypot(v[0], v[1], v[2])  # no overflow of the squares for huge components
    if n == 0.0:
        fail(
            f"{what} must not be the zero vector",
            got=v,
            allowed="any non-zero [x, y, z] (normalised on load)",
            fix="give a direction, e.g. [0, 0, 1]",
        )
    if abs(n - 1.0) <= UNIT_TOL:
        return v
    return (v[0] / n, v[1] / n, v[2] / n)


def check_corners(lower: tuple[float, ...], upper: tuple[float, ...],
                  fix: str = "correct the corner coordinates") -> None:
    """An axis-aligned box's corners: ``upper`` above ``lower`` on every axis (a scene problem otherwise)."""
    bad = [ax for ax, lo, hi in zip("xyz", lower, upper) if hi <= lo]
    if bad:
        fail(
            f"upper must be > lower on every axis; not so on {', '.join(bad)}",
            got={"lower": list(lower), "upper": list(upper)},
            allowed="upper[i] > lower[i] for x, y and z",
            fix=fix,
            sub="upper",
        )
