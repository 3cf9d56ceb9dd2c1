"""The measurements table (surrogate_cal.loop.measurements): format, aliases, uncertainty, checks (no DEM)."""

import os
import math

import pytest

from core.errors import ConfigError
from experiments.config import load_config
from experiments.conditions import alias_help, aliases_for
from experiments.registry import condition_aliases
from surrogate_cal.loop.measurements import (
    Measurement,
    condition_sets,
    load_measurements,
    to_frame,
    write_measurements,
)

PAPER = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "configs", "paper.yaml")
MASS_R = "experiments.repose.sample.mass"
MASS_S = "experiments.sliding.sample.mass"
OUTLET = "experiments.repose.funnel.outlet_diameter"
TILT = "experiments.sliding.tilt.speed_deg_s"

GOOD = """\
# synthetic example: not measured
test,quantity,value,std,n,role,mass_g,outlet_diameter_mm,experiments.sliding.tilt.speed_deg_s
repose,angle_of_repose,32.4,1.1,4,,200,40,
repose,angle_of_repose,31.2,0.9,4,,100,40,

sliding,sliding_angle,15.3,0.4,5,calibrate,100,,2.0
sliding,sliding_angle,15.9,0.5,5,validate,50,,
repose,angle_of_repose,30.0,0.0,1,,,,
repose,angle_of_repose,32.0,1.2,3,,200,40,
"""


@pytest.fixture(scope="module")
def raw():
    return load_config(PAPER)


def _write(tmp_path, text, name="m.csv"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_valid_file_conditions_in_si(tmp_path, raw):
    ms = load_measurements(_write(tmp_path, GOOD), raw, std_floor=0.2)
    assert [m.line for m in ms] == [3, 4, 6, 7, 8, 9]  # the file's own lines (comment, blank skipped)
    r200, r100, s1, s2, r_cfg, r200b = ms
    assert all(isinstance(m, Measurement) for m in ms)
    assert r200.test == "repose" and r200.quantity == "angle_of_repose" and r200.unit == "deg"
    assert r200.conditions == ((OUTLET, 0.04), (MASS_R, 0.2))  # sorted by path, g -> kg, mm -> m exactly
    assert r100.conditions == ((OUTLET, 0.04), (MASS_R, 0.1))
    assert s1.conditions == ((MASS_S, 0.1), (TILT, 2.0))
    assert s2.conditions == ((MASS_S, 0.05),) and s2.role == "validate"
    assert s1.role == "calibrate" and r200.role == "calibrate"  # empty cell -> calibrate
    assert r_cfg.conditions == ()  # every condition cell empty: the config's values
    assert (r200.value, r200.std, r200.n) == (32.4, 1.1, 4)
    with pytest.raises(Exception):
        r200.value = 1.0  # frozen


def test_a_quantity_may_be_written_as_the_test_declares(tmp_path, raw):
    text = ("test,quantity,value,std,n,mass_g\nrepose,angle_deg,32.4,1.1,4,200\nsliding,angle,15.3,0.4,5,100\n"
            "repose,repose_angle,31.0,1.0,3,100\n")
    ms = load_measurements(_write(tmp_path, text), raw)
    assert [m.quantity for m in ms] == ["angle_of_repose", "sliding_angle", "angle_of_repose"]
    with pytest.raises(ConfigError, match=r"b.csv:2: column quantity: not a quantity the repose test measures.*"
                                          r"also written angle, angle_deg, repose_angle"):
        load_measurements(_write(tmp_path, "test,quantity,value,std,n\nrepose,slope,32.4,1.1,4\n", "b.csv"), raw)


def test_sigma_with_and_without_floors(tmp_path, raw):
    path = _write(tmp_path, GOOD)
    with pytest.raises(ConfigError, match=r":8: column std: the uncertainty of the mean is 0"):
        load_measurements(path, raw)  # the single reading with std 0 needs a floor
    no_single = _write(tmp_path, GOOD.replace("repose,angle_of_repose,30.0,0.0,1,,,,\n", ""), "b.csv")
    plain = load_measurements(no_single, raw)
    assert [m.sigma for m in plain] == pytest.approx([0.55, 0.45, 0.4 / math.sqrt(5), 0.5 / math.sqrt(5), 1.2 / 3 ** 0.5])
    assert [m.std for m in plain] == [1.1, 0.9, 0.4, 0.5, 1.2]  # the raw std is kept beside sigma
    ms = load_measurements(path, raw, std_floor=0.2)
    r200, r100, s1, s2, r_cfg, r200b = ms
    assert r200.sigma == pytest.approx(1.1 / 2) and r200.std == 1.1
    assert s1.sigma == 0.2 and s1.std == 0.4  # 0.4 / sqrt(5) = 0.179 < 0.2: the floor bounds sigma
    assert r_cfg.sigma == 0.2 and r_cfg.std == 0.0
    rel = load_measurements(path, raw, rel_std_floor=0.015)
    assert rel[0].sigma == pytest.approx(0.55)  # 1.1 / 2 > 0.015 * 32.4 = 0.486
    assert rel[2].sigma == pytest.approx(0.015 * 15.3)  # 0.2295 > 0.4 / sqrt(5) = 0.179
    assert rel[4].sigma == pytest.approx(0.45)  # single reading, std 0: 0.015 * 30
    both = load_measurements(path, raw, std_floor=0.5, rel_std_floor=0.01)
    assert [m.sigma for m in both][:3] == pytest.approx([0.55, 0.5, 0.5])
    with pytest.raises(ConfigError, match="std_floor"):
        load_measurements(path, raw, std_floor=-1.0)


def test_condition_sets_and_frame(tmp_path, raw):
    ms = load_measurements(_write(tmp_path, GOOD), raw, std_floor=0.2)
    sets = condition_sets(ms)
    assert sets == [
        ("repose", ((OUTLET, 0.04), (MASS_R, 0.2))),
        ("repose", ((OUTLET, 0.04), (MASS_R, 0.1))),
        ("sliding", ((MASS_S, 0.1), (TILT, 2.0))),
        ("sliding", ((MASS_S, 0.05),)),
        ("repose", ()),
    ]  # the two 200 g rows share one set-up, first-appearance order
    assert condition_sets(ms, role="validate") == [("sliding", ((MASS_S, 0.05),))]
    df = to_frame(ms)
    assert len(df) == 6
    assert list(df.columns[:9]) == ["line", "test", "quantity", "unit", "value", "std", "n", "sigma", "role"]
    assert {OUTLET, MASS_R, MASS_S, TILT} <= set(df.columns)
    assert df.loc[0, MASS_R] == 0.2 and df.loc[2, TILT] == 2.0
    assert df.loc[3, "role"] == "validate"


def test_dotted_path_and_alias_give_the_same_condition(tmp_path, raw):
    text = ("test,quantity,value,std,n,experiments.repose.sample.mass,mass_g\n"
            "repose,angle_of_repose,30,1,3,0.15,\n"
            "repose,angle_of_repose,31,1,3,,150\n")
    a, b = load_measurements(_write(tmp_path, text), raw)
    assert a.conditions == b.conditions == ((MASS_R, 0.15),)
    assert len(condition_sets([a, b])) == 1


def test_many_errors_in_one_message(tmp_path, raw):
    text = (
        "test,quantity,value,std,n,role,mass_g,outlet_diameter_mm,foo_mm\n"
        "reposee,angle_of_repose,30,1,3,,200,,\n"          # 2: unknown test
        "repose,sliding_angl,30,1,3,,,,\n"                 # 3: unknown quantity
        "sliding,sliding_angle,15,1,3,,,50,\n"             # 4: repose-only alias on a sliding row
        "repose,angle_of_repose,30,-0.5,3,,,,\n"           # 5: negative std
        "repose,angle_of_repose,30,1,,,,,\n"               # 6: missing n
        "sliding,sliding_angle,15,1,3,fit,,,\n"            # 7: bad role
        "repose,angle_of_repose,30,1,3,,,,7\n"             # 8: unknown condition column
        "repose,angle_of_repose,30,1,2.5,,,,\n"            # 9: non-integer n
        "repose,angle_of_repose,x,1,3,,,,\n"               # 10: value not a number
    )
    path = _write(tmp_path, text, "bad.csv")
    with pytest.raises(ConfigError) as err:
        load_measurements(path, raw)
    msg = str(err.value)
    assert "9 problem(s)" in msg
    assert f"{path}:2: column test:" in msg and "'reposee'" in msg and "did you mean 'repose'" in msg
    assert "allowed: analytic, draft, repose, sliding" in msg
    assert f"{path}:3: column quantity:" in msg and "'sliding_angl'" in msg and "angle_of_repose" in msg
    assert f"{path}:4: column outlet_diameter_mm:" in msg and "repose test only" in msg
    assert "conditions of sliding: mass_g, tilt_speed_deg_s, or any dotted setting of experiments.sliding" in msg
    assert f"{path}:5: column std: negative" in msg
    assert f"{path}:6: column n: missing" in msg
    assert f"{path}:7: column role: unknown role (got 'fit')" in msg and "calibrate, validate" in msg
    assert f"{path}:8: column foo_mm:" in msg and "unknown condition" in msg
    assert f"{path}:9: column n: must be a whole number" in msg
    assert f"{path}:10: column value: not a number" in msg
    for line in msg.splitlines()[1:]:
        assert line.startswith(f"  - {path}:")  # every problem names the file and line


def test_condition_values_and_paths_are_resolved_for_the_rows_test(tmp_path, raw):
    text = (
        "test,quantity,value,std,n,experiments.repose.sample.mas,experiments.repose.sample.mass,"
        "experiments.sliding.tilt.speed_deg_s,soil_soil.static_friction,materials.soil.density,mass_g,"
        "outlet_diameter_mm\n"
        "repose,angle_of_repose,30,1,3,0.1,,,,,,\n"        # 2: typo in the path
        "repose,angle_of_repose,30,1,3,,-0.2,,,,,\n"       # 3: value the schema rejects
        "repose,angle_of_repose,30,1,3,,,2,,,,\n"          # 4: another test's setting
        "repose,angle_of_repose,30,1,3,,,,0.5,,,\n"        # 5: a calibration parameter
        "repose,angle_of_repose,30,1,3,,,,,1300,,\n"       # 6: a shared setting
        "repose,angle_of_repose,30,1,3,,0.2,,,,200,\n"     # 7: the same setting twice
        "repose,angle_of_repose,30,1,3,,,,,,,120\n"        # 8: outlet wider than the funnel top
        "sliding,sliding_angle,15,1,3,,,2,,,abc,\n"        # 9: alias value not a number
    )
    with pytest.raises(ConfigError) as err:
        load_measurements(_write(tmp_path, text), raw)
    msg = str(err.value)
    assert ":2: column experiments.repose.sample.mas:" in msg and "did you mean 'mass'" in msg
    assert ":3: column experiments.repose.sample.mass:" in msg and "must be > 0" in msg
    assert ":4: column experiments.sliding.tilt.speed_deg_s:" in msg and "setting of the sliding test" in msg
    assert ":5: column soil_soil.static_friction:" in msg and "calibration parameter" in msg
    assert ":6: column materials.soil.density:" in msg and "shared setting" in msg
    assert ":7: column mass_g:" in msg and "experiments.repose.sample.mass" in msg
    assert ":8: column outlet_diameter_mm:" in msg and "0.12" in msg and "top_diameter" in msg
    assert ":9: column mass_g: not a number" in msg
    assert "8 problem(s)" in msg
    # each valid alone, rejected together: named as one problem of the row
    text = ("test,quantity,value,std,n,experiments.repose.measure.fit_lo,experiments.repose.measure.fit_hi\n"
            "repose,angle_of_repose,30,1,3,0.6,0.5\n")
    with pytest.raises(ConfigError, match=r":2: column experiments.repose.measure.fit_lo, "
                                          r"experiments.repose.measure.fit_hi: each condition is valid alone.*fit_lo"):
        load_measurements(_write(tmp_path, text, "pair.csv"), raw)


def test_aliases_are_checked_against_the_tests_settings(tmp_path, raw):
    aliases = condition_aliases()
    assert aliases["mass_g"].paths == {"repose": MASS_R, "sliding": MASS_S}
    assert aliases["outlet_diameter_mm"].paths["repose"] == OUTLET and aliases["outlet_diameter_mm"].factor == 1e-3
    assert aliases["tilt_speed_deg_s"].paths["sliding"] == TILT
    assert aliases_for("repose") == ["mass_g", "outlet_diameter_mm", "base_radius_mm"]  # fixed-base method
    assert aliases_for("sliding") == ["mass_g", "tilt_speed_deg_s"]
    help_text = alias_help()
    for alias in aliases:
        assert alias in help_text
    assert "[no such test registered]" not in help_text  # every alias's test exists (draft included)
    assert aliases_for("draft") == ["speed_kmh"]
    ok = load_measurements(_write(tmp_path, "test,quantity,value,std,n,base_radius_mm\n"
                                            "repose,angle_of_repose,30,1,3,40\n", "base.csv"), raw)
    assert ok[0].conditions == (("experiments.repose.base.radius", pytest.approx(0.04)),)
    text = ("test,quantity,value,std,n,base_radius_mm,speed_kmh\n"
            "sliding,sliding_angle,15,1,3,40,\n"
            "repose,angle_of_repose,30,1,3,,5\n")
    with pytest.raises(ConfigError) as err:
        load_measurements(_write(tmp_path, text), raw)
    msg = str(err.value)
    assert ":2: column base_radius_mm:" in msg
    assert ":3: column speed_kmh:" in msg and "condition of the draft test only" in msg


def test_header_problems(tmp_path, raw):
    with pytest.raises(ConfigError, match=r"missing required column\(s\): std, n"):
        load_measurements(_write(tmp_path, "test,quantity,value,mass_g\nrepose,angle_of_repose,30,200\n"), raw)
    with pytest.raises(ConfigError, match=r"'Value' -> 'value'"):
        load_measurements(_write(tmp_path, "test,quantity,Value,std,n\nrepose,angle_of_repose,30,1,3\n"), raw)
    with pytest.raises(ConfigError, match="the file is empty"):
        load_measurements(_write(tmp_path, ""), raw)
    with pytest.raises(ConfigError, match="the file is empty"):
        load_measurements(_write(tmp_path, "# only a comment\n\n"), raw)
    with pytest.raises(ConfigError, match="header but no measurements"):
        load_measurements(_write(tmp_path, "test,quantity,value,std,n\n"), raw)
    with pytest.raises(ConfigError, match="not found"):
        load_measurements(tmp_path / "nope.csv", raw)
    with pytest.raises(ConfigError, match="no section for this experiment"):
        load_measurements(_write(tmp_path, "test,quantity,value,std,n\nanalytic,response,1,1,1\n"), raw)


def test_round_trip(tmp_path, raw):
    rows = [
        {"test": "repose", "quantity": "angle_of_repose", "value": 32.123456789, "std": 1.0, "n": 4, "mass_g": 200,
         "outlet_diameter_mm": 40},
        {"test": "repose", "quantity": "angle_of_repose", "value": 30.5, "std": 0.7, "n": 4.0, "role": "validate",
         "mass_g": 100},
        {"test": "sliding", "quantity": "sliding_angle", "value": 15.25, "std": 0.3, "n": 5, TILT: 4.0},
        {"test": "sliding", "quantity": "sliding_angle", "value": 15.5, "std": 0.3, "n": 1},
    ]
    path = write_measurements(tmp_path / "synth.csv", rows, comment="synthetic: truth at the paper optimum")
    assert path.read_text().startswith("# synthetic")
    ms = load_measurements(path, raw, std_floor=0.1)
    assert [m.value for m in ms] == [32.123456789, 30.5, 15.25, 15.5]
    assert [m.role for m in ms] == ["calibrate", "validate", "calibrate", "calibrate"]
    assert ms[0].conditions == ((OUTLET, 0.04), (MASS_R, 0.2))
    assert ms[2].conditions == ((TILT, 4.0),) and ms[3].conditions == ()
    assert ms[3].sigma == 0.3 and ms[1].n == 4
    # Measurements themselves write back to the same measurements (dotted-path columns)
    again = load_measurements(write_measurements(tmp_path / "again.csv", ms), raw, std_floor=0.1)
    assert [(m.test, m.quantity, m.conditions, m.value, m.std, m.n, m.sigma, m.role) for m in again] == \
        [(m.test, m.quantity, m.conditions, m.value, m.std, m.n, m.sigma, m.role) for m in ms]
    with pytest.raises(ConfigError, match="missing std"):
        write_measurements(tmp_path / "x.csv", [{"test": "repose", "quantity": "angle_of_repose", "value": 1, "n": 1}])


def test_a_setting_column_sets_up_the_runs_without_being_a_condition(tmp_path, raw):
    # a settling time the lab chose per row: part of the DEM set-up (two set-ups), not a condition
    text = ("test,quantity,value,std,n,mass_g,setting:experiments.repose.settle.max_time\n"
            "repose,angle_of_repose,32.4,1.1,4,200,2.0\nrepose,angle_of_repose,31.0,1.0,3,200,4.0\n"
            "repose,angle_of_repose,30.0,1.0,3,100,\n")
    a, b, c = load_measurements(_write(tmp_path, text), raw)
    assert a.conditions == b.conditions == ((MASS_R, 0.2),) and c.settings == ()
    assert a.settings == (("experiments.repose.settle.max_time", 2.0),)
    assert a.key != b.key and a.overrides == ((MASS_R, 0.2), ("experiments.repose.settle.max_time", 2.0))
    assert len(condition_sets([a, b, c])) == 3
    frame = to_frame([a, b, c])
    assert list(frame["setting:experiments.repose.settle.max_time"][:2]) == [2.0, 4.0]
    again = load_measurements(write_measurements(tmp_path / "again.csv", [a, b, c]), raw)
    assert [(m.conditions, m.settings) for m in again] == [(m.conditions, m.settings) for m in (a, b, c)]
    bad = "test,quantity,value,std,n,setting:experiments.repose.settle.longest\nrepose,angle_of_repose,32,1,4,2\n"
    with pytest.raises(ConfigError, match=r"column setting:experiments.repose.settle.longest"):
        load_measurements(_write(tmp_path, bad, "bad.csv"), raw)
