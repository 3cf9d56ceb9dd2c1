# DEM loop (configs/loop.yaml), hidden effect: none (friction only, the paper's optimum)
preset: fast
set:
  soil_soil.static_friction: 0.56
  soil_steel.static_friction: 0.31
replicates: 5
seed: 11
noise:
  sd: 0.3              # reading noise of the protractor (deg)
rows:
- {test: repose, mass_g: 200}
- {test: repose, mass_g: 300}
- {test: sliding, mass_g: 20}
- {test: sliding, mass_g: 40}
