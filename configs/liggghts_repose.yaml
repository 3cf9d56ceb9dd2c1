# A repose calibration that this package's engine and LIGGGHTS 3.8 can both run (docs/engines.md):
# the funnel pile of configs/liggghts_pile.yaml (3000 single spheres of r = 2 mm, cdt rolling
# friction, a steel funnel and plate), ended by the kinetic-energy settling rule instead of a fixed
# 1.5 s. (A smaller sample does not make a heap here: 1200 spheres spread over the plate as a layer
# two or three spheres deep, 5-10 deg.)
#
#   surrogate-cal experiment repose --config configs/liggghts_repose.yaml --engine liggghts --seed 1
#   surrogate-cal run configs/liggghts_repose.yaml --engine liggghts --workers 2 --out out/liggghts_repose
#   surrogate-cal run configs/liggghts_repose.yaml --workers 2 --out out/liggghts_repose_dem   # ours
#
# The target is NOT a lab measurement: it is LIGGGHTS' own angle at the config's coefficients (static
# friction 0.5, rolling friction 0.3), seeds 1-5 (2026-12-21: 29.30 +- 3.35 deg), so the calibration on LIGGGHTS has a
# known answer, and the same calibration on this package's engine shows where the two engines part.
extends: liggghts_pile.yaml
name: liggghts_repose
default_preset: settle
presets:
  settle:
    experiments.repose.settle.ke_per_particle: 1.0e-7  # J per sphere (0.07 m/s); checked every 0.05 s
    experiments.repose.settle.min_time: 0.1            # after the last of the 3000 is in (0.5 s)
    experiments.repose.settle.max_time: 1.5

parameters:
  soil_soil.static_friction:  {low: 0.3, high: 0.7, label: "sphere-sphere static friction"}
  soil_soil.rolling_friction: {low: 0.1, high: 0.5, label: "sphere-sphere rolling friction (cdt)"}

calibration:
  store: results.sqlite
  designs:
    repose:
      experiment: repose
      factors: [soil_soil.static_friction, soil_soil.rolling_friction]
      design: {kind: central_composite, alpha: rotatable, center: 3, axial_within_range: true}
      seed: 1
  targets:
    settle:
      repose: {value: 29.3, std: 1.5, note: "NOT a lab value: LIGGGHTS 3.8 through the back end at static 0.5, rolling 0.3, seeds 1-5 (2026-12-21): 27.89 34.32 25.18 29.06 30.05 (sd 3.35; std = the standard error of their mean)"}
  search: {starts: 20, trials: 100, sampler: tpe, solutions: 3, seed: 0}
  verify_seeds: [101, 102, 103]
  verification: {band_sd: 2.0, alpha: 0.05, max_seeds: 12}
  surrogate: rsm2
