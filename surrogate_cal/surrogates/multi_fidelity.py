"""``multi_fidelity``: two-level autoregressive co-kriging (Kennedy & O'Hagan 2000), fitted in
the recursive form of Le Gratiet & Garnier (2014).

Two kinds of runs of the same response on the same coded factors: many cheap low-fidelity runs
(a coarse DEM: fewer, larger particles, a short settling) and a few expensive high-fidelity
ones. The model is

    y_hi(x) = rho(x) * y_lo(x) + delta(x)

with y_lo a GP and delta an independent GP (the correction the cheap model misses). Both are
this package's ``gp`` kind (constant x anisotropic Matern + white noise, normalised outputs), with
their own settings ``low`` and ``high``. Fitting, level by level:

1. the low GP on the low runs (X_lo, y_lo);
2. mu_lo(X_hi), the low GP's mean at the high runs' points. For nested designs (X_hi a subset
   of X_lo) this is the low GP's prediction there, not the low runs themselves: it smooths the
   low runs' noise, the usual choice when the low runs are noisy;
3. ``rho: constant``: rho by maximum marginal likelihood of delta, profiled: for a candidate rho
   the delta GP is fitted on the residuals r = y_hi - rho * mu_lo(X_hi) and scored by its log
   marginal likelihood on the scale of r,

       L(rho) = L_norm(r / sd(r)) - n_hi * log sd(r)

   (scikit-learn scores the normalised residuals; the Jacobian term makes candidates with
   different sd(r) comparable). L is scanned on a grid of ``rho_grid`` values over
   ``rho_bounds``; from each of the (up to) three best local maxima of the scan, rho and delta
   are refined by coordinate ascent: rho (with delta's constant mean) by generalised least
   squares given the fitted delta covariance C,

       [rho, m] = argmin (y_hi - F b)' C^-1 (y_hi - F b),   F = [mu_lo(X_hi), 1]

   which is the exact maximiser of the likelihood in rho for that covariance, then delta refitted
   at the new rho, until rho settles (the step of largest L is kept). This replaces a bounded
   scalar search between grid points: where delta becomes smooth (near the true rho) L has a
   peak only about noise / |non-smooth part of mu_lo| wide, which such a search can step over
   onto a lower ridge; the GLS step climbs onto it. Inside the profile the delta GP uses
   ``profile_restarts`` optimizer restarts, the final delta GP at the chosen rho the full
   ``high.restarts``;
4. ``rho: linear``: rho(x) = rho0 + rho1 . x, with the same ascent on F = [mu_lo, mu_lo * x_1,
   ..., mu_lo * x_k, 1] (rho0, rho1 and delta's mean jointly by GLS, Le Gratiet's estimate of the
   regression coefficients given delta's covariance), started from the best constant rho and,
   with at least 2k + 3 high runs, from the joint ordinary least squares of y_hi on
   [mu_lo, mu_lo * x, 1, x] (rho and delta both linear); the start of larger L wins. It needs at
   least k + 3 high runs; ``rho_bounds`` bound only the constant rho, not the linear one.

Prediction at x (the low and delta GPs are independent):

    mean          = rho(x) * mu_lo(x) + mu_delta(x)
    latent var    = rho(x)^2 * var_lo(x) + var_delta(x)     (latent: without run noise)
    predictive sd = sqrt(latent var + s_hi^2)

where s_hi, the high runs' run-to-run scatter (`noise_std`), is the delta GP's learnt white
noise: the low GP's noise belongs to low runs, not to a new high run (s_hi also takes up
rho times the low GP's error at X_hi, so it overstates the high runs' scatter where the low GP
is poor there). The uncertainty of rho itself is not propagated (plug-in estimate, as in the
references).

The plain ``fit(X, y)`` has one level and raises: call ``fit_levels(X_lo, y_lo, X_hi, y_hi)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field, model_validator
from scipy.linalg import cho_factor, cho_solve

from core.errors import ConfigError
from core.validation import Int, Real, fail

from surrogate_cal.surrogates.base import Surrogate, register_surrogate
from surrogate_cal.surrogates.gp import GP


@register_surrogate
class MultiFidelityGP(Surrogate):
    kind = "multi_fidelity"
    levels = 2

    class Settings(Surrogate.Settings):
        low: GP.Settings = Field(default_factory=GP.Settings, description="settings of the low-fidelity GP "
                                 "(those of kind gp: nu, restarts, seed, length_scale_bounds, noise_bounds)")
        high: GP.Settings = Field(default_factory=GP.Settings, description="settings of the correction GP delta "
                                  "fitted on the high-fidelity runs (those of kind gp)")
        rho: Literal["constant", "linear"] = Field("constant", description="scale between the levels: constant "
                                                   "(profile likelihood) or linear in x, rho0 + rho1 . x (GLS)")
        rho_bounds: tuple[Real, Real] = Field((0.2, 5.0), description="range searched for the constant rho, [low, high]")
        rho_grid: Int = Field(13, ge=3, description="grid points of the profile scan of the constant rho before the GLS ascent")
        profile_restarts: Int = Field(1, ge=0, description="optimizer restarts of the delta GP inside the rho profile")

        @model_validator(mode="after")
        def _ordered(self):
            lo, hi = self.rho_bounds
            if not lo < hi:
                fail("rho_bounds must be [low, high] with low < high", got=list(self.rho_bounds),
                     allowed="two numbers, low < high, e.g. [0.2, 5.0]", fix="swap or correct the two ends",
                     sub="rho_bounds")
            return self

    # --- fitting ------------------------------------------------------------------------------
    def fit(self, X, y, names=None):
        raise ConfigError(f"{self.kind}.fit: this kind needs runs of two fidelity levels and fit(X, y) has one; "
                          "fix: call fit_levels(X_lo, y_lo, X_hi, y_hi, names), or choose a single-level kind "
                          "such as gp for one set of runs")

    def _level(self, X, y, what: str, at_least: int):
        y = np.asarray(y, dtype=float).ravel()
        X = np.asarray(X, dtype=float)
        X = X.reshape(-1, 1) if X.ndim == 1 and X.size == y.size else np.atleast_2d(X)
        where = f"{self.kind}.fit_levels"
        if X.ndim != 2 or X.shape[0] != y.size:
            raise ValueError(f"{where}: X_{what} has {X.shape[0]} rows but y_{what} has {y.size} values; "
                             "give one response per run")
        if not (np.isfinite(X).all() and np.isfinite(y).all()):
            raise ValueError(f"{where}: X_{what} and y_{what} must be finite; leave failed runs out")
        if y.size < at_least:
            raise ValueError(f"{where}: too few {what}-fidelity runs ({y.size}); at least {at_least} are needed here; "
                             f"fix: add {what}-fidelity runs" + (" or use rho: constant" if self.settings.rho == "linear"
                                                                 and what == "high" else ""))
        return X, y

    def fit_levels(self, X_lo, y_lo, X_hi, y_hi, names=None) -> "MultiFidelityGP":
        """Fit the low GP on (X_lo, y_lo), then rho and the correction GP on (X_hi, y_hi); coded
        factors in the same columns for both levels."""
        X_lo, y_lo = self._level(X_lo, y_lo, "low", 2)
        X_hi = np.asarray(X_hi, dtype=float)
        k_hi = 1 if X_hi.ndim == 1 and X_hi.size == np.size(y_hi) else np.atleast_2d(X_hi).shape[1]
        if k_hi != X_lo.shape[1]:
            raise ValueError(f"{self.kind}.fit_levels: X_hi has {k_hi} columns but X_lo has {X_lo.shape[1]}; "
                             "give both levels the same coded factors in the same order")
        k = X_lo.shape[1]
        X_hi, y_hi = self._level(X_hi, y_hi, "high", k + 3 if self.settings.rho == "linear" else 2)
        self.names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(k))
        if len(self.names) != k:
            raise ValueError(f"{self.kind}.fit_levels: {len(self.names)} names for {k} factors")
        s = self.settings
        self.low = GP(s.low).fit(X_lo, y_lo, self.names)
        mu = self.low.predict(X_hi)
        self.rho, self.rho_slope = self._fit_rho(X_hi, y_hi, mu)
        self.delta = self._delta_fit(X_hi, y_hi, mu, s.high.restarts)[0]
        self.k = k
        return self

    def _rho_at(self, X, rho0=None, slope=None):
        rho0 = self.rho if rho0 is None else rho0
        slope = self.rho_slope if slope is None else slope
        return rho0 + X @ slope

    def _delta_fit(self, X, y, mu, restarts, rho0=None, slope=None):
        """The delta GP on y - rho(X) mu and its log marginal likelihood on the residuals' scale."""
        r = y - self._rho_at(X, rho0, slope) * mu
        settings = self.settings.high.model_copy(update={"restarts": int(restarts)})
        g = GP(settings).fit(X, r, self.names)
        sd = float(np.std(r))
        sd = sd if sd > 0 else 1.0  # as scikit-learn's normalize_y
        return g, float(g.model.log_marginal_likelihood_value_) - len(r) * np.log(sd)

    def _fit_rho(self, X, y, mu):
        """rho0 and rho1 (zeros for constant rho) of the largest profile likelihood found."""
        s = self.settings
        zero = np.zeros(X.shape[1])
        grid = np.linspace(*s.rho_bounds, s.rho_grid)
        scan = [self._delta_fit(X, y, mu, s.profile_restarts, r, zero) for r in grid]
        lml = np.array([v for _, v in scan])
        padded = np.r_[-np.inf, lml, -np.inf]
        peaks = [i for i in range(len(grid)) if padded[i + 1] >= max(padded[i], padded[i + 2])]
        best = max((self._ascend(X, y, mu, (float(grid[i]), zero, *scan[i]), linear=False)
                    for i in sorted(peaks, key=lambda i: -lml[i])[:3]), key=lambda c: c[3])
        if s.rho == "linear":
            starts = [best]
            n, k = X.shape
            if n >= 2 * k + 3:  # least squares with rho and delta both linear in x: a smooth-delta start
                F = np.column_stack([mu, mu[:, None] * X, np.ones(n), X])
                beta = np.linalg.lstsq(F, y, rcond=None)[0]
                starts.append((float(beta[0]), beta[1:k + 1],
                               *self._delta_fit(X, y, mu, s.profile_restarts, float(beta[0]), beta[1:k + 1])))
            best = max((self._ascend(X, y, mu, start, linear=True) for start in starts), key=lambda c: c[3])
        self.profile = {"grid": grid, "lml": lml, "lml_fitted": best[3]}
        return best[0], best[1]

    def _ascend(self, X, y, mu, start, linear: bool, steps: int = 8):
        """From (rho0, rho1, delta, lml): rho by GLS given delta's covariance, delta refitted at
        that rho, repeated until rho settles; the step of largest profile likelihood is kept
        (a refit with few restarts can miss a step's best delta, so the path is not monotone)."""
        rho0, slope, delta, lml = best = start
        lo, hi = self.settings.rho_bounds
        for _ in range(steps):
            new0, new_slope = self._gls(X, y, mu, delta, linear)
            if not linear:
                new0 = float(np.clip(new0, lo, hi))
            if abs(new0 - rho0) + np.abs(new_slope - slope).sum() < 1e-4 * (hi - lo):
                break
            rho0, slope = new0, new_slope
            delta, lml = self._delta_fit(X, y, mu, self.settings.profile_restarts, rho0, slope)
            if lml > best[3]:
                best = (rho0, slope, delta, lml)
        return best

    @staticmethod
    def _gls(X, y, mu, delta, linear: bool):
        """(rho0, rho1) and delta's mean by GLS of y on [mu, (mu * x), 1] with the fitted delta
        GP's covariance (its correlation and noise; the scale does not matter)."""
        F = np.column_stack([mu, mu[:, None] * X, np.ones(len(y))] if linear else [mu, np.ones(len(y))])
        K = delta.model.kernel_(X)
        C = cho_factor(K + 1e-10 * np.trace(K) / len(y) * np.eye(len(y)))
        beta = np.linalg.lstsq(F.T @ cho_solve(C, F), F.T @ cho_solve(C, y), rcond=None)[0]
        return float(beta[0]), (np.asarray(beta[1:-1], float) if linear else np.zeros(X.shape[1]))

    # --- prediction ---------------------------------------------------------------------------
    def _check_fitted(self):
        if not hasattr(self, "delta"):
            raise ValueError(f"{self.kind}: not fitted; call fit_levels(X_lo, y_lo, X_hi, y_hi) first")

    def _mean(self, X):
        self._check_fitted()
        return self._rho_at(X) * self.low._mean(X) + self.delta._mean(X)

    def _predict(self, X):
        self._check_fitted()
        rho = self._rho_at(X)
        mu_lo, sd_lo = self.low.mean_and_latent_std(X)
        mu_d, sd_d = self.delta.mean_and_latent_std(X)
        latent_var = rho ** 2 * sd_lo ** 2 + sd_d ** 2
        return rho * mu_lo + mu_d, np.sqrt(latent_var + self.noise_std() ** 2)

    def noise_std(self):
        """The high-fidelity runs' scatter: the delta GP's learnt white noise."""
        return self.delta.noise_std() if hasattr(self, "delta") else 0.0

    def low_model(self) -> GP:
        """The fitted low-fidelity GP (predicts the cheap runs alone)."""
        self._check_fitted()
        return self.low

    def correction(self, X) -> np.ndarray:
        """The fitted correction y_hi - y_lo at X: (rho(x) - 1) mu_lo(x) + mu_delta(x)."""
        self._check_fitted()
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.k:
            raise ValueError(f"{self.kind}.correction: X has {X.shape[1]} columns; the surrogate was fitted on "
                             f"{self.k} factors")
        return self.predict(X) - self.low.predict(X)

    def describe(self):
        out = super().describe()
        if hasattr(self, "delta"):
            out["fitted_rho"] = (self.rho if self.settings.rho == "constant"
                                 else {"rho0": self.rho, "rho1": [float(v) for v in self.rho_slope]})
            for name, g in (("low", self.low), ("delta", self.delta)):
                out[f"fitted_{name}"] = {"length_scales": [float(v) for v in g.length_scales],
                                         "noise_sd": g.noise_sd}
        return out
