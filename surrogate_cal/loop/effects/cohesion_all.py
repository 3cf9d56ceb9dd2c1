"""``cohesion_all``: one linear cohesion energy density k on every contact of the soil,
particle-particle and particle-wall alike (F = k A, law: dem/contact/cohesion.py).

Its parameter ``cohesion_all`` is a tied parameter (``parameters.<name>.drives``): it sets the
``cohesion`` of every particle-particle and particle-wall interaction to the same value, as codes
with one cohesion energy density per material do. Where the config has no particle-wall pair it is
``cohesion`` itself and is not offered.
"""

from surrogate_cal.loop.effects.cohesion import K_RANGE
from surrogate_cal.loop.effects.registry import Effect, particle_pairs, register_effect

NAME = "cohesion_all"


def _settings(raw) -> list[str]:
    pp, pw = particle_pairs(raw)
    return [f"{p}.cohesion" for p in pp + pw] if pp and pw else []


def _parameters(raw):
    return {NAME: (K_RANGE[0], K_RANGE[1], 0.0)} if _settings(raw) else {}


def _ties(raw):
    return {NAME: _settings(raw)} if _settings(raw) else {}


register_effect(Effect(
    name=NAME,
    description="one linear cohesion F = k A on every contact, particle-particle and particle-wall (one k, J/m3)",
    parameters=_parameters,
    ties=_ties,
    signature=("both at once: steeper heaps than friction explains and samples that stick to steel (higher "
               "sliding angles, most for light samples)"),
    reference="EDEM Linear Cohesion with one energy density for every contact; LIGGGHTS cohesion sjkr on all pairs",
))
