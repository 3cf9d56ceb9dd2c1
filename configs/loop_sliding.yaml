# The model-vs-measurement loop on DEM data, sliding test only (fast preset): the tilting 65Mn
# plate at several sample masses, the paper's set-up otherwise. The friction-only model has one
# factor (soil-steel static friction), which shifts the sliding angle alike at every mass; a
# missing effect shows as a pattern across the masses. Used by `surrogate-cal demo` and
# tests/test_model_loop_dem.py with the data sets tests/data/dem_sliding_*.csv (truth files beside them).
extends: paper.yaml
default_preset: fast

model:
  factors: [soil_steel.static_friction]
  effects: []
  candidates: [adhesion, cohesion]   # a short list keeps the demo to a few minutes; null = every effect
  points_per_parameter: 5
  design_seed: 5
  seed: 1
  verify_seeds: [101, 102, 103]
  surrogate: gp_loop
  std_floor: 0.15      # the sd of 5 readings is itself uncertain: no row weighs more than +-0.15 deg
  refine: 1
calibration:
  surrogates:
    gp_loop: {kind: gp, restarts: 3}
