"""A virtual "test" with a known answer: a polynomial of the parameters plus seeded noise.

It runs no DEM. It is for checking everything downstream of the DEM (designs, sweeps, the
response-surface fit and its ANOVA, the search, the diagnosis) on a case whose truth is known, and
for fast sweeps in tests. The response, in the coded units of the config's ``parameters`` ranges
(x = -1 at low, +1 at high), is

    y = intercept + sum linear[i] x_i + sum quadratic[i] x_i^2 + sum interactions["i*j"] x_i x_j
          + sum cubic[i] x_i^3 + condition_linear c
          + sum_p v_p (coef_p + per_condition_p c + per_condition2_p c^2)        (``actual`` terms)
          + noise,   noise ~ N(0, noise_sd), seeded by (seed, parameters, condition).

``c`` is the ``condition`` setting (a stand-in for a test condition such as a sample mass, which a
measurements CSV can vary). ``actual`` terms use a parameter's actual value v_p (not coded), so an
effect parameter contributes nothing when it is off (0): with them the analytic test stands in for
the DEM in checks of the model-vs-measurement loop, each effect with its own known signature
across conditions.

``delay_s`` sleeps that long (wall clock) per run; ``fail_above`` makes runs whose noiseless value
exceeds it fail with a SimulationError, as an unstable DEM run would; ``censor_above`` makes a run
whose value exceeds it return NaN and ``censored_above`` (the value lies above it), as a sliding
sample that does not slide by the plate's largest angle.
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Optional

import numpy as np
from pydantic import Field

from dem import deadline
from core.errors import ConfigError, SimulationError
from core.validation import Model, Real

from .config import ResolvedConfig, validated_value
from .registry import ExperimentResult, register
from .setup import finish


class ActualTerm(Model):
    coef: Real = Field(0.0, description="coefficient of the parameter's actual value")
    per_condition: Real = Field(0.0, description="coefficient of value x condition")
    per_condition2: Real = Field(0.0, description="coefficient of value x condition^2")


class AnalyticSettings(Model):
    intercept: Real = Field(0.0, description="constant term")
    linear: dict[str, Real] = Field(default_factory=dict, description="parameter name -> coefficient of x")
    quadratic: dict[str, Real] = Field(default_factory=dict, description="parameter name -> coefficient of x^2")
    interactions: dict[str, Real] = Field(default_factory=dict, description="'name_a*name_b' -> coefficient")
    cubic: dict[str, Real] = Field(default_factory=dict, description="parameter name -> coefficient of x^3")
    condition: Real = Field(0.0, description="a test condition c the response may depend on")
    condition_linear: Real = Field(0.0, description="coefficient of c")
    actual: dict[str, ActualTerm] = Field(default_factory=dict,
                                          description="parameter name -> terms in its actual value (effects)")
    noise_sd: Real = Field(0.0, ge=0, description="standard deviation of the seeded noise")
    delay_s: Real = Field(0.0, ge=0, description="wall-clock seconds each run sleeps")
    fail_above: Optional[Real] = Field(None, description="runs with a noiseless value above this fail")
    censor_above: Optional[Real] = Field(None, description="a run whose value is above this gives no value, only "
                                                          "that it lies above (censored, as a sample that does not "
                                                          "slide by the plate's largest angle)")
    unit: str = Field("deg", description="unit of the response")


def coded_parameters(cfg: ResolvedConfig) -> dict[str, float]:
    """Every parameter with a range, in coded units (-1 at low, +1 at high)."""
    values = cfg.parameters()
    return {n: (values[n] - 0.5 * (r.low + r.high)) / (0.5 * (r.high - r.low)) for n, r in cfg.common.parameters.items()}


@register
class Analytic:
    """Known polynomial response (see the module docstring)."""

    name = "analytic"
    quantity = "response"
    unit = "deg"
    Settings = AnalyticSettings

    def evaluate(self, cfg: ResolvedConfig) -> float:
        s: AnalyticSettings = cfg.settings
        x = coded_parameters(cfg)

        def get(name: str, key: str) -> float:
            if name not in x:
                raise ConfigError(
                    f"experiments.analytic.{key}: {name!r} is not a parameter with a range; allowed: {', '.join(x)}"
                )
            return x[name]

        y = s.intercept
        y += sum(c * get(n, "linear") for n, c in s.linear.items())
        y += sum(c * get(n, "quadratic") ** 2 for n, c in s.quadratic.items())
        y += sum(c * get(n, "cubic") ** 3 for n, c in s.cubic.items())
        for pair, c in s.interactions.items():
            a, sep, b = pair.partition("*")
            if not sep:
                raise ConfigError(f"experiments.analytic.interactions: {pair!r} must be 'name_a*name_b'")
            y += c * get(a, "interactions") * get(b, "interactions")
        cond = s.condition
        y += s.condition_linear * cond
        values = cfg.parameters()
        for name, t in s.actual.items():
            if name not in values:
                try:
                    values[name] = float(validated_value(cfg.common, cfg.data, name))
                except ConfigError:
                    raise ConfigError(f"experiments.analytic.actual: {name!r} is not a parameter or numeric setting; "
                                      f"allowed: {', '.join(values)}, or e.g. soil.size_spread") from None
            y += values[name] * (t.coef + t.per_condition * cond + t.per_condition2 * cond * cond)
        return float(y)

    def run(self, cfg: ResolvedConfig, seed: int, out: Path | None = None, progress=None,
            threads: int | None = None) -> ExperimentResult:
        t_start = time.perf_counter()
        s: AnalyticSettings = cfg.settings
        truth = self.evaluate(cfg)
        end = time.monotonic() + s.delay_s
        while time.monotonic() < end:  # in slices, so that a run's wall-time limit can stop it
            time.sleep(min(0.05, max(end - time.monotonic(), 0.0)))
            deadline.check("while sleeping delay_s")
        if s.fail_above is not None and truth > s.fail_above:
            raise SimulationError(f"analytic: value {truth:.6g} above fail_above = {s.fail_above:g} (a simulated failure)")
        key = sorted(cfg.parameters().items()) + ([("condition", s.condition)] if s.condition else [])
        digest = hashlib.sha256(repr(key).encode()).digest()
        rng = np.random.default_rng([int(seed), int.from_bytes(digest[:8], "little")])
        value = truth + (float(rng.normal(0.0, s.noise_sd)) if s.noise_sd else 0.0)
        censored = s.censor_above if s.censor_above is not None and value > s.censor_above else None
        return finish(self, cfg, seed, t_start, float("nan") if censored is not None else value, None,
                      {"noiseless": truth}, list(cfg.warnings), {}, out, s.unit, censored_above=censored)
