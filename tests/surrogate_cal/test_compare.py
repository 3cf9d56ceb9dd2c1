"""`surrogate-cal compare` on the analytic test (known truth, a small store, seconds)."""

import json

import numpy as np
import pytest
import yaml

from surrogate_cal.cli import main
from surrogate_cal.chain.compare import cross_validate, error_metrics

from helpers.configs import toy_pipeline_config
from helpers.reports import assert_report_is_clean

ORDER = ["soil_soil.static_friction", "soil_soil.rolling_friction", "soil_soil.restitution"]


def test_error_metrics_and_grouped_leave_one_out():
    m = error_metrics([1.0, 2.0, 3.0], [1.0, 2.5, 3.0], [0.1, 0.1, 0.1])
    assert m["rmse"] == pytest.approx(np.sqrt(0.25 / 3)) and m["max_error"] == 0.5
    assert m["q2"] == pytest.approx(1 - 0.25 / 2) and m["coverage95"] == pytest.approx(2 / 3)
    # replicated points leave together: a surrogate never sees the point it predicts
    X = np.array([[0.0], [0.0], [1.0], [-1.0], [0.5], [-0.5]])
    y = np.array([1.0, 1.2, 2.0, 0.0, 1.5, 0.5])
    cv = cross_validate({"kind": "pce", "degree": 1, "selection": "ols"}, X, y, ["a"])
    mask = np.ones(6, bool)
    mask[:2] = False
    slope, icpt = np.polyfit(X[mask, 0], y[mask], 1)
    assert cv["mean"][0] == pytest.approx(icpt, abs=1e-9) and cv["mean"][1] == pytest.approx(icpt, abs=1e-9)


def test_compare_command_on_a_small_store(tmp_path, capsys):
    raw, _ = toy_pipeline_config()
    cal = raw["calibration"]
    cal["validation"] = {"design": {"kind": "latin_hypercube", "n": 8, "seed": 7}, "seed": 1001}
    cal["designs"]["toy"]["reference_order"] = ORDER
    cal["search"] = {"starts": 8, "trials": 20}
    raw.pop("_source")
    cfg = tmp_path / "toy.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out"
    assert main(["compare", str(cfg), "--out", str(out), "--workers", "1", "--json"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    rows = {r["surrogate"]: r for r in res["rows"]}
    assert set(rows) == {"rsm2", "gp", "pce"}
    for r in rows.values():
        assert r["response"] == "toy"
        assert r["held_out_q2"] > 0.9 and r["loo_q2"] > 0.8  # the truth is smooth: all predict it
        assert abs(r["verified_error_%"]) < 2.0  # each optimum verified by the (analytic) test
        assert max(r["sobol_total"], key=r["sobol_total"].get) == "soil_soil.static_friction"
    assert any("agrees: rsm2, gp, pce" in f for f in res["findings"])
    for f in ("compare.html", "compare_metrics.csv", "compare_optima.csv", "compare_parity_toy.png",
              "compare_sobol_toy.png", "compare_errors.png", "compare.json"):
        assert (out / f).exists(), f
    assert_report_is_clean(out / "compare.html")
    # a bad reference order names the design's factors
    cal["designs"]["toy"]["reference_order"] = ["soil_steel.static_friction"]
    cfg.write_text(yaml.safe_dump(raw))
    assert main(["compare", str(cfg), "--out", str(out), "--workers", "1"]) == 2
    assert "reference_order" in capsys.readouterr().err
