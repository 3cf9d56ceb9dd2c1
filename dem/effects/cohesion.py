"""``cohesion``: particle-particle linear cohesion, F = k A (law: dem/contact/cohesion.py)."""

from .registry import Effect, particle_pairs, register_effect

K_RANGE = (0.0, 3.0e4)  # J/m3; the fast preset's angle of repose rises from 26 to 37 deg at 1e4


def k_parameters(pairs) -> dict:
    """The cohesion energy density k of each interaction: range K_RANGE, off at 0."""
    return {f"{p}.cohesion": (K_RANGE[0], K_RANGE[1], 0.0) for p in pairs}


def _parameters(raw):
    return k_parameters(particle_pairs(raw)[0])


register_effect(Effect(
    name="cohesion",
    description="particle-particle linear cohesion F = k A (k: cohesion energy density, J/m3)",
    parameters=_parameters,
    signature=("steeper heaps than friction explains, most for small samples (cohesion has a length scale: "
               "its effect falls with pile size, friction's does not); little change on a steel plate"),
    reference="EDEM Linear Cohesion; LIGGGHTS cohesion sjkr (exact lens area)",
))
