"""The model section's seeds: distinct, and the signatures' independent of the verification's."""

import pytest

from dem.errors import ConfigError
from surrogate_cal.model_fit import model_section, signature_seeds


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
