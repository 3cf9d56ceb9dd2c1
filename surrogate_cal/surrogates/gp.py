"""``gp``: Gaussian process regression (scikit-learn) on the coded factors.

Kernel: constant x anisotropic Matern (one length scale per factor, smoothness ``nu``) + white
noise (the DEM's run-to-run scatter, learnt from the data; replicated centre points pin it down).
Outputs are normalised; hyperparameters by maximum marginal likelihood with seeded restarts.
Predictive std includes the learnt noise, so it is the spread of a new DEM run at X.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from core.validation import Int, Real

from surrogate_cal.surrogates.base import Surrogate, register_surrogate


@register_surrogate
class GP(Surrogate):
    kind = "gp"

    class Settings(Surrogate.Settings):
        nu: Literal[0.5, 1.5, 2.5] = Field(2.5, description="Matern smoothness: 0.5, 1.5 or 2.5")
        restarts: Int = Field(8, ge=0, description="optimizer restarts from random hyperparameters")
        seed: Int = Field(0, ge=0, description="seed of the restarts")
        length_scale_bounds: tuple[Real, Real] = Field((0.05, 50.0), description="bounds of the length scales (coded units)")
        noise_bounds: tuple[Real, Real] = Field((1e-6, 1.0), description="bounds of the noise variance (normalised units)")

    def _fit(self, X, y):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        s = self.settings
        k = X.shape[1]
        kernel = (ConstantKernel(1.0, (1e-3, 1e3))
                  * Matern(length_scale=np.ones(k), length_scale_bounds=tuple(s.length_scale_bounds), nu=s.nu)
                  + WhiteKernel(1e-2, tuple(s.noise_bounds)))
        self.model = GaussianProcessRegressor(kernel=kernel, normalize_y=True, n_restarts_optimizer=s.restarts,
                                              random_state=s.seed)
        import warnings

        from sklearn.exceptions import ConvergenceWarning

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # a bound reached is reported below instead
            self.model.fit(X, y)
        params = self.model.kernel_.get_params()
        scale = float(np.std(y)) if np.std(y) > 0 else 1.0
        self.length_scales = np.atleast_1d(params["k1__k2__length_scale"]).astype(float)
        self.noise_sd = float(np.sqrt(params["k2__noise_level"])) * scale

    def noise_std(self):
        return self.noise_sd

    def _mean(self, X):
        return np.asarray(self.model.predict(X), float)

    def _predict(self, X):
        mean, std = self.model.predict(X, return_std=True)
        return np.asarray(mean, float), np.asarray(std, float)

    def describe(self):
        out = super().describe()
        out["fitted_length_scales"] = [float(v) for v in getattr(self, "length_scales", [])]
        out["fitted_noise_sd"] = getattr(self, "noise_sd", None)
        return out
