"""The multi-fidelity calibration stage (surrogate_cal.chain.multi_fidelity) on the analytic test
with two presets of known relation: the "paper" preset's response is 1.5 x the "fast" one's - 6
(rho 1.5, a constant correction), so a calibration of the cheap model alone against the full
model's target lands far off, and the two-level surrogate with a few full runs recovers the
full model's truth."""

import json

import numpy as np
import pytest
import yaml

from core.errors import ConfigError
from helpers.configs import two_fidelity_config
from surrogate_cal.chain.multi_fidelity import multi_fidelity_stage, nested_subset
from surrogate_cal.cli import main
from surrogate_cal.study import Study

def test_nested_subset_is_space_filling_and_starts_at_the_centre():
    X = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [0.5, 0.0]])
    pick = nested_subset(X, 3)
    assert pick[0] == 0 and len(set(map(tuple, X[pick]))) == 3
    assert {tuple(X[i]) for i in pick[1:]} <= {(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)}
    assert len(nested_subset(X, 20)) == 6  # the distinct rows only


def test_nested_subset_of_a_central_composite_design_is_balanced_in_every_factor():
    # every corner of a CCD is as far from the centre as any other: plain maximin took the first
    # four in order, all at the top level of the last factor (the paper-preset sliding runs of
    # 2026-12-21 had no full-fidelity point below soil-65Mn friction 0.54, the solution at 0.30)
    from surrogate_cal.design.doe import make_design, make_factors

    d = make_design({"kind": "central_composite", "alpha": "rotatable", "center": 6, "axial_within_range": True},
                    make_factors({"a": (0.0, 1.0), "b": (0.0, 1.0), "c": (0.0, 1.0)}))
    X = np.asarray(d.coded)
    pick = nested_subset(X, 5)
    assert np.allclose(X[pick[0]], 0.0)
    corners = X[pick[1:]]
    assert np.all(np.abs(corners).min(axis=1) > 0.5)  # four corners of the cube
    assert np.allclose(np.sign(corners).sum(axis=0), 0.0)  # two low and two high in each factor


def test_a_few_full_runs_correct_the_cheap_model(tmp_path):
    raw, static_truth = two_fidelity_config()
    res = multi_fidelity_stage(Study(raw, "paper", tmp_path), workers=1)
    d = res["designs"]["toy"]
    assert d["low_runs"] == 20 and d["high_runs"] == 5  # a quarter of the CCD's 20 points at the full fidelity
    # rho: 1.5 in truth; the tolerance is what 5 full runs of noise 0.2 allow against a response
    # spread of about 6 over them (se of rho about 0.2 / 6 / sqrt(5 / 2) = 0.02; 0.1 is 5 se)
    assert d["rho"] == pytest.approx(1.5, abs=0.1)
    mf, cheap = d["multi_fidelity_optimum"], d["low_only_optimum"]
    assert mf["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.06)
    assert abs(cheap["soil_soil.static_friction"] - static_truth) > 0.1  # the cheap model alone cannot reach it
    assert d["correction"]["soil_soil.static_friction"] == pytest.approx(mf["soil_soil.static_friction"]
                                                                         - cheap["soil_soil.static_friction"])
    # verified at the full fidelity: the DEM mean inside the band (2 x the target's std 0.2). Measured
    # 2026-12-21: 31.69 against 31.73 +- 0.4, "met" at 5 seeds (four design points and one at the cheap
    # model's optimum); with five design points alone 32.10, which 12 seeds cannot show inside
    (v,) = d["verification"]
    assert v["band"][0] <= v["simulated_mean"] <= v["band"][1] and v["decision"] in ("met", "undecided")
    assert res["dem_runs"]["high"] == 5 + len(v["seeds"]) and res["dem_runs"]["low"] == 20
    again = multi_fidelity_stage(Study(raw, "paper", tmp_path), workers=1)  # every run from the store
    assert again["designs"]["toy"]["multi_fidelity_optimum"] == mf


def test_cli_writes_the_report_and_refuses_a_bad_low_preset(tmp_path, capsys):
    raw, _ = two_fidelity_config()
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    assert main(["multi-fidelity", str(cfg), "--preset", "paper", "--out", str(tmp_path / "o"), "--workers", "1",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["designs"]["toy"]["high_runs"] == 5 and out["designs"]["toy"]["verification"][0]["seeds"]
    html = (tmp_path / "o" / "multi_fidelity.html").read_text()
    assert "rho" in html and (tmp_path / "o" / "multi_fidelity_toy.png").exists()
    assert main(["multi-fidelity", str(cfg), "--preset", "paper", "--low", "cheap", "--out", str(tmp_path / "o")]) == 2
    assert "calibration.multi_fidelity.low: 'cheap' is not a preset" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="is also the study's preset"):
        multi_fidelity_stage(Study(raw, "fast", tmp_path / "x"), workers=1)


def test_refinement_adds_the_runs_at_the_optimum_until_it_is_met(tmp_path):
    # five full points of the design alone (no run at the cheap model's optimum) leave the surrogate
    # 0.37 off at its optimum: undecided at 12 seeds; one refinement round with those 12 runs in the
    # high level moves the optimum onto the target
    raw, static_truth = two_fidelity_config()
    raw["calibration"]["multi_fidelity"].update(refine=2, high_at_low_optimum=False)
    res = multi_fidelity_stage(Study(raw, "paper", tmp_path), workers=1)
    d = res["designs"]["toy"]
    first, last = res["rounds"][0]["designs"]["toy"], res["rounds"][-1]["designs"]["toy"]
    assert first["decision"] == "undecided" and first["seeds"] == 12
    assert len(res["rounds"]) == 2 and last["decision"] == "met" and d["verification"][0]["decision"] == "met"
    assert abs(last["mean"] - 31.73) < abs(first["mean"] - 31.73)
    assert d["high_level_runs"] == 5 + 12  # the design's full points and the first verification's runs
    assert res["dem_runs"]["high"] == 5 + 12 + last["seeds"]  # every full-fidelity run counted
    assert d["multi_fidelity_optimum"]["soil_soil.static_friction"] == pytest.approx(static_truth, abs=0.03)



def corner_config():
    """`two_fidelity_config` with the solution near a bound, outside the hull of the design's
    subset, and a correction that changes across the box: the full model's static friction truth at
    coded -0.9 (0.32); the cheap model = full + 2 x^2 - 1 (x: static friction coded), so the
    correction is +1 at the centre, +0.3 at the subset's corners (coded +-1/alpha) and -0.6 at the
    solution. The DEM's paper-preset sliding runs of 2026-12-21 were laid out so (the target at
    soil-65Mn friction 0.30, the subset's points at 0.36-0.54)."""
    raw, _ = two_fidelity_config()
    hi = raw["experiments"]["analytic"]
    x_true, q = -0.9, hi["quadratic"]["soil_soil.static_friction"]
    raw["calibration"]["targets"]["paper"]["toy"]["value"] = hi["intercept"] + 6.0 * x_true + q * x_true ** 2
    raw["presets"]["fast"].update({"experiments.analytic.intercept": hi["intercept"] - 1.0,
                                   "experiments.analytic.linear": dict(hi["linear"]),
                                   "experiments.analytic.quadratic": {"soil_soil.static_friction": q + 2.0},
                                   "experiments.analytic.noise_sd": hi["noise_sd"]})
    return raw, 0.5 + 0.2 * x_true


def test_one_full_run_at_the_cheap_models_optimum_pins_the_correction_where_the_solution_lies(tmp_path):
    # five other design draws measured 2026-12-21 (design seeds 100..500): with the subset alone the
    # verified mean was 0.74-1.63 below the target (all "not met": the correction extrapolated from
    # the subset, +0.3, where it is -0.6); with one of the five full runs at the cheap model's
    # optimum 0.03-0.91 off (mean |error| 0.45 against 1.32; 1 met, 3 undecided, 1 not met)
    raw, static_truth = corner_config()
    res = multi_fidelity_stage(Study(raw, "paper", tmp_path / "with"), workers=1)
    d = res["designs"]["toy"]
    anchor = d["high_at_low_optimum"]
    assert anchor == d["low_only_optimum"] and anchor in d["high_points"] and d["high_runs"] == 5
    raw["calibration"]["multi_fidelity"]["high_at_low_optimum"] = False
    alone = multi_fidelity_stage(Study(raw, "paper", tmp_path / "without"), workers=1)["designs"]["toy"]
    assert alone["high_at_low_optimum"] is None and alone["high_runs"] == 5
    assert d["low_only_optimum"] not in alone["high_points"]
    (v,), (v_alone,) = d["verification"], alone["verification"]
    # this draw: 23.46 undecided at 12 seeds without, 23.72 met at 5 with (target 23.95, band +-0.4)
    assert v_alone["decision"] != "met" and v["decision"] == "met"
    assert abs(v["simulated_mean"] - v["target"]) < abs(v_alone["simulated_mean"] - v["target"])
