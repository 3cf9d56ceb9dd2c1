"""The effect ``cohesion_all``: one cohesion energy density on every contact, a tied parameter
(``parameters.<name>.drives``) that the effect declares in every config that runs with it; and
the rules that keep it and the one-pair effects (``cohesion``, ``adhesion``) out of each other's
way in the loop."""

import os

import pytest

from experiments.config import load_config
from helpers.configs import write_loop_config
from helpers.paths import ROOT
from surrogate_cal.loop.diagnose import applicable_candidates, not_applicable
from surrogate_cal.loop.effects import get_effect, settings_of, with_ties
from surrogate_cal.loop.model_fit import model_section, parameter_space, with_parameters
from surrogate_cal.runs.sweep import Point
from surrogate_cal.study import Study


@pytest.fixture
def loop_raw(tmp_path):
    return load_config(str(write_loop_config(tmp_path)))


def test_its_one_parameter_sets_the_cohesion_of_every_soil_contact(loop_raw):
    eff = get_effect("cohesion_all")
    assert eff.parameters(loop_raw) == {"cohesion_all": (0.0, 3.0e4, 0.0)}
    assert settings_of(loop_raw, eff) == {"cohesion_all": ["soil_soil.cohesion", "soil_steel.cohesion"]}
    tied = with_ties(loop_raw, ["cohesion_all"])
    assert tied["parameters"]["cohesion_all"] == {"low": 0.0, "high": 3.0e4,
                                                  "drives": ["soil_soil.cohesion", "soil_steel.cohesion"]}
    assert "cohesion_all" not in (loop_raw.get("parameters") or {})  # a copy: the study's config is unchanged
    # a range the config already gives is kept as written
    loop_raw["parameters"]["cohesion_all"] = {"low": 0.0, "high": 1.0e4,
                                              "drives": ["soil_soil.cohesion", "soil_steel.cohesion"]}
    assert with_ties(loop_raw, ["cohesion_all"])["parameters"]["cohesion_all"]["high"] == 1.0e4


def test_a_run_with_it_equals_the_run_with_both_settings_at_its_value(tmp_path, loop_raw):
    """On the analytic test of the loop (a term in each pair's cohesion), cohesion_all = k gives
    the value of soil_soil.cohesion = soil_steel.cohesion = k: the tie reaches the run, and the
    store keys both settings (a different run from either one alone)."""
    from surrogate_cal.chain.pipeline import run_values

    sec = model_section(loop_raw)
    factors, off = parameter_space(loop_raw, sec, ["cohesion_all"])
    assert [f.name for f in factors][-1] == "cohesion_all" and off == {"cohesion_all": 0.0}
    raw_v = with_parameters(loop_raw, factors, ["cohesion_all"])
    study = Study(loop_raw, None, tmp_path / "out")
    base = {"soil_soil.static_friction": 0.5, "soil_soil.rolling_friction": 0.3, "soil_steel.static_friction": 0.3}
    k = 1.2e4
    tied, _ = run_values(study, [Point.make("analytic", {**base, "cohesion_all": k}, 1)], workers=1, config=raw_v)
    both, _ = run_values(study, [Point.make("analytic", {**base, "soil_soil.cohesion": k,
                                                         "soil_steel.cohesion": k}, 1)], workers=1)
    pp, _ = run_values(study, [Point.make("analytic", {**base, "soil_soil.cohesion": k}, 1)], workers=1)
    spec = loop_raw["experiments"]["analytic"]["actual"]
    # noiseless difference at condition 0: k (coef_pp + coef_pw) against k coef_pp
    expected = k * (spec["soil_soil.cohesion"]["coef"] + spec["soil_steel.cohesion"]["coef"])
    assert tied[0] is not None and both[0] is not None
    assert tied[0] - pp[0] == pytest.approx(expected - k * spec["soil_soil.cohesion"]["coef"], abs=2.0)
    assert sum(study.store.counts().values()) == 3  # three distinct runs in the store


def test_it_and_the_one_pair_effects_exclude_each_other(loop_raw):
    sec = model_section(loop_raw)
    keep, skipped = applicable_candidates(loop_raw, sec, [])
    assert "cohesion_all" in keep and skipped == {}
    assert not_applicable(loop_raw, sec, "cohesion", ["cohesion_all"]) == \
        "its settings soil_soil.cohesion are set by cohesion_all, which is in the model"
    assert not_applicable(loop_raw, sec, "adhesion", ["cohesion_all"]) == \
        "its settings soil_steel.cohesion are set by cohesion_all, which is in the model"
    assert not_applicable(loop_raw, sec, "cohesion_all", ["adhesion"]) == \
        "its settings soil_steel.cohesion are set by adhesion, which is in the model"
    assert not_applicable(loop_raw, sec, "jkr_cohesion", ["cohesion_all"]) is None  # its own parameter
    # a user's own tied factor over both cohesions: none of the three is offered
    loop_raw["parameters"]["k"] = {"low": 0.0, "high": 3.0e4, "drives": ["soil_soil.cohesion", "soil_steel.cohesion"]}
    loop_raw["model"]["factors"] = list(loop_raw["model"]["factors"]) + ["k"]
    sec = model_section(loop_raw)
    keep, skipped = applicable_candidates(loop_raw, sec, [])
    assert {"cohesion", "adhesion", "cohesion_all"} <= set(skipped) and "calibrated factors" in skipped["cohesion_all"]


def test_without_a_particle_wall_pair_it_is_not_offered():
    raw = load_config(os.path.join(ROOT, "configs", "loop.yaml"))
    sec = model_section(raw)
    soil = raw["soil"]["material"]
    raw["interactions"] = {k: v for k, v in raw["interactions"].items() if list(v["materials"]).count(soil) == 2}
    assert applicable_candidates(raw, sec, [])[1]["cohesion_all"] == "no parameter of it in this config"
