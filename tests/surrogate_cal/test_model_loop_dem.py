"""The model-vs-measurement loop on DEM data (fast preset): the acceptance data sets of
tests/data, each made by `surrogate-cal synth` from the truth file beside it.

On configs/loop.yaml (repose at 200 and 300 g, sliding at 20 and 40 g) unless said:

1. hidden particle-particle cohesion (dem_cohesion.csv, 5 readings a row). On the data synthesised
   2026-12-18 (engine dfb2c23) the data cannot decide, and the tool says so: the friction-only fit
   has chi2/dof 2.60 (9.9 on 3.81 effective dof, p 0.035, soil_soil.static_friction on its upper
   bound 0.7), cohesion is ranked first and its refit fits (chi2/dof 0.74, p 0.55, AIC 13.9 -> 8.0,
   k 4.19e4 [3.03e4, 5.36e4]: the truth 3e4 sits 2.0 standard errors below, just outside), but
   its evidence beyond what friction absorbs is z = 2.95 < 3, so the verdict is "the data cannot
   decide" and names the rows to measure more. That was with the libraries of 2026-12-18; with those
   of 2026-12-20 (numpy 2.4.6, scipy 1.17.1, scikit-learn 1.9.1; the DEM runs are identical, the
   surrogate fits are not) the same data give friction-only 2.94 (p 0.019), cohesion z 3.16,
   dAIC -8.0, refit 0.66 (p 0.61), k 2.83e4 [1.74e4, 3.91e4], and the verdict "cohesion". The case
   sits on the verdict's threshold; the test accepts either verdict about cohesion, nothing else.
   The 200 g row is the cause: its five readings (DEM seeds 11-15) scatter 5.6 deg (30.9 to 43.8).
   That scatter is the test's, not the engine's: 16 more seeds (100-115) at the truth read
   36.5 +- 6.1 deg on the engine before 2026-12-18 (f79fcb1) and 38.6 +- 2.9 on this one (300 g:
   48.4 +- 2.9 and 47.3 +- 3.0). The data of 2026-12-17 (same seeds, the old engine's random
   stream) happened to scatter 2.1 deg there and gave friction-only 7.24 and the verdict
   "cohesion". `.ci/run` runs this case end to end (diagnose the shipped data, add the effect);
   that synth reproduces the shipped file is its own test (20 more DEM runs).
1b. the same truth with 10 readings a row (dem_cohesion_10.csv, DEM seeds 11-20), as the verdict
   above advises: the data decide. Measured: friction-only chi2/dof 5.49 (19.6 on 3.57 effective
   dof, p 2.2e-4; the 300 g heap above everything friction reaches), cohesion first (z 3.93,
   dAIC -13.4; adhesion z -3.92), with it chi2/dof 0.79 (p 0.52), k 3.02e4 [2.20e4, 3.85e4].
   Measured 2026-12-20 (signatures on their own seeds, the libraries of that day): friction-only
   6.46 (23.1 on 3.57, p 3.8e-5), cohesion z 4.42, dAIC -17.6; with it 0.41 (p 0.78), k 3.93e4,
   posterior 95 % 9.2e3 .. 4.27e4 (linearised 3.44e4 .. 4.41e4, which misses the truth).
   It starts from the store of case 1 (the design runs do not depend on the data): about 80
   new DEM runs.
2. hidden particle-65Mn adhesion, `surrogate-cal demo` (configs/demo.yaml, demo_adhesion.csv: the
   lean loop, 124 DEM runs): adhesion ranked first, the refit with it consistent with the data
   (p >= 0.05; measured 2026-12-18: chi2 2.76 on 3.6 effective degrees of freedom, p 0.55, against
   83.1 per dof without it), the truth k in its interval (measured 2.08e4, 95 % 1.21e4-2.94e4;
   truth 2.5e4). Measured 2026-12-20 (fresh clone, 156 DEM runs, 7.8 min): 70.2 per dof without
   it, adhesion z 16.0, with it 0.97 (p 0.42), k 2.08e4, posterior 95 % 1.74e4-3.54e4. Since
   2026-12-21 cohesion_all (one k on every contact) is a candidate whose pattern on these four rows
   is parallel to adhesion's (cosine 1.00): both are refitted, cohesion_all has the lower AIC and
   is added, and the verdict says the data cannot tell the two apart; the test asks for adhesion
   or one the data cannot tell from it, adhesion refitted, its posterior holding the truth.
   dem_adhesion.csv is the same truth on loop.yaml.
3. no hidden effect (dem_none.csv): no candidate effect is needed (measured 2026-12-18: chi2/dof
   0.45, p 0.76, best adhesion z 0.81; 2026-12-20 with all five candidates: chi2/dof 0.89, p 0.46,
   best cohesion z 1.19, 188 DEM runs, 24 min; 2026-12-21 with six: the same, cohesion_all z 1.16).

Slow (minutes of DEM each): `python -m pytest -m slow tests/surrogate_cal/test_model_loop_dem.py`.
"""

import json
import os
import shutil

import numpy as np
import pandas as pd
import pytest

from surrogate_cal.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DATA = os.path.join(ROOT, "tests", "data")
LOOP = os.path.join(ROOT, "configs", "loop.yaml")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def cohesion_out(tmp_path_factory):
    """One output folder (and results store) for the hidden-cohesion cases of this module."""
    return tmp_path_factory.mktemp("cohesion") / "d"


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def assert_same_measurements(a, b):
    """synth is reproducible: the file it writes now equals the shipped one."""
    x, y = pd.read_csv(a, comment="#"), pd.read_csv(b, comment="#")
    assert list(x.columns) == list(y.columns) and len(x) == len(y)
    np.testing.assert_allclose(x["value"], y["value"], rtol=1e-9)
    np.testing.assert_allclose(x["std"], y["std"], rtol=1e-9)


def test_dem_synth_reproduces_the_shipped_cohesion_data(tmp_path, capsys):
    meas = tmp_path / "cohesion.csv"
    run_json(capsys, ["synth", LOOP, "--truth", os.path.join(DATA, "truth_dem_cohesion.yaml"),
                      "--out", str(meas), "--json"])
    assert_same_measurements(meas, os.path.join(DATA, "dem_cohesion.csv"))


def test_dem_hidden_cohesion_end_to_end(cohesion_out, capsys):
    meas = os.path.join(DATA, "dem_cohesion.csv")
    out = cohesion_out
    d = run_json(capsys, ["diagnose", LOOP, "--measurements", meas, "--out", str(out), "--json"])
    # friction-only: a poor fit, friction on its bound. Measured 2026-12-20 with the bootstrap reference
    # (surrogate_cal.loop.goodness): chi2 11.17 over dof 2.74, p 0.0054; with the reference before it (the
    # whole surrogate band counted as unabsorbed noise, the bounded friction dropped) dof 3.81, p 0.019,
    # which the 1 % test accepted
    assert d["p_value"] < 0.05
    assert any(s.startswith("soil_soil.static_friction = 0.7 sits on the upper bound")
               for s in d["failure_signs"]["at_bound"])
    # cohesion ranked first and confirmed by its refit. Its z sits on the verdict's threshold (2.95 in
    # one environment, 3.16 in another: the surrogate fits move with the library versions), so the
    # verdict is "cohesion" or "the data cannot decide whether cohesion is missing"; either names
    # cohesion, nothing else may be claimed
    assert d["effects"][0]["name"] == "cohesion"
    if d["effects"][0]["z"] >= 3:
        assert d["winner"] == "cohesion" and not d["undecided"]
        assert d["verdict"][0].startswith("Missing effect: cohesion")
    else:
        assert d["winner"] is None and d["undecided"]
        assert d["verdict"][0].startswith("The data cannot decide whether cohesion is missing")
    conf = d["confirmed"][0]
    assert conf["name"] == "cohesion" and conf["chi2_per_dof"] <= 2 and conf["p_value"] >= 0.05
    assert conf["aic"] < d["model"]["chi2"] + 2 * d["model"]["n_parameters"]
    # the truth in the posterior's 95 % interval (measured 2026-12-20: k 3.64e3 .. 4.64e4, median
    # 3.07e4; soil-soil friction 0.32 .. 0.68, truth 0.65). The linearised interval had missed it
    # (1.74e4 .. 3.91e4 contains it now; 3.03e4 .. 5.36e4 with the libraries of 2026-12-18 did not)
    k = conf["posterior"]["soil_soil.cohesion"]
    assert k["low95"] <= 3.0e4 <= k["high95"]
    # the user adds it anyway with --add-effect: every run is in the store already; the error fell
    r = run_json(capsys, ["run", LOOP, "--measurements", meas, "--add-effect", "cohesion",
                          "--out", str(out), "--json"])
    assert r["chi2_per_dof"] <= 2 and r["effects"] == ["cohesion"]
    assert (out / "model.html").exists() and (out / "model_versions.png").exists()


def assert_found_or_one_the_data_cannot_tell_from_it(d, truth):
    """Since 2026-12-20 every applicable effect is a candidate: on two heaps and two plates
    jkr_cohesion and size_spread can have patterns nearly parallel to cohesion's (cosine 0.98-0.99
    beyond the friction parameters), and since 2026-12-21 cohesion_all (one k on every contact) can
    be parallel to either cohesion or adhesion. The effect added is then the truth or one the verdict
    says the data cannot tell from it, with the truth among those; the refit of the one added fits.
    Returns the truth's refit, if it was refitted."""
    group = d["cannot_tell_apart"] or [d["effects"][0]["name"]]
    assert d["winner"] in group and truth in group and not d["undecided"]
    if d["winner"] != truth:
        assert any(t.startswith("The data cannot tell") and truth in t for t in d["verdict"])
    conf = next(c for c in d["confirmed"] if c["name"] == d["winner"])
    assert conf["chi2_per_dof"] <= 2 and conf["p_value"] >= 0.05
    return next((c for c in d["confirmed"] if c["name"] == truth), None)


def test_dem_hidden_cohesion_ten_readings_decide(cohesion_out, tmp_path, capsys):
    meas = os.path.join(DATA, "dem_cohesion_10.csv")
    out = tmp_path / "d10"
    out.mkdir()
    if (cohesion_out / "results.sqlite").exists():  # the design runs of case 1, if it ran first
        shutil.copy(cohesion_out / "results.sqlite", out / "results.sqlite")
    d = run_json(capsys, ["diagnose", LOOP, "--measurements", meas, "--out", str(out), "--json"])
    assert d["p_value"] < 0.01  # the friction-only model fails
    # measured 2026-12-20, evening, with all five candidates: jkr_cohesion, size_spread and cohesion
    # all at z 4.78 (two rows of freedom beyond the parameters: three patterns on one line); the top
    # two refitted, jkr_cohesion 0.21 (p 0.92) against size_spread 7.57, so jkr_cohesion was added
    # and the verdict names the three as ones the data cannot tell apart. With cohesion and adhesion
    # only (2026-12-20, afternoon): cohesion z 4.78, refit 0.67 (p 0.60)
    conf = assert_found_or_one_the_data_cannot_tell_from_it(d, "cohesion")
    # the truth in the posterior's 95 % interval when cohesion is refitted (measured 2026-12-20:
    # 9.2e3 .. 4.27e4, median 3.49e4), not in the linearised one (3.44e4 .. 4.41e4): the refit's
    # solution (soil-soil friction 0.39, k 3.93e4) lies on a valley where friction trades against
    # cohesion, which passes through the truth (0.65, 3e4); the linearisation sees only its width
    if conf is not None:
        k = conf["posterior"]["soil_soil.cohesion"]
        assert k["low95"] <= 3.0e4 <= k["high95"]  # the truth


def test_dem_hidden_adhesion_demo(tmp_path, capsys):
    # measured 2026-12-21 with six candidates: adhesion z 17.50 ranked first, cohesion_all z 17.34
    # (cosine 1.00 on two heaps and two plates: friction absorbs its heap part); both refitted,
    # cohesion_all 1.37 (p 0.25, AIC 10.1, k at the top of its range) against adhesion 1.58 (p 0.20,
    # AIC 11.4), so cohesion_all was added and the verdict says the data cannot tell the two apart
    # (one more 300 g heap: z 1.38; about 5 for z 3). With five candidates: adhesion added.
    d = run_json(capsys, ["demo", "--out", str(tmp_path / "demo"), "--json"])
    assert d["effects"][0]["name"] in ("adhesion", "cohesion_all")
    conf = assert_found_or_one_the_data_cannot_tell_from_it(d, "adhesion")
    assert conf is not None  # adhesion refitted
    assert conf["p_value"] >= 0.05 and conf["chi2_per_dof"] < d["chi2_per_dof"] / 5
    k = conf["posterior"]["soil_steel.cohesion"]
    assert k["low95"] <= 2.5e4 <= k["high95"]  # the truth, in the posterior's 95 % interval
    assert (tmp_path / "demo" / "model.html").exists()


def test_dem_no_hidden_effect(tmp_path, capsys):
    d = run_json(capsys, ["diagnose", LOOP, "--measurements", os.path.join(DATA, "dem_none.csv"),
                          "--out", str(tmp_path / "d"), "--json"])
    assert d["chi2_per_dof"] < 2.5 and not d["needed"] and d["winner"] is None
    assert any("No candidate effect is needed" in t for t in d["verdict"])
