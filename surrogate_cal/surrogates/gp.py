"""``gp``: Gaussian process regression (scikit-learn) on the coded factors.

Kernel: constant x anisotropic Matern (one length scale per factor, smoothness ``nu``) + white
noise (the DEM's run-to-run scatter, learnt from the data; replicated centre points pin it down).
Outputs are normalised; hyperparameters by maximum marginal likelihood with seeded restarts.
Predictive std includes the learnt noise, so it is the spread of a new DEM run at X.

Predictions are scikit-learn's arithmetic without its per-call input checks and kernel objects
(`_posterior`, `_cross`: the same operations on the fitted constant, length scales and training
points, scaled once): the posterior sampler predicts at every one of its thousands of steps, where
those layers cost 3-8x the prediction itself on this project's small designs. The fitted model is checked once to give
bit-identical numbers to ``GaussianProcessRegressor.predict`` (at its training points and at
random ones); where it does not (another scikit-learn), predictions go through ``predict``.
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
        self._direct = False
        self._constant = float(params["k1__k1__constant_value"])
        self._train_scaled = self.model.X_train_ / self.length_scales  # as Matern.__call__ scales it
        L = self.model.L_  # the triangular solve as scipy.linalg.solve_triangular calls LAPACK's trtrs
        self._trtrs = (L, 1, 0) if L.flags.f_contiguous else (L.T, 0, 1)
        probe = np.vstack([X, np.random.default_rng(0).uniform(-1.0, 1.0, (8, X.shape[1]))])
        ref_mean, ref_std = self.model.predict(probe, return_std=True)
        try:
            mean, std = self._posterior(probe)
            self._direct = (np.array_equal(mean, ref_mean) and np.array_equal(std, ref_std)
                            and np.array_equal(self._posterior(probe, std=False)[0], self.model.predict(probe)))
        except (AttributeError, ValueError, TypeError):  # attributes of another scikit-learn version
            self._direct = False

    def _posterior(self, X, std: bool = True):
        """(mean, std or None) as ``GaussianProcessRegressor.predict`` computes them (Algorithm
        2.1 of Rasmussen & Williams with normalised outputs), without its input validation."""
        from scipy.linalg.lapack import dtrtrs

        m = self.model
        K_trans = self._cross(X)
        mean = m._y_train_std * (K_trans @ m.alpha_) + m._y_train_mean
        if not std:
            return mean, None
        A, lower, trans = self._trtrs
        V, info = dtrtrs(A, K_trans.T, lower=lower, trans=trans)
        if info != 0:
            raise ValueError(f"triangular solve failed (LAPACK info {info})")
        var = np.full(len(X), self._constant) + m.kernel_.k2.noise_level  # (constant x Matern + white) on X
        var -= np.einsum("ij,ji->i", V.T, V)
        var[var < 0] = 0.0
        return mean, np.sqrt(var * m._y_train_std ** 2)  # (one output: outer(var, std^2) is this)

    def _cross(self, X):
        """k(X, X_train) of the fitted kernel: constant x Matern (the white noise is 0 between
        distinct points), in the operations of scikit-learn's kernels."""
        import math

        from scipy.spatial.distance import cdist

        d = cdist(X / self.length_scales, self._train_scaled, metric="euclidean")
        nu = self.settings.nu
        if nu == 0.5:
            K = np.exp(-d)
        elif nu == 1.5:
            K = d * math.sqrt(3)
            K = (1.0 + K) * np.exp(-K)
        else:
            K = d * math.sqrt(5)
            K = (1.0 + K + K ** 2 / 3.0) * np.exp(-K)
        return np.full(K.shape, self._constant) * K

    def noise_std(self):
        return self.noise_sd

    def _mean(self, X):
        if getattr(self, "_direct", False):
            return np.asarray(self._posterior(X, std=False)[0], float)
        return np.asarray(self.model.predict(X), float)

    def _predict(self, X):
        mean, std = self._posterior(X) if getattr(self, "_direct", False) else self.model.predict(X, return_std=True)
        return np.asarray(mean, float), np.asarray(std, float)

    def describe(self):
        out = super().describe()
        out["fitted_length_scales"] = [float(v) for v in getattr(self, "length_scales", [])]
        out["fitted_noise_sd"] = getattr(self, "noise_sd", None)
        return out
