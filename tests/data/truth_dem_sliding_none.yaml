# DEM loop, sliding test (tests/data/dem_loop_sliding.yaml), hidden effect: none
preset: fast
set:
  soil_steel.static_friction: 0.31

replicates: 5
seed: 11
noise:
  sd: 0.2              # reading noise of the protractor (deg)
rows:
- {test: sliding, mass_g: 20}
- {test: sliding, mass_g: 30}
- {test: sliding, mass_g: 50}
- {test: sliding, mass_g: 40, role: validate}
