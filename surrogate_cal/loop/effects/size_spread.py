"""``size_spread``: particle size spread: each template's scale uniform in [1 - w, 1 + w] by mass
(experiments.config.CommonConfig.soil_mix)."""

from surrogate_cal.loop.effects.registry import Effect, register_effect

register_effect(Effect(
    name="size_spread",
    description="particle size spread: scale uniform in [1 - w, 1 + w] by mass (5 classes)",
    parameters=lambda raw: {"soil.size_spread": (0.0, 0.4, 0.0)},
    signature=("denser packing and smoother heaps: lower, less scattered angles of repose; "
               "the funnel flows differently with outlet size"),
    reference="polydispersity; small particles fill the voids of large ones",
))
