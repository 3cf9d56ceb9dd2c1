# The model-vs-measurement loop on DEM data, repose and sliding tests (fast preset): the funnel
# repose test at three sample masses and the sliding test at one, the paper's set-up otherwise.
# The friction-only model has the three friction factors of the paper's ranges; tests/data/
# truth_dem_cohesion.yaml hides particle-particle cohesion in soil whose friction lies near the
# top of those ranges, the classic case where a friction-only calibration runs into its bounds.
# Used by tests/test_model_loop_dem.py (the data set tests/data/dem_cohesion.csv).
extends: paper.yaml
default_preset: fast

model:
  factors: [soil_soil.static_friction, soil_soil.rolling_friction, soil_steel.static_friction]
  effects: []
  candidates: null                 # every registered effect
  points_per_parameter: 5
  design_seed: 5
  seed: 1
  verify_seeds: [101, 102, 103]
  surrogate: gp_loop
  std_floor: 0.3                   # the sd of 5 readings is itself uncertain: no row weighs more than +-0.3 deg
  refine: 1
  effect_ranges:
    soil_soil.cohesion: {low: 0.0, high: 6.0e+4}   # J/m3; wider than the default 3e4
calibration:
  surrogates:
    gp_loop: {kind: gp, restarts: 3}
