"""The surrogate interface and its registry.

A surrogate maps coded factor settings (n, k), where -1 and +1 are each factor's range ends (the
design region), to a response. Every kind implements:

- ``fit(X, y, names=None) -> self``: learn from DEM runs (replicated points allowed);
- ``predict(X, return_std=False)``: the mean response, and with ``return_std`` also the standard
  deviation of a *new DEM run* at X (predictive: surrogate uncertainty plus the run-to-run noise
  it has learnt). That is what a held-out DEM run is compared with, so 95 % intervals
  ``mean ± 1.96 std`` should cover about 95 % of held-out runs;
- ``sobol()``: first-order and total Sobol indices per factor over the coded box (uniform
  inputs), as ``{"first": array(k), "total": array(k)}`` when the surrogate has them in closed
  form, else None (`surrogate_cal.surrogates.sensitivity.sobol_indices` estimates them by sampling).

A kind with ``levels = 2`` (`multi_fidelity`) learns from runs of two fidelities and is fitted by its
own ``fit_levels``; the single-level stages (``run``, ``compare``, the loop) refuse it by name.

Kinds register with `register_surrogate`; a config chooses one by ``kind`` with its own
validated settings: ``{"kind": "gp", "nu": 2.5}``. `make_surrogate` builds one from such a spec.
Adding a kind is one module with a class and the decorator, imported in ``__init__``.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from core.errors import ConfigError
from core.validation import Model, validate_model

_REGISTRY: dict[str, type["Surrogate"]] = {}


class Surrogate:
    kind: ClassVar[str] = ""
    levels: ClassVar[int] = 1  # fidelity levels its fit takes (2: `multi_fidelity`, fitted by fit_levels)

    class Settings(Model):
        pass

    def __init__(self, settings: "Model | None" = None):
        self.settings = settings if settings is not None else self.Settings()
        self.names: tuple[str, ...] = ()

    # --- to implement -------------------------------------------------------------------------
    def _fit(self, X: np.ndarray, y: np.ndarray) -> None:
        raise NotImplementedError

    def _predict(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mean, predictive std) at coded X (n, k)."""
        raise NotImplementedError

    def _mean(self, X: np.ndarray) -> np.ndarray:
        """The mean alone (override where it is cheaper than mean and std together)."""
        return self._predict(X)[0]

    def noise_std(self) -> float:
        """The run-to-run scatter the surrogate has learnt (std of a DEM run about the mean
        response); 0 if it has none. ``latent_std`` subtracts it from the predictive std."""
        return 0.0

    def sobol(self) -> dict[str, np.ndarray] | None:
        return None

    # --- shared -------------------------------------------------------------------------------
    def fit(self, X, y, names=None) -> "Surrogate":
        y = np.asarray(y, dtype=float).ravel()
        X = np.asarray(X, dtype=float)
        X = X.reshape(-1, 1) if X.ndim == 1 and X.size == y.size else np.atleast_2d(X)  # 1-D: one factor
        if X.shape[0] != y.size:
            raise ValueError(f"{self.kind}.fit: X has {X.shape[0]} rows but y has {y.size} values; "
                             "give one response per run")
        if not (np.isfinite(X).all() and np.isfinite(y).all()):
            raise ValueError(f"{self.kind}.fit: X and y must be finite; leave failed runs out")
        self.names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(X.shape[1]))
        if len(self.names) != X.shape[1]:
            raise ValueError(f"{self.kind}.fit: {len(self.names)} names for {X.shape[1]} factors")
        self.k = X.shape[1]
        self._fit(X, y)
        return self

    def predict(self, X, return_std: bool = False):
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != getattr(self, "k", -1):
            raise ValueError(f"{self.kind}.predict: X has {X.shape[1]} columns; the surrogate was fitted on "
                             f"{getattr(self, 'k', '?')} factors")
        if not return_std:
            return self._mean(X)
        return self._predict(X)

    def latent_std(self, X) -> np.ndarray:
        """Std of the mean response at X (the surrogate's own uncertainty, without the run noise):
        what an acquisition function explores."""
        return self.mean_and_latent_std(X)[1]

    def mean_and_latent_std(self, X) -> tuple[np.ndarray, np.ndarray]:
        """(`predict`, `latent_std`) at X from one prediction: the same numbers as the two calls,
        at the cost of one (the posterior's sampler asks for both at every step)."""
        mean, sd = self.predict(X, return_std=True)
        return mean, np.sqrt(np.maximum(sd ** 2 - self.noise_std() ** 2, 0.0))

    def describe(self) -> dict[str, Any]:
        """Kind and settings (for reports)."""
        return {"kind": self.kind, **self.settings.model_dump()}


def register_surrogate(cls: type[Surrogate]) -> type[Surrogate]:
    if not cls.kind:
        raise TypeError(f"{cls.__name__}: set the class attribute 'kind'")
    _REGISTRY[cls.kind] = cls
    return cls


def surrogate_kinds() -> list[str]:
    return sorted(_REGISTRY)


def make_surrogate(spec: "dict | str", where: str = "surrogate") -> Surrogate:
    """A surrogate from ``{"kind": ..., **settings}`` (or just the kind's name)."""
    if isinstance(spec, str):
        spec = {"kind": spec}
    if not isinstance(spec, dict) or "kind" not in spec:
        raise ConfigError(f"{where}: {spec!r} is not a surrogate spec; allowed: a mapping with 'kind' "
                          f"(one of {', '.join(surrogate_kinds())}) and that kind's settings; "
                          "fix: e.g. {kind: gp}")
    kind = spec["kind"]
    if not isinstance(kind, str) or kind not in _REGISTRY:
        raise ConfigError(f"{where}.kind: {kind!r} is not a surrogate kind; allowed: {', '.join(surrogate_kinds())}")
    cls = _REGISTRY[kind]
    settings = validate_model(cls.Settings, {k: v for k, v in spec.items() if k != "kind"}, f"{where} ({kind})")
    return cls(settings)
