"""Cross-engine check (slow): the funnel pile of configs/liggghts_repose.yaml and the sliding test of
configs/liggghts_sliding.yaml on this package's engine and on LIGGGHTS 3.8 through the back end, the
same seeds, read by the same procedure: the mean angles agree within three standard errors of their
difference (docs/engines.md; measured 2026-12-21 with seeds 1-5: repose +0.47 +- 1.68 deg, sliding
+0.12 +- 0.25 deg). About 12 minutes on 2 cores.

    python -m pytest -m slow tests/experiments/test_slow_cross_engine.py
"""

import math
import os
import shutil
from concurrent.futures import ProcessPoolExecutor

import pytest

from helpers.paths import ROOT

CASES = {"repose": os.path.join(ROOT, "configs", "liggghts_repose.yaml"),
         "sliding": os.path.join(ROOT, "configs", "liggghts_sliding.yaml")}
SEEDS = (1, 2, 3)
NO_LIGGGHTS = "LIGGGHTS is not installed (apt-get install liggghts openmpi-bin): no cross-engine check"


def _angle(test: str, engine: str, seed: int) -> float:
    from experiments.run import run_experiment

    return run_experiment(CASES[test], test, None, [("engine.kind", engine)], seed, None, threads=1).value


def both_engines(test: str) -> tuple[list[float], list[float], float]:
    """The angles of SEEDS on ours and on LIGGGHTS, and the standard error of their mean difference."""
    tasks = [(test, e, s) for s in SEEDS for e in ("dem", "liggghts")]
    with ProcessPoolExecutor(2) as pool:
        values = list(pool.map(_angle, *zip(*tasks)))
    ours = [v for (_, e, _), v in zip(tasks, values) if e == "dem"]
    theirs = [v for (_, e, _), v in zip(tasks, values) if e == "liggghts"]

    def var(x):
        m = sum(x) / len(x)
        return sum((v - m) ** 2 for v in x) / (len(x) - 1)

    return ours, theirs, math.sqrt(var(ours) / len(ours) + var(theirs) / len(theirs))


def mean(x):
    return sum(x) / len(x)


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("liggghts") is None, reason=NO_LIGGGHTS)
def test_the_funnel_pile_reads_the_same_on_both_engines():
    ours, theirs, se = both_engines("repose")
    assert abs(mean(ours) - mean(theirs)) < 3 * se, (ours, theirs)
    assert 20 < mean(ours) < 40 and 20 < mean(theirs) < 40  # a heap, not a layer: both engines pour the same pile


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("liggghts") is None, reason=NO_LIGGGHTS)
def test_the_sliding_angle_reads_the_same_on_both_engines():
    ours, theirs, se = both_engines("sliding")
    assert abs(mean(ours) - mean(theirs)) < 3 * se, (ours, theirs)
    assert 10 < mean(ours) < 20 and 10 < mean(theirs) < 20  # (measured: 13.6-15.0 deg on both)
