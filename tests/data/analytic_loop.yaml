# The model-vs-measurement loop on the analytic test (no DEM, seconds): a known response in the
# three friction factors, plus one term per effect in its actual value with its own signature
# across the condition c (a stand-in for a sample mass): cohesion raises the response and less so
# at large c (a cohesion length scale); adhesion raises it more at large c; size spread lowers it
# with a curvature in c. Used by tests/test_model_loop.py with the truth files beside it.
experiments:
  analytic:
    intercept: 30.0
    linear: {soil_soil.static_friction: 4.0, soil_soil.rolling_friction: 1.5, soil_steel.static_friction: 0.8}
    quadratic: {soil_soil.static_friction: -0.5}
    actual:
      soil_soil.cohesion: {coef: 6.0e-4, per_condition: -3.0e-4}
      soil_steel.cohesion: {coef: 2.0e-4, per_condition: 2.0e-4}
      soil.size_spread: {coef: -8.0, per_condition2: 10.0}
    noise_sd: 0.3
calibration:
  surrogates:
    gp_quick: {kind: gp, restarts: 2}
model:
  factors: [soil_soil.static_friction, soil_soil.rolling_friction, soil_steel.static_friction]
  effects: []
  points_per_parameter: 8
  surrogate: gp_quick   # 2 optimizer restarts instead of 8: the analytic runs cost nothing, the GP fits do
  std_floor: 0.15      # the sd of 5 readings is itself uncertain: no row weighs more than +-0.15
  verify_seeds: [101, 102, 103]
