"""Measurement procedures of the virtual lab tests (pure numpy/matplotlib, no DEM runs).

- `experiments.measure.repose`: angle of repose of a settled pile, read in several vertical
  half-planes through the pile axis, as a lab person reads it (`measure_repose`, `plot_repose`).
- `experiments.measure.sliding`: sliding angle of a tilting-plate test, the plate angle at which
  the soil's displacement relative to the plate passes a threshold (`sliding_angle`,
  `plot_sliding`).
"""
