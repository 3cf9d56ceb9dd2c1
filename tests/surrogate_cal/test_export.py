"""`surrogate-cal export`: calibrated parameters as another engine's input, conventions converted."""

import json
import os

import pytest
import yaml

from core.errors import ConfigError
from helpers.paths import ROOT
from surrogate_cal.cli import main
from surrogate_cal.export import calibrated, export

PAPER = os.path.join(ROOT, "configs", "paper.yaml")
PILE = os.path.join(ROOT, "configs", "liggghts_pile.yaml")


def run_dir(tmp_path, config, params, name="summary.json", preset=None):
    tmp_path.mkdir(parents=True, exist_ok=True)
    if name == "multi_fidelity.json":
        body = {"designs": {"repose": {"multi_fidelity_optimum": params}}, "provenance": {"config": config,
                                                                                          "preset": preset}}
    else:
        body = {"parameters": params, "config": config, "preset": preset}
    (tmp_path / name).write_text(json.dumps(body))
    return tmp_path


def test_yaml_carries_the_calibrated_values_into_a_config_fragment(tmp_path):
    d = run_dir(tmp_path, PAPER, {"soil_soil.static_friction": 0.45, "soil_steel.static_friction": 0.31}, preset="fast")
    out = yaml.safe_load(export(d, "yaml").text)
    assert out["interactions"]["soil_soil"]["static_friction"] == 0.45
    assert out["interactions"]["soil_steel"]["static_friction"] == 0.31
    assert out["materials"]["soil"]["shear_modulus"] == 3e6  # the fast preset's soft soil
    assert out["contact"]["rolling"] == "type_a"


def test_liggghts_lines_are_those_of_the_back_ends_deck_and_type_a_is_converted(tmp_path):
    d = run_dir(tmp_path / "pile", PILE, {"soil_soil.static_friction": 0.42, "soil_soil.rolling_friction": 0.25})
    res = export(d, "liggghts")
    lines = res.text.splitlines()
    assert "fix m4 all property/global coefficientFriction peratomtypepair 2 0.42 0.5 0.5 0.5" in lines
    assert "fix m5 all property/global coefficientRollingFriction peratomtypepair 2 0.25 0.3 0.3 0" in lines
    assert "pair_style gran model hertz tangential history rolling_friction cdt" in lines
    assert res.warnings == []  # cdt and single spheres: an exact transfer
    d = run_dir(tmp_path / "paper", PAPER, {"soil_soil.rolling_friction": 0.24, "soil_steel.rolling_friction": 0.1})
    res = export(d, "liggghts")
    # EDEM type A -> cdt: x 2 between particles (R* = R / 2), x 1 against the wall
    assert "fix m5 all property/global coefficientRollingFriction peratomtypepair 2 0.48 0.1 0.1 0" in res.text.splitlines()
    assert any("type_a" in w and "cdt" in w for w in res.warnings)
    assert any("clumps" in w for w in res.warnings)
    # type C -> epsd: the same law between particles, not at turning walls (said)
    with open(os.path.join(ROOT, "configs", "liggghts_sliding.yaml")) as fh:
        raw = yaml.safe_load(fh)
    raw["contact"]["rolling"] = "type_c"
    (tmp_path / "type_c.yaml").write_text(yaml.safe_dump(raw))
    res = export(run_dir(tmp_path / "c", str(tmp_path / "type_c.yaml"), {"soil_soil.rolling_friction": 0.2}), "liggghts")
    assert "pair_style gran model hertz tangential history rolling_friction epsd" in res.text.splitlines()
    assert len(res.warnings) == 1 and "epsd resists the particle's own rotation" in res.warnings[0]


def test_the_edem_table_converts_cdt_and_cohesion(tmp_path):
    d = run_dir(tmp_path, PILE, {"soil_soil.rolling_friction": 0.3, "soil_soil.cohesion": 4000.0,
                                 "soil_steel.cohesion": 1000.0}, name="multi_fidelity.json")
    res = export(d, "edem-table")
    row = next(ln for ln in res.text.splitlines() if ln.startswith("| soil_soil"))
    assert "| 0.15 | 2000 |" in row  # mu_r / 2 and k / 2 between particles
    wall = next(ln for ln in res.text.splitlines() if ln.startswith("| soil_steel"))
    assert "| 0.3 | 1000 |" in wall
    assert any("cdt" in w for w in res.warnings) and any("Linear Cohesion" in w for w in res.warnings)


def test_bad_input_says_what_to_give(tmp_path, capsys):
    with pytest.raises(ConfigError, match="holds none of summary.json"):
        calibrated(tmp_path)
    with pytest.raises(ConfigError, match="is not a folder"):
        calibrated(tmp_path / "missing")
    d = run_dir(tmp_path / "x", str(tmp_path / "gone.yaml"), {"soil_soil.static_friction": 0.4})
    with pytest.raises(ConfigError, match="--config FILE"):
        export(d, "yaml")
    assert main(["export", str(d), "--config", PAPER, "--format", "liggghts", "--out", str(tmp_path / "l.txt")]) == 0
    assert "coefficientFriction" in (tmp_path / "l.txt").read_text()
    assert "type_a" in capsys.readouterr().err
