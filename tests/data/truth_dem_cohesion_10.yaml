# DEM loop (configs/loop.yaml), hidden effect: particle-particle cohesion; the truth of
# truth_dem_cohesion.yaml with 10 readings a row instead of 5 (DEM seeds 11-20)
preset: fast
set:
  soil_soil.static_friction: 0.65
  soil_steel.static_friction: 0.31
  soil_soil.cohesion: 30000.0      # J/m3, linear cohesion F = k A
replicates: 10
seed: 11
noise:
  sd: 0.3              # reading noise of the protractor (deg)
rows:
- {test: repose, mass_g: 200}
- {test: repose, mass_g: 300}
- {test: sliding, mass_g: 20}
- {test: sliding, mass_g: 40}
