"""The model section's seeds: distinct, and the signatures' independent of the verification's."""

import pytest

from core.errors import ConfigError
from surrogate_cal.loop.model_fit import model_section, signature_seeds


def _raw(**model):
    return {"_source": "c.yaml", "model": {"factors": ["soil_soil.static_friction"], **model}}


def test_signature_seeds_default_to_verify_seeds_plus_1000():
    assert signature_seeds(model_section(_raw(verify_seeds=[101, 102]))) == [1101, 1102]
    assert signature_seeds(model_section(_raw(verify_seeds=[1, 2], signature_seeds=[7, 8]))) == [7, 8]


def test_repeated_verify_seeds_are_refused():
    with pytest.raises(ConfigError, match=r"c.yaml: model.verify_seeds: \[101, 101, 102\] repeats \[101\].*"
                                          r"give each seed once"):
        model_section(_raw(verify_seeds=[101, 101, 102]))


def test_signature_seeds_shared_with_verify_seeds_are_refused():
    with pytest.raises(ConfigError, match=r"model.signature_seeds: \[102, 200\] shares \[102\] with verify_seeds.*"
                                          r"fix: drop \[102\] or set signature_seeds: null"):
        model_section(_raw(verify_seeds=[101, 102], signature_seeds=[102, 200]))


def test_a_misspelt_effect_range_is_refused_with_the_close_name():
    from experiments.config import load_config

    raw = load_config("configs/loop.yaml")
    assert set(model_section(raw).effect_ranges) == {"soil_soil.cohesion", "soil_steel.cohesion"}
    raw["model"]["effect_ranges"]["soil_soil.cohesoin"] = {"low": 0.0, "high": 1.0}
    with pytest.raises(ConfigError, match=r"model.effect_ranges.soil_soil.cohesoin: not a parameter of any effect.*"
                                          r"Did you mean 'soil_soil.cohesion'\?"):
        model_section(raw)
    raw["model"]["effect_ranges"] = {"soil_soil.cohesion": {"low": 5.0, "high": 1.0}}
    with pytest.raises(ConfigError, match=r"low 5 >= high 1"):
        model_section(raw)


def test_default_candidates_are_every_effect_that_applies():
    import copy
    import os

    from surrogate_cal.loop.effects import effect_names
    from experiments.config import load_config
    from surrogate_cal.loop.diagnose import applicable_candidates

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    raw = load_config(os.path.join(root, "configs", "loop.yaml"))
    sec = model_section(raw)
    assert sec.candidates is None
    keep, skipped = applicable_candidates(raw, sec, [])
    assert keep == effect_names() and skipped == {}  # all six apply to the paper's tests
    keep, skipped = applicable_candidates(raw, sec, ["cohesion"])
    assert "cohesion" not in keep and skipped == {
        "cohesion": "already in the model",
        "cohesion_all": "its settings soil_soil.cohesion are set by cohesion, which is in the model"}
    # a switch already set, a parameter already calibrated, an effect with nothing to act on
    typec = copy.deepcopy(raw)
    typec.setdefault("contact", {})["rolling"] = "type_c"
    assert "rolling_type_c" in applicable_candidates(typec, sec, [])[1]
    cal = copy.deepcopy(raw)
    cal["model"]["factors"] = list(cal["model"]["factors"]) + ["soil_soil.cohesion"]
    cal["parameters"]["soil_soil.cohesion"] = {"low": 0.0, "high": 3.0e4}
    keep, skipped = applicable_candidates(cal, model_section(cal), [])
    assert "cohesion" not in keep and "calibrated factors" in skipped["cohesion"]
    walls = copy.deepcopy(raw)
    soil = walls["soil"]["material"]
    walls["interactions"] = {k: v for k, v in walls["interactions"].items() if list(v["materials"]).count(soil) == 2}
    assert applicable_candidates(walls, sec, [])[1]["adhesion"] == "no parameter of it in this config"
