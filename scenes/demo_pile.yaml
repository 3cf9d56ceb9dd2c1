# A small heap: 1500 spheres (r = 2 mm) poured through a steel funnel onto a steel floor.
# SI units throughout (m, s, kg, Pa). Validate with:  python -c "from dem.scene import load_scene; load_scene('scenes/demo_pile.yaml')"
name: demo_pile
seed: 1
threads: null                 # all cores
duration: 0.6                 # s: ~0.25 s of pouring, then the heap settles

gravity: [0, 0, -9.81]        # m/s2

domain:                       # 0.24 x 0.24 x 0.2 m; particles whose centre leaves it are removed
  lower: [-0.12, -0.12, -0.01]
  upper: [0.12, 0.12, 0.19]

contact:
  normal: hertz
  tangential: mindlin
  rolling: type_a             # EDEM standard rolling friction

time_step:
  rayleigh_fraction: 0.25     # with G = 1e7 Pa and r = 2 mm: dt ~ 1.9e-5 s, ~32 000 steps
  max_rayleigh_fraction: 0.4

safety: {max_overlap_fraction: 0.25, max_speed: 50.0}

materials:
  soil:
    density: 1250             # kg/m3
    # The calibrated soil has G = 1.0e8 Pa; 1.0e7 Pa is used here for speed (the Rayleigh step
    # scales as 1/sqrt(G), so this run needs ~3x fewer steps). Set 1.0e8 for production runs.
    shear_modulus: 1.0e7      # Pa
    poisson_ratio: 0.36
  steel:
    density: 7850
    shear_modulus: 7.9e10
    poisson_ratio: 0.3

interactions:                 # every pair that can touch: soil-soil and soil-steel (walls)
  - {materials: [soil, soil], restitution: 0.48, static_friction: 0.5, rolling_friction: 0.3}
  - {materials: [soil, steel], restitution: 0.5, static_friction: 0.31, rolling_friction: 0.1}

templates:
  ball: {spheres: [[0, 0, 0, 0.002]]}     # one sphere, radius 2 mm

insertions:
  - name: pour
    material: soil
    mixture: {ball: 1.0}
    count: 1500
    region: {kind: cylinder, center: [0, 0, 0.14], radius: 0.028, height: 0.018}   # z 0.14-0.158, inside the funnel
    rate: 6000                # particles/s -> 0.25 s of pouring
    start: 0.0
    interval: 0.01            # s between batches (60 particles each)
    velocity: [0, 0, -0.5]    # m/s
    random_orientation: true
    max_attempts: 1000

walls:
  - name: funnel              # outlet r = 15 mm at z = 0.10, inlet r = 40 mm at z = 0.16
    kind: cone
    material: steel
    base_center: [0, 0, 0.10]
    axis: [0, 0, 1]
    height: 0.06
    radius_bottom: 0.015
    radius_top: 0.04
  - name: floor
    kind: plane
    material: steel
    point: [0, 0, 0]
    normal: [0, 0, 1]

outputs:
  interval: 0.1               # s between particle snapshots
  format: csv
  vtk: true
  wall_force_interval: null   # every 1e-3 s
