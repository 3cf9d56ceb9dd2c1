"""``rsm2``: the second-order response surface (`surrogate_cal.surrogates.rsm.fit_rsm`, Design-Expert ANOVA)
behind the surrogate interface. Predictive std: sqrt(se(mean)^2 + residual mean square)."""

from __future__ import annotations

import numpy as np
from pydantic import Field

from core.validation import Bool, Real

from surrogate_cal.surrogates.rsm import fit_rsm
from surrogate_cal.surrogates.base import Surrogate, register_surrogate


@register_surrogate
class RSM2(Surrogate):
    kind = "rsm2"

    class Settings(Surrogate.Settings):
        backward: Bool = Field(False, description="backward elimination of non-significant terms (hierarchy kept)")
        alpha_out: Real = Field(0.1, gt=0, lt=1, description="p-value above which backward elimination removes a term")

    def _fit(self, X, y):
        self.fit_ = fit_rsm(X, y, list(self.names), backward=self.settings.backward,
                            alpha_out=self.settings.alpha_out)
        self.residual_sd = float(self.fit_.stats["std_dev"])

    def noise_std(self):
        return self.residual_sd

    def _predict(self, X):
        mean = self.fit_.predict(X)
        se = self.fit_.predict_se(X)
        return mean, np.sqrt(se ** 2 + self.residual_sd ** 2)
