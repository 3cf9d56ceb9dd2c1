"""The registry of virtual experiments and the result every run returns.

An experiment is a class with a ``name``, the ``quantity`` and ``unit`` it measures, a pydantic
``Settings`` schema for its config section, and ``run(cfg, seed, out, progress)`` returning an
`ExperimentResult`; optionally ``aliases``, the short lab-unit names of its conditions that a
measurements CSV may use as columns (`ConditionAlias`: ``mass_g`` for ``sample.mass`` in g), and
``quantity_aliases``, other names a lab writes for its quantity (``angle_deg`` for
``angle_of_repose``; `quantity_of` reads them).
Register it with ``@register``; `get_experiment` finds it by name. Adding a test is one module and
a registration (`experiments/__init__.py` imports the builtin ones).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, NamedTuple

import numpy as np

from core.errors import ConfigError

_REGISTRY: dict[str, type] = {}


@dataclass(frozen=True)
class ConditionAlias:
    """A short name of a condition in lab units: the setting it means in the experiment's section
    (``sample.mass``), the factor from the lab unit to the config's (config value = cell x factor),
    the unit text ("g -> kg") and what it is ("sample mass"). Tests that share an alias must give
    it the same factor, unit and meaning."""

    setting: str
    factor: float
    unit: str
    meaning: str


class Alias(NamedTuple):
    """A short condition name as the measurements reader uses it: the setting it means in each test
    that declares it (dotted paths), the factor from its unit to the config's, the unit text and
    what it is."""

    paths: Mapping[str, str]
    factor: float
    unit: str
    meaning: str


def condition_aliases() -> dict[str, Alias]:
    """Every registered test's aliases, merged by name (`register` has made sure that tests sharing
    one give it the same factor, unit and meaning)."""
    out: dict[str, Alias] = {}
    for name in experiment_names():
        for alias, a in getattr(_REGISTRY[name], "aliases", {}).items():
            paths = dict(out[alias].paths) if alias in out else {}
            paths[name] = f"experiments.{name}.{a.setting}"
            out[alias] = Alias(paths, a.factor, a.unit, a.meaning)
    return out

# progress(phase: str, fraction_of_phase: float, message: str)
Progress = Callable[[str, float, str], None]


def register(cls: type) -> type:
    """Class decorator: make an experiment available by its ``name``."""
    name = getattr(cls, "name", None)
    if not name or not isinstance(name, str):
        raise TypeError(f"{cls.__name__}: an experiment needs a string attribute 'name'")
    if name in _REGISTRY and _REGISTRY[name] is not cls:
        raise ValueError(f"an experiment named {name!r} is already registered ({_REGISTRY[name].__name__})")
    for attr in ("quantity", "unit", "Settings", "run"):
        if not hasattr(cls, attr):
            raise TypeError(f"experiment {name!r}: missing attribute {attr!r}")
    for alias, a in getattr(cls, "aliases", {}).items():
        for other, known in _REGISTRY.items():
            b = getattr(known, "aliases", {}).get(alias)
            if other != name and b is not None and (b.factor, b.unit, b.meaning) != (a.factor, a.unit, a.meaning):
                raise TypeError(f"experiment {name!r}: alias {alias!r} differs from experiment {other!r}'s "
                                f"({a.factor}, {a.unit!r}, {a.meaning!r} against {b.factor}, {b.unit!r}, "
                                f"{b.meaning!r}); a shared alias needs the same factor, unit and meaning")
    _REGISTRY[name] = cls
    return cls


def quantity_of(test: str, name: str) -> str | None:
    """The quantity of ``test`` that ``name`` means (its own name or one of its
    ``quantity_aliases``), None if neither."""
    cls = get_experiment(test)
    return cls.quantity if name == cls.quantity or name in getattr(cls, "quantity_aliases", ()) else None


def experiment_names() -> list[str]:
    return sorted(_REGISTRY)


def get_experiment(name: str):
    """An instance of the experiment called ``name``; ConfigError listing the known ones."""
    if name not in _REGISTRY:
        raise ConfigError(f"experiment {name!r} is not known; allowed: {', '.join(experiment_names())}")
    return _REGISTRY[name]()


def _json_safe(x: Any) -> Any:
    """JSON-safe copy: tuples -> lists, numpy scalars/arrays -> Python, NaN -> None."""
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return _json_safe(x.tolist())
    if isinstance(x, np.generic):
        return _json_safe(x.item())
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, Path):
        return str(x)
    return x


@dataclass
class ExperimentResult:
    """What one run of a virtual experiment returns (and writes as ``result.json``)."""

    experiment: str
    quantity: str
    value: float
    unit: str
    preset: str | None
    seed: int
    wall_seconds: float
    config_hash: str
    parameters: dict[str, float]
    details: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)
    config_source: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    versions: dict[str, str] = field(default_factory=dict)
    simulation: dict[str, Any] = field(default_factory=dict)
    # the read-out was not reached (a sample that did not slide by the plate's largest angle): the
    # quantity lies above this bound, and value is NaN (surrogate_cal.loop.censored uses both)
    censored_above: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return _json_safe(asdict(self))

    def to_json(self, indent: int | None = None) -> str:
        return json.dumps(self.to_dict(), indent=indent, allow_nan=False)

    def write(self, out: Path) -> Path:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        path = out / "result.json"
        path.write_text(self.to_json(indent=2) + "\n", encoding="utf-8")
        return path
