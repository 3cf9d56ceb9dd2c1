"""``adhesion``: particle-wall linear adhesion, F = k A with k of each particle-wall pair."""

from .cohesion import K_RANGE
from .registry import Effect, particle_pairs, register_effect


def _parameters(raw):
    _, pw = particle_pairs(raw)
    return {f"{p}.cohesion": (K_RANGE[0], K_RANGE[1], 0.0) for p in pw}


register_effect(Effect(
    name="adhesion",
    description="particle-wall linear adhesion F = k A (k per particle-wall material pair, J/m3)",
    parameters=_parameters,
    signature=("particles stick to steel: higher sliding angles, most for thin (light) samples whose weight "
               "is small against the adhesive area; the heap on its base changes little"),
    reference="EDEM Linear Cohesion between particle and geometry",
))
