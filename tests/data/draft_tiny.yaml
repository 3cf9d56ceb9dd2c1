# A tiny soil bin for the default test suite (tests/test_draft_dem.py): 5 mm spheres (not the
# paper's clumps: clumps 3x coarsened, as small a bin would need, jam between the tool's underside
# and the floor), a 350 x 80 mm bin with 50 mm of soil and a 20 mm wedge opener 20 mm deep.
# Seconds per run; for the procedure (zero force before contact, speed trend, repeatability).
# The bin is 350 mm long so that one run's draft is resolved: the test asks for a draft above
# 3 standard errors of its mean. With 250 mm (before 2026-12-22) draft / SE over seeds 1-4 was
# 3.81 4.08 3.49 5.17 on the engine of 31fca21 and 2.39 3.06 2.91 7.56 on 677407a (whose clump
# turn and wall contact round differently): too close to 3 to hold for every draw. With 350 mm
# it was 5.14 6.16 7.80 6.08 and 6.29 9.58 5.88 4.31 (drafts 2.4-3.4 N on both engines).
name: draft_tiny
seed: 1
contact: {normal: hertz, tangential: mindlin, rolling: type_a}
time_step: {rayleigh_fraction: 0.25}
materials:
  soil: {density: 1250, shear_modulus: 1.0e8, poisson_ratio: 0.36}
  steel_65mn: {density: 7850, shear_modulus: 7.9e10, poisson_ratio: 0.3}
interactions:
  soil_soil: {materials: [soil, soil], restitution: 0.48, static_friction: 0.56, rolling_friction: 0.1}
  soil_steel: {materials: [soil, steel_65mn], restitution: 0.5, static_friction: 0.31, rolling_friction: 0.1}
templates:
  ball: {spheres: [[0, 0, 0, 0.005]]}
soil: {material: soil, mixture: {ball: 1.0}}
experiments:
  draft:
    bin: {length: 0.35, width: 0.08, soil_depth: 0.05, material: steel_65mn}
    fill: {packing: 0.58, surplus: 0.1, gap: 0.01, height: 0.04, speed: 0.5,
           settle: {ke_per_particle: 1.0e-6, check_interval: 0.05, min_time: 0.1, max_time: 1.0}}
    tool: {shape: opener, shank_width: 0.02, shank_length: 0.03, height: 0.06, rake_angle_deg: 90,
           point: wedge, wedge_half_angle_deg: 30, material: steel_65mn}
    speed_kmh: 2
    depth: 0.02
    pit_gap: 0.03
    start_delay: 0.05
    entry_length: 0.04
    start_gap: 0.01
    end_gap: 0.06
    sample_interval: 0.002
    vtk: false
