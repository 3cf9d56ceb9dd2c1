"""Results converge in the time step (slow: about 6 minutes on one idle core).

The sliding angle (fast preset, configs/paper.yaml's optimum, the default type A rolling, the
two-speed tilt) at 40 % and at 10 % of the Rayleigh step, seeds 1-8 each: the two means must agree
within three standard errors of their difference. The tolerance is the seed spread, measured, not a
number of degrees: each seed's settled bed is another draw, so a single seed cannot show a step
dependence and a wider band would hide one.

Measured 2026-12-20 (engine of dfb2c23, docs/experiments.md, "time step"): 15.42 +- 0.41 deg
(40 %), 15.36 +- 0.45 (20 %), 15.49 +- 0.38 (10 %), sd of a run; the difference 40 - 10 % is
-0.07 deg, its standard error 0.20.
"""

import numpy as np
import pytest

from experiments.run import run_replicates

pytestmark = pytest.mark.slow

SEEDS = range(1, 9)


def _angles(fraction):
    sets = (("time_step.rayleigh_fraction", fraction),)
    results, _ = run_replicates("configs/paper.yaml", "sliding", SEEDS, "fast", sets, threads=1)
    assert all(r.details["settled"] for r in results)
    return np.array([r.value for r in results])


def test_sliding_angle_does_not_depend_on_the_time_step():
    coarse, fine = _angles(0.4), _angles(0.1)
    assert np.all(np.isfinite(coarse)) and np.all(np.isfinite(fine))
    diff = coarse.mean() - fine.mean()
    se = np.sqrt(coarse.var(ddof=1) / len(coarse) + fine.var(ddof=1) / len(fine))
    assert abs(diff) <= 3 * se, (coarse, fine)
