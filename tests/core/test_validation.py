"""The validation kit's messages name the key, the value, what is allowed and the fix; where the
allowed values are not spelled out, they point to the schema that holds them."""

import pytest
from pydantic import Field

from core.errors import ConfigError
from core.validation import Int, Model, Real, validate_model


class _Section(Model):
    size: Real = Field(gt=0)
    count: Int = 3


def test_a_missing_key_names_the_schema_and_its_file():
    with pytest.raises(ConfigError) as err:
        validate_model(_Section, {"count": 2}, "cfg.yaml: section")
    text = str(err.value)
    assert "size: required key is missing" in text and "add size: <value>" in text
    assert "0 < size" in text  # the field's bound, spelled out


def test_an_unknown_key_and_a_bad_value_are_reported_together():
    with pytest.raises(ConfigError) as err:
        validate_model(_Section, {"size": -1.0, "cuont": 2}, "cfg.yaml: section")
    text = str(err.value)
    assert "2 problems" in text
    assert "size: must be > 0 (got -1.0)" in text
    assert "cuont: unknown key" in text and "did you mean 'count'?" in text


def test_without_a_description_the_message_points_to_the_schema_class():
    class _Bare(Model):
        names: list[str]

    with pytest.raises(ConfigError) as err:
        validate_model(_Bare, {"names": "a"}, "cfg.yaml: bare")
    text = str(err.value)
    assert "names: must be a list" in text
    assert "see the schema _Bare in test_validation.py" in text  # (pytest imports this file as test_validation)
