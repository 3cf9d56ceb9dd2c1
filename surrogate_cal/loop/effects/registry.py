"""Effect registry: name -> `Effect` (parameters with ranges, how to switch it on, what it does)."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from typing import Callable, Mapping

from core.errors import ConfigError

_EFFECTS: dict[str, "Effect"] = {}


@dataclass(frozen=True)
class Effect:
    """A switchable physical effect.

    name : registry name (what ``model.effects`` lists)
    description : one line for reports
    parameters : raw config -> {dotted parameter name: (low, high, off)}: the calibration range and
        the value that switches the effect off (the friction-only model's value)
    signature : in words, the pattern in the measurements that points to this effect
    switch_on : optional raw config -> None, any setting besides its parameters that it needs
    """

    name: str
    description: str
    parameters: Callable[[Mapping], dict[str, tuple[float, float, float]]]
    signature: str
    switch_on: Callable[[dict], None] | None = None
    reference: str = ""
    tags: tuple[str, ...] = field(default=())


def register_effect(effect: Effect) -> Effect:
    _EFFECTS[effect.name] = effect
    return effect


def effect_names() -> list[str]:
    return sorted(_EFFECTS)


def get_effect(name: str, where: str = "model.effects") -> Effect:
    if name not in _EFFECTS:
        close = difflib.get_close_matches(str(name), list(_EFFECTS), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(f"{where}: {name!r} is not an effect; allowed: {', '.join(effect_names())}.{hint}")
    return _EFFECTS[name]


def particle_pairs(raw: Mapping) -> tuple[list[str], list[str]]:
    """(particle-particle, particle-wall) interaction names of a config: pairs whose materials are
    both the soil's, and pairs of the soil's material with another."""
    soil = (raw.get("soil") or {}).get("material")
    pp, pw = [], []
    for name, spec in (raw.get("interactions") or {}).items():
        mats = list(spec.get("materials", ()))
        if mats.count(soil) == 2:
            pp.append(name)
        elif soil in mats:
            pw.append(name)
    return pp, pw
