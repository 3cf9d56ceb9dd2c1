"""Exception hierarchy shared by the engine, the experiments and the calibration layer.

Library code raises these; only the CLI turns them into messages and exit codes.
"""

from __future__ import annotations


class SurrogateCalError(Exception):
    """Base class of every error this project raises on purpose."""


class ConfigError(SurrogateCalError, ValueError):
    """Bad user input: a config key, value, file or combination that is not allowed.

    The message names the key (dotted path) or file, the value, what is allowed and the fix.
    """


class SimulationError(SurrogateCalError, RuntimeError):
    """A DEM run became unstable (NaN, excessive overlap, runaway speed) or could not go on.

    Attributes
    ----------
    step : int or None
        Time step index at which the problem was detected.
    time : float or None
        Simulated time at that step (s).
    """

    def __init__(self, message: str, step: int | None = None, time: float | None = None):
        super().__init__(message)
        self.step = step
        self.time = time


class MeasurementError(SurrogateCalError, RuntimeError):
    """A virtual test ran but its result cannot be read (no pile formed, the funnel jammed, ...).

    The message says what was seen and what to change.
    """


class NotFittedError(SurrogateCalError, RuntimeError):
    """A surrogate or model was used before `fit` was called."""


class RunTimeLimitError(SimulationError):
    """A run went past its wall-time limit (`dem.deadline.run_deadline`) and was stopped."""


class StoreError(SurrogateCalError, RuntimeError):
    """The results store cannot be read or written: a damaged file, a full disk, a locked database.

    The message names the file, what happened, what was kept and the fix.
    """
