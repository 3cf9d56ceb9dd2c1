"""Pluggable surrogates of DEM responses: one interface (`base.Surrogate`: fit, predict with
uncertainty, Sobol indices where closed-form), chosen by ``kind`` in the config.

Kinds: ``rsm2`` (quadratic response surface, `rsm2.py`), ``gp`` (Gaussian process, `gp.py`),
``pce`` (sparse polynomial chaos, `pce.py`), ``multi_fidelity`` (two-level co-kriging: a cheap
preset's runs and a few of the full one, `multi_fidelity.py`; fitted by ``fit_levels``).
"""

from . import gp, multi_fidelity, pce, rsm2  # noqa: F401  (register the kinds)
from surrogate_cal.surrogates.base import Surrogate, make_surrogate, register_surrogate, surrogate_kinds

__all__ = ["Surrogate", "make_surrogate", "register_surrogate", "surrogate_kinds"]
