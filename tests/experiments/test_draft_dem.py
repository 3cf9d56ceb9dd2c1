"""The draft test on small DEM cases: no force before the tool meets the soil, a run repeats
exactly for a seed (from the saved bed, whether it was just made or reused), the draft rises with
the speed, the outputs are written; and (slow) the known answer: passive earth pressure on a wide
blade. The tiny bin (tests/data/draft_tiny.yaml, 350 mm long: its comment says why) takes about a
minute and a half for its three runs here (beside another DEM job)."""

from pathlib import Path

import numpy as np
import pytest

from experiments.earth_pressure import coulomb_kp, rankine_kp
from experiments.run import run_experiment

DATA = Path(__file__).resolve().parents[1] / "data"
TINY = str(DATA / "draft_tiny.yaml")
BLADE = str(DATA / "draft_blade.yaml")


def _draft(config, tmp, out=None, **sets):
    over = [("experiments.draft.bed_cache", str(tmp / "beds"))]
    over += [(f"experiments.draft.{k}", v) for k, v in sets.items()]
    return run_experiment(config, "draft", None, tuple(over), 1, out)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("draft")
    first = _draft(TINY, tmp, tmp / "out")
    again = _draft(TINY, tmp)
    fast = _draft(TINY, tmp, speed_kmh=10.0)
    return first, again, fast, tmp


def test_no_force_before_the_tool_meets_the_soil(tiny):
    first = tiny[0]
    d = first.details
    t, fx, fz = (np.asarray(d[k]) for k in ("time_s", "force_x_N", "force_z_N"))
    v = d["speed_m_s"]
    # the tip starts pit_gap = 30 mm from the soil face; grains slumping from the face reach less
    # than a grain diameter (10 mm) towards it
    before = t < 0.05 + (0.03 - 0.01) / v
    assert before.sum() >= 5
    assert np.all(fx[before] == 0.0) and np.all(fz[before] == 0.0)
    assert np.any(fx[~before] != 0.0)
    assert first.value > 0 and first.value == pytest.approx(d["draft_N"])
    assert first.value > 3 * d["draft_sem_N"]


def test_a_run_repeats_exactly_from_the_saved_bed(tiny):
    first, again = tiny[:2]
    assert not first.details["bed_reused"] and again.details["bed_reused"]
    assert first.details["bed_file"] == again.details["bed_file"]
    assert again.value == first.value
    assert np.array_equal(np.asarray(again.details["force_x_N"]), np.asarray(first.details["force_x_N"]))


def test_draft_rises_with_speed(tiny):
    slow, _, fast = tiny[:3]
    assert fast.details["bed_reused"]
    err = np.hypot(slow.details["draft_sem_N"], fast.details["draft_sem_N"])
    assert fast.value > slow.value + 2 * err, (slow.value, fast.value, err)


def test_outputs_and_furrow(tiny):
    first = tiny[0]
    for key in ("force_png", "views_png", "furrow_png", "series_csv", "result_json"):
        assert Path(first.files[key]).stat().st_size > 0, key
    f = first.details["furrow"]
    # a 20 mm opener 20 mm deep leaves a furrow: lower than the bed, wider than nothing, no deeper than the tool
    assert 0.0 < f["depth_m"] <= 0.02 + 0.01
    assert f["width_m"] > 0.0


def test_validation_table_per_speed(tiny, capsys, monkeypatch):
    """`surrogate-cal validate`: draft rows of a measurements CSV (condition speed_kmh) run at the
    config's parameters; the table gives the relative error per speed. The "field" values here are
    made up for the test (the paper's are not in our copy)."""
    import json

    from surrogate_cal.cli import main

    slow, _, fast, tmp = tiny
    monkeypatch.setenv("SURROGATE_CAL_CACHE", str(tmp))  # the fixture's bed folder, tmp / "beds"
    csv = tmp / "field.csv"
    csv.write_text("test,speed_kmh,quantity,value,std,n\n"
                   "draft,2,draft_force,3.0,0.5,3\n"
                   "draft,10,draft_force,10.0,1.0,3\n")
    rc = main(["validate", TINY, "--measurements", str(csv), "--test", "draft", "--out", str(tmp / "val"),
               "--workers", "1", "--json"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    rows = {r["conditions"]["experiments.draft.speed_kmh"]: r for r in res["rows"]}
    assert rows[2.0]["simulated_mean"] == pytest.approx(slow.value)  # the same run as the fixture's
    assert rows[10.0]["simulated_mean"] == pytest.approx(fast.value)
    assert rows[2.0]["relative_error"] == pytest.approx((slow.value - 3.0) / 3.0)
    for name in ("validation.html", "validation.csv", "validation.png"):
        assert (tmp / "val" / name).stat().st_size > 0


@pytest.mark.slow
def test_passive_earth_pressure_on_a_wide_blade(tmp_path):
    """A 40 mm wide vertical blade, spanning the bin between frictionless walls, pushed at 0.14 m/s
    through a 120 mm bed of 4 mm spheres at 30 and 60 mm depth. Passive earth pressure theory: the
    horizontal force F = 0.5 gamma d^2 Kp w, with Kp between Rankine's (smooth wall) and Coulomb's
    (wall friction delta = atan 0.31 = 17 deg) for the soil's friction angle. Band (stated): the
    effective Kp = 2 F / (gamma d^2 w) between Rankine at phi = 20 deg (2.0) and Coulomb at
    phi = 40 deg (10.0) at both depths, and the force growing faster than the depth (F(60 mm) >
    2 F(30 mm); theory: 4x). Measured (one seed per depth, one depth of travel): 0.76 / 4.58 N
    (Kp 6.1 / 9.2) in a 90 mm bed, 0.39 / 4.47 N (Kp 3.1 / 8.9) in this 120 mm bed: the d^2 law's
    exponent (2.6, 3.5) is not pinned down by one seed and a short window; the band on Kp held in
    all four runs."""
    # the force right after passive failure is mobilised (0.5-1.5 depths of travel past the soil
    # face); later the heap pushed ahead surcharges the wedge and the force keeps rising
    runs = {d: _draft(BLADE, tmp_path, depth=d, entry_length=0.5 * d, window_length=d) for d in (0.03, 0.06)}
    gamma = runs[0.03].details["bed"]["bulk_density_kg_m3"] * 9.81
    w = runs[0.03].details["tool_width_m"]
    kp = {d: 2 * r.value / (gamma * d * d * w) for d, r in runs.items()}
    ratio = runs[0.06].value / runs[0.03].value
    print(f"blade: F = {runs[0.03].value:.3g} N at 30 mm, {runs[0.06].value:.3g} N at 60 mm; ratio {ratio:.2f} "
          f"(exponent {np.log(ratio) / np.log(2.0):.2f}); effective Kp {kp[0.03]:.2f}, {kp[0.06]:.2f}")
    assert ratio > 2.0
    lo, hi = rankine_kp(20.0), coulomb_kp(40.0, 17.2)
    for d, k in kp.items():
        assert lo <= k <= hi, (d, k, lo, hi)


def test_the_pass_has_its_own_overlap_limit():
    """experiments.draft.max_overlap_fraction sets the pass's limit; unset, the pass keeps safety's."""
    from experiments.config import load_config, resolve
    from experiments.draft import Draft, build_pass, tool_mesh

    bed = {"template": np.zeros(1, dtype=np.int64), "x": np.array([[0.2, 0.0, 0.01]]),
           "q": np.array([[1.0, 0.0, 0.0, 0.0]]), "v": np.zeros((1, 3)), "w": np.zeros((1, 3))}
    for sets, want in (((), 0.25), ((("experiments.draft.max_overlap_fraction", 0.4),), 0.4)):
        cfg = resolve(load_config(TINY), "draft", None, sets, Draft.Settings)
        sim, _ = build_pass(cfg, 1, bed, tool_mesh(cfg.settings.tool, TINY))
        assert sim.safety.max_overlap_fraction == want
