"""``jkr_cohesion``: particle-particle JKR cohesion with surface energy gamma (law: dem/contact/jkr.py)."""

from surrogate_cal.loop.effects.registry import Effect, particle_pairs, register_effect

GAMMA_RANGE = (0.0, 5.0)  # J/m2 (EDEM soil calibrations use 0 to about 15; the fast preset's soft soil needs less)


def _parameters(raw):
    return {f"{p}.surface_energy": (GAMMA_RANGE[0], GAMMA_RANGE[1], 0.0) for p in particle_pairs(raw)[0]}


register_effect(Effect(
    name="jkr_cohesion",
    description="particle-particle JKR cohesion (surface energy gamma, J/m2), the attraction of JKR theory "
                "while in contact",
    parameters=_parameters,
    signature=("steeper heaps than friction explains, as linear cohesion; the attraction hardly grows with "
               "overlap (from 8/3 to 2 pi gamma R*; linear cohesion's grows with the lens area), so lightly "
               "loaded and stiff contacts feel relatively more of it"),
    reference="Johnson, Kendall and Roberts 1971; EDEM Hertz-Mindlin with JKR Cohesion",
))
