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
    ties : optional raw config -> {parameter name: [settings]}, for parameters that are not settings
        themselves but set several together (a tied parameter, ``parameters.<name>.drives``); every
        config that runs with such a parameter declares the tie (`with_ties`)
    """

    name: str
    description: str
    parameters: Callable[[Mapping], dict[str, tuple[float, float, float]]]
    signature: str
    switch_on: Callable[[dict], None] | None = None
    ties: Callable[[Mapping], dict[str, list[str]]] | None = None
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


def with_ties(raw: Mapping, effects) -> dict:
    """A copy of ``raw`` in which the tied parameters of ``effects`` are declared under
    ``parameters`` (range: the effect's default; ``drives``: its settings), so runs can set them. A
    parameter the config already declares is kept as written."""
    import copy

    out = copy.deepcopy(dict(raw))
    params = dict(out.get("parameters") or {})
    for name in effects:
        eff = get_effect(name)
        if eff.ties is None:
            continue
        ranges = eff.parameters(raw)
        for pname, targets in eff.ties(raw).items():
            if pname in params or pname not in ranges:
                continue
            lo, hi, _ = ranges[pname]
            params[pname] = {"low": lo, "high": hi, "drives": list(targets)}
    if params:
        out["parameters"] = params
    return out


def settings_of(raw: Mapping, effect: "Effect") -> dict[str, list[str]]:
    """{parameter name: the settings it sets} of an effect in this config: a tied parameter's
    settings, else the parameter itself."""
    ties = effect.ties(raw) if effect.ties is not None else {}
    return {p: list(ties.get(p, [p])) for p in effect.parameters(raw)}
