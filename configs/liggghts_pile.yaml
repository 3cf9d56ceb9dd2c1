# The repose test set to the apparatus of the LIGGGHTS peer case tools/liggghts/in.pile, for the
# cross-check in tools/liggghts_repose_crosscheck.py and docs/liggghts_pile.md: 3000 spheres of r = 2 mm
# poured at 6000 /s through a funnel (outlet r 15 mm at z = 0.10 m, inlet r 40 mm at z = 0.16 m) onto a
# steel floor, LIGGGHTS-compatible rolling friction (cdt), 1.5 s simulated as in the peer run.
#
#   surrogate-cal experiment repose --config configs/liggghts_pile.yaml --seed 1
#
# Differences that remain: LIGGGHTS' funnel is a 48-segment STL, ours the exact cone; its floor is an
# infinite plane in a 0.24 m box that loses particles at the box side, ours a 0.24 m plate they fall off.
name: liggghts_pile
seed: 1
contact: {normal: hertz, tangential: mindlin, rolling: cdt}     # gran model hertz tangential history rolling_friction cdt
time_step: {value: 5.9e-6, max_rayleigh_fraction: 0.4}           # in.pile: timestep 5.9e-6 (24.8 % of Rayleigh)
neighbor: {skin: 0.001}                                          # neighbor 0.001 bin
materials:
  soil: {density: 1250, shear_modulus: 1.0e8, poisson_ratio: 0.36}       # Y 2.72e8, nu 0.36
  steel: {density: 7850, shear_modulus: 8.077e10, poisson_ratio: 0.3}    # Y 2.1e11, nu 0.3
interactions:                                                    # the same coefficients for every type pair
  soil_soil: {materials: [soil, soil], restitution: 0.48, static_friction: 0.5, rolling_friction: 0.3}
  soil_steel: {materials: [soil, steel], restitution: 0.48, static_friction: 0.5, rolling_friction: 0.3}
templates:
  ball: {spheres: [[0, 0, 0, 0.002]]}
soil: {material: soil, mixture: {ball: 1.0}}
experiments:
  repose:
    sample: {mass: 0.12566371}          # 3000 spheres x 4.18879e-5 kg
    funnel: {top_diameter: 0.08, outlet_diameter: 0.03, height: 0.06, outlet_height: 0.10, material: steel}
    plate: {size: [0.24, 0.24], material: steel}                 # the peer's box is -0.12..0.12 m
    fill:
      rate: 0.25132741                  # kg/s = 6000 spheres/s
      interval: 0.00295                 # insert_every 500 steps x 5.9e-6 s
      region_bottom: 0.140              # region insreg cylinder z 0 0 0.028 0.140 0.158
      region_height: 0.018
      region_radius: 0.028
      speed: 0.5                        # vel constant 0 0 -0.5
    # in.pile runs a fixed 1.5 s; the threshold is set so low that the run uses all of max_time (the
    # result then carries a "not settled" warning, which is expected here).
    settle: {ke_per_particle: 1.0e-15, check_interval: 0.05, min_time: 0.0, max_time: 1.5}
    measure: {n_directions: 4, fit_lo: 0.2, fit_hi: 0.8}
    vtk: false
presets: {}
