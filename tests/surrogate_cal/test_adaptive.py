"""Adaptive sampling on the analytic test (known truth): converges (a solution verified, noise-aware,
to meet the target within its band) with fewer runs than the 20-run central composite design, resumes from the store, and its expected
improvement points towards the target set."""

import json
import sqlite3

import numpy as np
import pytest
import yaml

from surrogate_cal.chain.adaptive import adaptive_stage, expected_improvement
from surrogate_cal.cli import main
from surrogate_cal.surrogates import make_surrogate

from helpers.configs import toy_pipeline_config
from helpers.reports import assert_report_is_clean
from surrogate_cal.study import Study


def adaptive_toy():
    raw, static_truth = toy_pipeline_config()
    raw["calibration"]["adaptive"] = {"initial": {"kind": "latin_hypercube", "n": 8, "seed": 3}, "batch": 2,
                                      "max_points": 30, "tolerance": 0.01}
    return raw, static_truth


def test_adaptive_converges_with_fewer_runs_and_resumes(tmp_path):
    raw, static_truth = adaptive_toy()
    res = adaptive_stage(Study(raw, None, tmp_path), workers=1)
    assert res["status"] == "converged" and res["verified"]["decision"] == "met"
    t = res["verified"]["targets"]["toy"]  # the verified mean's interval inside the band (2 x the target's std)
    assert t["band_low"] <= t["low"] <= t["mean"] <= t["high"] <= t["band_high"] and t["band"] == pytest.approx(0.4)
    assert len(res["verified"]["seeds"]) == t["n"] >= 3
    assert res["dem_runs"] < 20 + 3  # the CCD's 20 runs plus its 3 verification runs
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.06)
    assert res["identifiability"]["soil_soil.static_friction"]["identified"]
    assert not res["identifiability"]["soil_soil.restitution"]["identified"]
    again = adaptive_stage(Study(raw, None, tmp_path), workers=1)  # every run is in the store now
    assert again["parameters"] == res["parameters"] and again["dem_runs"] == res["dem_runs"]


def test_budget_stop_says_so(tmp_path):
    raw, _ = adaptive_toy()
    raw["calibration"]["targets"]["paper"]["toy"]["std"] = 1e-4  # a band (2e-4) far below the runs' scatter (0.2)
    res = adaptive_stage(Study(raw, None, tmp_path), workers=1, max_points=9, tolerance=1e-6)
    assert res["status"] == "budget" and res["points"] == 9 and "budget" in res["message"]


def test_expected_improvement_is_largest_near_the_target_set():
    rng = np.random.default_rng(0)
    X = 2 * rng.random((25, 2)) - 1
    y = 10 * X[:, 0] + rng.normal(0, 0.05, 25)
    sur = {"r": make_surrogate("gp").fit(X, y)}
    C = np.array([[0.3, 0.0], [-0.9, 0.0], [0.9, 0.5]])
    ei = expected_improvement(sur, {"r": (3.0, 0.1)}, C, best=5.0, rng=np.random.default_rng(1))
    assert ei[0] > 10 * max(ei[1], ei[2])


def test_cli_adaptive_json(tmp_path, capsys):
    raw, _ = adaptive_toy()
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    assert main(["adaptive", str(cfg), "--out", str(tmp_path / "o"), "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["status"] == "converged" and set(out["parameters"]) >= {"soil_soil.static_friction"}
    assert (tmp_path / "o" / "adaptive.html").exists() and (tmp_path / "o" / "adaptive.png").exists()
    assert_report_is_clean(tmp_path / "o" / "adaptive.html")


def test_a_two_level_guide_runs_the_start_design_at_the_cheap_preset(tmp_path):
    """adaptive.surrogate of kind multi_fidelity: the start design at the cheap preset, a nested half
    of it and every later run at the study's; the solution is the full model's (paper = 1.5 fast - 6)."""
    from helpers.configs import two_fidelity_config

    raw, static_truth = two_fidelity_config()
    raw["calibration"]["surrogates"] = {"mf": raw["calibration"]["multi_fidelity"]["surrogate"]}
    raw["calibration"]["adaptive"] = {"initial": {"kind": "latin_hypercube", "n": 8, "seed": 3}, "batch": 2,
                                      "max_points": 30, "tolerance": 0.01, "surrogate": "mf"}
    study = Study(raw, "paper", tmp_path)
    res = adaptive_stage(study, workers=1)
    assert res["low_preset"] == "fast" and res["low_runs"] == 8  # the 8 start points, one test
    assert res["status"] == "converged" and res["verified"]["decision"] == "met"
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.06)
    con = sqlite3.connect(str(study.store_path))
    by_preset = dict(con.execute("SELECT preset, COUNT(*) FROM runs GROUP BY preset"))
    con.close()
    assert by_preset["fast"] == 8 and by_preset["paper"] == res["dem_runs"]
    assert res["rounds"][0]["points"] == 4 + 2  # half the start design at the full preset, then a batch of 2


def test_a_two_level_guide_refuses_a_low_preset_that_is_not_cheaper(tmp_path):
    from core.errors import ConfigError
    from helpers.configs import two_fidelity_config

    raw, _ = two_fidelity_config()
    raw["calibration"]["adaptive"] = {"surrogate": "multi_fidelity", "low": "paper"}
    with pytest.raises(ConfigError, match="adaptive.low: 'paper' is also the study's preset"):
        adaptive_stage(Study(raw, "paper", tmp_path), workers=1)


def test_a_cheap_preset_without_a_two_level_guide_is_refused(tmp_path):
    from core.errors import ConfigError

    raw, _ = adaptive_toy()
    raw["calibration"]["adaptive"]["low"] = "fast"
    with pytest.raises(ConfigError, match="adaptive.low: set, but adaptive.surrogate 'gp' is a single-level"):
        adaptive_stage(Study(raw, None, tmp_path), workers=1)
