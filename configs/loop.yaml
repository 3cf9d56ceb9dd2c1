# The model-vs-measurement loop on DEM data (fast preset): the funnel repose test at 200 and 300 g
# and the tilting-plate sliding test at 20 and 40 g, the paper's set-up otherwise.
#
# The friction-only model calibrates the two Coulomb coefficients (soil-soil for the heap,
# soil-65Mn for the plate; rolling friction and restitution stay at the paper's values). The data
# sets tests/data/dem_*.csv were made from the truth files beside them (`surrogate-cal synth`);
# in the two with a hidden effect the soil's friction lies near the top of the paper's ranges, so
# the friction-only calibration runs into its bounds, the usual sign of a missing cohesion or
# adhesion. Which of the two is missing, only both tests together tell: both raise the sliding
# angle, only cohesion raises the heap much. Used by `surrogate-cal demo` and
# tests/test_model_loop_dem.py.
extends: paper.yaml
default_preset: fast

model:
  factors: [soil_soil.static_friction, soil_steel.static_friction]
  effects: []
  # the effects diagnose may propose: null = every registered effect that applies to this config
  # (cohesion, jkr_cohesion, adhesion, size_spread, rolling_type_c); each costs one run per
  # condition set and signature seed at each step (20 here, 16 in the demo)
  candidates: null
  points_per_parameter: 6
  design_seed: 5
  seed: 1
  verify_seeds: [101, 102, 103, 104, 105]   # 5: one repose run scatters 2-3 deg; the model's band is the mean's
  surrogate: gp_loop
  std_floor: 0.3                   # the sd of 5 readings is itself uncertain: no row weighs more than +-0.3 deg
  refine: 3            # at most 3 rounds of surrogate refinement at the solution (until the DEM agrees)
  effect_ranges:                   # J/m3, wider than the library's default 0-3e4
    soil_soil.cohesion: {low: 0.0, high: 6.0e+4}
    soil_steel.cohesion: {low: 0.0, high: 6.0e+4}
calibration:
  surrogates:
    gp_loop: {kind: gp, restarts: 3}
