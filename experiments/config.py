"""Experiment configuration files: one soil, its contact parameters, one section per virtual test,
and fidelity presets (see ``configs/paper.yaml``).

A config file has shared sections (``materials``, ``interactions``, ``templates``, ``soil``,
``contact``, ``time_step``, ...), one section per experiment under ``experiments`` (validated by
that experiment's own schema, see `experiments.registry`), a ``parameters`` table of the
calibration factors and their ranges, and ``presets``.

Names
-----
Every setting has a dotted name: its path in the file, e.g. ``experiments.repose.sample.mass`` or
``materials.soil.shear_modulus``. The contact parameters also have short names,
``<interaction>.<coefficient>``, e.g. ``soil_soil.static_friction`` for
``interactions.soil_soil.static_friction``; these are the *parameter names* shared by the CLI
(``--set``), the designs and the results store.

Presets
-------
``presets.<name>`` maps dotted names to values; `resolve` applies the chosen preset (default
``default_preset``) to the file, then the user's ``--set`` overrides, then validates the result.
The resolved, fully validated config and its SHA-256 identify a run.
"""

from __future__ import annotations

import copy
import difflib
import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any, Literal, Optional

import yaml
from pydantic import Field, field_validator, model_validator

from dem import coefficients as _coefficients
from dem import plausible
from core.errors import ConfigError
from experiments.engines import EngineSpec
from core.validation import (
    Fraction,
    Int,
    Model,
    Real,
    Replace,
    Vec3,
    check_fractions,
    fail,
    plain,
    read_yaml,
    validate_model,
)
from dem.scene import (
    BUILTIN_TEMPLATES,
    ContactSpec,
    InteractionSpec,
    MaterialSpec,
    NeighborSettings,
    SafetySettings,
    TemplateSpec,
    TimeStepSettings,
    template_named,
)

# the interaction coefficients a parameter <pair>.<coefficient> may name (dem.coefficients)
COEFFICIENTS = _coefficients.NAMES


def parameter_unit(name: str) -> str:
    """The unit of a parameter name as its declaration states it (``soil_soil.cohesion`` -> ``J/m3``,
    dem.coefficients); "" for a dimensionless coefficient or a setting that is no coefficient."""
    c = _coefficients.BY_NAME.get(name.rsplit(".", 1)[-1])
    return "" if c is None or c.unit == "-" else c.unit


class ParameterRange(Model):
    """A calibration factor's range (actual units) and an optional label for reports."""

    low: Real = Field(description="lower end of the range")
    high: Real = Field(description="upper end of the range, > low")
    label: Optional[str] = Field(None, description="a readable name for plots and tables")
    drives: Optional[list[str]] = Field(
        None, min_length=1, description="the settings this one parameter sets together (parameter names or dotted "
        "paths), e.g. [soil_soil.cohesion, soil_steel.cohesion] for one cohesion energy density on every contact; "
        "null = the parameter's own name is the setting")

    @model_validator(mode="after")
    def _ordered(self) -> ParameterRange:
        if not self.high > self.low:
            fail(
                "high must be > low",
                got={"low": self.low, "high": self.high},
                allowed="low < high",
                fix="swap or correct the two ends",
                sub="high",
            )
        return self


SIZE_CLASSES = 5  # classes of the size-spread effect (SoilSpec.size_spread)


class SoilSpec(Model):
    """The granular material under test: its material and particle mix (mass fractions, or number
    fractions with ``fractions: number``)."""

    material: str = Field(description="material name of the particles")
    mixture: dict[str, Fraction] = Field(
        min_length=1, description="template name -> fraction (-), summing to 1: of the mass, or of the number of "
                                  "particles with fractions: number"
    )
    fractions: Literal["mass", "number"] = Field(
        "mass", description="what the mixture's fractions count: mass (default) or number of particles (converted "
                            "to mass fractions with each template's mass at the soil's density)")

    size_spread: Real = Field(
        0.0, ge=0, lt=0.5,
        description="particle size spread w: each template's scale is uniform in [1 - w, 1 + w] by mass, "
                    f"in {SIZE_CLASSES} equal-mass classes (0 = every particle at its template size)")

    _sums_to_one = field_validator("mixture")(classmethod(lambda cls, m: check_fractions(m)))


class CommonConfig(Model):
    """The shared part of an experiment config file (everything except the experiment sections,
    which their experiments validate)."""

    name: str = Field("config", description="config name, used in reports")
    seed: Int = Field(1, ge=0, description="default random seed")
    threads: Optional[Int] = Field(None, ge=1, description="worker threads; null = automatic")
    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="gravity (m/s2)")
    contact: ContactSpec = Field(default_factory=ContactSpec, description="contact sub-models")
    time_step: TimeStepSettings = Field(default_factory=TimeStepSettings, description="time step")
    neighbor: NeighborSettings = Field(default_factory=NeighborSettings, description="neighbour list")
    safety: SafetySettings = Field(default_factory=SafetySettings, description="stability limits")
    engine: EngineSpec = Field(default_factory=EngineSpec,
                               description="the simulator behind the lab tests: dem, liggghts or command "
                                           "(experiments.engines)")
    materials: dict[str, MaterialSpec] = Field(min_length=1, description="material name -> properties")
    interactions: dict[str, InteractionSpec] = Field(
        min_length=1, description="interaction name (e.g. soil_soil) -> material pair and coefficients"
    )
    templates: dict[str, TemplateSpec] = Field(default_factory=dict, description="template name -> shape")
    soil: SoilSpec = Field(description="the particles under test")
    parameters: dict[str, ParameterRange] = Field(
        default_factory=dict, description="calibration factors: parameter name -> range"
    )
    experiments: dict[str, dict] = Field(min_length=1, description="experiment name -> its settings")
    presets: dict[str, dict[str, Any]] = Field(default_factory=dict, description="preset -> overrides")
    default_preset: Optional[str] = Field(None, description="preset used when none is asked for")
    calibration: Optional[dict] = Field(None, description="designs, targets and search (surrogate_cal.chain.calibration)")
    model: Optional[dict] = Field(None, description="model vs measurement: factors, effects, candidates "
                                                    "(surrogate_cal.model_section)")
    allow_implausible: list[str] = Field(
        default_factory=list, description="dotted keys whose values may lie outside their plausible range "
                                          "(dem.plausible), e.g. [experiments.sliding.sample.mass]; 'section.*' "
                                          "for a whole section")

    def soil_mix(self) -> list[tuple[str, TemplateSpec, float]]:
        """(template name, spec, mass fraction) of the particles inserted: the mixture, each
        template split into ``SIZE_CLASSES`` scaled copies (named ``name@scale``) when
        ``soil.size_spread`` > 0. Class k of n has scale 1 + w (2k + 1 - n) / n: the midpoints of
        n equal parts of [1 - w, 1 + w], equal mass each."""
        w = self.soil.size_spread
        out = []
        for name, f in self._mass_fractions().items():
            spec = self.template_spec(name)
            if w == 0:
                out.append((name, spec, float(f)))
                continue
            n = SIZE_CLASSES
            for k in range(n):
                s = 1.0 + w * (2 * k + 1 - n) / n
                out.append((f"{name}@{s:.4f}", spec.model_copy(update={"scale": spec.scale * s}), float(f) / n))
        return out

    def _mass_fractions(self) -> dict[str, float]:
        """The mixture as mass fractions: as given, or from number fractions n_k as n_k m_k / sum
        (m_k: the template's mass at the soil's density, at its scale)."""
        if self.soil.fractions == "mass":
            return dict(self.soil.mixture)
        from dem.build import template_from_spec
        from dem.mass_properties import mass_properties

        rho = self.materials[self.soil.material].density
        mass = {n: f * mass_properties(template_from_spec(n, self.template_spec(n)), rho).mass
                for n, f in self.soil.mixture.items()}
        total = sum(mass.values())
        return {n: m / total for n, m in mass.items()}

    def template_spec(self, name: str) -> TemplateSpec:
        return template_named(self.templates, name)


# --------------------------------------------------------------------------------------------------
# Names and overrides
# --------------------------------------------------------------------------------------------------


def parameter_names(raw: Mapping) -> list[str]:
    """The short parameter names ``<interaction>.<coefficient>`` a config defines."""
    inter = raw.get("interactions") or {}
    if not isinstance(inter, Mapping):
        return []
    return [f"{k}.{c}" for k in inter for c in COEFFICIENTS]


def resolve_name(raw: Mapping, name: str) -> tuple[str, ...]:
    """The path (tuple of keys) of a dotted name in the raw config; ConfigError if unknown."""
    params = parameter_names(raw)
    if name in params:
        pair, coef = name.split(".")
        return ("interactions", pair, coef)
    parts = tuple(p for p in name.split("."))
    if not name or any(not p for p in parts):
        raise ConfigError(f"{name!r}: not a dotted name; allowed parameter names: {', '.join(params)}")
    top = set(raw) | set(CommonConfig.model_fields)
    if parts[0] not in top:
        close = difflib.get_close_matches(name, params, n=1) or difflib.get_close_matches(parts[0], sorted(top), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"{name}: unknown name.{hint} Allowed parameter names: {', '.join(params)}; "
            f"or a setting's dotted path in the config file (e.g. experiments.repose.sample.mass), "
            f"starting with one of: {', '.join(sorted(top))}"
        )
    # walk the file; a key may itself contain dots (parameters.soil_soil.restitution.low): the
    # longest existing key wins
    node: Any = raw
    keys: list[str] = []
    i = 0
    while i < len(parts):
        if not isinstance(node, Mapping):
            where = ".".join(keys)
            raise ConfigError(f"{name}: {where} is a value, not a section, so it has no key {parts[i]!r}")
        step = 1
        for j in range(len(parts), i + 1, -1):
            if ".".join(parts[i:j]) in node:
                step = j - i
                break
        key = ".".join(parts[i:i + step])
        keys.append(key)
        value = node.get(key, {})
        node = {} if value is None else value
        i += step
    # a key that is not in the file yet (a default) is allowed: the schema checks it on validation
    return tuple(keys)


def driven(raw: Mapping, name: str) -> list[str] | None:
    """The settings a tied parameter sets (``parameters.<name>.drives``), None for any other name."""
    spec = (raw.get("parameters") or {}).get(name)
    drives = spec.get("drives") if isinstance(spec, Mapping) else None
    return list(drives) if drives else None


def set_value(raw: dict, name: str, value: Any) -> None:
    """Set a dotted name (parameter name or config path) in the raw config dict, in place; missing
    sections on the way are created (the schema rejects names it does not know). A tied parameter
    (``drives``) sets each of its settings to the value."""
    tied = driven(raw, name)
    if tied is not None:
        for target in tied:
            set_value(raw, target, value)
        return
    path = resolve_name(raw, name)
    node = raw
    for part in path[:-1]:
        if node.get(part) is None:
            node[part] = {}
        node = node[part]
    node[path[-1]] = copy.deepcopy(value)


def validated_value(common: "CommonConfig", data: Mapping, name: str) -> Any:
    """The value of a dotted shared setting after validation (defaults included), e.g.
    ``soil.size_spread`` = 0.0 when the file does not set it; a tied parameter's is its first
    setting's."""
    tied = driven(data, name)
    if tied is not None:
        return validated_value(common, data, tied[0])
    path = resolve_name(data, name)
    if path and path[0] == "experiments":
        raise ConfigError(f"{name}: an experiment's setting is a condition, not a parameter")
    node: Any = common
    for part in path:
        node = node[part] if isinstance(node, Mapping) else getattr(node, part)
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError(f"{name}: {node!r} is not a number")
    return node


def get_value(raw: Mapping, name: str) -> Any:
    tied = driven(raw, name)
    if tied is not None:
        return get_value(raw, tied[0])
    path = resolve_name(raw, name)
    node: Any = raw
    for part in path:
        node = node[part]
    return node


def parse_assignment(text: str) -> tuple[str, Any]:
    """``NAME=VALUE`` from the command line; VALUE is read as YAML (numbers, lists, true/false)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected NAME=VALUE, e.g. --set soil_soil.static_friction=0.5")
    name, _, value = text.partition("=")
    name = name.strip()
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError:
        parsed = value
    if isinstance(parsed, str):
        try:
            parsed = float(parsed)
        except ValueError:
            pass
    return name, parsed


# --------------------------------------------------------------------------------------------------
# Loading and resolving
# --------------------------------------------------------------------------------------------------


def load_config(path: str | os.PathLike, _chain: tuple = ()) -> dict:
    """Read a config file (raw mapping, not yet resolved); checks only that it is a mapping.

    ``extends: OTHER.yaml`` (a path relative to the file) starts from that config and merges this
    file's sections into it, mapping by mapping (a list or a value replaces the base's), so a
    small config can change a few settings of ``configs/paper.yaml``. A mapping tagged
    ``!replace`` takes the inherited mapping's place whole instead of being merged into it, e.g.
    ``soil: {material: soil, mixture: !replace {ball: 1.0}}`` for a soil of one template only."""
    data, p = read_yaml(path, "config")
    if not isinstance(data, Mapping):
        raise ConfigError(f"config file {p}: expected a mapping of sections, got {type(data).__name__}")
    data = dict(data)
    base = data.pop("extends", None)
    if base is not None:
        if not isinstance(base, str) or not base:
            raise ConfigError(f"config file {p}: extends: {base!r} is not a file name; allowed: the path of "
                              "another config, relative to this file (e.g. extends: paper.yaml)")
        bpath = (p.parent / base).resolve()
        if str(bpath) in _chain or bpath == p.resolve():
            raise ConfigError(f"config file {p}: extends: {base!r} extends itself through "
                              f"{' -> '.join(_chain + (str(bpath),))}; fix: remove the cycle")
        parent = load_config(bpath, _chain + (str(p.resolve()),))
        parent.pop("_source", None)
        data = _merge(parent, data)
    if not _chain:  # the file asked for: every !replace has been applied
        data = plain(data)
    data.setdefault("_source", str(p))
    return data


def _merge(base: dict, over: Mapping) -> dict:
    """``over`` merged into ``base``, mapping by mapping; a `Replace` mapping (``!replace``), a list
    or a value takes the base's place."""
    out = dict(base)
    for k, v in over.items():
        merge = isinstance(v, Mapping) and not isinstance(v, Replace) and isinstance(out.get(k), Mapping)
        out[k] = _merge(out[k], v) if merge else v
    return out


# Settings of an experiment's section that choose which files are written (or where a cache lives),
# never the result (experiments.setup.OutputSettings; a test checks a movie leaves the run
# bit-identical; the draft test's saved beds are reloaded the same way whether cached or not).
OUTPUT_ONLY = ("vtk", "movie", "bed_cache")


@dataclass(frozen=True)
class ResolvedConfig:
    """A config with its preset and overrides applied, validated for one experiment."""

    experiment: str
    preset: str | None
    common: CommonConfig
    settings: Any  # the experiment's validated settings model
    data: dict  # the resolved raw mapping (plain YAML types), what the hash covers
    overrides: tuple[tuple[str, Any], ...] = ()
    source: str | None = None
    warnings: tuple[str, ...] = field(default=())

    @property
    def config_hash(self) -> str:
        """SHA-256 of what the run's result depends on: the resolved shared sections and the
        experiment's own section, and the contents of the mesh files (``stl.file``) it names, so a
        changed mesh is a new run. Left out: the other experiments' sections, the presets (already
        applied), the calibration ranges, the name, the default seed and the thread count (a run's
        seed is recorded beside the hash; results do not depend on threads), and the output-only
        settings (``vtk``, ``movie``: files written, the run itself unchanged)."""
        keep = self.shared_data()
        section = {k: v for k, v in self.data["experiments"][self.experiment].items() if k not in OUTPUT_ONLY}
        keep["experiment"] = {self.experiment: section}
        meshes = {f: _file_sha256(self.path_of(f)) for f in _mesh_files(section)}
        if meshes:
            keep["mesh_files"] = meshes
        return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()).hexdigest()

    def path_of(self, file: str) -> Path:
        """A file a config names, relative to the config file's folder (or absolute)."""
        p = Path(file).expanduser()
        if not p.is_absolute():
            base = Path(self.source).parent if self.source and self.source != "config" else Path.cwd()
            p = base / p
        return p.absolute()

    def shared_data(self) -> dict:
        """The resolved shared sections a run depends on (what `config_hash` covers besides the
        experiment's own section)."""
        skip = ("experiments", "presets", "default_preset", "_source", "parameters", "name", "seed", "threads",
                "calibration", "model", "allow_implausible")
        out = {k: v for k, v in self.data.items() if k not in skip}
        from experiments.engines import RUN_ONLY

        spec = out.get("engine") or {}
        engine = {k: v for k, v in spec.items() if k not in RUN_ONLY}
        if engine in ({}, {"kind": "dem"}):  # the default engine spelt out: the same runs
            out.pop("engine", None)
        else:
            if engine.get("kind") == "liggghts":  # another LIGGGHTS build is another engine: its runs are new
                from experiments.engines.liggghts import liggghts_version

                engine["liggghts_version"] = liggghts_version(spec.get("executable") or "liggghts")
            out["engine"] = engine
        return out

    def key_parameters(self) -> dict[str, float]:
        """The parameters whose values the config states (in the file, a preset or an override):
        what a results-store key lists beside the config hash. A coefficient left at its default
        (an effect switched off, e.g. cohesion 0) is not listed, so adding a default never
        changes the keys of stored runs."""
        out = {}
        for name, value in self.parameters().items():
            try:
                get_value(self.data, name)
            except (ConfigError, KeyError, TypeError):
                continue
            out[name] = value
        return out

    def parameters(self) -> dict[str, float]:
        """Current value of every parameter name: the interaction coefficients, and any other
        numeric setting that ``parameters`` gives a range (e.g. ``soil.size_spread``)."""
        out = {}
        for pair, spec in self.common.interactions.items():
            for c in COEFFICIENTS:
                out[f"{pair}.{c}"] = float(getattr(spec, c))
        for name in self.common.parameters:
            if name not in out:
                out[name] = float(validated_value(self.common, self.data, name))
        return out

    def interaction_for(self, a: str, b: str) -> InteractionSpec:
        key = frozenset((a, b))
        for spec in self.common.interactions.values():
            if frozenset(spec.materials) == key:
                return spec
        raise ConfigError(
            f"interactions: no entry for the material pair ({a}, {b}); fix: add e.g. "
            f"{a}_{b}: {{materials: [{a}, {b}], restitution: ..., static_friction: ..., rolling_friction: ...}}"
        )


def resolve(raw: Mapping, experiment: str, preset: str | None = None, overrides=(),
            settings_model: type | None = None) -> ResolvedConfig:
    """Apply ``preset`` (None = the file's default_preset) and ``overrides`` ((name, value) pairs,
    applied in order after the preset) to ``raw`` and validate the shared sections and the section
    of ``experiment`` (with ``settings_model``, normally the registered experiment's schema)."""
    source = str(raw.get("_source", "config"))
    data = copy.deepcopy({k: v for k, v in raw.items() if k != "_source"})
    presets = data.get("presets") or {}
    if not isinstance(presets, Mapping):
        raise ConfigError(f"{source}: presets must be a mapping of preset name -> overrides")
    chosen = preset if preset is not None else data.get("default_preset")
    if chosen is not None:
        if chosen not in presets:
            raise ConfigError(
                f"--preset {chosen!r}: no such preset in {source}; allowed: {', '.join(presets) or '(none defined)'}"
            )
        entries = presets[chosen] or {}
        if not isinstance(entries, Mapping):
            raise ConfigError(f"{source}: presets.{chosen} must map dotted names to values")
        for name, value in entries.items():
            parts = str(name).split(".")
            if parts[0] in ("templates", "materials") and len(parts) > 2 and parts[1] not in (data.get(parts[0]) or {}):
                have = ", ".join(data.get(parts[0]) or {}) or "none"
                raise ConfigError(
                    f"{source}: presets.{chosen}: {name}: this config has no {parts[0][:-1]} {parts[1]!r} ({parts[0]}: "
                    f"{have}); fix: drop the entry from the preset (an inherited preset is replaced whole by "
                    f"presets: {{{chosen}: !replace {{...}}}}) or define {parts[0]}.{parts[1]}")
            try:
                set_value(data, str(name), value)
            except ConfigError as exc:
                raise ConfigError(f"{source}: presets.{chosen}: {exc}") from None
    for name, value in overrides:
        set_value(data, name, value)
    common = validate_model(CommonConfig, data, source)
    exps = common.experiments
    if experiment not in exps:
        raise ConfigError(
            f"{source}: experiments.{experiment}: the config has no section for this experiment; "
            f"sections: {', '.join(exps)}"
        )
    settings = None
    if settings_model is not None:
        settings = validate_model(settings_model, exps[experiment] or {}, f"{source}: experiments.{experiment}")
    _check_names(common, source)
    _check_ties(common, data, source)
    checked = [(common, "")] + ([] if settings is None else [(settings, f"experiments.{experiment}")])
    plausible.check(checked, common.allow_implausible, source)
    warnings = []
    values = {f"{p}.{c}": float(getattr(s, c)) for p, s in common.interactions.items() for c in COEFFICIENTS}
    for name, rng in common.parameters.items():
        if name not in values:
            try:
                values[name] = float(validated_value(common, data, name))
            except (ConfigError, AttributeError, KeyError, TypeError, ValueError):
                raise ConfigError(
                    f"{source}: parameters.{name}: not a parameter name; allowed: {', '.join(values)}, or any "
                    "numeric shared setting (e.g. soil.size_spread)"
                ) from None
        v = values[name]
        eps = 1e-9 * abs(rng.high - rng.low)  # a bound mapped back from coded units (0.29999999999999993) is on it
        if not (rng.low - eps <= v <= rng.high + eps):
            warnings.append(f"{name} = {v:g} lies outside its calibration range [{rng.low:g}, {rng.high:g}]")
    return ResolvedConfig(experiment, chosen, common, settings, data, tuple(overrides), source, tuple(warnings))


def _mesh_files(section: Any) -> list[str]:
    """The files of an experiment's section's meshes (``stl: {file: ...}`` of a lab wall, ``stl: FILE``
    of the draft tool), sorted."""
    out: set[str] = set()
    if isinstance(section, Mapping):
        for k, v in section.items():
            if k == "stl" and isinstance(v, Mapping) and isinstance(v.get("file"), str):
                out.add(v["file"])
            elif k == "stl" and isinstance(v, str):  # the draft tool's own mesh
                out.add(v)
            else:
                out.update(_mesh_files(v))
    return sorted(out)


def _file_sha256(path: Path) -> str | None:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return None  # a missing file: the run stops with its own message


def _check_ties(common: CommonConfig, data: Mapping, source: str) -> None:
    """Every setting a tied parameter drives is a name of this config, not itself tied, and its
    settings agree (they are set together)."""
    for name, rng in common.parameters.items():
        for target in rng.drives or ():
            where = f"{source}: parameters.{name}.drives"
            if driven(data, target) is not None:
                raise ConfigError(f"{where}: {target!r} is itself a tied parameter; allowed: settings (parameter "
                                  "names or dotted paths); fix: list its settings instead")
            try:
                resolve_name(data, target)
            except ConfigError as exc:
                raise ConfigError(f"{where}: {exc}") from None
        got = {t: _current(common, data, t) for t in rng.drives or ()}
        if len({repr(v) for v in got.values()}) > 1:
            raise ConfigError(f"{source}: parameters.{name}: its settings differ ({got}); allowed: one value for "
                              f"all (the parameter sets them together); fix: give them the same value or set {name}")


def _current(common: CommonConfig, data: Mapping, name: str) -> Any:
    """A setting's value after validation (its default where the file gives none), else as written."""
    try:
        return validated_value(common, data, name)
    except (ConfigError, AttributeError, KeyError, TypeError):
        try:
            return get_value(data, name)
        except (ConfigError, KeyError, TypeError):
            return None


def _check_names(common: CommonConfig, source: str) -> None:
    problems = []
    mats = set(common.materials)
    for name, spec in common.interactions.items():
        for m in spec.materials:
            if m not in mats:
                problems.append(f"interactions.{name}.materials: {m!r} is not a material; materials: {', '.join(mats)}")
    if common.soil.material not in mats:
        problems.append(f"soil.material: {common.soil.material!r} is not a material; materials: {', '.join(mats)}")
    known = list(common.templates) + list(BUILTIN_TEMPLATES)
    for t in common.soil.mixture:
        if t not in known:
            problems.append(f"soil.mixture: {t!r} is not a template; allowed: {', '.join(known)}")
    if problems:
        raise ConfigError(f"{source}: {len(problems)} problem(s):\n" + "\n".join(f"  - {p}" for p in problems))
