# Known answer for the draft test (tests/test_draft_dem.py, slow): a wide vertical blade pushed slowly
# through a cohesionless bed of 4 mm spheres 120 mm deep (a 60 mm deep blade in a 90 mm bed felt the floor:
# force exponent 2.6). The blade spans the bin but for 2.5 mm gaps (narrower
# than a sphere) and the bin's side walls are frictionless, so the soil deforms in plane strain
# and passive earth-pressure theory (experiments/earth_pressure.py) applies.
name: draft_blade
seed: 1
contact: {normal: hertz, tangential: mindlin, rolling: type_a}
time_step: {rayleigh_fraction: 0.25}
materials:
  soil: {density: 1250, shear_modulus: 1.0e8, poisson_ratio: 0.36}
  steel: {density: 7850, shear_modulus: 7.9e10, poisson_ratio: 0.3}
  smooth: {density: 7850, shear_modulus: 7.9e10, poisson_ratio: 0.3}
interactions:
  soil_soil: {materials: [soil, soil], restitution: 0.5, static_friction: 0.5, rolling_friction: 0.05}
  soil_steel: {materials: [soil, steel], restitution: 0.5, static_friction: 0.31, rolling_friction: 0.05}
  soil_smooth: {materials: [soil, smooth], restitution: 0.5, static_friction: 0.0, rolling_friction: 0.0}
templates:
  ball: {spheres: [[0, 0, 0, 0.004]]}
soil: {material: soil, mixture: {ball: 1.0}}
experiments:
  draft:
    bin: {length: 0.3, width: 0.045, soil_depth: 0.12, material: smooth}
    fill: {packing: 0.6, surplus: 0.1, gap: 0.01, height: 0.04, speed: 0.5}
    tool: {shape: opener, shank_width: 0.04, shank_length: 0.004, height: 0.12, rake_angle_deg: 90,
           point: flat, material: steel}
    speed_kmh: 0.5             # 0.14 m/s: quasi-static
    depth: 0.06
    pit_gap: 0.02
    entry_length: 0.015         # tests set 0.5 x depth past the face, then a window of one depth
    window_length: 0.03
    start_gap: 0.01
    end_gap: 0.1
    sample_interval: 0.002
    vtk: false
