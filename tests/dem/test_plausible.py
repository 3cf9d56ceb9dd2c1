"""Plausibility bounds (dem.plausible): implausible physical inputs are refused before any run,
with the key, the value, the plausible range and the fix; `allow_implausible` keeps them."""

import glob
import os

import pytest

from core.errors import ConfigError
from core.validation import read_yaml
from dem.scene import load_scene, parse_scene
from experiments import get_experiment
from experiments.config import load_config, resolve
from surrogate_cal.runs.store import ResultsStore
from surrogate_cal.runs.sweep import Point, run_sweep

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PAPER = os.path.join(ROOT, "configs", "paper.yaml")


def _resolve(raw, experiment, *sets):
    return resolve(raw, experiment, None, tuple(sets), get_experiment(experiment).Settings)


@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(ROOT, "configs", "*.yaml"))))
def test_every_shipped_config_and_preset_is_plausible(path):
    raw = load_config(path)
    for experiment in raw.get("experiments") or {}:
        for preset in [None, *(raw.get("presets") or {})]:
            resolve(raw, experiment, preset, (), get_experiment(experiment).Settings)


@pytest.mark.parametrize("path", sorted(glob.glob(os.path.join(ROOT, "scenes", "*.yaml"))))
def test_every_shipped_scene_is_plausible(path):
    load_scene(path)


@pytest.mark.parametrize("key, value, shown", [
    ("experiments.sliding.sample.mass", 1e9, "1e-05 to 1000 kg"),
    ("materials.soil.density", 2.6, "100 to 25000 kg/m3"),           # g/cm3 for kg/m3
    ("materials.soil.shear_modulus", 1.0, "1000 to 1e+12 Pa"),
    ("experiments.sliding.plate.length", 250.0, "0.0001 to 20 m"),   # mm for m
    ("interactions.soil_soil.static_friction", 31.0, "0 to 5"),      # degrees for a coefficient
    ("time_step.value", 0.5, "1e-10 to 0.01 s"),
    ("experiments.sliding.tilt.speed_deg_s", 1e-05, "0.001 to 1000 deg/s"),  # rad or per minute
])
def test_an_implausible_value_is_refused_with_key_value_range_and_fix(key, value, shown):
    raw = load_config(PAPER)
    with pytest.raises(ConfigError) as err:
        _resolve(raw, "sliding", (key, value))
    text = str(err.value)
    assert f"{key}: {value!r} is outside the plausible range of {shown}" in text
    assert "fix: correct the value" in text and f"allow_implausible: [{key}]" in text


def test_allow_implausible_keeps_a_value_the_user_means():
    raw = load_config(PAPER)
    raw["allow_implausible"] = ["experiments.sliding.sample.mass"]
    cfg = _resolve(raw, "sliding", ("experiments.sliding.sample.mass", 1e9))
    assert cfg.settings.sample.mass == 1e9
    plain = _resolve(load_config(PAPER), "sliding")
    assert cfg.config_hash != plain.config_hash  # the mass differs; the allow list itself is not hashed
    same = load_config(PAPER)
    same["allow_implausible"] = ["materials.*"]
    assert _resolve(same, "sliding").config_hash == plain.config_hash
    raw = load_config(PAPER)
    raw["allow_implausible"] = ["materials.*"]  # a whole section
    assert _resolve(raw, "sliding", ("materials.soil.density", 2.6)).common.materials["soil"].density == 2.6
    with pytest.raises(ConfigError, match="sample.mass"):  # other sections are still checked
        _resolve(raw, "sliding", ("materials.soil.density", 2.6), ("experiments.sliding.sample.mass", 1e9))


def test_a_huge_sample_never_starts_a_run(tmp_path):
    """The reported case: a sample of 1e9 kg started DEM design runs and left rows 'running'."""
    raw = load_config(PAPER)
    st = ResultsStore(tmp_path / "r.sqlite")
    pts = [Point.make("sliding", {"experiments.sliding.sample.mass": 1e9}, 1)]
    with pytest.raises(ConfigError, match="experiments.sliding.sample.mass: 1000000000.0 is outside"):
        run_sweep(raw, pts, st, workers=1)
    assert st.counts() == {"done": 0, "failed": 0, "running": 0}


def test_an_implausible_condition_in_a_measurements_file_names_its_line(tmp_path):
    from surrogate_cal.loop.measurements import load_measurements

    text = open(os.path.join(ROOT, "tests", "data", "dem_cohesion.csv")).read().replace(",,0.02", ",,2e7", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=r"bad.csv:5: column experiments.sliding.sample.mass: '2e7'.*plausible range"):
        load_measurements(bad, load_config(os.path.join(ROOT, "configs", "loop.yaml")), preset="fast")


def test_a_template_sphere_of_metres_is_refused():
    raw = load_config(PAPER)
    raw["templates"]["big"] = {"spheres": [[0, 0, 0, 2.0]]}
    raw["soil"]["mixture"] = {"big": 1.0}
    with pytest.raises(ConfigError, match=r"templates.big.spheres\[0\] \(radius x scale\): 2.0 is outside .* m"):
        _resolve(raw, "sliding")


def test_a_scene_with_an_implausible_density_is_refused_unless_allowed():
    data, _ = read_yaml(os.path.join(ROOT, "scenes", "demo_pile.yaml"))
    mat = next(iter(data["materials"]))
    data["materials"][mat]["density"] = 1.0
    with pytest.raises(ConfigError, match=rf"materials.{mat}.density: 1.0 is outside the plausible range"):
        parse_scene(data, base_dir=os.path.join(ROOT, "scenes"))
    data["allow_implausible"] = [f"materials.{mat}.density"]
    assert parse_scene(data, base_dir=os.path.join(ROOT, "scenes")).materials[mat].density == 1.0
