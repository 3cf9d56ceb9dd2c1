"""``adhesion``: particle-wall linear adhesion, F = k A with k of each particle-wall pair."""

from surrogate_cal.loop.effects.cohesion import k_parameters
from surrogate_cal.loop.effects.registry import Effect, particle_pairs, register_effect


def _parameters(raw):
    return k_parameters(particle_pairs(raw)[1])


register_effect(Effect(
    name="adhesion",
    description="particle-wall linear adhesion F = k A (k per particle-wall material pair, J/m3)",
    parameters=_parameters,
    signature=("particles stick to steel: higher sliding angles, most for thin (light) samples whose weight "
               "is small against the adhesive area; the heap on its base changes little"),
    reference="EDEM Linear Cohesion between particle and geometry",
))
