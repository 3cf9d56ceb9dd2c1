"""Angle-of-repose measurement on synthetic piles with a known angle (no DEM runs)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.measure.repose import measure_repose, plot_repose

R = 0.002  # sphere radius, m


def cone_pile(angle_deg, *, base_radius=0.1, seed=0, centre=(0.0, 0.0), floor_z=0.0, angle_neg_x_deg=None,
              rough=0.5, cell=0.9):
    """Spheres of radius R filling a cone of base angle ``angle_deg`` standing on z = floor_z.

    Random close-ish packing: one sphere per cubic cell of ``cell`` diameters at a uniform random place
    in its cell (a stratified random packing, packing fraction ~0.7 counting overlaps; the lattice is
    randomly rotated and shifted so no lattice direction lines up with the measurement), kept when its
    top lies under the cone surface plus a normal roughness of ``rough`` radii (a rough free surface).
    ``angle_neg_x_deg``: another angle for the half x < 0 (same apex height).
    """
    rng = np.random.default_rng(seed)
    d = 2 * R
    c = cell * d
    t_pos = math.tan(math.radians(angle_deg))
    height = base_radius * t_pos
    t_neg = t_pos if angle_neg_x_deg is None else math.tan(math.radians(angle_neg_x_deg))
    n = int(1.5 * base_radius / c) + 2
    g = np.arange(-n, n + 1) * c
    zs = np.arange(int(height / c) + 2) * c
    X, Y, Z = np.meshgrid(g, g, zs, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]) + rng.uniform(0, c, (X.size, 3))
    th = rng.uniform(0, 2 * math.pi)
    rot = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
    P[:, :2] = P[:, :2] @ rot - 0.5 * c
    P[:, 2] += floor_z + R - rng.uniform(0, c)
    P = P[P[:, 2] >= floor_z + R]
    rho = np.hypot(P[:, 0], P[:, 1])
    t = np.where(P[:, 0] >= 0, t_pos, t_neg)
    P = P[P[:, 2] + R <= floor_z + height - rho * t + rng.normal(0, rough * R, len(P))]
    P[:, 0] += centre[0]
    P[:, 1] += centre[1]
    return P, np.full(len(P), R)


@pytest.mark.parametrize("n_dir", [4, 8])
@pytest.mark.parametrize("angle", [30.0, 40.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_cone_within_half_degree(angle, n_dir, seed):
    pos, rad = cone_pile(angle, seed=seed)
    m = measure_repose(pos, rad, n_directions=n_dir)
    assert abs(m.angle_deg - angle) < 0.5, m.angles_deg
    assert len(m.angles_deg) == n_dir and all(np.isfinite(m.angles_deg))
    assert all(abs(a - angle) < 2.0 for a in m.angles_deg)
    assert m.directions_deg == tuple(360.0 * k / n_dir for k in range(n_dir))
    assert m.pile_height_m == pytest.approx(0.1 * math.tan(math.radians(angle)), abs=3 * R)
    assert m.n_spheres == len(rad) and m.warnings == ()
    assert np.isfinite(m.angle_std_deg)
    for d in m.directions:  # the fitted flank lies inside the height window, profile points are kept
        assert d.n_bins_fitted >= 8
        assert d.fitted.sum() == d.n_bins_fitted and len(d.profile_r) == len(d.profile_z)
        zf = d.profile_z[d.fitted]
        assert zf.min() > 0.1 * m.pile_height_m and zf.max() < 0.9 * m.pile_height_m
        assert d.r_min < d.r_max


def test_offset_pile_with_axis_point_and_raised_floor():
    centre, floor = (0.35, -0.2), 0.05
    pos, rad = cone_pile(35.0, seed=3, centre=centre, floor_z=floor)
    m = measure_repose(pos, rad, axis_point=centre, floor_z=floor, first_direction_deg=45.0)
    assert abs(m.angle_deg - 35.0) < 0.5
    assert m.directions_deg == (45.0, 135.0, 225.0, 315.0)
    assert m.pile_height_m == pytest.approx(0.1 * math.tan(math.radians(35.0)), abs=3 * R)
    # read about the default axis (0, 0), 0.4 m away from the pile, there is nothing to read
    with pytest.raises(ValueError, match="no direction gave an angle"):
        measure_repose(pos, rad, floor_z=floor)
    # an axis 1 cm off the pile's still gives ~35 deg on the average, not per direction
    off = measure_repose(pos, rad, axis_point=(centre[0] + 0.01, centre[1]), floor_z=floor)
    assert max(off.angles_deg) - min(off.angles_deg) > 1.0


def test_asymmetric_pile_per_direction():
    pos, rad = cone_pile(30.0, seed=4, angle_neg_x_deg=40.0)
    m = measure_repose(pos, rad, n_directions=4)
    by_dir = dict(zip(m.directions_deg, m.angles_deg))
    assert abs(by_dir[0.0] - 30.0) < 1.0
    assert abs(by_dir[180.0] - 40.0) < 1.0
    assert 30.0 < m.angle_deg < 40.0
    assert m.angle_std_deg > 3.0


def test_funnel_spheres_above_base_z_max_ignored():
    pos, rad = cone_pile(40.0, seed=5)
    ref = measure_repose(pos, rad)
    rng = np.random.default_rng(0)
    h = ref.pile_height_m
    # a column of spheres held in a funnel 20-80 mm above the apex
    k = 600
    ang, rr = rng.uniform(0, 2 * math.pi, k), 0.015 * np.sqrt(rng.uniform(0, 1, k))
    funnel = np.column_stack([rr * np.cos(ang), rr * np.sin(ang), rng.uniform(h + 0.02, h + 0.08, k)])
    allpos = np.vstack([pos, funnel])
    allrad = np.full(len(allpos), R)
    m = measure_repose(allpos, allrad, base_z_max=h + 0.01)
    assert m.angles_deg == ref.angles_deg
    assert m.pile_height_m == ref.pile_height_m
    assert m.n_excluded_above == k and m.n_spheres == len(rad)
    assert any("base_z_max" in w for w in m.warnings)
    # not excluding them breaks the height (and the window), the measurement differs
    bad = measure_repose(allpos, allrad)
    assert bad.pile_height_m > h + 0.07


def test_spheres_below_floor_ignored():
    pos, rad = cone_pile(30.0, seed=6)
    ref = measure_repose(pos, rad)
    fallen = np.array([[0.3, 0.0, -0.05], [-0.2, 0.1, -0.1]])
    m = measure_repose(np.vstack([pos, fallen]), np.full(len(pos) + 2, R))
    assert m.angles_deg == ref.angles_deg and m.n_excluded_below == 2


def test_missing_direction_gives_nan_and_warning():
    pos, rad = cone_pile(35.0, seed=7)
    # cut the -y quarter of the pile away (a direction a lab person cannot read)
    phi = np.degrees(np.arctan2(pos[:, 1], pos[:, 0])) % 360.0
    keep = ~((phi > 225.0) & (phi < 315.0) & (np.hypot(pos[:, 0], pos[:, 1]) > 0.004))
    m = measure_repose(pos[keep], rad[keep])
    by_dir = dict(zip(m.directions_deg, m.angles_deg))
    assert math.isnan(by_dir[270.0])
    assert m.n_valid == 3 and abs(m.angle_deg - 35.0) < 1.0
    assert any("270 deg" in w for w in m.warnings)
    d = m.to_dict()
    assert d["angles_deg"][3] is None and d["angle_deg"] == pytest.approx(m.angle_deg)


def test_too_flat_pile_raises():
    rng = np.random.default_rng(1)
    n = 2000
    pos = np.column_stack([rng.uniform(-0.05, 0.05, n), rng.uniform(-0.05, 0.05, n),
                           R + rng.uniform(0, 0.0003, n)])
    with pytest.raises(ValueError, match=r"pile height .* mm is below 3 sphere diameters"):
        measure_repose(pos, np.full(n, R))


def test_no_spheres_and_bad_inputs_raise():
    pos, rad = cone_pile(30.0, seed=0, base_radius=0.04)
    with pytest.raises(ValueError, match="no spheres on the pile"):
        measure_repose(pos, rad, base_z_max=-1.0)
    with pytest.raises(ValueError, match="n_directions"):
        measure_repose(pos, rad, n_directions=3)
    with pytest.raises(ValueError, match="radii"):
        measure_repose(pos, rad[:-1])
    with pytest.raises(ValueError, match="positions"):
        measure_repose(pos[:, :2], rad)
    with pytest.raises(ValueError, match="fit_lo"):
        measure_repose(pos, rad, fit_lo=0.8, fit_hi=0.2)


def test_no_valid_direction_raises():
    # a cylinder of spheres (a column, not a pile): no flank in any direction
    rng = np.random.default_rng(2)
    n = 3000
    ang, rr = rng.uniform(0, 2 * math.pi, n), 0.004 * np.sqrt(rng.uniform(0, 1, n))
    pos = np.column_stack([rr * np.cos(ang), rr * np.sin(ang), rng.uniform(R, 0.05, n)])
    with pytest.raises(ValueError, match="no direction gave an angle"):
        measure_repose(pos, np.full(n, R))


@pytest.mark.parametrize("n_dir", [4, 8])
def test_plot_repose_writes_png(tmp_path, n_dir):
    pos, rad = cone_pile(35.0, seed=8, base_radius=0.06)
    m = measure_repose(pos, rad, n_directions=n_dir)
    out = plot_repose(m, pos, rad, tmp_path / "sub" / "pile.png")
    data = out.read_bytes()
    assert out.exists() and len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_more_directions_read_the_same_angle_on_a_sparse_pile():
    """A pile of a few hundred spheres (as the DEM's): reading 16 or 36 directions gives the same mean
    angle as 4, with less scatter over piles. (When each direction was clipped to its own sector,
    +-180/n deg, the bins near the axis held too few spheres: -9.9 deg at 16 directions.)"""
    err = {n: [] for n in (4, 16, 36)}
    for seed in range(10):
        pos, rad = cone_pile(30.0, base_radius=0.05, seed=seed, cell=1.3)
        for n in err:
            err[n].append(measure_repose(pos, rad, n_directions=n).angle_deg - 30.0)
    for n, e in err.items():
        assert abs(np.mean(e)) < 1.0, (n, e)
    assert np.std(err[16]) < np.std(err[4]), err


# ------------------------------------------------------------------ the fixed-base and cone read-outs
def test_fixed_base_angle_is_the_tallest_top_on_the_disc_over_its_radius():
    from experiments.measure.repose import fixed_base_angle

    R_base, angle = 0.05, 35.0
    pos, rad = cone_pile(angle, base_radius=R_base, seed=0)
    apex = R_base * math.tan(math.radians(angle))
    pos = np.vstack([pos, [0.001, 0.0, apex - R],  # a sphere whose top is the ideal apex
                     [R_base + 2 * R, 0.0, apex + 0.01],  # off the disc (on its way down): not the heap
                     [0.0, 0.0, apex + 0.03]])  # above base_z_max (still in the funnel)
    rad = np.full(len(pos), R)
    deg, height = fixed_base_angle(pos, rad, R_base, base_z_max=apex + 0.02)
    assert height == pytest.approx(apex, abs=1e-12)
    assert deg == pytest.approx(angle, abs=1e-9)  # atan(H / R_base)


@pytest.mark.parametrize("angle", [25.0, 35.0, 42.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fixed_base_angle_on_rough_cones_is_within_a_diameter_of_apex_height(angle, seed):
    # the heap's tallest top is a sphere near the apex, not the ideal tip: on these rough cones it lay
    # 0.9 d below to 0.5 d above it (6 seeds x 3 angles), so the angle resolves cos^2 d / R_base (3 deg at 35)
    from experiments.measure.repose import fixed_base_angle

    R_base = 0.05
    pos, rad = cone_pile(angle, base_radius=R_base, seed=seed)
    deg, height = fixed_base_angle(pos, rad, R_base)
    true_h = R_base * math.tan(math.radians(angle))
    assert height == pytest.approx(np.max(pos[:, 2] + rad)) and abs(height - true_h) < 2 * R
    lo, hi = (math.degrees(math.atan2(true_h + dh, R_base)) for dh in (-2 * R, 2 * R))
    assert lo < deg < hi


def test_fixed_base_angle_reads_a_heap_two_to_four_diameters_high_where_the_flank_cannot():
    from experiments.measure.repose import fixed_base_angle

    R_base = 0.015  # a 30 mm disc, spheres of 4 mm: a 28 deg heap is 2 diameters high
    pos, rad = cone_pile(28.0, base_radius=R_base, seed=4)
    assert np.max(pos[:, 2] + rad) < 4 * 2 * R
    with pytest.raises(ValueError, match="below 3 sphere diameters"):
        measure_repose(pos, rad)
    deg, height = fixed_base_angle(pos, rad, R_base)
    true_h = R_base * math.tan(math.radians(28.0))
    lo, hi = (math.degrees(math.atan2(true_h + dh, R_base)) for dh in (-2 * R, 2 * R))
    assert lo < deg < hi and 0 < height < 4 * 2 * R
    with pytest.raises(ValueError, match="no sphere lies on the base disc"):
        fixed_base_angle(pos + (1.0, 0.0, 0.0), rad, R_base)


@pytest.mark.parametrize("angle", [30.0, 40.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cone_fit_reads_the_angle_from_every_azimuth(angle, seed):
    from experiments.measure.repose import cone_fit

    pos, rad = cone_pile(angle, seed=seed)
    c = cone_fit(pos, rad)
    assert abs(c.angle_deg - angle) < 0.5 and c.n_cells > 100
    assert c.pile_height_m == pytest.approx(0.1 * math.tan(math.radians(angle)), abs=3 * R)
    flank = measure_repose(pos, rad).angle_deg
    assert abs(c.angle_deg - flank) < 1.0  # the same surface read two ways
    # an off-axis pile read about its own axis, and a fixed base's rim that bounds the cells
    off = cone_fit(pos + (0.2, -0.1, 0.0), rad, axis_point=(0.2, -0.1), r_limit=0.1)
    assert abs(off.angle_deg - c.angle_deg) < 0.3 and off.r_max <= 0.1


def test_cone_fit_scatter_is_below_the_four_direction_flank_scatter():
    # over seeds of one cone: the whole surface averages more of its roughness than four slices do
    from experiments.measure.repose import cone_fit

    cone, flank = [], []
    for seed in range(8):
        pos, rad = cone_pile(35.0, base_radius=0.06, seed=seed, rough=1.0)
        cone.append(cone_fit(pos, rad).angle_deg)
        flank.append(measure_repose(pos, rad).angle_deg)
    assert np.std(cone, ddof=1) < np.std(flank, ddof=1)
    assert abs(np.mean(cone) - 35.0) < 0.5


def test_cone_fit_refuses_a_surface_with_too_few_cells():
    from experiments.measure.repose import cone_fit

    pos, rad = cone_pile(30.0, base_radius=0.015, seed=0)  # a heap of a few spheres
    assert 0 < len(rad) < 60
    with pytest.raises(ValueError, match="surface cells between"):
        cone_fit(pos, rad)
