# The LIGGGHTS peer case tools/liggghts/in.pile (+ common.liggghts), run with -var tsim 1.5,
# written in our scene format for a side-by-side cross-check (tools/liggghts_pile_compare.py,
# docs/liggghts_pile.md). 3000 soil spheres (r = 2 mm) poured through a conical steel funnel (STL
# from make_funnel_stl.py: outlet r 15 mm at z = 0.10 m, inlet r 40 mm at z = 0.16 m) onto a flat
# steel plate at z = 0. SI units throughout.
#
# Mapping from the LIGGGHTS input:
#   pair_style gran model hertz tangential history rolling_friction cdt -> hertz / mindlin / cdt
#   youngsModulus 2.72e8 2.1e11, poissonsRatio 0.36 0.30               -> G = E / (2 (1 + nu))
#   coefficientRestitution / Friction / RollingFriction 0.48 / 0.5 / 0.3 for every type pair
#   timestep 5.9e-6, neighbor 0.001 bin                                 -> time_step.value, neighbor.skin
#   insert/rate/region nparticles 3000 particlerate 6000 insert_every 500 (steps)
#     -> rate 6000 /s, interval 500 * 5.9e-6 s = 2.95e-3 s (17.7 particles per batch)
#   region insreg cylinder z 0 0 0.028 0.140 0.158, all_in yes, vel constant 0 0 -0.5
#   fix wall/gran ... primitive type 2 zplane 0.0                       -> plane wall, steel
#   fix mesh/surface file funnel.stl type 2                             -> mesh wall, steel
# The random insertion positions necessarily differ from LIGGGHTS' (different generators).
name: liggghts_pile
seed: 32452867                # the LIGGGHTS insertion seed (our generator is different anyway)
threads: 1                    # LIGGGHTS' reference timing is on 1 core; --threads overrides
duration: 1.5                 # s (-var tsim 1.5): 0.5 s of pouring, then the pile settles

gravity: [0, 0, -9.81]

domain:                       # region domain block -0.12 0.12 -0.12 0.12 0.0 0.17, boundary f f f
  lower: [-0.12, -0.12, 0.0]
  upper: [0.12, 0.12, 0.17]

contact:
  normal: hertz
  tangential: mindlin
  rolling: cdt                # LIGGGHTS rolling_friction cdt (R*, relative omega, elastic F_n)

time_step:
  value: 5.9e-6               # s (24.8 % of the Rayleigh step 2.375e-5 s)
  max_rayleigh_fraction: 0.4

neighbor:
  skin: 0.001                 # m

safety: {max_overlap_fraction: 0.25, max_speed: 50.0}

materials:
  soil:
    density: 1250             # kg/m3
    shear_modulus: 1.0e8      # Pa  (Young's modulus 2.72e8 Pa)
    poisson_ratio: 0.36
  steel:
    density: 7850
    shear_modulus: 8.076923076923077e10   # 2.1e11 / (2 * 1.3) Pa
    poisson_ratio: 0.3

interactions:                 # LIGGGHTS: the same coefficients for every type pair
  - {materials: [soil, soil], restitution: 0.48, static_friction: 0.5, rolling_friction: 0.3}
  - {materials: [soil, steel], restitution: 0.48, static_friction: 0.5, rolling_friction: 0.3}

templates:
  ball: {spheres: [[0, 0, 0, 0.002]]}     # one sphere, radius 2 mm

insertions:
  - name: pour
    material: soil
    mixture: {ball: 1.0}
    count: 3000
    region: {kind: cylinder, center: [0, 0, 0.140], radius: 0.028, height: 0.018}   # z 0.140-0.158
    rate: 6000                # particles/s
    start: 0.0
    interval: 2.95e-3         # s = insert_every 500 steps * 5.9e-6 s
    velocity: [0, 0, -0.5]    # m/s
    random_orientation: true
    max_attempts: 1000

walls:
  - name: funnel
    kind: mesh
    material: steel
    file: liggghts_funnel.stl # python3 tools/liggghts/make_funnel_stl.py scenes/liggghts_funnel.stl
    scale: 1.0
  - name: floor
    kind: plane
    material: steel
    point: [0, 0, 0]
    normal: [0, 0, 1]

outputs:
  interval: null              # final state only
  format: csv
  vtk: false
  wall_force_interval: 0.1    # s (coarse: wall forces are not used by the comparison)
