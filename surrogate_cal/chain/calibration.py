"""The ``calibration`` section of a config: which designs feed which test, targets, seeds.

Example (configs/paper.yaml)::

    calibration:
      store: results.sqlite            # relative to the output folder
      designs:
        repose:                        # a name of your choice
          experiment: repose
          factors: [soil_soil.restitution, soil_soil.rolling_friction, soil_soil.static_friction]
          design: {kind: central_composite, alpha: rotatable, center: 6}
          seed: 1                      # first seed; identical design points get seed, seed+1, ...
      targets:                         # per preset: the measured values with their uncertainty
        paper: {repose: {value: 32.1, std: 1.0}}

Identical design points (the centre points of a CCD) are replicates: each gets its own seed
(``seed``, ``seed + 1``, ...), as EDEM's centre runs differ by its random particle generation;
otherwise the same point with the same seed would be one cached run and the lack-of-fit test
would have no pure error.
"""

from __future__ import annotations

from typing import Any, Literal, Optional

from pydantic import Field

from core.errors import ConfigError
from core.validation import Bool, Int, Model, Real, validate_model

from surrogate_cal.design.doe import Design, make_design, make_factors
from surrogate_cal.runs.sweep import Point
from surrogate_cal.chain.verification import VerificationSettings
from surrogate_cal.chain.multi_fidelity import MultiFidelitySettings


class DesignSpec(Model):
    experiment: str = Field(description="registered experiment name")
    factors: list[str] = Field(min_length=1, description="parameter names, each with a range under parameters")
    design: dict[str, Any] = Field(description="design spec for surrogate_cal.design.doe.make_design")
    seed: Int = Field(1, ge=0, description="seed of the first replicate of each point")
    replicates: Int = Field(1, ge=1, description="seeds per design point (1 = each point once)")
    reference_order: Optional[list[str]] = Field(
        None, description="factors from most to least important as reported elsewhere (e.g. the paper's ANOVA); "
                          "`compare` sets its Sobol order beside it")


class Target(Model):
    value: Real = Field(description="measured value")
    std: Real = Field(gt=0, description="its standard uncertainty")
    note: Optional[str] = Field(None, description="where the value comes from")


class SearchSettings(Model):
    starts: Int = Field(40, ge=1, description="SLSQP starts (Latin hypercube)")
    trials: Int = Field(200, ge=0, description="Optuna trials (0 = none)")
    sampler: Literal["tpe", "cmaes"] = Field("tpe", description="Optuna sampler: tpe or cmaes")
    solutions: Int = Field(5, ge=1, description="distinct solutions reported")
    seed: Int = Field(0, ge=0, description="seed of the starts and of the sampler")
    joint: Bool = Field(False, description="also search all designs' factors at once against all targets "
                                           "(one parameter set, verified on every test)")


class ValidationSpec(Model):
    design: dict[str, Any] = Field(description="held-out design for `compare`, e.g. {kind: latin_hypercube, n: 8, seed: 7}")
    seed: Int = Field(1001, ge=0, description="DEM seed of the held-out runs")


class AdaptiveSettings(Model):
    designs: Optional[list[str]] = Field(None, description="designs whose targets are calibrated jointly; null = all with a target")
    initial: dict[str, Any] = Field(default_factory=lambda: {"kind": "latin_hypercube", "n": 12, "seed": 3},
                                    description="space-filling start design over the union of the designs' factors")
    batch: Optional[Int] = Field(None, ge=1, description="DEM points per round (null = the worker count)")
    max_points: Int = Field(40, ge=2, description="budget of design points (each runs every test)")
    tolerance: Optional[Real] = Field(None, ge=0, description="relative floor of the verification band (band = max("
                                      "band_sd x std, tolerance x |target|)); null = calibration.verification.tolerance")
    surrogate: str = Field("gp", description="surrogate name or kind that guides the sampling; a two-level kind "
                           "(multi_fidelity) runs the start design at the cheap preset `low` as well")
    low: Optional[str] = Field(None, description="with a two-level surrogate: the cheap preset the start design runs at "
                               "(null = calibration.multi_fidelity.low); rounds and verification run at the study's")
    high_initial: Optional[Int] = Field(None, ge=3, description="with a two-level surrogate: start-design points also "
                                        "run at the study's preset (a nested, space-filling subset); null = half "
                                        "the start design, at least 4")
    seed: Int = Field(1, ge=0, description="DEM seed of the sampled points")
    candidates: Int = Field(4096, ge=64, description="Sobol candidates scored per round")


class CalibrationConfig(Model):
    store: str = Field("results.sqlite", description="results store file, relative to the output folder")
    workers: Optional[Int] = Field(None, ge=1, description="worker processes; null = CPU count")
    scheduler: Optional[str] = Field(None, description="Dask scheduler address; null = local workers")
    max_run_seconds: Optional[Real] = Field(
        None, gt=0, description="wall-time limit of one DEM run (s): a run past it is stopped and stored as failed "
                                "(RunTimeLimitError); null = no limit")
    designs: dict[str, DesignSpec] = Field(
        default_factory=dict, description="design name -> spec (the chain's commands need at least one; the model "
                                          "loop uses none)")
    targets: dict[str, dict[str, Target]] = Field(
        default_factory=dict, description="preset -> design name -> target"
    )
    search: SearchSettings = Field(default_factory=SearchSettings, description="search settings")
    surrogate: str = Field("rsm2", description="surrogate `run` searches on: a name under surrogates or a kind")
    surrogates: dict[str, dict[str, Any]] = Field(
        default_factory=lambda: {"rsm2": {"kind": "rsm2"}, "gp": {"kind": "gp"}, "pce": {"kind": "pce"}},
        description="surrogates `compare` fits: name -> {kind, settings}")
    validation: Optional[ValidationSpec] = Field(None, description="held-out DEM runs per design for `compare`")
    adaptive: AdaptiveSettings = Field(default_factory=AdaptiveSettings, description="`adaptive` settings")
    multi_fidelity: MultiFidelitySettings = Field(default_factory=MultiFidelitySettings,
                                                  description="`multi-fidelity` settings: the cheap preset and the "
                                                  "full-fidelity runs per design")
    verify_seeds: list[int] = Field([101, 102, 103], min_length=1, description="seeds of the DEM verification "
                                    "(its first look; more follow from the largest, as `verification` asks)")
    verification: VerificationSettings = Field(default_factory=VerificationSettings,
                                               description="how a solution is verified: the band around each "
                                               "target, the error rate, the seeds per look and their cap")


def calibration_config(raw: dict) -> CalibrationConfig:
    source = str(raw.get("_source", "config"))
    section = raw.get("calibration")
    if section is None:
        raise ConfigError(f"{source}: no calibration section; fix: add one (see configs/paper.yaml)")
    cal = validate_model(CalibrationConfig, section, f"{source}: calibration")
    ranges = raw.get("parameters") or {}
    for name, d in cal.designs.items():
        stray = [f for f in (d.reference_order or []) if f not in d.factors]
        if stray:
            raise ConfigError(f"{source}: calibration.designs.{name}.reference_order: {stray} are not factors of "
                              f"the design; allowed: {', '.join(d.factors)}")
        missing = [f for f in d.factors if f not in ranges]
        if missing:
            raise ConfigError(
                f"{source}: calibration.designs.{name}.factors: {missing} have no range under parameters; "
                f"parameters with ranges: {', '.join(ranges)}"
            )
    return cal


def surrogate_spec(cal: CalibrationConfig, name: str | None = None) -> tuple[str, dict]:
    """(name, spec) of a configured surrogate, by its name under ``surrogates`` or by a kind."""
    name = cal.surrogate if name is None else name
    if name in cal.surrogates:
        return name, cal.surrogates[name]
    from surrogate_cal.surrogates import surrogate_kinds

    if name in surrogate_kinds():
        return name, {"kind": name}
    raise ConfigError(f"calibration.surrogate: {name!r} is neither a name under calibration.surrogates "
                      f"({', '.join(cal.surrogates) or 'none'}) nor a kind ({', '.join(surrogate_kinds())}); "
                      "fix: use one of those")


def target_for(cal: CalibrationConfig, preset: str | None, design: str) -> "Target | None":
    """A design's target for the preset: under its design name, else under its experiment's name
    (so several designs of one test share the measured value)."""
    targets = cal.targets.get(preset) or {}
    if design in targets:
        return targets[design]
    return targets.get(cal.designs[design].experiment)


def build_design(raw: dict, spec: DesignSpec) -> Design:
    ranges = raw.get("parameters") or {}
    factors = make_factors({f: (ranges[f]["low"], ranges[f]["high"]) for f in spec.factors})
    return make_design(spec.design, factors)


def design_points(raw: dict, spec: DesignSpec) -> tuple[Design, list[Point]]:
    """The design and one `Point` per run (replicates of identical rows get consecutive seeds)."""
    design = build_design(raw, spec)
    seen: dict[tuple, int] = {}
    points = []
    for row in design.actual:
        key = tuple(round(float(v), 12) for v in row)
        for r in range(spec.replicates):
            n = seen.get(key, 0)
            seen[key] = n + 1
            points.append(Point.make(spec.experiment, dict(zip(spec.factors, map(float, row))), spec.seed + n))
    return design, points
