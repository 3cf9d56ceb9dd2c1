"""Scene schema and loader: the demo loads, round trips, and bad input gives one clear ConfigError."""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from core.errors import ConfigError
from dem.scene import WALL_KINDS, MeshWall, RectangleWall, Scene, load_scene, parse_scene

DEMO = Path(__file__).resolve().parents[2] / "scenes" / "demo_pile.yaml"


@pytest.fixture
def raw() -> dict:
    with open(DEMO, encoding="utf-8") as f:
        return yaml.safe_load(f)


def error_of(data: dict, base_dir=None) -> str:
    with pytest.raises(ConfigError) as info:
        parse_scene(data, base_dir=base_dir)
    return str(info.value)


# ---- the demo ------------------------------------------------------------------------------------


def test_demo_loads():
    s = load_scene(DEMO)
    assert isinstance(s, Scene)
    assert s.duration == 0.6
    assert s.domain.upper[0] - s.domain.lower[0] == pytest.approx(0.24)
    assert s.domain.upper[2] - s.domain.lower[2] == pytest.approx(0.2)
    assert s.materials_used() == ("soil", "steel")
    assert set(s.required_pairs()) == {("soil", "soil"), ("soil", "steel")}
    assert s.interaction("steel", "soil").static_friction == 0.31
    funnel = s.walls[0]
    assert funnel.kind == "cone" and funnel.radius_bottom == 0.015 and funnel.axis == (0.0, 0.0, 1.0)
    ins = s.insertions[0]
    assert ins.count == 1500 and ins.rate == 6000 and ins.velocity == (0.0, 0.0, -0.5)
    assert ins.region.kind == "cylinder"
    assert s.outputs.vtk is True and s.outputs.interval == 0.1


def test_round_trip(raw, tmp_path):
    s = parse_scene(raw)
    d = s.to_dict()
    assert parse_scene(d) == s
    # YAML-safe: dumps with safe_dump and reads back equal
    p = tmp_path / "again.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    assert load_scene(p) == s


def test_round_trip_with_normalised_walls_and_inf(raw, tmp_path):
    stl = tmp_path / "meshes" / "part.stl"
    stl.parent.mkdir()
    stl.write_text("solid x\nendsolid x\n")
    raw["walls"] += [
        {"name": "r", "kind": "rectangle", "material": "steel", "center": [0, 0, 0.05],
         "normal": [0, 0, 2], "u_axis": [1, 0, 1], "size": [0.1, 0.2],
         "motion": [{"start": 0, "end": 0.1}, {"start": 0.1, "end": float("inf"), "velocity": [0, 0, 1]}]},
        {"name": "m", "kind": "mesh", "material": "steel", "file": "meshes/part.stl", "scale": 0.001,
         "rotate_deg": [0, 0, 90]},
        {"name": "box", "kind": "box", "material": "steel", "lower": [-0.1, -0.1, 0], "upper": [0.1, 0.1, 0.1],
         "faces": ["x_min", "x_max"]},
    ]
    s = parse_scene(raw, base_dir=tmp_path)
    rect = s.walls[2]
    assert isinstance(rect, RectangleWall)
    assert rect.normal == (0.0, 0.0, 1.0) and rect.u_axis == (1.0, 0.0, 0.0) and rect.v_axis == (0.0, 1.0, 0.0)
    assert math.isinf(rect.motion[1].end)
    mesh = s.walls[3]
    assert isinstance(mesh, MeshWall) and mesh.file == str(stl)
    np.testing.assert_allclose(mesh.rotation_matrix() @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    assert parse_scene(s.to_dict()) == s
    assert parse_scene(yaml.safe_load(yaml.safe_dump(s.to_dict()))) == s


def test_caller_dict_not_mutated(raw):
    before = copy.deepcopy(raw)
    parse_scene(raw)
    assert raw == before
    raw["interactions"][0]["restitution"] = 7
    before = copy.deepcopy(raw)
    with pytest.raises(ConfigError):
        parse_scene(raw)
    assert raw == before


def test_yaml_number_forms(tmp_path):
    text = DEMO.read_text().replace("shear_modulus: 7.9e10", "shear_modulus: 7.9e+10").replace(
        "shear_modulus: 1.0e7", "shear_modulus: 1e7"
    )
    assert "1e7" in text
    p = tmp_path / "s.yaml"
    p.write_text(text)
    s = load_scene(p)
    assert s.materials["soil"].shear_modulus == 1e7 and s.materials["steel"].shear_modulus == 7.9e10


def test_non_numeric_string_rejected(raw):
    raw["materials"]["soil"]["density"] = "heavy"
    msg = error_of(raw)
    assert "materials.soil.density" in msg and "expected a number" in msg and "'heavy'" in msg


# ---- single problems -----------------------------------------------------------------------------


def test_unknown_key_did_you_mean(raw):
    raw["interactions"][0]["restitutoin"] = raw["interactions"][0].pop("restitution")
    msg = error_of(raw)
    assert "interactions[0].restitutoin: unknown key" in msg
    assert "did you mean 'restitution'?" in msg


def test_unknown_top_level_key(raw):
    raw["duraton"] = 1.0
    msg = error_of(raw)
    assert "duraton: unknown key" in msg and "did you mean 'duration'?" in msg


@pytest.mark.parametrize("value", [0, 1.5])
def test_restitution_out_of_range(raw, value):
    raw["interactions"][1]["restitution"] = value
    msg = error_of(raw)
    assert "interactions[1].restitution:" in msg and "0 < restitution <= 1" in msg


def test_negative_static_friction(raw):
    raw["interactions"][0]["static_friction"] = -0.1
    msg = error_of(raw)
    assert "interactions[0].static_friction: must be >= 0 (got -0.1)" in msg


def test_poisson_half(raw):
    raw["materials"]["soil"]["poisson_ratio"] = 0.5
    msg = error_of(raw)
    assert "materials.soil.poisson_ratio: must be < 0.5" in msg and "-1 < poisson_ratio < 0.5" in msg


def test_missing_duration(raw):
    del raw["duration"]
    msg = error_of(raw)
    assert "duration: required key is missing" in msg and "fix: add duration" in msg


def test_count_and_mass(raw):
    raw["insertions"][0]["mass"] = 0.1
    msg = error_of(raw)
    assert "insertions[0]: give exactly one of count and mass" in msg


def test_mixture_sum(raw):
    raw["insertions"][0]["mixture"] = {"ball": 0.5, "dual_sphere": 0.4}
    msg = error_of(raw)
    assert "insertions[0].mixture: mass fractions must sum to 1" in msg


def test_unknown_template_in_mixture(raw):
    raw["insertions"][0]["mixture"] = {"bal": 1.0}
    msg = error_of(raw)
    assert "insertions[0].mixture.bal: unknown template" in msg and "did you mean 'ball'?" in msg


def test_unknown_wall_material(raw):
    raw["walls"][1]["material"] = "steal"
    msg = error_of(raw)
    assert "walls[1].material: unknown material 'steal'" in msg and "did you mean 'steel'?" in msg


def test_missing_pair(raw):
    raw["interactions"] = [raw["interactions"][0]]
    msg = error_of(raw)
    assert "interactions: missing interaction for the material pair (soil, steel)" in msg


def test_wall_wall_pair_not_required(raw):
    raw["materials"]["glass"] = {"density": 2500, "shear_modulus": 2.6e10, "poisson_ratio": 0.25}
    raw["walls"][1]["material"] = "glass"
    raw["interactions"].append(
        {"materials": ["glass", "soil"], "restitution": 0.6, "static_friction": 0.2, "rolling_friction": 0.05}
    )
    s = parse_scene(raw)  # no steel-glass entry needed
    assert s.materials_used() == ("soil", "steel", "glass")


def test_duplicate_pair(raw):
    raw["interactions"].append(
        {"materials": ["steel", "soil"], "restitution": 0.5, "static_friction": 0.3, "rolling_friction": 0.1}
    )
    msg = error_of(raw)
    assert "interactions[2].materials: duplicate pair (steel, soil)" in msg and "interactions[1]" in msg


def test_overlapping_motion(raw):
    raw["walls"][0]["motion"] = [{"start": 0.0, "end": 0.3}, {"start": 0.2, "end": 0.5}]
    msg = error_of(raw)
    assert "walls[0].motion[1].start:" in msg and "motion[0]" in msg and "overlaps" in msg


def test_motion_end_before_start(raw):
    raw["walls"][0]["motion"] = [{"start": 0.3, "end": 0.1}]
    assert "walls[0].motion[0].end: must be > start" in error_of(raw)


def test_missing_stl(raw, tmp_path):
    raw["walls"].append({"name": "part", "kind": "mesh", "material": "steel", "file": "meshes/none.stl"})
    p = tmp_path / "scene.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as info:
        load_scene(p)
    msg = str(info.value)
    assert "walls[2].file: STL file not found" in msg and str(tmp_path / "meshes" / "none.stl") in msg


def test_bad_wall_kind(raw):
    raw["walls"][1]["kind"] = "sphere"
    msg = error_of(raw)
    assert "walls[1].kind: unknown wall kind (got 'sphere')" in msg
    assert all(k in msg for k in WALL_KINDS)
    assert "1 problem:" in msg  # the discriminator picks the variant: no errors from the others


def test_unknown_box_face(raw):
    raw["walls"].append({"name": "b", "kind": "box", "material": "steel", "lower": [-0.1, -0.1, 0],
                         "upper": [0.1, 0.1, 0.1], "faces": ["x_min", "top"]})
    msg = error_of(raw)
    assert "walls[2].faces[1]: not an allowed name (got 'top')" in msg and "z_max" in msg


def test_vector_of_length_two(raw):
    raw["gravity"] = [0, -9.81]
    msg = error_of(raw)
    assert "gravity: must be a list of exactly 3 finite numbers" in msg and "(got [0, -9.81])" in msg


def test_domain_upper_not_above_lower(raw):
    raw["domain"]["upper"][2] = raw["domain"]["lower"][2]
    msg = error_of(raw)
    assert "domain.upper:" in msg and "not so on z" in msg


def test_region_outside_domain(raw):
    raw["insertions"][0]["region"]["radius"] = 0.2
    assert "insertions[0].region: reaches outside the domain" in error_of(raw)


def test_zero_normal(raw):
    raw["walls"][1]["normal"] = [0, 0, 0]
    assert "walls[1].normal: normal must not be the zero vector" in error_of(raw)


# ---- several at once, files ----------------------------------------------------------------------


def test_all_problems_in_one_message(raw):
    del raw["duration"]
    raw["interactions"][0]["restitution"] = 0
    raw["materials"]["soil"]["poisson_ratio"] = 0.5
    raw["walls"][0]["material"] = "steal"
    raw["gravity"] = [0, 1]
    raw["contact"]["rolling"] = "typeA"
    msg = error_of(raw)
    for key in ("duration:", "interactions[0].restitution:", "materials.soil.poisson_ratio:",
                "walls[0].material:", "gravity:", "contact.rolling:"):
        assert key in msg, key
    assert "6 problems" in msg


def test_yaml_syntax_error_names_file_and_line(tmp_path):
    p = tmp_path / "broken.yaml"
    p.write_text("name: x\ngravity: [0, 0\nduration: 1\n")
    with pytest.raises(ConfigError) as info:
        load_scene(p)
    assert f"{p}:3:" in str(info.value) and "YAML syntax error" in str(info.value)


def test_yaml_duplicate_key(tmp_path):
    p = tmp_path / "dup.yaml"
    p.write_text("name: x\nduration: 1\nduration: 2\n")
    with pytest.raises(ConfigError, match="'duration' is given twice"):
        load_scene(p)


def test_missing_scene_file(tmp_path):
    with pytest.raises(ConfigError, match="scene file not found"):
        load_scene(tmp_path / "nope.yaml")


def test_not_a_mapping():
    with pytest.raises(ConfigError, match="must be a mapping"):
        parse_scene([1, 2])  # type: ignore[arg-type]
