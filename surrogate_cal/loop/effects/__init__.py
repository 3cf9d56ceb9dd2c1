"""The effect library: physical effects a calibrated model may lack, each switchable, with its
parameters and default ranges (the model-vs-measurement loop adds them one at a time).

Registered effects (one module each, `registry.register_effect`):

- ``cohesion``: particle-particle linear cohesion F = k A (`dem/contact/cohesion.py`);
- ``jkr_cohesion``: particle-particle JKR cohesion with surface energy gamma (`dem/contact/jkr.py`);
- ``adhesion``: particle-wall linear adhesion, its own k per particle-wall material pair;
- ``cohesion_all``: one linear cohesion k on every contact, particle-particle and particle-wall (a
  tied parameter, `registry.with_ties`);
- ``size_spread``: particle size spread, scale uniform in [1 - w, 1 + w] by mass;
- ``rolling_type_c``: rolling resistance type C (EPSD) instead of type A, a switch.

Adding one: a module here with an `Effect` and ``register_effect``, imported below.
"""

from . import adhesion, cohesion, cohesion_all, jkr_cohesion, rolling_type_c, size_spread  # noqa: F401  (register)
from surrogate_cal.loop.effects.registry import Effect, effect_names, get_effect, register_effect, settings_of, with_ties

__all__ = ["Effect", "effect_names", "get_effect", "register_effect", "settings_of", "with_ties"]
