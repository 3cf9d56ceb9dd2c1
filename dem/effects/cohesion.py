"""``cohesion``: particle-particle linear cohesion, F = k A (law: dem/contact/cohesion.py)."""

from .registry import Effect, particle_pairs, register_effect

K_RANGE = (0.0, 3.0e4)  # J/m3; the fast preset's angle of repose rises from 26 to 37 deg at 1e4


def _parameters(raw):
    pp, _ = particle_pairs(raw)
    return {f"{p}.cohesion": (K_RANGE[0], K_RANGE[1], 0.0) for p in pp}


register_effect(Effect(
    name="cohesion",
    description="particle-particle linear cohesion F = k A (k: cohesion energy density, J/m3)",
    parameters=_parameters,
    signature=("steeper heaps than friction explains, most for small samples (cohesion has a length scale: "
               "its effect falls with pile size, friction's does not); little change on a steel plate"),
    reference="EDEM Linear Cohesion; LIGGGHTS cohesion sjkr (exact lens area)",
))
