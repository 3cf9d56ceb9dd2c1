"""The calibration chain end to end: on the analytic experiment (known truth, seconds), and on
the fast preset of configs/paper.yaml (real DEM, slow: both designs, 46 runs; `.ci/run` runs the repose design alone, 20 runs)."""

import json
import os

import pytest
import yaml

from experiments.config import load_config
from surrogate_cal.cli import main
from surrogate_cal.chain.pipeline import run_pipeline

from helpers.configs import FACTORS, toy_pipeline_config

from helpers.reports import assert_report_is_clean
from surrogate_cal.study import Study

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAPER = os.path.join(ROOT, "configs", "paper.yaml")


def test_pipeline_on_a_known_truth(tmp_path):
    raw, static_truth = toy_pipeline_config()
    res = run_pipeline(Study(raw, None, tmp_path), workers=1, starts=20, trials=60)
    assert res["sweep"] == {"total": 20, "done": 20, "cached": 0, "failed": 0, "ran": 20}
    ident = res["identifiability"]["toy"]
    assert ident["soil_soil.static_friction"]["identified"]
    assert not ident["soil_soil.restitution"]["identified"]  # the target cannot decide it
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.05)
    t = res["targets"]["toy"]
    assert abs(t["relative_error"]) < 0.02
    for f in ("report.html", "anova_toy.csv", "design_toy.csv", "solutions_toy.csv", "verification_toy.csv",
              "toy_pred_vs_actual.png", "toy_contour_BC.png", "summary.json"):
        assert (tmp_path / f).exists(), f
    html = (tmp_path / "report.html").read_text()
    assert "ANOVA" in html and "Lack of Fit" in html and "Can the data decide?" in html
    assert_report_is_clean(tmp_path / "report.html")
    prov = json.loads((tmp_path / "summary.json").read_text())["provenance"]
    assert len(prov["config_sha256"]) == 64 and prov["designs"]["toy"]["runs_used"] == 20
    assert prov["designs"]["toy"]["seeds"] == [1, 2, 3, 4, 5, 6] and prov["targets"]["toy"]["std"] == 0.2
    # everything is cached on a second run
    again = run_pipeline(Study(raw, None, tmp_path), workers=1, starts=20, trials=60)
    assert again["sweep"]["ran"] == 0 and again["parameters"] == res["parameters"]


def test_cli_run_json_on_the_known_truth(tmp_path, capsys):
    raw, _ = toy_pipeline_config()
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "--workers", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert set(FACTORS) <= set(out["parameters"])
    t = out["targets"]["toy"]
    assert {"measured", "verified", "relative_error"} <= set(t)


@pytest.mark.slow
def test_pipeline_end_to_end_on_the_fast_preset(tmp_path):
    """The real chain on DEM: two 20-run designs, fits, search, 3-seed verification (46 DEM runs:
    about 4 min on 2 cores of a normal machine, 17 min on a slow one; slow, so the default suite
    stays short; `python -m pytest -m slow tests/surrogate_cal/test_pipeline.py`)."""
    res = run_pipeline(Study(load_config(PAPER), "fast", tmp_path), workers=2, starts=20, trials=100)
    assert res["sweep"]["failed"] == 0 and res["sweep"]["done"] == 40
    for name in ("repose", "sliding"):
        assert abs(res["targets"][name]["relative_error"]) < 0.1, res["targets"][name]
    # the sliding angle pins down the soil-steel static friction: the optimum's 0.31
    assert res["identifiability"]["sliding"]["soil_steel.static_friction"]["identified"]
    assert res["parameters"]["soil_steel.static_friction"] == pytest.approx(0.31, abs=0.03)
    assert not res["identifiability"]["sliding"]["soil_steel.restitution"]["identified"]


@pytest.mark.slow
def test_pipeline_end_to_end_on_the_fast_preset_repose_design(tmp_path):
    """What `.ci/run` runs of the chain on real DEM (the whole chain with both designs does not fit
    the CI's 90 minutes beside the loop's acceptance case): the repose design alone, 20 runs, fit,
    ANOVA, search, 3-seed verification and the report."""
    raw = load_config(PAPER)
    cal = raw["calibration"]
    cal["designs"] = {"repose": cal["designs"]["repose"]}
    cal["targets"] = {p: {"repose": t["repose"]} for p, t in cal["targets"].items()}
    res = run_pipeline(Study(raw, "fast", tmp_path), workers=2, starts=20, trials=100)
    assert res["sweep"]["failed"] == 0 and res["sweep"]["done"] == 20
    assert abs(res["targets"]["repose"]["relative_error"]) < 0.1, res["targets"]["repose"]
    for f in ("report.html", "anova_repose.csv", "design_repose.csv", "verification_repose.csv", "summary.json"):
        assert (tmp_path / f).exists(), f


def test_stage_commands_on_a_stored_sweep(tmp_path, capsys):
    raw, _ = toy_pipeline_config()
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = str(tmp_path / "out")
    assert main(["sweep", str(cfg), "--out", out, "--workers", "1", "--json"]) == 0
    capsys.readouterr()
    assert main(["fit", str(cfg), "--out", out, "--json"]) == 0
    fit = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert fit["fit"]["toy"]["stats"]["r2"] > 0.9 and "Lack of Fit" in fit["fit"]["toy"]["anova"]
    assert main(["search", str(cfg), "--out", out, "--json"]) == 0
    found = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert found["search"]["toy"]["solutions"]
    assert main(["verify", str(cfg), "--out", out, "--workers", "1"]) == 0
    assert "toy verified" in capsys.readouterr().out


def test_cmaes_search_from_the_config(tmp_path):
    raw, static_truth = toy_pipeline_config()
    raw["calibration"]["search"] = {"sampler": "cmaes", "trials": 80, "starts": 5}
    res = run_pipeline(Study(raw, None, tmp_path), workers=1)
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.05)
    summary = json.loads((tmp_path / "summary.json").read_text())
    methods = {s["method"] for s in summary["search"]["toy"]["solutions"]}
    assert methods <= {"slsqp", "optuna-cmaes"}
    raw["calibration"]["search"] = {"sampler": "annealing"}
    with pytest.raises(Exception, match=r"(?s)calibration: 1 problem.*search.sampler.*annealing"):
        run_pipeline(Study(raw, None, tmp_path / "b"), workers=1)


def test_joint_search_over_two_designs_sharing_a_target(tmp_path):
    """Two designs of one test on overlapping factors, the target given once under the experiment's
    name: the joint search works on the union of the factors and verifies every response."""
    raw, static_truth = toy_pipeline_config()
    cal = raw["calibration"]
    spec = cal["designs"].pop("toy")
    cal["designs"]["d1"] = {**spec, "factors": ["soil_soil.rolling_friction", "soil_soil.static_friction"]}
    cal["designs"]["d2"] = {**spec, "factors": ["soil_soil.restitution", "soil_soil.static_friction"]}
    cal["targets"]["paper"] = {"analytic": cal["targets"]["paper"]["toy"]}
    cal["search"] = {"joint": True, "starts": 10, "trials": 40}
    res = run_pipeline(Study(raw, None, tmp_path), workers=1, surrogate="gp")
    summary = json.loads((tmp_path / "summary.json").read_text())
    joint = summary["search"]["joint"]
    assert set(joint["responses"]) == {"d1", "d2"}
    assert set(joint["solutions"][0]["parameters"]) == set(FACTORS)
    assert {r["response"] for r in summary["verification"]["joint"]} == {"d1", "d2"}
    assert set(res["targets"]) == {"d1", "d2"} and res["surrogate"]["kind"] == "gp"
    assert res["parameters"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.06)
    assert "Joint search" in (tmp_path / "report.html").read_text()
