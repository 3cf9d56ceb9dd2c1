"""The model-vs-measurement loop end to end on the analytic test (known truth, no DEM):
synthetic data with a hidden effect -> friction-only calibration fails -> diagnose ranks the
hidden effect first -> adding it brings chi-square per dof down and recovers its strength.
The truth files are tests/data/truth_analytic_*.yaml; the response is tests/data/analytic_loop.yaml."""

import json
import os

import pytest
import yaml

from dem.effects import effect_names, get_effect
from dem.errors import ConfigError
from experiments.config import load_config
from surrogate_cal.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data")


def merge(a, b):
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(a.get(k), dict):
            merge(a[k], v)
        else:
            a[k] = v
    return a


@pytest.fixture
def loop_config(tmp_path):
    raw = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    raw.pop("_source")
    with open(os.path.join(DATA, "analytic_loop.yaml")) as fh:
        merge(raw, yaml.safe_load(fh))
    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def synth_and_diagnose(tmp_path, capsys, cfg, case):
    meas = tmp_path / f"{case}.csv"
    run_json(capsys, ["synth", str(cfg), "--truth", os.path.join(DATA, f"truth_analytic_{case}.yaml"),
                      "--out", str(meas), "--workers", "1", "--json"])
    return meas, run_json(capsys, ["diagnose", str(cfg), "--measurements", str(meas), "--out", str(tmp_path / "d"),
                                   "--workers", "1", "--json"])


def test_hidden_cohesion_is_found_added_and_its_strength_recovered(tmp_path, capsys, loop_config):
    meas, d = synth_and_diagnose(tmp_path, capsys, loop_config, "cohesion")
    assert d["chi2_per_dof"] >= 5  # the friction-only model fails
    assert d["effects"][0]["name"] == "cohesion" and d["winner"] == "cohesion"
    assert any("trend" in t or "changes with" in t for t in [x["text"] for x in d["failure_signs"]["trends"]])
    conf = d["confirmed"][0]
    assert conf["name"] == "cohesion" and conf["chi2_per_dof"] <= 2
    k = conf["intervals"]["soil_soil.cohesion"]
    assert k["low95"] <= 1.0e4 <= k["high95"]  # the truth
    assert (tmp_path / "d" / "model.html").exists() and (tmp_path / "d" / "model_effects.png").exists()
    # add it with --add-effect: a second model version, the error falls
    out = run_json(capsys, ["run", str(loop_config), "--measurements", str(meas), "--add-effect", "cohesion",
                            "--out", str(tmp_path / "d"), "--workers", "1", "--json"])
    assert out["chi2_per_dof"] <= 2 and out["effects"] == ["cohesion"]
    html = (tmp_path / "d" / "model.html").read_text()
    assert "friction only" in html and "model_versions.png" in html


@pytest.mark.slow  # 2.5 min of surrogate fits (five candidates): CI time; the DEM adhesion case is slow too
def test_a_different_hidden_effect_is_ranked_first_in_its_case(tmp_path, capsys, loop_config):
    _, d = synth_and_diagnose(tmp_path, capsys, loop_config, "size_spread")
    assert d["effects"][0]["name"] == "size_spread" and d["needed"]
    assert d["confirmed"][0]["chi2_per_dof"] <= 2


def test_no_hidden_effect_no_candidate_needed(tmp_path, capsys, loop_config):
    _, d = synth_and_diagnose(tmp_path, capsys, loop_config, "none")
    assert d["chi2_per_dof"] < 2.5 and not d["needed"] and d["winner"] is None
    assert any("No candidate effect is needed" in t for t in d["verdict"])


def test_effect_registry_and_errors(loop_config):
    assert {"cohesion", "adhesion", "size_spread"} <= set(effect_names())
    raw = load_config(str(loop_config))
    assert list(get_effect("cohesion").parameters(raw)) == ["soil_soil.cohesion"]
    assert list(get_effect("adhesion").parameters(raw)) == ["soil_steel.cohesion"]
    with pytest.raises(ConfigError, match="Did you mean 'cohesion'"):
        get_effect("cohesian")
    assert main(["run", str(loop_config), "--add-effect", "cohesion"]) == 2  # needs --measurements
