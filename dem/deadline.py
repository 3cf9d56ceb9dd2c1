"""A wall-time limit for one run: ``with run_deadline(seconds): ...`` and `check`.

The engine calls `check` between its compiled segments (`Simulation.run`, at most ``chunk_steps``
steps apart), so a run that goes past its limit stops there with a `RunTimeLimitError` naming the
limit, the time spent and where the run was; the sweep stores it as failed with that cause. A
compiled segment is never interrupted: the limit is met to within one segment's wall time.
The limit is per thread of control (a context variable), so nested limits keep the tighter one.
"""

from __future__ import annotations

import contextvars
import math
import time
from contextlib import contextmanager

from core.errors import ConfigError, RunTimeLimitError

_DEADLINE: contextvars.ContextVar[tuple[float, float, str] | None] = contextvars.ContextVar("run_deadline", default=None)


@contextmanager
def run_deadline(seconds: float | None, setting: str = "calibration.max_run_seconds"):
    """Limit the wall time of what runs inside to ``seconds`` (None: no limit). ``setting``: the
    key the limit came from, named in the error with the fix."""
    if seconds is None:
        yield
        return
    check_limit(seconds, setting)
    now = time.monotonic()
    end = now + float(seconds)
    outer = _DEADLINE.get()
    if outer is not None and outer[0] <= end:  # an enclosing, tighter limit stays
        yield
        return
    token = _DEADLINE.set((end, now, setting))
    try:
        yield
    finally:
        _DEADLINE.reset(token)


def check_limit(seconds, setting: str = "calibration.max_run_seconds") -> None:
    """Refuse a limit that is not None or a finite number of seconds > 0 (a ConfigError naming
    ``setting``, the value and the fix)."""
    if seconds is None:
        return
    if not (isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and math.isfinite(seconds)
            and seconds > 0):
        raise ConfigError(f"{setting}: {seconds!r} is not allowed; allowed: a number of seconds > 0, or null for no "
                          f"limit; fix: e.g. {setting.rsplit('.', 1)[-1]}: 3600")


def remaining() -> tuple[float, str] | None:
    """(seconds left, the setting it came from) of the current limit, None without one: for a
    run that hands its work to another process (experiments.engines) and must stop it in time."""
    d = _DEADLINE.get()
    if d is None:
        return None
    return max(0.0, d[0] - time.monotonic()), d[2]


def check(where: str = "") -> None:
    """Raise `RunTimeLimitError` if the current limit has passed; ``where``: the run's state, for
    the message (e.g. "at step 120000 (t = 0.71 s)")."""
    d = _DEADLINE.get()
    if d is None:
        return
    now = time.monotonic()
    if now < d[0]:
        return
    end, start, setting = d
    spent = now - start
    at = f" {where}" if where else ""
    raise RunTimeLimitError(
        f"the run was stopped{at} after {spent:.1f} s of wall time: it went past its limit of {end - start:.6g} s "
        f"({setting}); fix: raise {setting} (or set it to null for no limit), or make the run cheaper "
        "(a coarser preset, fewer particles, a shorter test)")
