"""The model-vs-measurement loop end to end on the analytic test (known truth, no DEM):
synthetic data with a hidden effect -> friction-only calibration fails -> diagnose ranks the
hidden effect first -> adding it brings chi-square per dof down and recovers its strength.
The truth files are tests/data/truth_analytic_*.yaml; the response is tests/data/analytic_loop.yaml."""

import os

import pytest

from surrogate_cal.loop.effects import effect_names, get_effect
from core.errors import ConfigError
from experiments.config import load_config
from surrogate_cal.cli import main

from helpers.configs import run_json, write_loop_config
from helpers.reports import assert_report_is_clean
from surrogate_cal.study import Study

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "tests", "data")


@pytest.fixture
def loop_config(tmp_path):
    return write_loop_config(tmp_path)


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
    k = conf["posterior"]["soil_soil.cohesion"]
    assert k["low95"] <= 1.0e4 <= k["high95"]  # the truth, in the posterior's 95 % interval
    lin = conf["intervals"]["soil_soil.cohesion"]
    assert lin["low95"] <= 1.0e4 <= lin["high95"]  # and in the linearised one
    assert (tmp_path / "d" / "model.html").exists() and (tmp_path / "d" / "model_effects.png").exists()
    assert_report_is_clean(tmp_path / "d" / "model.html")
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
    # Nothing hidden: no effect may be claimed. "No candidate effect is needed" or, on a draw where a
    # candidate reaches 2 < z < 3 and lowers the AIC, "the data cannot decide whether X is missing".
    # Measured 2026-12-20 (numpy 2.4.6, scipy 1.17.1, scikit-learn 1.9.1): chi2/dof 1.35 (p 0.17),
    # best size_spread z 0.41, "no candidate effect is needed". With the signatures measured against
    # the verification runs (before 2026-12-20, biased upward) the same data gave jkr_cohesion z 2.51
    # and "cannot decide"
    _, d = synth_and_diagnose(tmp_path, capsys, loop_config, "none")
    assert d["chi2_per_dof"] < 2.5 and d["p_value"] >= 0.01 and not d["needed"] and d["winner"] is None
    assert not any(t.startswith(("Missing effect", "The model misses something")) for t in d["verdict"])
    assert d["verdict"][0].startswith(("No candidate effect is needed", "The data cannot decide whether"))


def test_effect_registry_and_errors(loop_config):
    assert {"cohesion", "adhesion", "size_spread"} <= set(effect_names())
    raw = load_config(str(loop_config))
    assert list(get_effect("cohesion").parameters(raw)) == ["soil_soil.cohesion"]
    assert list(get_effect("adhesion").parameters(raw)) == ["soil_steel.cohesion"]
    with pytest.raises(ConfigError, match="Did you mean 'cohesion'"):
        get_effect("cohesian")
    assert main(["run", str(loop_config), "--add-effect", "cohesion"]) == 2  # needs --measurements


def test_reuse_base_adds_only_a_design_for_the_new_parameters(tmp_path, capsys, loop_config):
    """model.reuse_base: the version with cohesion takes the friction-only design runs as its points
    at cohesion 0 (every one a cache hit) and runs only points_per_parameter x 1 new points per
    condition set (plus its verification); the hidden cohesion is still recovered."""
    from surrogate_cal.loop.measurements import condition_sets, load_measurements
    from surrogate_cal.loop.model_fit import design_blocks, fit_model, model_section, parameter_space, with_parameters
    from surrogate_cal.runs.store import ResultsStore

    raw = load_config(str(loop_config))
    raw["model"]["reuse_base"] = True
    sec = model_section(raw)
    base_f, _ = parameter_space(raw, sec, [])
    f, off = parameter_space(raw, sec, ["cohesion"])
    raw_v = with_parameters(raw, f, ["cohesion"])
    (b_raw, b_coded, b_vals), (n_raw, n_coded, n_vals) = design_blocks(raw, raw_v, sec, ["cohesion"], f, off)
    [(_, base_coded, base_vals)] = design_blocks(raw, with_parameters(raw, base_f), sec, [], base_f, {})
    assert b_vals == base_vals and len(n_vals) == sec.points_per_parameter  # one new parameter
    k = [x.name for x in f].index("soil_soil.cohesion")
    assert (b_coded[:, k] == -1.0).all() and (b_coded[:, :k] == base_coded).all()  # cohesion off = its low end
    assert n_coded.shape == (sec.points_per_parameter, len(f)) and n_coded[:, k].min() > -1.0

    run_json(capsys, ["synth", str(loop_config), "--truth", os.path.join(DATA, "truth_analytic_cohesion.yaml"),
                      "--out", str(tmp_path / "m.csv"), "--workers", "1", "--json"])
    ms = load_measurements(tmp_path / "m.csv", raw, std_floor=sec.std_floor)
    n_sets = len(condition_sets(ms))
    store = ResultsStore(tmp_path / "d" / "results.sqlite")
    base = fit_model(Study(raw, None, tmp_path / "d"), ms, workers=1)
    n0 = sum(store.counts().values())
    fit = fit_model(Study(raw, None, tmp_path / "d"), ms, effects=["cohesion"], workers=1)
    new_runs = sum(store.counts().values()) - n0
    assert new_runs == n_sets * (sec.points_per_parameter + len(sec.verify_seeds) * len(fit.refine_rounds))
    assert fit.points == len(base_vals) + sec.points_per_parameter
    assert base.chi2_per_dof >= 5 and fit.chi2_per_dof <= 2
    iv = fit.posterior["parameters"]["soil_soil.cohesion"]
    assert iv["low95"] <= 1.0e4 <= iv["high95"]


def test_reuse_base_needs_the_off_value_inside_the_effect_range(loop_config):
    from surrogate_cal.loop.model_fit import design_blocks, model_section, parameter_space, with_parameters

    raw = load_config(str(loop_config))
    raw["model"]["reuse_base"] = True
    raw["model"]["effect_ranges"] = {"soil_soil.cohesion": {"low": 1.0e3, "high": 3.0e4}}
    sec = model_section(raw)
    f, off = parameter_space(raw, sec, ["cohesion"])
    with pytest.raises(ConfigError, match=r"soil_soil.cohesion is off at 0, outside its range.*reuse_base: false"):
        design_blocks(raw, with_parameters(raw, f, ["cohesion"]), sec, ["cohesion"], f, off)
    raw["model"]["reuse_base"] = False  # without reuse: one full design
    assert len(design_blocks(raw, with_parameters(raw, f, ["cohesion"]), model_section(raw), ["cohesion"], f, off)) == 1
