"""The interaction coefficients are declared once (dem/coefficients.py); the engine record, the
interaction table and its column indices, the scene/config schema and the calibration parameter
names all follow from that declaration. These tests check that each of them does, for every
declared coefficient, so that a coefficient added to the declaration reaches every one."""

import dataclasses
import math

import pytest

from dem import coefficients as C
from dem import materials as M
from core.errors import ConfigError
from dem.scene import InteractionSpec
from experiments import config as X

SOIL = M.Material("soil", 1250.0, 1e8, 0.36)
STEEL = M.Material("steel", 7850.0, 7.9e10, 0.3)


def _values(shift: float = 0.0) -> dict[str, float]:
    """A distinct allowed value of every coefficient."""
    out = {}
    for k, c in enumerate(C.COEFFICIENTS):
        v = 0.11 * (k + 1) + shift
        out[c.name] = min(v, c.high) if math.isfinite(c.high) else v
    return out


def test_table_columns_are_the_declared_ones_in_order():
    assert C.COLUMNS[:2] == ("ESTAR", "GSTAR")
    assert len(set(C.COLUMNS)) == len(C.COLUMNS) == M.N_PAIR_PARAMS
    for c in C.COEFFICIENTS:
        assert getattr(M, f"P_{c.column}") == C.COLUMNS.index(c.column)
    assert (M.P_ESTAR, M.P_GSTAR) == (0, 1)


def test_engine_record_has_every_coefficient_in_declared_order_with_its_default():
    fields = dataclasses.fields(M.Interaction)
    assert [f.name for f in fields] == ["materials"] + list(C.NAMES)
    for f, c in zip(fields[1:], C.COEFFICIENTS):
        if c.default is None:
            assert f.default is dataclasses.MISSING
        else:
            assert f.default == c.default
    # positional order as declared (the bench and tests build interactions positionally)
    values = _values()
    inter = M.Interaction(("soil", "steel"), *values.values())
    assert {n: getattr(inter, n) for n in C.NAMES} == values


def test_every_column_of_the_table_holds_its_coefficient():
    values = _values()
    table = M.interaction_table([SOIL, STEEL], [M.Interaction(("soil", "steel"), **values),
                                                M.Interaction(("soil", "soil"), **_values(0.01))])
    row = table[0, 1]
    assert (table[1, 0] == row).all()  # symmetric
    for c in C.COEFFICIENTS:
        assert row[C.COLUMNS.index(c.column)] == pytest.approx(c.to_column(values[c.name]), rel=1e-15)
    assert row[M.P_BETA] == pytest.approx(C.damping_beta(values["restitution"]))
    assert row[M.P_ESTAR] == pytest.approx(M.effective_youngs(SOIL, STEEL))
    assert math.isnan(table[1, 1, 0])  # steel-steel has no interaction


@pytest.mark.parametrize("c", C.COEFFICIENTS, ids=lambda c: c.name)
def test_out_of_range_is_refused_by_record_and_schema(c):
    bad = c.low if c.low_open else c.low - 1.0
    values = {**_values(), c.name: bad}
    with pytest.raises(ConfigError, match=rf"{c.name}.*not allowed.*{c.symbol}"):
        M.Interaction(("soil", "steel"), **values)
    with pytest.raises(Exception):
        InteractionSpec(materials=["soil", "steel"], **values)
    InteractionSpec(materials=["soil", "steel"], **_values())  # in range: accepted


@pytest.mark.parametrize("c", C.COEFFICIENTS, ids=lambda c: c.name)
def test_schema_field_default_unit_and_parameter_name(c):
    field = InteractionSpec.model_fields[c.name]
    assert field.is_required() == (c.default is None)
    if c.default is not None:
        assert field.default == c.default
    assert f"({c.unit})" in field.description
    assert c.name in X.COEFFICIENTS
    assert X.parameter_unit(f"soil_steel.{c.name}") == ("" if c.unit == "-" else c.unit)


def test_a_schema_interaction_reaches_the_engine_record_unchanged():
    from dem.build import engine_interactions

    values = _values()
    spec = InteractionSpec(materials=["soil", "steel"], **values)
    (inter,) = engine_interactions([spec])
    assert inter.materials == ("soil", "steel")
    assert {n: getattr(inter, n) for n in C.NAMES} == values
