"""Plausibility bounds on physical inputs: a value that the schema allows but no lab test of
granular materials would use (a sample of 1e9 kg, a density of 1 kg/m3, a plate 1 km long) is
refused before any run starts, with the plausible range in the message and the way to keep it.

A field declares its range in its type, ``Annotated[Real, Plausible(1e-4, 100.0, "kg")]``; a model
may add derived values (e.g. a template's sphere radii times its scale) in a
``plausible_items()`` method returning ``(sub-path, value, Plausible)`` triples. `check` walks a
validated model and lists every value outside its range, by dotted key. A user who really means
such a value names its key in the config's top-level list ``allow_implausible`` (or a scene's);
a trailing ``.*`` keeps a whole section, e.g. ``experiments.sliding.*``.

The ranges are wide on purpose: they catch unit slips (mm for m, g for kg) and typing errors, not
unusual experiments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Iterator

from pydantic import BaseModel

from core.errors import ConfigError


@dataclass(frozen=True)
class Plausible:
    """The plausible range ``[low, high]`` of a value in ``unit``; ``what`` names the quantity."""

    low: float
    high: float
    unit: str
    what: str = ""

    def holds(self, value: Any) -> bool:
        vals = value if isinstance(value, (tuple, list)) else (value,)
        for v in vals:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                continue
            if not (self.low <= v <= self.high):
                return False
        return True

    def describe(self) -> str:
        u = f" {self.unit}" if self.unit and self.unit != "-" else ""
        return f"{self.low:g} to {self.high:g}{u}"


# common ranges, shared by the schemas of the engine and of the virtual tests
LENGTH_LAB = Plausible(1e-4, 20.0, "m", "a length of lab apparatus")
PARTICLE_RADIUS = Plausible(1e-6, 0.5, "m", "a particle radius")
SAMPLE_MASS = Plausible(1e-5, 1e3, "kg", "a sample mass")
FLOW_RATE = Plausible(1e-5, 1e3, "kg/s", "a mass flow rate")
SPEED = Plausible(0.0, 100.0, "m/s", "a speed")
DENSITY = Plausible(100.0, 25000.0, "kg/m3", "a density")
SHEAR_MODULUS = Plausible(1e3, 1e12, "Pa", "a shear modulus")
FRICTION = Plausible(0.0, 5.0, "-", "a friction coefficient")
TIME_LAB = Plausible(0.0, 3600.0, "s", "a duration of a lab test")
TIME_STEP = Plausible(1e-10, 1e-2, "s", "a DEM time step")
TILT_RATE = Plausible(1e-3, 1e3, "deg/s", "a tilt rate")
COHESION_ENERGY = Plausible(0.0, 1e8, "J/m3", "a cohesion energy density")
SURFACE_ENERGY = Plausible(0.0, 1e3, "J/m2", "a surface energy")
COUNT = Plausible(1, 1e8, "-", "a particle count")


def _field_bounds(model: BaseModel) -> Iterator[tuple[str, Any, Plausible | None]]:
    for name, info in type(model).model_fields.items():
        value = getattr(model, name, None)
        bound = next((m for m in info.metadata if isinstance(m, Plausible)), None)
        yield name, value, bound


def _walk(value: Any, path: str) -> Iterator[tuple[str, Any, Plausible]]:
    if isinstance(value, BaseModel):
        for name, sub, bound in _field_bounds(value):
            p = f"{path}.{name}" if path else name
            if bound is not None and sub is not None:
                yield p, sub, bound
            yield from _walk(sub, p)
        extra = getattr(value, "plausible_items", None)
        if callable(extra):
            for sub_path, v, bound in extra():
                yield (f"{path}.{sub_path}" if path else sub_path), v, bound
    elif isinstance(value, dict):
        for k, sub in value.items():
            yield from _walk(sub, f"{path}.{k}" if path else str(k))
    elif isinstance(value, (list, tuple)):
        for i, sub in enumerate(value):
            if isinstance(sub, (BaseModel, dict, list, tuple)):
                yield from _walk(sub, f"{path}[{i}]")


def _allowed(path: str, allowed: Iterable[str]) -> bool:
    for a in allowed:
        a = str(a)
        if a == path or (a.endswith(".*") and (path == a[:-2] or path.startswith(a[:-1]))):
            return True
    return False


def problems(model: BaseModel, prefix: str = "", allowed: Iterable[str] = ()) -> list[str]:
    """One line per value of ``model`` (validated; its keys under ``prefix``) outside its plausible
    range and not named in ``allowed``."""
    allowed = list(allowed)
    out = []
    for path, value, bound in _walk(model, prefix):
        if not bound.holds(value) and not _allowed(path, allowed):
            what = f" ({bound.what})" if bound.what else ""
            out.append(f"{path}: {value!r} is outside the plausible range of {bound.describe()}{what}")
    return out


def check(models: Iterable[tuple[BaseModel, str]], allowed: Iterable[str], source: str,
          allow_key: str = "allow_implausible") -> None:
    """Raise a `ConfigError` listing every implausible value of the ``(model, key prefix)`` pairs,
    with the fix: correct the value (often a unit: m, kg, s, Pa), or name its key in ``allow_key``."""
    found = []
    allowed = list(allowed or ())
    for model, prefix in models:
        found.extend(problems(model, prefix, allowed))
    if not found:
        return
    keys = ", ".join(p.split(":", 1)[0] for p in found)
    raise ConfigError(
        f"{source}: {len(found)} implausible value(s):\n" + "\n".join(f"  - {p}" for p in found)
        + f"\nfix: correct the value (units are SI: m, kg, s, Pa; a value in mm or g is the usual slip), or, if "
          f"you mean it, list its key at the top of the config (or scene): {allow_key}: [{keys}]")
