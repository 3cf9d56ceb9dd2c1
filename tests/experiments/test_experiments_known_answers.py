"""The virtual tests' procedures on cases with a known answer, run through the real experiments.

- Sliding: one rigid, flat block (3 x 3 touching spheres, one clump) on the tilting plate slides
  at atan(mu_s) of the block-plate pair; the experiment must read that within 1 deg.
- Repose: the measurement itself is checked on synthetic cones in test_measure_repose.py; here the
  experiment's pile read-out is checked for consistency with its own outputs.
"""

import math

import numpy as np
import pytest

from experiments.config import load_config, set_value
from experiments.run import run_experiment

BLOCK = [[x, y, 0.0, 0.003] for x in (-0.006, 0.0, 0.006) for y in (-0.006, 0.0, 0.006)]


def block_config(mu: float) -> dict:
    raw = load_config("configs/paper.yaml")
    set_value(raw, "templates.block", {"spheres": BLOCK})
    set_value(raw, "soil.mixture", {"block": 1.0})
    set_value(raw, "materials.soil.shear_modulus", 1.0e6)  # slow sliding: softness does not matter
    set_value(raw, "soil_steel.static_friction", mu)
    for key, value in {
        "sample": {"mass": None, "count": 1, "random_orientation": False},
        "deposit": {"size": [0.03, 0.03], "bottom_height": 0.0, "height": 0.0235, "rate": None},
        "settle": {"ke_per_particle": 1e-12, "check_interval": 0.05, "min_time": 0.1, "max_time": 1.0},
        "tilt": {"speed_deg_s": 1.0, "max_angle_deg": 40.0},
        "measure": {"threshold": 0.002, "sample_every_deg": 0.05, "stop_after_deg": 0.3},
        "vtk": False,
    }.items():
        set_value(raw, f"experiments.sliding.{key}", value)
    return raw


@pytest.mark.parametrize("mu", [0.3, 0.5])
def test_rigid_block_slides_at_atan_mu(mu, tmp_path):
    res = run_experiment(block_config(mu), "sliding", preset="paper", seed=3, out=tmp_path)
    expected = math.degrees(math.atan(mu))
    assert res.details["n_particles"] == 1
    assert res.value == pytest.approx(expected, abs=1.0), (res.value, expected)
    # it reads the crossing *after* the onset (the block must first move 2 mm), but not much after
    assert res.value >= expected - 0.05
    # before the onset the block does not creep: displacement ~0 up to 1 deg below atan(mu)
    a = np.asarray(res.details["plate_angle_deg"])
    d = np.asarray(res.details["displacement_m"])
    assert np.all(np.abs(d[a < expected - 1.0]) < 1e-4)
    assert (tmp_path / "sliding_slip.png").stat().st_size > 1000
    assert (tmp_path / "sliding_series.csv").exists() and (tmp_path / "result.json").exists()


def test_the_two_speed_tilt_reads_the_block_as_the_single_speed_tilt_does():
    """A rigid block is the slowest Coulomb onset: tilted at 40 deg/s it passes the 0.5 mm precursor
    about 3.3 deg past atan(mu), more than the 2.5 deg margin. The slow tilt then sees the block move
    before its rate was reached, goes back a second margin and reads the single-speed angle."""
    two = run_experiment(block_config(0.3), "sliding", preset="paper", seed=3)
    raw = block_config(0.3)
    set_value(raw, "experiments.sliding.tilt.fast_speed_deg_s", None)
    set_value(raw, "experiments.sliding.tilt.acceleration_deg_s2", None)
    one = run_experiment(raw, "sliding", preset="paper", seed=3)
    assert one.details["protocol"] == "single-speed" and two.details["protocol"] == "two-speed"
    assert len(two.details["restores_deg"]) == 2 and "went back further" in two.details["restore_notes"][0]
    assert two.details["slow_precursor_deg"] > two.details["slow_from_deg"]
    assert two.value == pytest.approx(one.value, abs=0.05)
    assert two.simulation["steps"] < 0.5 * one.simulation["steps"]


def test_a_plate_tilting_about_its_centre_line_reads_the_block_at_atan_mu():
    # the tilt axis across the plate's middle instead of its lower edge: the block (deposited at the
    # centre, on the axis) still starts to slide at atan(mu); off the plate is refused by name
    raw = block_config(0.4)
    set_value(raw, "experiments.sliding.tilt.hinge_x", 0.0)
    res = run_experiment(raw, "sliding", preset="paper", seed=3)
    expected = math.degrees(math.atan(0.4))
    assert expected - 0.05 <= res.value <= expected + 1.0, (res.value, expected)
    from core.errors import ConfigError

    set_value(raw, "experiments.sliding.tilt.hinge_x", 0.3)
    with pytest.raises(ConfigError, match=r"experiments.sliding.tilt.hinge_x: 0.3 m is off the plate"):
        run_experiment(raw, "sliding", preset="paper", seed=3)
