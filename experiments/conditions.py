"""The conditions of a lab test: its settings, and the short lab-unit aliases for them.

A *condition* of a measurement (a column of a measurements CSV, a ``--set`` of ``surrogate-cal
experiment``) is a setting of that test's config section, ``experiments.<test>.<setting>``, or an
alias with a lab unit that each test declares on its class (``condition_aliases`` in
`experiments.registry`: ``mass_g``, ``outlet_diameter_mm``, ...). This module answers which
settings a test has (`setting_paths`, `has_setting`), whether an alias applies to a test
(`alias_status`, `aliases_for`), and turns an alias into its setting in config units
(`resolve_alias`); `alias_help` prints the table.
"""

from __future__ import annotations

import types
import typing
from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel

from core.errors import ConfigError
from experiments.registry import condition_aliases, get_experiment



def _unwrap(annotation: Any) -> list[Any]:
    """The concrete types inside an annotation (Annotated, Optional and unions unwrapped)."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin is typing.Union or origin is types.UnionType:
        out = []
        for a in typing.get_args(annotation):
            if a is not type(None):
                out.extend(_unwrap(a))
        return out
    return [annotation]


def _model_of(annotation: Any) -> type | None:
    for t in _unwrap(annotation):
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def _is_mapping(annotation: Any) -> bool:
    return any(typing.get_origin(t) in (dict, Mapping) or t is dict for t in _unwrap(annotation))


def has_setting(model: type, parts: list[str]) -> bool:
    """Whether ``parts`` is a setting (or section) of the pydantic ``model``."""
    if not parts:
        return True
    f = model.model_fields.get(parts[0])
    if f is None:
        return False
    sub = _model_of(f.annotation)
    if sub is not None:
        return has_setting(sub, parts[1:])
    if _is_mapping(f.annotation):
        return True  # free keys (validated by resolve)
    return len(parts) == 1


def setting_paths(test: str) -> list[str]:
    """Every leaf setting of a registered test's ``Settings``, as ``experiments.<test>.<path>``."""
    out: list[str] = []

    def walk(model: type, prefix: str) -> None:
        for name, f in model.model_fields.items():
            sub = _model_of(f.annotation)
            if sub is not None:
                walk(sub, f"{prefix}.{name}")
            else:
                out.append(f"{prefix}.{name}")

    walk(get_experiment(test).Settings, f"experiments.{test}")
    return out


def alias_status(alias: str, test: str) -> tuple[str | None, str]:
    """(dotted path, "") where the alias is valid for ``test``; (None, why not) otherwise."""
    spec = condition_aliases()[alias]
    path = spec.paths.get(test)
    if path is None:  # (an alias names only registered tests: those that declare it)
        return None, f"{alias} ({spec.meaning}) is a condition of the {', '.join(spec.paths)} test only"
    model = get_experiment(test).Settings
    parts = path.split(".")[2:]
    if not has_setting(model, parts):
        have = ", ".join(model.model_fields)
        return None, (
            f"{alias} ({spec.meaning}) means {path}, which the {test} test does not support: its settings "
            f"({model.__name__}) have no {'.'.join(parts)} (its sections and settings: {have})"
        )
    return path, ""


def resolve_alias(test: str, name: str, value: Any) -> tuple[str, Any]:
    """``(path, value)`` for a ``--set`` assignment: a short alias valid for ``test`` (e.g.
    ``speed_kmh`` on draft) becomes its dotted setting with the value in config units; any other
    name is returned unchanged. An alias that ``test`` does not support is a ConfigError."""
    spec = condition_aliases().get(name)
    if spec is None:
        return name, value
    path, why = alias_status(name, test)
    if path is None:
        raise ConfigError(f"--set {name}: {why}; allowed for {test}: {', '.join(aliases_for(test)) or '(none)'}, "
                          f"or any dotted setting of experiments.{test}")
    if spec.factor != 1.0:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"--set {name}: {value!r} is not a number; allowed: a number in {spec.unit}")
        value = value * spec.factor
    return path, value


def aliases_for(test: str) -> list[str]:
    """The aliases valid on rows of ``test`` (their setting exists in the test's Settings)."""
    return [a for a in condition_aliases() if alias_status(a, test)[0] is not None]


def alias_help(test: str | None = None) -> str:
    """The alias table as text, one line per alias (only those of ``test`` if given), with the
    setting each means per test and whether the registered tests support it."""
    lines = []
    for alias, spec in condition_aliases().items():
        targets = []
        for t, path in spec.paths.items():
            if test is not None and t != test:
                continue
            ok, why = alias_status(alias, t)
            note = "" if ok else " [not a setting of this test yet]"
            targets.append(f"{t}: {path}{note}")
        if not targets:
            continue
        lines.append(f"  {alias} ({spec.meaning}, {spec.unit}): {'; '.join(targets)}")
    return "\n".join(lines)
