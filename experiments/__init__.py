"""Virtual lab tests on the DEM engine.

- `experiments.registry`: the registry (`register`, `get_experiment`) and `ExperimentResult`.
- `experiments.config`: config files, presets, dotted parameter names (`resolve`).
- `experiments.repose`: funnel angle of repose; `experiments.sliding`: tilting-plate sliding angle;
  `experiments.draft`: draft force of a furrow opener in a soil bin (`experiments.opener` makes the
  tool, `experiments.earth_pressure` the passive earth-pressure reference);
  `experiments.analytic`: a known polynomial response (no DEM) for checking the calibration chain.
- `experiments.measure`: the measurement procedures (pure numpy), tested on known answers.
- `experiments.run`: `run_experiment(config, name, preset, sets, seed, out)`, what the CLI calls.
"""

from . import analytic, draft, repose, sliding  # noqa: F401  (registers the builtin experiments)
from .registry import ExperimentResult, experiment_names, get_experiment, register

__all__ = ["ExperimentResult", "experiment_names", "get_experiment", "register"]
