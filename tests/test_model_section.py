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
