"""``cohesion``: particle-particle linear cohesion, F = k A (law: dem/contact/cohesion.py)."""

from surrogate_cal.loop.effects.registry import Effect, particle_pairs, register_effect

K_RANGE = (0.0, 3.0e4)  # J/m3; fast preset, 200 g, paper friction: repose 25.7 deg at 0, 28.3 at 1e4, 34.8 at 2.5e4 (seeds 1-3)


def k_parameters(pairs) -> dict:
    """The cohesion energy density k of each interaction: range K_RANGE, off at 0."""
    return {f"{p}.cohesion": (K_RANGE[0], K_RANGE[1], 0.0) for p in pairs}


def _parameters(raw):
    return k_parameters(particle_pairs(raw)[0])


register_effect(Effect(
    name="cohesion",
    description="particle-particle linear cohesion F = k A (k: cohesion energy density, J/m3)",
    parameters=_parameters,
    signature=("steeper heaps than friction explains; in the fast preset about alike at 100-300 g, so friction "
               "absorbs a moderate k and the sign is friction pushed to the top of its range; little change "
               "on a steel plate"),
    reference="EDEM Linear Cohesion; LIGGGHTS cohesion sjkr (exact lens area)",
))
