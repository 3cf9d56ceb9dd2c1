"""The draft test's measurement procedures and set-up on cases with known answers (no DEM runs):
steady-window statistics of a force record, the furrow read off a surface profile, the tool from
an STL file, and which settings the saved bed depends on."""

import math

import numpy as np
import pytest

from core.errors import ConfigError, MeasurementError
from dem.walls.stl import write_stl
from experiments.config import load_config, resolve
from experiments.draft import DraftSettings, DraftTool, bed_key, pass_plan, tool_mesh
from experiments.measure.draft import furrow, steady_force, surface_profile
from experiments.opener import OpenerGeometry, opener_mesh
from experiments.conditions import resolve_alias

PAPER = "configs/paper.yaml"


def test_steady_force_mean_fluctuation_and_window():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 1.0, 0.001)
    draft = np.where(t < 0.3, 40.0 * t / 0.3, 40.0) + rng.normal(0.0, 2.0, t.size)  # build-up, then 40 N
    fz = np.where(t < 0.3, 0.0, -5.0) + rng.normal(0.0, 1.0, t.size)
    m = steady_force(t, -draft, fz, (0.4, 1.0))
    n = int(((t >= 0.4) & (t <= 1.0)).sum())
    assert m.n_samples == n
    assert m.draft_N == pytest.approx(40.0, abs=4 * 2.0 / math.sqrt(n))
    assert m.vertical_N == pytest.approx(-5.0, abs=4 * 1.0 / math.sqrt(n))
    assert m.draft_sd_N == pytest.approx(2.0, rel=0.1)
    assert 0.5 * 2.0 / math.sqrt(n) < m.draft_sem_N < 3 * 2.0 / math.sqrt(n)  # white noise: close to sd/sqrt(n)
    assert not m.warnings
    # a window over the build-up is flagged as not steady
    ramp = steady_force(t, -draft, fz, (0.0, 0.3))
    assert ramp.warnings and "not have reached a steady state" in ramp.warnings[0]
    with pytest.raises(MeasurementError, match="steady window"):
        steady_force(t, -draft, fz, (0.5, 0.5015))


def test_batch_means_see_correlated_noise():
    """Slowly varying (correlated) fluctuation: the batch-means error is far above sd / sqrt(n)."""
    t = np.arange(0.0, 1.0, 0.001)
    fx = -(30.0 + 5.0 * np.sin(2 * math.pi * 3.0 * t + 0.3))
    m = steady_force(t, fx, np.zeros_like(t), (0.0, 1.0))
    assert m.draft_N == pytest.approx(30.0, abs=0.5)
    assert m.draft_sem_N > 5 * m.draft_sd_N / math.sqrt(m.n_samples)


def test_furrow_of_a_known_trapezoid():
    """A trapezoidal furrow 30 mm deep, 60 mm wide at the surface (40 mm at the bottom), with 10 mm
    ridges, on a 100 mm surface: depth, width and ridge as built (to a strip width)."""
    dy = 0.002
    edges = np.arange(-0.15, 0.15 + 1e-12, dy)
    y = 0.5 * (edges[:-1] + edges[1:])
    before = np.full(y.size, 0.1)
    after = before.copy()
    a = np.abs(y)
    after[a < 0.02] = 0.07
    slope = (a >= 0.02) & (a < 0.03)
    after[slope] = 0.07 + 0.03 * (a[slope] - 0.02) / 0.01
    after[(a >= 0.03) & (a < 0.05)] = 0.11
    f = furrow(y, before, after, 0.4, tolerance=0.002)
    assert f.reference_z == pytest.approx(0.1)
    assert f.depth == pytest.approx(0.03, abs=1e-12)
    assert f.ridge == pytest.approx(0.01, abs=1e-12)
    assert f.width == pytest.approx(0.06 - 2 * 0.002 * 0.01 / 0.03, abs=dy + 1e-9)  # lower than ref - tol
    flat = furrow(y, before, before, 0.4, tolerance=0.002)
    assert flat.depth == 0.0 and flat.width == 0.0


def test_surface_profile_takes_the_highest_sphere_top_in_the_slab():
    xs = np.array([[0.0, -0.01, 0.05], [0.0, -0.01, 0.08], [0.0, 0.01, 0.03], [0.5, 0.01, 0.2]])
    rs = np.array([0.005, 0.004, 0.006, 0.01])
    top = surface_profile(xs, rs, 0.0, 0.02, np.array([-0.02, 0.0, 0.02, 0.04]), floor=0.0)
    assert top == pytest.approx([0.084, 0.036, 0.0])  # the sphere at x = 0.5 lies outside the slab


def test_tool_from_stl_matches_the_parametric_opener(tmp_path):
    g = OpenerGeometry(shank_width=0.03, shank_length=0.05, height=0.1, rake_angle_deg=70, point="wedge")
    tri = opener_mesh(g)
    path = tmp_path / "opener.stl"
    # the CAD export: in mm, standing at some other place, turned 90 deg about z (travel along -y)
    rz = np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # +x -> -y
    write_stl(path, (tri @ rz.T + np.array([0.3, 0.2, 0.05])) * 1000.0)
    tool = DraftTool(shape="stl", stl=str(path), stl_scale=0.001, rotate_deg=(0.0, 0.0, 90.0), material="steel")
    back = tool_mesh(tool)
    assert back.shape == tri.shape
    assert np.abs(back - tri).max() < 1e-6  # float32 STL rounding
    with pytest.raises(ConfigError, match="experiments.draft.tool.stl"):
        tool_mesh(DraftTool(shape="stl", stl=str(tmp_path / "missing.stl"), material="steel"))


def _cfg(*sets):
    return resolve(load_config(PAPER), "draft", "paper", tuple(sets), DraftSettings)


def test_the_bed_depends_on_material_bin_and_seed_not_on_the_pass():
    base = bed_key(_cfg(), 1)
    assert bed_key(_cfg(), 1) == base
    for sets in ((("experiments.draft.speed_kmh", 7.0),), (("experiments.draft.depth", 0.05),),
                 (("experiments.draft.tool.shank_width", 0.03),), (("experiments.draft.bed_cache", "/tmp/x"),),
                 (("experiments.draft.vtk", False),)):
        assert bed_key(_cfg(*sets), 1) == base, sets
    for sets in ((("soil_soil.static_friction", 0.5),), (("soil_steel.rolling_friction", 0.05),),
                 (("experiments.draft.bin.length", 0.7),), (("experiments.draft.scale.particles", 3.0),),
                 (("experiments.draft.fill.packing", 0.45),)):
        assert bed_key(_cfg(*sets), 1) != base, sets
    assert bed_key(_cfg(), 2) != base
    # bed_cache is output-only for the results store too
    assert _cfg().config_hash == _cfg(("experiments.draft.bed_cache", "/tmp/x")).config_hash


def test_pass_plan_of_the_default_config():
    cfg = _cfg()
    s = cfg.settings
    tool = tool_mesh(s.tool)
    plan = pass_plan(s, tool)
    assert plan["v"] == pytest.approx(6.0 / 3.6)
    t_len = s.tool.shank_length + s.tool.height / math.tan(math.radians(s.tool.rake_angle_deg))
    assert plan["tool_length"] == pytest.approx(t_len)
    assert plan["x_start"] == pytest.approx(s.start_gap + t_len)
    x_end = s.bin.length - s.end_gap
    if s.window_length is not None:  # the pass ends with the steady window
        x_end = min(x_end, plan["x_face"] + s.entry_length + s.window_length)
    assert plan["x_end"] == pytest.approx(x_end)
    assert plan["t_end"] - plan["t0"] == pytest.approx((x_end - plan["x_start"]) / plan["v"])
    assert plan["x_window"] < plan["x_end"]


def test_speed_alias_on_the_command_line():
    assert resolve_alias("draft", "speed_kmh", 6) == ("experiments.draft.speed_kmh", 6)
    assert resolve_alias("repose", "mass_g", 200) == ("experiments.repose.sample.mass", pytest.approx(0.2))
    assert resolve_alias("draft", "soil_soil.static_friction", 0.5) == ("soil_soil.static_friction", 0.5)
    with pytest.raises(ConfigError, match="speed_kmh.*draft test only"):
        resolve_alias("repose", "speed_kmh", 6)


def test_bad_draft_settings_name_the_key():
    from experiments.draft import Draft

    for sets, key in (((("experiments.draft.depth", 0.2),), "experiments.draft.depth"),
                      ((("experiments.draft.bin.length", 0.3),), "experiments.draft.bin.length"),
                      ((("experiments.draft.tool.shank_width", 0.5),), "experiments.draft.tool")):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            Draft().run(_cfg(*sets), 1)
