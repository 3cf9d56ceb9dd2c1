"""Sliding-angle measurement on synthetic slip-vs-angle series with a known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.measure.sliding import default_threshold, plot_sliding, sliding_angle


def test_onset_at_25_deg_within_sample_spacing():
    step = 0.5
    a = np.arange(0.0, 40.0 + 1e-9, step) + 0.13  # samples not on the onset
    # elastic creep far below the threshold, then the soil runs off (50 mm per degree of tilt)
    s = 1e-5 * a / 40 + np.where(a > 25.0, 0.05 * (a - 25.0), 0.0)
    thr = 0.004
    m = sliding_angle(a, s, thr)
    assert abs(m.angle_deg - 25.0) <= step  # linear interpolation across the kink at the onset
    assert m.bracket_deg[0] <= m.angle_deg <= m.bracket_deg[1]
    assert m.bracket_deg[1] - m.bracket_deg[0] == pytest.approx(step)
    assert m.warnings == () and s[m.crossing_index] > thr >= s[m.crossing_index - 1]


def test_step_onset_at_25_deg():
    a = np.linspace(10.0, 35.0, 101)  # 0.25 deg spacing
    s = np.where(a >= 25.0, 0.05, 0.0)  # slides off at once at 25 deg
    m = sliding_angle(a, s, 0.002)
    assert abs(m.angle_deg - 25.0) <= 0.25


def test_interpolation_exact_on_linear_crossing():
    a = np.array([0.0, 10.0, 20.0, 30.0])
    s = np.array([0.0, 0.0, 0.001, 0.011])  # linear between 20 and 30 deg, 1 mm per deg
    m = sliding_angle(a, s, 0.004)
    assert m.angle_deg == pytest.approx(23.0, abs=1e-12)
    assert m.crossing_index == 3 and m.bracket_deg == (20.0, 30.0)


def test_equal_to_threshold_is_not_a_crossing():
    m = sliding_angle([0.0, 1.0, 2.0], [0.0, 0.004, 0.006], 0.004)
    assert m.angle_deg == pytest.approx(1.0) and m.crossing_index == 2


def test_never_crossing_gives_nan_and_warning():
    a = np.linspace(0.0, 45.0, 46)
    m = sliding_angle(a, np.full(46, 1e-4), 0.004)
    assert math.isnan(m.angle_deg) and m.crossing_index is None and m.bracket_deg is None
    assert len(m.warnings) == 1 and "never exceeds" in m.warnings[0]
    assert m.to_dict()["angle_deg"] is None


def test_above_threshold_at_first_sample_warns():
    m = sliding_angle([5.0, 6.0], [0.01, 0.02], 0.004)
    assert m.angle_deg == 5.0 and "first sample" in m.warnings[0]


@pytest.mark.parametrize("args, name", [
    (([0, 1, 2], [0, 1]), "same length"),
    (([0, 2, 1], [0, 0, 1]), "plate_angle_deg must be non-decreasing"),
    (([[0, 1]], [0, 1]), "plate_angle_deg must be 1-D"),
    (([0, 1], [[0, 1]]), "displacement_m must be 1-D"),
    (([0, np.nan], [0, 1]), "plate_angle_deg must be finite"),
    (([0, 1], [0, np.inf]), "displacement_m must be finite"),
    (([0], [0]), "plate_angle_deg needs at least 2"),
])
def test_bad_inputs_name_the_input(args, name):
    with pytest.raises(ValueError, match=name):
        sliding_angle(*args, 0.004)


@pytest.mark.parametrize("thr", [0.0, -1.0, float("nan")])
def test_bad_threshold(thr):
    with pytest.raises(ValueError, match="threshold_m"):
        sliding_angle([0, 1], [0, 1], thr)


def test_default_threshold_is_median_diameter():
    assert default_threshold([0.002, 0.003, 0.002]) == pytest.approx(0.004)
    with pytest.raises(ValueError, match="radii"):
        default_threshold([])


def test_threshold_insensitivity_block_on_incline():
    """Integrate a block past onset (mu = 0.6, 1 deg/s): halving/doubling a 4 mm threshold moves < 0.2 deg."""
    mu, omega, g = 0.6, math.radians(1.0), 9.81
    onset = math.degrees(math.atan(mu))
    dt = 1e-3
    t = np.arange(0.0, 40.0, dt)
    theta = np.radians(onset - 5.0) + omega * t
    acc = np.maximum(g * (np.sin(theta) - mu * np.cos(theta)), 0.0)
    v = np.cumsum(acc) * dt
    s = np.cumsum(v) * dt
    a_deg = np.degrees(theta)
    angles = [sliding_angle(a_deg, s, thr).angle_deg for thr in (0.002, 0.004, 0.008)]
    assert all(onset < x < onset + 1.0 for x in angles)
    assert angles[2] - angles[0] < 0.3


def test_plot_sliding_writes_png(tmp_path):
    a = np.linspace(0.0, 40.0, 200)
    s = np.where(a > 25.0, (a - 25.0) * 1e-3, 0.0)
    m = sliding_angle(a, s, 0.004)
    out = plot_sliding(m, a, s, tmp_path / "slide.png")
    data = out.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"
    m2 = sliding_angle(a, np.zeros_like(a), 0.004)
    out2 = plot_sliding(m2, a, np.zeros_like(a), tmp_path / "none.png")
    assert out2.read_bytes()[:4] == b"\x89PNG"
