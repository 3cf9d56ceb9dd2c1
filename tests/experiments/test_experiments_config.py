"""Experiment configs: presets, dotted names, overrides and their errors (no DEM runs)."""

import json
import os

import pytest

from core.errors import ConfigError
from experiments import experiment_names, get_experiment
from experiments.config import get_value, load_config, parameter_names, parse_assignment, resolve
from surrogate_cal.cli import main

PAPER = "configs/paper.yaml"
SIX = [
    "soil_soil.restitution", "soil_soil.rolling_friction", "soil_soil.static_friction",
    "soil_steel.restitution", "soil_steel.rolling_friction", "soil_steel.static_friction",
]


@pytest.fixture(scope="module")
def raw():
    return load_config(PAPER)


def test_registry_has_both_tests():
    assert {"repose", "sliding"} <= set(experiment_names())
    with pytest.raises(ConfigError, match="allowed: .*repose.*sliding"):
        get_experiment("nope")


def test_paper_config_names_the_six_parameters_with_ranges(raw):
    cohesion = ["soil_soil.cohesion", "soil_steel.cohesion", "soil_soil.rolling_damping", "soil_steel.rolling_damping",
                "soil_soil.surface_energy", "soil_steel.surface_energy"]
    assert sorted(parameter_names(raw)) == sorted(SIX + cohesion)
    for name in ("repose", "sliding"):
        cfg = resolve(raw, name, None, (), get_experiment(name).Settings)
        assert cfg.preset == "paper"
        assert sorted(cfg.common.parameters) == sorted(SIX)
        assert sorted(cfg.parameters()) == sorted(SIX + cohesion)
        assert cfg.parameters()["soil_soil.cohesion"] == 0.0
    r = resolve(raw, "repose", None, (), get_experiment("repose").Settings)
    assert r.settings.sample.mass == 0.2
    s = resolve(raw, "sliding", None, (), get_experiment("sliding").Settings)
    assert s.settings.sample.mass == 0.1
    assert s.settings.plate.material == "steel_65mn"
    assert r.common.time_step.rayleigh_fraction == 0.25
    assert set(r.common.soil.mixture) == {"dual_sphere", "square_four", "straight_four"}


def test_presets_apply_and_are_recorded(raw):
    paper = resolve(raw, "repose", "paper", (), get_experiment("repose").Settings)
    fast = resolve(raw, "repose", "fast", (), get_experiment("repose").Settings)
    assert fast.preset == "fast"
    assert fast.common.materials["soil"].shear_modulus < paper.common.materials["soil"].shear_modulus
    assert fast.config_hash != paper.config_hash
    with pytest.raises(ConfigError, match="no such preset.*allowed: paper, fast"):
        resolve(raw, "repose", "quick", (), get_experiment("repose").Settings)


def test_overrides_by_parameter_name_and_by_path(raw):
    base = resolve(raw, "repose", None, (), get_experiment("repose").Settings)
    cfg = resolve(raw, "repose", None, (("soil_soil.static_friction", 0.4), ("experiments.repose.sample.mass", 0.15)),
                  get_experiment("repose").Settings)
    assert cfg.common.interactions["soil_soil"].static_friction == 0.4
    assert cfg.parameters()["soil_soil.static_friction"] == 0.4
    assert cfg.settings.sample.mass == 0.15
    assert cfg.config_hash != base.config_hash
    assert get_value(raw, "soil_steel.static_friction") == 0.31  # the file is not modified
    # a setting that has a default but is absent from the file can be set too
    cfg = resolve(raw, "sliding", None, (("experiments.sliding.measure.statistic", "mean"),), get_experiment("sliding").Settings)
    assert cfg.settings.measure.statistic == "mean"


def test_unknown_names_list_the_valid_parameters(raw):
    with pytest.raises(ConfigError) as err:
        resolve(raw, "repose", None, (("soil_soil.static_fricton", 0.4),), get_experiment("repose").Settings)
    msg = str(err.value)
    assert "soil_soil.static_fricton" in msg and "soil_soil.static_friction" in msg
    for name in SIX:
        assert name in msg
    with pytest.raises(ConfigError, match="Did you mean 'soil_steel.rolling_friction'"):
        resolve(raw, "repose", None, (("soil_steel.rolling_frictio", 0.1),), get_experiment("repose").Settings)
    with pytest.raises(ConfigError, match=r"funnel.outlet_diam: unknown key.*did you mean 'outlet_diameter'"):
        resolve(raw, "repose", None, (("experiments.repose.funnel.outlet_diam", 0.03),), get_experiment("repose").Settings)


def test_bad_values_name_key_value_and_range(raw):
    with pytest.raises(ConfigError, match=r"interactions.soil_soil.restitution.*1.5.*restitution <= 1"):
        resolve(raw, "repose", None, (("soil_soil.restitution", 1.5),), get_experiment("repose").Settings)
    with pytest.raises(ConfigError, match=r"measure.n_directions.*4 <= n_directions"):
        resolve(raw, "repose", None, (("experiments.repose.measure.n_directions", 2),), get_experiment("repose").Settings)
    with pytest.raises(ConfigError, match="outlet_diameter must be smaller than top_diameter"):
        resolve(raw, "repose", None, (("experiments.repose.funnel.outlet_diameter", 0.2),), get_experiment("repose").Settings)


def test_outside_range_is_a_warning_not_an_error(raw):
    # the paper's printed reading of the soil-soil friction pair lies outside both ranges
    cfg = resolve(raw, "repose", None, (("soil_soil.rolling_friction", 0.56), ("soil_soil.static_friction", 0.24)),
                  get_experiment("repose").Settings)
    assert any("soil_soil.rolling_friction = 0.56 lies outside" in w for w in cfg.warnings)
    assert any("soil_soil.static_friction = 0.24 lies outside" in w for w in cfg.warnings)


def test_parse_assignment():
    assert parse_assignment("soil_soil.static_friction=0.5") == ("soil_soil.static_friction", 0.5)
    assert parse_assignment("experiments.repose.plate.size=[0.2, 0.2]") == ("experiments.repose.plate.size", [0.2, 0.2])
    assert parse_assignment("x=1e8") == ("x", 1e8)
    with pytest.raises(ConfigError, match="expected NAME=VALUE"):
        parse_assignment("soil_soil.static_friction")


def test_cli_unknown_parameter_is_exit_2(capsys):
    rc = main(["experiment", "sliding", "--config", PAPER, "--set", "soil_steel.friction=0.3", "--json"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "soil_steel.friction" in err and "soil_steel.static_friction" in err


def test_cli_missing_config_is_exit_2(capsys, tmp_path):
    rc = main(["experiment", "repose", "--config", str(tmp_path / "none.yaml")])
    assert rc == 2
    assert "config file not found" in capsys.readouterr().err


def test_result_json_round_trip():
    from experiments.registry import ExperimentResult

    r = ExperimentResult("repose", "angle_of_repose", float("nan"), "deg", "fast", 1, 1.0, "h", {"a": 0.1},
                         details={"x": (1.0, float("inf"))})
    d = json.loads(r.to_json())
    assert d["value"] is None and d["details"]["x"] == [1.0, None]


def test_config_hash_ignores_what_does_not_change_a_result(raw):
    settings = get_experiment("repose").Settings
    base = resolve(raw, "repose", None, (), settings).config_hash
    assert resolve(raw, "repose", None, (("seed", 7), ("threads", 2), ("name", "x")), settings).config_hash == base
    assert resolve(raw, "repose", None, (("experiments.sliding.sample.mass", 0.05),), settings).config_hash == base
    assert resolve(raw, "repose", None, (("parameters.soil_soil.restitution.low", 0.1),), settings).config_hash == base
    assert resolve(raw, "repose", None, (("soil_steel.restitution", 0.4),), settings).config_hash != base
    # output-only settings choose files, not the result
    out_only = (("experiments.repose.vtk", False), ("experiments.repose.movie", 0.01))
    assert resolve(raw, "repose", None, out_only, settings).config_hash == base
    assert resolve(raw, "repose", None, (("experiments.repose.sample.mass", 0.15),), settings).config_hash != base


def test_extends_merges_a_small_config_over_its_base(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(open(PAPER).read())
    child = tmp_path / "sub" / "child.yaml"
    child.parent.mkdir()
    child.write_text("extends: ../base.yaml\ndefault_preset: fast\n"
                     "interactions:\n  soil_soil: {cohesion: 5000.0}\n"
                     "model: {factors: [soil_soil.static_friction]}\n")
    raw = load_config(child)
    assert raw["_source"] == str(child.absolute()) and "extends" not in raw
    assert raw["interactions"]["soil_soil"]["cohesion"] == 5000.0
    assert raw["interactions"]["soil_soil"]["static_friction"] == 0.56  # kept from the base
    assert raw["default_preset"] == "fast" and raw["model"]["factors"] == ["soil_soil.static_friction"]
    cfg = resolve(raw, "repose")
    assert cfg.common.interactions["soil_soil"].cohesion == 5000.0


def test_replace_tag_swaps_an_inherited_mapping_for_one_of_single_spheres(tmp_path):
    # a soil of one sphere template extending the paper's three clumps: !replace drops theirs, where a
    # plain merge would keep them beside the new one (fractions summing to 2)
    child = tmp_path / "balls.yaml"
    child.write_text(f"extends: {os.path.abspath(PAPER)}\n"
                     "templates: !replace\n  ball: {spheres: [[0, 0, 0, 0.003]]}\n"
                     "soil: {material: soil, mixture: !replace {ball: 1.0}}\n")
    raw = load_config(child)
    assert raw["templates"] == {"ball": {"spheres": [[0, 0, 0, 0.003]]}} and raw["soil"]["mixture"] == {"ball": 1.0}
    assert type(raw["soil"]["mixture"]) is dict  # the marker is gone once merged (plain YAML/JSON data)
    assert [name for name, _, _ in resolve(raw, "repose").common.soil_mix()] == ["ball"]
    # the fast preset scales the paper's templates, which this config no longer has: named, with the fix
    with pytest.raises(ConfigError, match=r"presets.fast: templates.dual_sphere.scale: this config has no template "
                                          r"'dual_sphere' \(templates: ball\).*!replace"):
        resolve(raw, "repose", preset="fast")
    child.write_text(child.read_text() + "presets:\n  fast: !replace {materials.soil.shear_modulus: 3.0e6, "
                                         "templates.ball.scale: 1.25}\n")
    mix = resolve(load_config(child), "sliding", preset="fast").common.soil_mix()
    assert [(n, t.scale, f) for n, t, f in mix] == [("ball", 1.25, 1.0)]
    child.write_text(f"extends: {os.path.abspath(PAPER)}\nseed: !replace 3\n")
    with pytest.raises(ConfigError, match="!replace applies to a mapping"):
        load_config(child)


def test_extends_errors_name_the_problem(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    a.write_text("extends: b.yaml\n")
    b.write_text("extends: a.yaml\n")
    with pytest.raises(ConfigError, match="extends itself"):
        load_config(a)
    a.write_text("extends: [b.yaml]\n")
    with pytest.raises(ConfigError, match="not a file name"):
        load_config(a)
    a.write_text("extends: missing.yaml\n")
    with pytest.raises(ConfigError, match="not found"):
        load_config(a)


def test_parameter_units_come_from_the_schema():
    from experiments.config import parameter_unit

    assert parameter_unit("soil_soil.cohesion") == "J/m3" and parameter_unit("soil_steel.surface_energy") == "J/m2"
    assert parameter_unit("soil_soil.static_friction") == "" and parameter_unit("soil.size_spread") == ""


def test_number_fractions_are_converted_to_mass_fractions_by_template_mass(raw):
    from dem.build import template_from_spec
    from dem.mass_properties import mass_properties
    from experiments.config import set_value
    from experiments.setup import soil_particles

    set_value(raw, "soil.mixture", {"dual_sphere": 0.5, "straight_four": 0.5})
    set_value(raw, "soil.fractions", "number")
    cfg = resolve(raw, "repose")
    c = cfg.common
    m = {n: mass_properties(template_from_spec(n, c.template_spec(n)), c.materials["soil"].density).mass
         for n in ("dual_sphere", "straight_four")}
    fr = {n: f for n, _, f in c.soil_mix()}
    assert fr["dual_sphere"] == pytest.approx(m["dual_sphere"] / (m["dual_sphere"] + m["straight_four"]), rel=1e-12)
    assert sum(fr.values()) == pytest.approx(1.0, abs=1e-12)
    # equal numbers of particles: the mean particle mass is the plain mean of the two masses
    assert soil_particles(cfg).mean_mass == pytest.approx(0.5 * (m["dual_sphere"] + m["straight_four"]), rel=1e-12)


def test_a_tied_parameter_sets_every_setting_it_drives(raw):
    from experiments.config import set_value

    raw["parameters"]["cohesion_all"] = {"low": 0.0, "high": 5e4,
                                         "drives": ["soil_soil.cohesion", "soil_steel.cohesion"]}
    cfg = resolve(raw, "sliding", overrides=(("cohesion_all", 2.5e4),))
    assert cfg.common.interactions["soil_soil"].cohesion == 2.5e4 == cfg.common.interactions["soil_steel"].cohesion
    assert cfg.parameters()["cohesion_all"] == 2.5e4
    keys = cfg.key_parameters()  # the store key lists the settings the run was made with
    assert keys["soil_soil.cohesion"] == keys["soil_steel.cohesion"] == 2.5e4
    same = resolve(raw, "sliding", overrides=(("soil_soil.cohesion", 2.5e4), ("soil_steel.cohesion", 2.5e4)))
    assert same.config_hash == cfg.config_hash  # the same run as stating both settings
    tie = {"low": 0, "high": 1, "drives": ["soil_soil.cohesion", "soil_steel.glue"]}
    bad = dict(raw, parameters={**raw["parameters"], "k": tie})
    with pytest.raises(ConfigError, match=r"parameters.k.drives: soil_steel.glue: unknown name"):
        resolve(bad, "sliding")
    set_value(raw, "soil_soil.cohesion", 100.0)
    with pytest.raises(ConfigError, match=r"parameters.cohesion_all: its settings differ.*fix: give them the same value"):
        resolve(raw, "sliding")


def test_a_value_outside_its_calibration_range_is_warned_but_a_bound_mapped_back_is_not():
    exp = get_experiment("sliding")
    paper = load_config(PAPER)  # (not the module's shared `raw`: a test above changes it)

    def warned(v):
        cfg = resolve(paper, "sliding", "fast", (("soil_steel.static_friction", v),), exp.Settings)
        return [w for w in cfg.warnings if "calibration range" in w]

    assert warned(0.29) == ["soil_steel.static_friction = 0.29 lies outside its calibration range [0.3, 0.6]"]
    # the low bound as the search maps it back from coded -1 (rounding): on the bound
    assert warned(0.29999999999999993) == [] and warned(0.6000000000000001) == []
