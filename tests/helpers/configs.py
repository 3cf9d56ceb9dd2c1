"""Configs and runners the tests share (imported as ``helpers.configs``; tests/conftest.py puts
tests/ on the path)."""

import json
import os

import yaml

from experiments.config import load_config, set_value
from helpers.paths import DATA, ROOT
from surrogate_cal.cli import main
from surrogate_cal.runs.sweep import Point

PAPER = os.path.join(ROOT, "configs", "paper.yaml")


def analytic_raw(**settings):
    raw = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    spec = {"intercept": 30.0, "linear": {"soil_soil.static_friction": 5.0}, "noise_sd": 0.2}
    spec.update(settings)
    set_value(raw, "experiments.analytic", spec)
    return raw


def points(n=6, seed=1):
    return [Point.make("analytic", {"soil_soil.static_friction": 0.3 + 0.4 * k / (n - 1)}, seed) for k in range(n)]


def toy_sweep_config(tmp_path, center: int = 3):
    """A config file with one 2-factor central composite design of the analytic test (11 runs
    with 3 centre points)."""
    raw = analytic_raw(noise_sd=0.3)
    raw["calibration"] = {"designs": {"toy": {
        "experiment": "analytic", "factors": ["soil_soil.static_friction", "soil_soil.rolling_friction"],
        "design": {"kind": "central_composite", "alpha": "rotatable", "center": center}}}}
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    return cfg


FACTORS = ["soil_soil.restitution", "soil_soil.rolling_friction", "soil_soil.static_friction"]


def toy_pipeline_config():
    raw = load_config(PAPER)
    # truth: mostly static friction, a little rolling, restitution almost nothing
    set_value(raw, "experiments.analytic", {
        "intercept": 30.0, "linear": {"soil_soil.static_friction": 6.0, "soil_soil.rolling_friction": 1.0,
                                      "soil_soil.restitution": 0.2},
        "quadratic": {"soil_soil.static_friction": -0.8}, "noise_sd": 0.2})
    truth_static_coded = 0.3
    target = 30.0 + 6.0 * truth_static_coded - 0.8 * truth_static_coded ** 2
    raw["calibration"] = {
        "designs": {"toy": {"experiment": "analytic", "factors": FACTORS,
                            "design": {"kind": "central_composite", "alpha": "rotatable", "center": 6,
                                       "axial_within_range": True}}},
        "targets": {"paper": {"toy": {"value": target, "std": 0.2}}},
    }
    return raw, 0.5 + 0.2 * truth_static_coded


def merge(a, b):
    for k, v in b.items():
        if isinstance(v, dict) and isinstance(a.get(k), dict):
            merge(a[k], v)
        else:
            a[k] = v
    return a


def write_loop_config(folder):
    """configs/paper.yaml with the analytic loop response (tests/data/analytic_loop.yaml), written
    to ``folder``/loop.yaml."""
    raw = load_config(os.path.join(ROOT, "configs", "paper.yaml"))
    raw.pop("_source")
    with open(os.path.join(DATA, "analytic_loop.yaml")) as fh:
        merge(raw, yaml.safe_load(fh))
    path = folder / "loop.yaml"
    path.write_text(yaml.safe_dump(raw))
    return path


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def two_fidelity_config():
    """`toy_pipeline_config` with a second fidelity: the "fast" preset's response is (paper's - 6) /
    1.5, so paper = 1.5 fast - 6 (rho 1.5, a constant correction), for the multi-fidelity stage;
    returns (raw, the paper response's static-friction truth)."""
    raw, static_truth = toy_pipeline_config()  # the paper preset's response; target at coded 0.3
    hi = raw["experiments"]["analytic"]
    lo = {"intercept": (hi["intercept"] + 6.0) / 1.5,
          "linear": {k: v / 1.5 for k, v in hi["linear"].items()},
          "quadratic": {k: v / 1.5 for k, v in hi["quadratic"].items()},
          "noise_sd": hi["noise_sd"] / 1.5}
    raw["presets"]["fast"].update({f"experiments.analytic.{k}": v for k, v in lo.items()})
    raw["calibration"]["multi_fidelity"] = {"low": "fast", "surrogate": {"kind": "multi_fidelity",
                                                                         "high": {"restarts": 2}, "low": {"restarts": 2}}}
    raw["calibration"]["search"] = {"starts": 20, "trials": 0, "solutions": 3, "seed": 0}
    return raw, static_truth
