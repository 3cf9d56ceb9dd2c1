# The demo (configs/demo.yaml), hidden effect: particle-65Mn adhesion (as truth_dem_adhesion.yaml)
preset: fast
set:
  soil_soil.static_friction: 0.56
  soil_steel.static_friction: 0.5
  soil_steel.cohesion: 25000.0     # J/m3, linear adhesion F = k A
replicates: 5
seed: 11
noise:
  sd: 0.3              # reading noise of the protractor (deg)
rows:
- {test: repose, mass_g: 200}
- {test: repose, mass_g: 300}
- {test: sliding, mass_g: 20}
- {test: sliding, mass_g: 40}
