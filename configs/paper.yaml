# The set-up of Song et al. 2021 (Trans. CSAE 37(20):63-70): tilled cotton-field soil from Shihezi,
# Xinjiang, calibrated against a funnel angle-of-repose test (200 g) and a tilting 65Mn steel plate
# sliding test (100 g). SI units throughout (m, s, kg, Pa); angles in degrees where a key ends in _deg.
#
# Facts from the paper are marked "paper". Everything the paper does not give is marked
# "ASSUMPTION" with the reason (docs/paper.md lists what the paper gives). Our copy of the paper has no tables:
# no measured angles, no material table (Table 1), no apparatus dimensions.
#
# Run one test:   surrogate-cal experiment repose --config configs/paper.yaml [--preset fast]
# Change a value: --set soil_soil.static_friction=0.5  (parameter names: <interaction>.<coefficient>)
#                 --set experiments.repose.sample.mass=0.1  (any setting by its dotted path)
name: paper
seed: 1
threads: null                  # automatic (1 thread for these small runs)

contact:
  normal: hertz                # paper: Hertz-Mindlin (no slip), no cohesion
  tangential: mindlin
  rolling: type_a              # EDEM's standard rolling friction (constant directional torque)

time_step:
  rayleigh_fraction: 0.25      # paper: 5.936e-6 s = 25 % of the Rayleigh step
  max_rayleigh_fraction: 0.4

materials:
  soil:
    # paper: bulk density 1250 kg/m3 (ring knife). ASSUMPTION: used as the particle density, as the
    # paper's time step implies (5.936e-6 s = 25 % Rayleigh with R = 2 mm, rho = 1250 needs G ~ 1e8).
    density: 1250
    # ASSUMPTION: G = 1.0e8 Pa and nu = 0.36 are inferred from the paper's time step (Table 1, which
    # gives them, is missing from our copy).
    shear_modulus: 1.0e8
    poisson_ratio: 0.36
  steel_65mn:
    # ASSUMPTION: handbook values for 65Mn spring steel (the paper names the steel only).
    density: 7850
    shear_modulus: 7.9e10
    poisson_ratio: 0.3

# The six calibration parameters are named <interaction>.<coefficient>, e.g. soil_soil.static_friction.
# Values: the paper's printed optimum, with the soil-soil friction pair READ AS SWAPPED: the paper prints
# rolling 0.56 / static 0.24, but 0.56 lies outside the rolling range (0.14-0.4) and 0.24 outside the
# static range (0.3-0.7); swapped, both lie inside. Use --set to try the printed reading.
interactions:
  soil_soil:
    materials: [soil, soil]
    restitution: 0.48          # paper optimum
    static_friction: 0.56      # paper prints 0.24 (see above)
    rolling_friction: 0.24     # paper prints 0.56 (see above)
  soil_steel:
    materials: [soil, steel_65mn]
    restitution: 0.5           # paper optimum
    static_friction: 0.31      # paper optimum
    rolling_friction: 0.1      # paper optimum

parameters:                    # paper: the six factors of the two central composite designs
  soil_soil.restitution:      {low: 0.2,  high: 0.6, label: "soil-soil restitution"}
  soil_soil.rolling_friction: {low: 0.14, high: 0.4, label: "soil-soil rolling friction"}
  soil_soil.static_friction:  {low: 0.3,  high: 0.7, label: "soil-soil static friction"}
  soil_steel.restitution:      {low: 0.28, high: 0.6, label: "soil-65Mn restitution"}
  soil_steel.rolling_friction: {low: 0.04, high: 0.2, label: "soil-65Mn rolling friction"}
  soil_steel.static_friction:  {low: 0.3,  high: 0.6, label: "soil-65Mn static friction"}

templates:
  # paper: "dual sphere" (2 spheres, r = 3 mm), "square four" (4, r = 3 mm), "straight four" (4, r = 2 mm).
  # ASSUMPTION: neighbouring sphere centres one radius apart (the paper gives no spacing; see
  # dem/templates.py). Masses at 1250 kg/m3: 0.2386 g, 0.3973 g, 0.1283 g.
  dual_sphere: {builtin: dual_sphere}
  square_four: {builtin: square_four}
  straight_four: {builtin: straight_four}

soil:
  material: soil
  # ASSUMPTION: equal mass fractions (the paper mixes the three shapes without giving proportions).
  mixture: {dual_sphere: 0.3333334, square_four: 0.3333333, straight_four: 0.3333333}

experiments:
  repose:
    sample: {mass: 0.2}        # paper: 200 g
    funnel:
      # ASSUMPTION (all four sizes): a lab funnel for soils, not given in our copy. The outlet is
      # 40 mm so that the 10 mm long "straight four" particles (3-4 lengths across) do not arch.
      top_diameter: 0.1
      outlet_diameter: 0.05
      height: 0.06
      outlet_height: 0.1       # above the plate; the 200 g pile is about 40-50 mm high
      material: steel_65mn     # ASSUMPTION: funnel material (not given); soil-steel contacts
    plate:
      size: [0.3, 0.3]         # ASSUMPTION: large enough for the whole pile
      material: steel_65mn     # ASSUMPTION: the paper names the stand, not its material
    fill:
      rate: 0.5                # kg/s; ASSUMPTION: faster than the outlet drains, so the funnel runs full
      interval: 0.01
      region_height: 0.04
      speed: 0.5
    settle: {ke_per_particle: 1.0e-8, check_interval: 0.05, min_time: 0.2, max_time: 4.0}
    measure: {n_directions: 4, fit_lo: 0.2, fit_hi: 0.8}   # paper: 4 directions 90 deg apart
    vtk: true
  sliding:
    sample: {mass: 0.1}        # paper: 100 g, from a particle factory above the plate
    plate:
      length: 0.25             # ASSUMPTION: along the slope (the paper gives no size)
      width: 0.2               # ASSUMPTION
      material: steel_65mn     # paper: 65Mn steel
    deposit:
      # ASSUMPTION: the factory is a 60 x 60 mm box 40-80 mm above the plate centre (above the
      # heap, which grows about 30 mm high, so that new particles always find room)
      size: [0.06, 0.06]
      bottom_height: 0.04
      height: 0.04
      rate: 0.5                # kg/s
      interval: 0.01
      speed: 0.5               # m/s downwards at insertion
    settle: {ke_per_particle: 1.0e-8, check_interval: 0.05, min_time: 0.2, max_time: 3.0}
    tilt:
      # ASSUMPTION: the paper turns a screw by hand; 2 deg/s is slow enough that the angle read at the
      # threshold lags the onset by well under a degree (see experiments/measure/sliding.py).
      speed_deg_s: 2.0
      max_angle_deg: 45.0
      # Two speeds (docs/experiments.md, "sliding"): tilt at fast_speed_deg_s, keeping a saved state every
      # checkpoint_every_deg, until the read-out passes precursor_fraction of the threshold; then go back
      # to the latest saved state from which the slow rate is reached margin_deg below that angle and
      # tilt on at speed_deg_s: the angle is always read at speed_deg_s. Rate changes are ramps of at
      # most acceleration_deg_s2 (0 to 40 deg/s in 0.1 s); the slow-down is also held to the soil's
      # unloading (the decelerating plate relieves it of part of its weight): 40 to 2 deg/s in ~0.4 s.
      # fast_speed_deg_s: null and acceleration_deg_s2: null = the single-speed tilt of before.
      fast_speed_deg_s: 40.0
      acceleration_deg_s2: 400.0
      precursor_fraction: 0.25
      margin_deg: 2.5
      checkpoint_every_deg: 0.2
    measure:
      threshold: 0.002         # m of soil displacement relative to the plate (see the sliding docs)
      sample_every_deg: 0.1
      stop_after_deg: 0.2      # keep tilting this far past the crossing (for the plot), then stop
    vtk: true
  draft:
    # The paper's field validation (Table 10): a layered-fertilisation furrow opener in a
    # 1500 x 500 x 300 mm soil bin at 5, 6 and 7 km/h. That bin with 2-3 mm particles holds about a
    # million clumps: far beyond 2 cores. DEFAULT = SCALED (ASSUMPTION, see experiments/draft.py):
    # a 600 x 200 mm bin with 100 mm of soil, particles 1.6x the calibrated ones (contact parameters
    # unchanged; clumps 15-16 mm long) and a 30 mm parametric opener 50 mm deep. Coarser particles
    # jam: with clumps more than about a third of the tool's width or of the soil left under it, the
    # tool wedges them against the floor (overlap errors). The paper's opener (imported CAD) and its
    # dimensions are not in our copy: give yours as an STL (tool.shape: stl).
    # Paper scale: bin {length: 1.5, width: 0.5, soil_depth: 0.3}, scale.particles: 1, your tool.
    # STATUS: seed 1: draft 18.3 / 19.0 / 22.4 N at 5 / 6 / 7 km/h (SE 2-3 N: one bed does not resolve
    # the speed effect); at 1.3x particles 28.1 N at 6 km/h (SE 5.9); fill 17 min once + 11-12 min per
    # speed on one slow core; docs/experiments.md, "draft".
    speed_kmh: 6               # paper: 5, 6 and 7 km/h (--set speed_kmh=5)
    depth: 0.05                # m, tip below the surface (ASSUMPTION: half the scaled bed)
    bin: {length: 0.6, width: 0.2, soil_depth: 0.1, material: steel_65mn}   # ASSUMPTION: steel bin walls
    scale: {particles: 1.6}
    fill: {packing: 0.5, surplus: 0.15, gap: 0.02, height: 0.05, speed: 1.0}
    tool:
      shape: opener            # or stl, with stl: FILE, stl_scale: 0.001 for mm, rotate_deg: [rx, ry, rz]
      shank_width: 0.03        # ASSUMPTION: a scaled opener, 30 mm wide, raked 70 deg, wedge point
      shank_length: 0.06
      height: 0.1
      rake_angle_deg: 70
      point: wedge
      wedge_half_angle_deg: 30
      material: steel_65mn     # paper: 65Mn openers
    pit_gap: 0.03              # the tool starts at depth in a pit; the soil face 30 mm ahead of the tip
    start_delay: 0.1           # s for the pit's face to slump before the tool moves
    entry_length: 0.1          # m of travel into the face left out of the mean
    window_length: 0.15        # m of steady travel averaged; the pass ends there, 0.23 m short of the far wall
                               # (the one full-length run jammed with the tip 0.135 m from it)
    start_gap: 0.02
    end_gap: 0.08              # the soil pushed ahead must not jam against the far wall
    sample_interval: 0.002
    vtk: true

calibration:
  store: results.sqlite        # in the output folder (surrogate-cal sweep/run --out DIR)
  # paper: two rotatable central composite designs, alpha 1.682. ASSUMPTION: the factor ranges are
  # the axial extremes (Design-Expert's "inscribed" form, axial_within_range): with the ranges as the
  # factorial cube instead, the axial points would ask for a negative soil-steel rolling friction
  # (0.12 - 1.682 x 0.08 = -0.015). 6 centre points (Design-Expert's default): 20 runs per design.
  designs:
    repose:
      experiment: repose
      factors: [soil_soil.restitution, soil_soil.rolling_friction, soil_soil.static_friction]
      design: {kind: central_composite, alpha: rotatable, center: 6, axial_within_range: true}
      seed: 1
      # the paper's ANOVA order (Table 5): static > rolling > restitution; `compare` sets ours beside it
      reference_order: [soil_soil.static_friction, soil_soil.rolling_friction, soil_soil.restitution]
    sliding:
      experiment: sliding
      factors: [soil_steel.restitution, soil_steel.rolling_friction, soil_steel.static_friction]
      design: {kind: central_composite, alpha: rotatable, center: 6, axial_within_range: true}
      seed: 1
      reference_order: [soil_steel.static_friction, soil_steel.rolling_friction, soil_steel.restitution]
  # The paper's measured angles are NOT in our copy (its tables are missing). As targets we use the
  # engine's own angles at the paper's printed optimum (soil-soil friction pair read as swapped),
  # measured per preset because the angles depend on fidelity (docs/experiments.md): the pipeline
  # must recover that optimum where the data can identify it.
  targets:
    paper:
      repose: {value: 33.1, std: 1.0, note: "NOT measured (paper tables missing): engine at the printed optimum, friction pair swapped, seeds 1-3 (2026-12-18, dfb2c23): 33.78, 31.93, 33.69"}
      sliding: {value: 15.6, std: 0.24, note: "NOT measured: engine at the printed optimum, seeds 1-6 (2026-12-18, dfb2c23, two-speed tilt): 15.45 15.82 15.86 15.27 15.51 15.81"}
    fast:
      repose: {value: 27.0, std: 2.2, note: "NOT measured: engine at the printed optimum (pair swapped), fast preset, seeds 1-5"}
      sliding: {value: 15.6, std: 0.3, note: "NOT measured: engine at the printed optimum, fast preset, seeds 1-5"}
  search: {starts: 40, trials: 200, sampler: tpe, solutions: 5, seed: 0}   # sampler: tpe or cmaes
  verify_seeds: [101, 102, 103]  # full DEM at the best solution, like the paper's Table 9: the first look
  verification:                # noise-aware: a target is met when the DEM mean lies within band_sd x its std
    band_sd: 2.0               # of it, decided by the mean's interval (error rate alpha each way); seeds
    alpha: 0.05                # after verify_seeds are added (3, 5, 8, 12 runs) until it decides
    max_seeds: 12
  surrogate: rsm2              # what `run` searches on (the paper's quadratic); --surrogate gp|pce
  surrogates:                  # what `compare` fits on the same runs
    rsm2: {kind: rsm2}
    gp: {kind: gp, nu: 2.5}
    pce: {kind: pce, degree: 3}
  adaptive:                    # `surrogate-cal adaptive`: all targets jointly over the union of the designs'
    # factors (six here; every test runs with all six set), GP-guided batches of `workers` points
    initial: {kind: latin_hypercube, n: 12, seed: 3}
    max_points: 40
    tolerance: 0.01            # floor of the verification band, relative to the target (the band is
                               # max(band_sd x std, this x |target|): calibration.verification)
    surrogate: gp
    seed: 1                    # DEM seed of the sampled points (verification uses verify_seeds)
  validation:                  # held-out DEM runs per design for `compare` (not used by the fits)
    design: {kind: latin_hypercube, n: 8, seed: 7}
    seed: 1001

default_preset: paper
presets:
  paper: {}                    # the paper's masses, particle sizes and 25 % Rayleigh step
  fast:
    # For tests and a first look (>= 10x faster than paper): a 33x softer soil (Rayleigh step 5.8x
    # longer), particles 1.25x larger (half as many, step 1.25x longer), 30 % of the Rayleigh step.
    # Same sample masses: a smaller pile is a flat cake. Softer than 3e6 Pa overlaps > 25 % of a
    # radius in the impacts under the funnel. Angles differ from the paper preset: compare like with
    # like (docs/experiments.md).
    materials.soil.shear_modulus: 3.0e6
    time_step.rayleigh_fraction: 0.3
    templates.dual_sphere.scale: 1.25
    templates.square_four.scale: 1.25
    templates.straight_four.scale: 1.25
    neighbor.skin: 0.002
    experiments.sliding.tilt.speed_deg_s: 4.0
  coarse:
    # The cheap level below fast, for a multi-fidelity calibration at the fast preset
    # (tools/bench_strategies.py --strategies multi-fidelity): fast's soft soil with particles 1.5x the
    # paper's (0.58x fast's sphere count), 35 % of the Rayleigh step and the sliding tilt at 8 deg/s;
    # about 0.4-0.5x a fast run. Seed 1 at the printed optimum: repose 27.7 deg (fast 24.1), sliding
    # 15.16 deg (fast 15.45). Not for calibrating on its own: a biased level that the co-kriging corrects.
    materials.soil.shear_modulus: 3.0e6
    time_step.rayleigh_fraction: 0.35
    templates.dual_sphere.scale: 1.5
    templates.square_four.scale: 1.5
    templates.straight_four.scale: 1.5
    neighbor.skin: 0.0024
    experiments.sliding.tilt.speed_deg_s: 8.0
