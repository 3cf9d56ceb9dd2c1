"""The typed results of the model-vs-measurement loop: `ModelFit` (one calibrated model version,
`model_fit.fit_model`) and `Diagnosis` (`diagnose.diagnose`).

Each has the fields a report or a later stage reads, by name, and ``to_dict()``: the JSON view
(``run --measurements --json``, diagnose.json). Rows, ranked effects and the steps of the model
building stay plain records (dicts of documented keys: they are what the JSON shows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from surrogate_cal.study import Study

# the JSON view of a fit, in this order
FIT_PUBLIC = ("version", "measurements_sha256", "per_test", "effects", "parameters", "intervals", "rows", "chi2",
              "dof", "fit_dof", "chi2_per_dof", "p_value", "n_calibrate", "n_parameters", "effective_parameters",
              "points", "sets", "dem_runs", "censored_runs", "surrogate", "refine_rounds", "warnings", "posterior")


@dataclass(frozen=True, kw_only=True, eq=False)
class ModelFit:
    """One model version fitted to a measurements table (`model_fit.fit_model`, its docstring says how).

    The first group is the result (``to_dict``); the second what the diagnosis and the reports
    compute from: the study it belongs to, the version's config, the surrogates at the solution,
    which rows are calibrated and the Jacobian there."""

    version: str = ""
    measurements_sha256: str = ""
    per_test: dict[str, dict] = field(default_factory=dict)
    effects: list[str] = field(default_factory=list)
    parameters: dict[str, float] = field(default_factory=dict)
    intervals: dict[str, dict] = field(default_factory=dict)
    rows: list[dict] = field(default_factory=list)  # per measurement: measured, model, band, residual, z, ...
    chi2: float = math.nan
    dof: float = math.nan  # the mean of the chi-square's own reference (surrogate_cal.loop.goodness)
    fit_dof: int = 0  # rows minus the parameter directions they tell apart
    chi2_per_dof: float = math.nan
    p_value: float = math.nan
    n_calibrate: int = 0
    n_parameters: int = 0
    effective_parameters: int = 0
    points: int = 0
    sets: list[dict] = field(default_factory=list)
    dem_runs: int = 0
    censored_runs: int = 0
    surrogate: str = ""
    refine_rounds: list[dict] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    posterior: dict[str, Any] = field(default_factory=dict)

    study: "Study | None" = None  # its section (study.model), store and preset
    config: dict | None = None  # the version's config: the effects switched on, every factor with its range
    factors: list = field(default_factory=list)  # doe.Factor of every parameter, coded box
    off: dict[str, float] = field(default_factory=dict)  # an effect parameter's "off" value
    surrogates: list = field(default_factory=list)  # one per condition set
    x_hat: np.ndarray | None = None  # the solution, coded
    condition_sets: list[tuple] = field(default_factory=list)  # (test, conditions) per set
    row_set: list[int] = field(default_factory=list)  # the condition set of every row
    cal_rows: list[int] = field(default_factory=list)  # the rows with role calibrate
    measurements: list = field(default_factory=list)  # loop.measurements.Measurement per row
    verify_values: np.ndarray | None = None  # DEM at the solution: sets x verify seeds
    jacobian: np.ndarray | None = None  # d(model / total sigma)/d(coded x), calibrate rows x parameters
    free: np.ndarray | None = None  # the parameters not on a bound of their range
    posterior_samples: np.ndarray | None = None  # (n, parameters), actual units

    def to_dict(self) -> dict[str, Any]:
        """The fit as JSON data (without what only later stages compute from)."""
        return {k: getattr(self, k) for k in FIT_PUBLIC}


@dataclass(frozen=True, kw_only=True, eq=False)
class Diagnosis:
    """What `diagnose.diagnose` found: the failure signs of the model, the candidates ranked at its
    solution, the verdict, the refits and every step of the model building."""

    fit: ModelFit
    failure_signs: dict[str, Any]
    effects: list[dict]  # the first step's ranked candidates, best first (without their signature vectors)
    verdict: dict[str, Any]  # text, winner, needed, undecided, added, separation, cannot_tell_apart
    confirmed: list[dict]  # the first step's refits
    steps: list[dict]  # each: model (a ModelFit), candidates, ranked, confirmed, verdict, added, stop
    not_offered: dict[str, str] = field(default_factory=dict)  # effect -> why it is not a candidate here
    not_screened: dict[str, str] = field(default_factory=dict)  # effect -> why its probe could not run

    @property
    def chi2_per_dof(self) -> float:
        return self.fit.chi2_per_dof

    @property
    def p_value(self) -> float:
        return self.fit.p_value

    def to_dict(self) -> dict[str, Any]:
        """JSON view (diagnose.json): `diagnose.diagnose_public`."""
        from surrogate_cal.loop.diagnose import diagnose_public

        return diagnose_public(self)
