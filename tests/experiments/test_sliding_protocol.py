"""The sliding test's two-speed tilt (issue 16, item 4): fast up to a precursor of the slide, back to a
saved state, slow through the crossing (experiments/sliding.py, docs/experiments.md "sliding").

Small DEM cases on the fast preset (20 g of soil, a few seconds each) check the mechanism: a saved
state continues exactly as the run it was taken from; the restore lies below the precursor by the
margin, before the crossing, and the angle is read inside the slow window; a margin too small for
the soil is caught and the run goes back further; a seed repeats exactly;
the single-speed tilt of before is still a config away; a fast tilt that never reaches the
precursor still reads slowly; bad values are refused with the key, the value and the allowed range.
"""

import copy
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from core.errors import ConfigError
from experiments import get_experiment
from experiments.config import load_config, resolve
from experiments.run import run_experiment
from experiments.setup import run_until_settled
from experiments.sliding import ramp_stairs

PAPER = "configs/paper.yaml"
SMALL = (("experiments.sliding.sample.mass", 0.02), ("experiments.sliding.vtk", False))
SINGLE = (("experiments.sliding.tilt.fast_speed_deg_s", None), ("experiments.sliding.tilt.acceleration_deg_s2", None))


def sliding(seed=1, sets=(), out=None):
    return run_experiment(PAPER, "sliding", "fast", SMALL + tuple(sets), seed, out)


@pytest.fixture(scope="module")
def two_speed(tmp_path_factory):
    out = tmp_path_factory.mktemp("two_speed")
    return sliding(1, (("experiments.sliding.movie", 0.05),), out), out


def test_a_saved_state_continues_exactly_as_the_run_it_was_taken_from():
    exp = get_experiment("sliding")
    cfg = resolve(load_config(PAPER), "sliding", "fast", SMALL, exp.Settings)
    sim = exp.build(cfg, 1, 1)
    run_until_settled(sim, cfg.settings.settle)
    saved = copy.deepcopy(sim)
    sim.run(0.05)
    saved.run(0.05)
    assert saved.step == sim.step and saved.time == sim.time
    for name in ("xb", "vb", "wb", "bq", "xs", "vs", "ws", "balive"):
        assert np.array_equal(getattr(saved, name), getattr(sim, name)), name
    for name, value in sim.neighbour_state().items():
        assert np.array_equal(saved.neighbour_state()[name], value), name


def test_the_restore_lies_below_the_precursor_and_the_angle_is_read_slowly(two_speed):
    res, _ = two_speed
    d = res.details
    t = get_experiment("sliding").Settings.model_fields["tilt"].default_factory()
    assert d["protocol"] == "two-speed" and d["restored"] is True
    assert math.isfinite(res.value) and res.warnings == []
    # the fast tilt passed the precursor, a quarter of the threshold, and was cut back by the margin
    assert d["precursor_m"] == pytest.approx(t.precursor_fraction * d["threshold_m"])
    assert d["precursor_deg"] is not None
    assert d["restored_to_deg"] < d["slow_from_deg"] <= d["precursor_deg"] - t.margin_deg + 1e-9
    # the discarded fast samples are the ones after the restore, up to the one above the precursor
    da, dd = np.asarray(d["discarded_plate_angle_deg"]), np.asarray(d["discarded_displacement_m"])
    assert da[0] > d["restored_to_deg"] and da[-1] == pytest.approx(d["precursor_deg"])
    assert dd[-1] > d["precursor_m"] and np.all(dd[:-1] <= d["precursor_m"])
    # everything before the restore stayed below the precursor: no motion started in the fast tilt
    a, s = np.asarray(d["plate_angle_deg"]), np.asarray(d["displacement_m"])
    k = d["restored_index"]
    assert a[k] == pytest.approx(d["restored_to_deg"]) and np.all(s[:k + 1] <= d["precursor_m"])
    assert np.all(np.diff(a) >= 0)
    # the crossing lies in the slow window, after the slow rate was reached
    lo, hi = d["bracket_deg"]
    assert d["slow_from_deg"] <= lo < res.value <= hi
    assert d["slow_precursor_deg"] > d["slow_from_deg"]
    assert a[-1] == pytest.approx(d["measurement"]["bracket_deg"][1] + 0.2, abs=0.11)  # stop_after_deg past it
    # the run's cost counts the discarded steps too
    dt = res.simulation["time_step_s"]
    assert res.simulation["steps"] == round(res.simulation["simulated_s"] / dt) + d["discarded_steps"]
    assert d["discarded_steps"] > 0 and d["checkpoints"] >= 2


def test_the_movie_forgets_the_discarded_frames(two_speed):
    res, out = two_speed
    times = [float(e.get("timestep")) for e in ET.parse(out / "movie" / "movie.pvd").getroot().iter("DataSet")]
    assert times == sorted(times) and times[-1] == pytest.approx(res.simulation["simulated_s"], abs=0.051)
    listed = {e.get("file") for e in ET.parse(out / "movie" / "movie.pvd").getroot().iter("DataSet")}
    assert {p.name for p in (out / "movie").glob("*.vtp")} == listed


def test_the_same_seed_gives_the_same_result(two_speed):
    again = sliding(1, (("experiments.sliding.movie", 0.05),))
    first = two_speed[0]
    assert again.value == first.value
    for key in ("plate_angle_deg", "displacement_m", "precursor_deg", "restored_to_deg", "discarded_steps"):
        assert np.array_equal(np.asarray(again.details[key]), np.asarray(first.details[key])), key
    assert again.simulation["steps"] == first.simulation["steps"]


def test_the_single_speed_tilt_is_a_config_away():
    res = sliding(1, SINGLE)
    d = res.details
    assert d["protocol"] == "single-speed" and d["restored"] is False and d["checkpoints"] == 0
    assert d["precursor_deg"] is None and d["slow_from_deg"] == 0.0 and d["discarded_steps"] == 0
    assert math.isfinite(res.value)
    # every sample at the one rate: omega * (t - t0) on a 0.1 deg grid (rounded to whole steps)
    a = np.asarray(d["plate_angle_deg"])
    dt = res.simulation["time_step_s"]
    assert np.allclose(np.diff(a), np.diff(a)[0], rtol=0, atol=1e-9)
    assert abs(np.diff(a)[0] - 0.1) <= 0.5 * 4.0 * dt  # the fast preset's 4 deg/s
    assert res.simulation["steps"] == round(res.simulation["simulated_s"] / dt)


def test_a_margin_too_small_goes_back_further_until_the_motion_starts_in_the_slow_tilt():
    res = sliding(1, (("experiments.sliding.tilt.margin_deg", 0.1),))
    d = res.details
    assert len(d["restores_deg"]) >= 2 and len(d["restore_notes"]) == len(d["restores_deg"]) - 1
    assert all("went back further" in n for n in d["restore_notes"])
    assert d["restores_deg"] == sorted(d["restores_deg"], reverse=True)  # each time further back
    assert d["restored_to_deg"] == d["restores_deg"][-1]
    # the attempt kept is one where the soil moved the precursor distance only in the slow tilt
    assert d["slow_precursor_deg"] > d["slow_from_deg"] and d["bracket_deg"][0] >= d["slow_from_deg"]
    assert math.isfinite(res.value) and not any("margin" in w or "precursor" in w for w in res.warnings)
    assert res.censored_above is None
    dt = res.simulation["time_step_s"]
    assert res.simulation["steps"] == round(res.simulation["simulated_s"] / dt) + d["discarded_steps"]


def test_a_fast_tilt_that_never_reaches_the_precursor_still_reads_slowly():
    res = sliding(1, (("experiments.sliding.tilt.max_angle_deg", 6.0),))
    d = res.details
    assert math.isnan(res.value) and any("never exceeds" in w for w in res.warnings)
    assert d["precursor_deg"] is None and d["restored"] is True
    assert d["slow_from_deg"] <= 6.0 - 2.5 + 1e-9  # tilt.margin_deg
    assert np.asarray(d["plate_angle_deg"])[-1] == pytest.approx(6.0, abs=1e-3)  # to within half a step
    # censored: the sliding angle lies above the largest angle reached (surrogate_cal.loop.censored)
    assert res.censored_above == pytest.approx(6.0, abs=1e-3) and res.to_dict()["censored_above"] == res.censored_above


@pytest.mark.parametrize("start_deg", [2.0, 12.0, 30.0])
def test_the_slow_down_never_lets_the_soil_bear_more_than_the_angle_where_the_slow_tilt_begins(start_deg):
    dt, g, reach = 6e-6, 9.81, 0.17
    stairs = ramp_stairs(40.0, 2.0, start_deg, 400.0, dt, g, reach)
    rates = np.array([v for v, _ in stairs])
    steps = np.array([n for _, n in stairs])
    assert rates[-1] == 2.0 and np.all(np.diff(rates) < 0) and np.allclose(-np.diff(rates), 0.1)
    turned = rates * steps * dt  # deg per stair
    remaining = np.cumsum(turned[::-1])[::-1]  # deg still to turn from the start of each stair
    angle = start_deg + np.concatenate([[0.0], np.cumsum(turned)[:-1]])
    decel = 0.1 / (steps * dt)  # deg/s2
    assert np.all(decel <= 400.0 * 1.001)
    excess = decel * reach * np.sin(np.radians(angle)) / g  # deg: the equivalent tilt the unloading adds
    assert np.all(excess <= remaining)
    # speeding up (and a null acceleration) is not limited by it
    up = ramp_stairs(0.0, 40.0, start_deg, 400.0, dt, g, reach)
    assert sum(n for _, n in up) * dt == pytest.approx(0.1, rel=0.02)
    assert ramp_stairs(40.0, 2.0, start_deg, None, dt, g, reach) == []


@pytest.mark.parametrize("key, value, words", [
    ("fast_speed_deg_s", 4.0, r"tilt.fast_speed_deg_s: must be above speed_deg_s = 4 \(got 4.0\); allowed: "
                              r"fast_speed_deg_s > speed_deg_s = 4 \(deg/s\), or null"),
    ("fast_speed_deg_s", -1.0, r"tilt.fast_speed_deg_s: must be > 0 \(got -1.0\)"),
    ("acceleration_deg_s2", 0.0, r"tilt.acceleration_deg_s2: must be > 0 \(got 0.0\)"),
    ("precursor_fraction", 1.0, r"tilt.precursor_fraction: must be < 1 \(got 1.0\)"),
    ("precursor_fraction", 0.0, r"tilt.precursor_fraction: must be > 0 \(got 0.0\)"),
    ("margin_deg", 0.0, r"tilt.margin_deg: must be > 0 \(got 0.0\)"),
    ("checkpoint_every_deg", -0.5, r"tilt.checkpoint_every_deg: must be > 0 \(got -0.5\)"),
    ("fast_speeed_deg_s", 30.0, r"fast_speeed_deg_s"),
])
def test_bad_tilt_values_are_refused_with_key_value_and_range(key, value, words):
    with pytest.raises(ConfigError, match=words):
        resolve(load_config(PAPER), "sliding", "fast", ((f"experiments.sliding.tilt.{key}", value),),
                get_experiment("sliding").Settings)


def test_the_defaults_are_the_two_speed_tilt_and_paper_yaml_spells_them_out():
    raw = load_config(PAPER)
    tilt = raw["experiments"]["sliding"]["tilt"]
    for key in ("fast_speed_deg_s", "acceleration_deg_s2", "precursor_fraction", "margin_deg", "checkpoint_every_deg"):
        assert key in tilt, key
    cfg = resolve(raw, "sliding", "paper", (), get_experiment("sliding").Settings)
    defaults = get_experiment("sliding").Settings.model_fields["tilt"].default_factory()
    assert cfg.settings.tilt.model_dump() == {**defaults.model_dump(), "speed_deg_s": 2.0}
