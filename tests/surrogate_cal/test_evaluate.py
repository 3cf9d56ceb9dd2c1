"""`surrogate-cal evaluate`: the calibration as a function of its parameters for outside tools
(JSON in, JSON out, every run through the store), on the analytic test of known response."""

import json

import pytest
import yaml

from helpers.configs import toy_pipeline_config
from surrogate_cal.cli import main


@pytest.fixture
def toy(tmp_path):
    raw, truth = toy_pipeline_config()
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    return cfg


def _json(capsys):
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_describe_then_evaluate_through_the_store(toy, tmp_path, capsys, monkeypatch):
    import io

    assert main(["evaluate", str(toy), "--describe", "--out", str(tmp_path / "o")]) == 0
    d = _json(capsys)
    assert d["tests"] == {"toy": "analytic"}
    assert d["targets"]["toy"] == {"value": pytest.approx(31.728), "std": 0.2, "band": pytest.approx(0.4)}
    assert d["parameters"]["soil_soil.static_friction"] == {"low": 0.3, "high": 0.7}
    params = {"soil_soil.static_friction": 0.56, "soil_soil.rolling_friction": 0.27, "soil_soil.restitution": 0.4}
    monkeypatch.setattr("sys.stdin", io.StringIO(json.dumps(params)))
    assert main(["evaluate", str(toy), "--params", "-", "--seed", "3", "--out", str(tmp_path / "o")]) == 0
    got = _json(capsys)
    # the analytic truth at coded static 0.3, rolling 0, restitution 0: 30 + 6 x 0.3 - 0.8 x 0.09, noise sd 0.2
    assert got["values"]["toy"] == pytest.approx(31.728, abs=5 * 0.2) and got["errors"] == {}
    f = tmp_path / "p.json"
    f.write_text(json.dumps(params))
    assert main(["evaluate", str(toy), "--params", str(f), "--seed", "3", "--out", str(tmp_path / "o")]) == 0
    assert _json(capsys)["values"] == got["values"]  # the same run, from the store
    from surrogate_cal.runs.store import ResultsStore

    assert ResultsStore(tmp_path / "o" / "results.sqlite").counts()["done"] == 1


def test_bad_parameters_are_refused_by_name(toy, tmp_path, capsys):
    assert main(["evaluate", str(toy), "--set", "soil_soil.static_friction=0.9", "--out", str(tmp_path / "o")]) == 2
    assert "soil_soil.static_friction = 0.9 is outside its range [0.3, 0.7]" in capsys.readouterr().err
    f = tmp_path / "p.json"
    f.write_text("[1, 2]")
    assert main(["evaluate", str(toy), "--params", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "allowed: an object of numbers by parameter name" in capsys.readouterr().err
    assert main(["evaluate", str(toy), "--test", "nope", "--out", str(tmp_path / "o")]) == 2
    assert "not calibration designs; allowed: toy" in capsys.readouterr().err


def test_verify_a_point_noise_aware(toy, tmp_path, capsys):
    """At the truth (31.728, band +- 2 x 0.2, runs' scatter 0.2) the mean lies in the band and the
    decision is "met" once the interval (at 5 runs t(0.0125, 4) x 0.2 / sqrt(5) = 0.31 wide each
    side) fits, or undecided at the cap; never "not met". Far from it (static friction 0.3: 30 - 6
    - 0.8 = 23.2) it is "not met" at the first look."""
    params = {"soil_soil.static_friction": 0.56, "soil_soil.rolling_friction": 0.27, "soil_soil.restitution": 0.4}
    f = tmp_path / "p.json"
    f.write_text(json.dumps(params))
    assert main(["evaluate", str(toy), "--params", str(f), "--verify", "--out", str(tmp_path / "o")]) == 0
    v = _json(capsys)
    assert v["decision"] in ("met", "undecided") and v["dem_runs"] == len(v["seeds"]) >= 3
    t = v["targets"]["toy"]
    assert t["band_low"] <= t["mean"] <= t["band_high"]
    f.write_text(json.dumps({**params, "soil_soil.static_friction": 0.3}))
    assert main(["evaluate", str(toy), "--params", str(f), "--verify", "--out", str(tmp_path / "o")]) == 0
    v = _json(capsys)
    assert v["decision"] == "not met" and len(v["seeds"]) == 3
