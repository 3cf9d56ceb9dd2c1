# `surrogate-cal demo`: the model-vs-measurement loop of configs/loop.yaml, made lean enough for
# minutes on 2 cores. Its data set is tests/data/demo_adhesion.csv (hidden particle-65Mn adhesion,
# truth tests/data/truth_demo_adhesion.yaml, made by `surrogate-cal synth` with THIS config: data and
# model read the tests the same way). What differs from loop.yaml:
# - the repose angle is read in 16 directions, not the paper's 4: on 8 fast piles at the paper's
#   optimum the pile-to-pile sd fell from 1.81 to 1.09 deg (measured 2026-12-17, morning session);
#   at this data set's truth (5 piles) it did not (2.34 / 3.54 deg at 200 / 300 g against 2.46 /
#   3.58 with 4 directions);
# - the plate tilts at 10 deg/s, not 4: a sliding run costs 2.3x less (the sample slides 2 mm
#   about 1 deg later; at the adhesion truth 34.7 deg either way, 4 seeds);
# - the time step is 40 % of the Rayleigh step, not 30 % (the engine's limit; 1.33x fewer steps): at
#   this data set's truth over 6 seeds the sd of a run was 2.30 / 1.75 deg (repose 200 / 300 g) and
#   1.67 / 1.70 deg (sliding 20 / 40 g), as with 30 % (measured 2026-12-17, evening session);
# - 4 seeds at every solution (5), 5 design points per parameter (6), at most 2 refinement rounds (3);
# - the model with an added effect reuses the friction-only design runs (its points with the effect
#   off) and adds 5 points over its whole box (model.reuse_base) instead of a design of its own.
# The cost: wider bands and intervals than loop.yaml gives with its own data.
extends: loop.yaml

experiments:
  repose:
    measure: {n_directions: 16}
presets:
  fast:
    experiments.sliding.tilt.speed_deg_s: 10.0   # the preset sets the tilt speed (paper.yaml: 4.0)
    time_step.rayleigh_fraction: 0.4

model:
  verify_seeds: [101, 102, 103, 104]
  points_per_parameter: 5
  refine: 2
  reuse_base: true
