"""The two virtual tests at the paper preset (slow: about 1 and 3 minutes on one core)."""

import math

import pytest

from experiments.run import run_experiment

pytestmark = pytest.mark.slow


def test_paper_repose_at_the_optimum(tmp_path):
    res = run_experiment("configs/paper.yaml", "repose", "paper", (), 1, tmp_path)
    assert res.preset == "paper" and res.simulation["rayleigh_fraction"] == pytest.approx(0.25)
    assert res.details["settled"] and not any("funnel" in w for w in res.warnings)
    assert 25.0 < res.value < 40.0  # 32.1 +- 1.0 deg over seeds 1-3 when written
    assert all(math.isfinite(a) for a in res.details["angles_deg"])


def test_paper_sliding_at_the_optimum(tmp_path):
    res = run_experiment("configs/paper.yaml", "sliding", "paper", (), 1, tmp_path)
    assert res.details["settled"]
    assert 10.0 < res.value < 20.0  # 15.2 deg for seed 1 when written
