"""Another lab's apparatus as a config (docs/your_apparatus.md), end to end on the DEM (slow):
single spheres over configs/paper.yaml's clumps (``!replace``), a fixed base, a loop config without
calibration designs; `experiment`, `run` and `diagnose` on it."""

import json

import pytest
import yaml

from helpers.paths import ROOT
from surrogate_cal.cli import main

pytestmark = pytest.mark.slow

BALLS = f"""
extends: {ROOT}/configs/paper.yaml
templates: !replace
  ball: {{spheres: [[0, 0, 0, 0.002]]}}
soil: {{material: soil, mixture: !replace {{ball: 1.0}}}}
presets:
  paper: {{}}
  fast: !replace
    materials.soil.shear_modulus: 3.0e6
    time_step.rayleigh_fraction: 0.3
    templates.ball.scale: 1.25
    neighbor.skin: 0.002
    experiments.sliding.tilt.speed_deg_s: 4.0
"""

LOOP = """
model:
  factors: [soil_soil.static_friction, soil_soil.rolling_friction, soil_steel.static_friction]
  candidates: [cohesion]
  points_per_parameter: 4
  verify_seeds: [101, 102]
  surrogate: gp
default_preset: fast
"""


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_a_config_of_single_spheres_runs_every_command(tmp_path, capsys):
    cfg = tmp_path / "balls.yaml"
    cfg.write_text(BALLS)
    for test in ("repose", "sliding"):
        res = _json(capsys, ["experiment", test, "--config", str(cfg), "--preset", "fast", "--json",
                             "--out", str(tmp_path / test)])
        assert res["value"] == res["value"] and 5.0 < res["value"] < 60.0  # read, not NaN
    # the paper's calibration chain on it (its designs and targets inherited)
    run = _json(capsys, ["run", str(cfg), "--preset", "fast", "--workers", "2", "--json",
                         "--out", str(tmp_path / "run")])
    assert run["sweep"]["failed"] == 0 and set(run["targets"]) == {"repose", "sliding"}
    # the loop on measurements synthesised from it, with a config that has no calibration designs
    loop = tmp_path / "loop.yaml"
    loop.write_text(BALLS + LOOP + "calibration: !replace {store: runs.sqlite}\n")  # no designs
    truth = tmp_path / "truth.yaml"
    truth.write_text(yaml.safe_dump({"preset": "fast", "set": {"soil_soil.static_friction": 0.5},
                                     "replicates": 2, "seed": 11,
                                     "rows": [{"test": "repose", "mass_g": 200}, {"test": "repose", "mass_g": 300},
                                              {"test": "sliding", "mass_g": 20}, {"test": "sliding", "mass_g": 40}]}))
    meas = tmp_path / "m.csv"
    _json(capsys, ["synth", str(loop), "--truth", str(truth), "--out", str(meas), "--workers", "2", "--json"])
    diag = _json(capsys, ["diagnose", str(loop), "--measurements", str(meas), "--workers", "2", "--json",
                          "--out", str(tmp_path / "diag")])
    assert diag["model"]["dem_runs"] > 0 and (tmp_path / "diag" / "runs.sqlite").exists()
    assert [e["name"] for e in diag["effects"]] == ["cohesion"]
