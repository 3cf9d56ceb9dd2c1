# configs/loop.yaml with a lighter fit, for the CI acceptance run of the hidden-cohesion case
# (tests/test_model_loop_dem.py): 5 Latin hypercube points per parameter instead of 6 and 3
# verification seeds instead of 5, about 170 DEM runs instead of 240. The CI machine (2 cores,
# 90 min for install, default suite and this case) cannot afford the full loop.yaml fit beside the
# default suite. The data (tests/data/dem_cohesion.csv) does not depend on the model section.
extends: ../../configs/loop.yaml
model:
  points_per_parameter: 5
  verify_seeds: [101, 102, 103]
