# A sliding test that this package's engine and LIGGGHTS 3.8 can both run (docs/engines.md): 40 g of
# single spheres (r = 2.5 mm, a soft soil, G = 1e7 Pa) poured from a factory box onto a 65Mn steel
# plate, settled, then tilted at 5 deg/s at one speed (LIGGGHTS cannot go back to saved states, so
# the two-speed tilt of configs/paper.yaml is off), cdt rolling friction. About 490 spheres and
# 1.2e5 steps: a run takes 30-50 s on one core (LIGGGHTS about 30 s, ours about 50 s).
#
#   surrogate-cal experiment sliding --config configs/liggghts_sliding.yaml --seed 1             # ours
#   surrogate-cal experiment sliding --config configs/liggghts_sliding.yaml --engine liggghts --seed 1
#   python tools/cross_engine.py --cases sliding --seeds 5 --jobs 2 --markdown       # both, seeds 1-5
#
# NOT the paper's soil: single spheres (public LIGGGHTS has no clumps), softer, fewer, tilted faster.
name: liggghts_sliding
seed: 1
contact: {normal: hertz, tangential: mindlin, rolling: cdt}     # gran model hertz tangential history rolling_friction cdt
time_step: {rayleigh_fraction: 0.25, max_rayleigh_fraction: 0.4}
neighbor: {skin: 0.001}
materials:
  soil: {density: 1250, shear_modulus: 1.0e7, poisson_ratio: 0.36}
  steel_65mn: {density: 7850, shear_modulus: 7.9e10, poisson_ratio: 0.3}
interactions:
  soil_soil: {materials: [soil, soil], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.3}
  soil_steel: {materials: [soil, steel_65mn], restitution: 0.5, static_friction: 0.3, rolling_friction: 0.3}
templates:
  ball: {spheres: [[0, 0, 0, 0.0025]]}
soil: {material: soil, mixture: {ball: 1.0}}
experiments:
  sliding:
    sample: {mass: 0.04}
    plate: {length: 0.25, width: 0.2, material: steel_65mn}
    deposit: {size: [0.06, 0.06], bottom_height: 0.03, height: 0.04, rate: 0.5, interval: 0.01, speed: 0.5}
    settle: {ke_per_particle: 2.0e-8, check_interval: 0.05, min_time: 0.1, max_time: 2.0}
    tilt: {speed_deg_s: 5.0, max_angle_deg: 45.0, fast_speed_deg_s: null, acceleration_deg_s2: null}
    measure: {threshold: 0.002, sample_every_deg: 0.1, stop_after_deg: 0.2}
    vtk: false
presets: {}
