# analytic loop, hidden effect: cohesion
set:
  soil_soil.static_friction: 0.55
  soil_soil.rolling_friction: 0.3
  soil_steel.static_friction: 0.33
  soil_soil.cohesion: 10000.0
replicates: 5
seed: 11
noise:
  sd: 0.3
rows:
- test: analytic
  experiments.analytic.condition: -1.0
- test: analytic
  experiments.analytic.condition: -0.846
- test: analytic
  experiments.analytic.condition: -0.692
- test: analytic
  experiments.analytic.condition: -0.538
- test: analytic
  experiments.analytic.condition: -0.385
- test: analytic
  experiments.analytic.condition: -0.231
- test: analytic
  experiments.analytic.condition: -0.077
- test: analytic
  experiments.analytic.condition: 0.077
- test: analytic
  experiments.analytic.condition: 0.231
- test: analytic
  experiments.analytic.condition: 0.385
- test: analytic
  experiments.analytic.condition: 0.538
- test: analytic
  experiments.analytic.condition: 0.692
- test: analytic
  experiments.analytic.condition: 0.846
- test: analytic
  experiments.analytic.condition: 1.0
- test: analytic
  experiments.analytic.condition: -0.85
  role: validate
- test: analytic
  experiments.analytic.condition: 0.1
  role: validate
- test: analytic
  experiments.analytic.condition: 0.65
  role: validate
