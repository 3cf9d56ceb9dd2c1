"""Cross-engine check (slow): the funnel pile of configs/liggghts_repose.yaml on this package's
engine and on LIGGGHTS 3.8 through the back end, the same seeds, read by the same procedure: the
mean angles agree within three standard errors of their difference (docs/engines.md; measured
2026-12-21 with seeds 1-5: +0.47 +- 1.68 deg). About 10 minutes on 2 cores.

    python -m pytest -m slow tests/experiments/test_slow_cross_engine.py
"""

import math
import os
import shutil
from concurrent.futures import ProcessPoolExecutor

import pytest

from helpers.paths import ROOT

CONFIG = os.path.join(ROOT, "configs", "liggghts_repose.yaml")
SEEDS = (1, 2, 3)


def _angle(engine: str, seed: int) -> float:
    from experiments.run import run_experiment

    return run_experiment(CONFIG, "repose", None, [("engine.kind", engine)], seed, None, threads=1).value


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("liggghts") is None,
                    reason="LIGGGHTS is not installed (apt-get install liggghts openmpi-bin): no cross-engine check")
def test_the_funnel_pile_reads_the_same_on_both_engines():
    tasks = [(e, s) for s in SEEDS for e in ("dem", "liggghts")]
    with ProcessPoolExecutor(2) as pool:
        values = list(pool.map(_angle, *zip(*tasks)))
    ours = [v for (e, _), v in zip(tasks, values) if e == "dem"]
    theirs = [v for (e, _), v in zip(tasks, values) if e == "liggghts"]

    def mean_var(x):
        m = sum(x) / len(x)
        return m, sum((v - m) ** 2 for v in x) / (len(x) - 1)

    (m1, v1), (m2, v2) = mean_var(ours), mean_var(theirs)
    se = math.sqrt(v1 / len(ours) + v2 / len(theirs))
    assert abs(m1 - m2) < 3 * se, (ours, theirs)
    assert 20 < m1 < 40 and 20 < m2 < 40  # a heap, not a layer: both engines pour the same pile
