"""Designs of experiments (surrogate_cal.design.doe): textbook tables, alpha values, orthogonality,
rotatability, space-filling properties and error messages. Fast: no DEM."""

import itertools
import warnings

import numpy as np
import pytest

from surrogate_cal.design.doe import (
    Design, Factor, box_behnken, central_composite, fractional_factorial, full_factorial,
    latin_hypercube, make_design, make_factors, plackett_burman, sobol, to_actual, to_coded,
)

A3 = 2 ** 0.75  # rotatable alpha for k = 3, 1.681792830507429

# the paper's (Song et al. 2021) soil-soil factors
PAPER = (
    Factor("soil_soil.restitution", 0.2, 0.6),
    Factor("soil_soil.rolling_friction", 0.14, 0.4),
    Factor("soil_soil.static_friction", 0.3, 0.7),
)


def unit_factors(k):
    return [Factor(f"x{i + 1}", -1.0, 1.0) for i in range(k)]


def quadratic_model(X):
    """Full quadratic model matrix: 1, x_i, x_i x_j (i < j), x_i^2."""
    k = X.shape[1]
    cols = [np.ones(len(X))] + [X[:, i] for i in range(k)]
    cols += [X[:, i] * X[:, j] for i, j in itertools.combinations(range(k), 2)]
    cols += [X[:, i] ** 2 for i in range(k)]
    return np.column_stack(cols)


def prediction_variance(design_coded, points):
    M = quadratic_model(design_coded)
    inv = np.linalg.inv(M.T @ M)
    P = quadratic_model(points)
    return np.einsum("ij,jk,ik->i", P, inv, P)


# --------------------------------------------------------------------------- coding


def test_coding_round_trip_and_endpoints():
    rng = np.random.default_rng(3)
    coded = rng.uniform(-2, 2, size=(7, 3))
    assert np.allclose(to_coded(to_actual(coded, PAPER), PAPER), coded, rtol=0, atol=1e-14)
    act = np.array([[0.2, 0.14, 0.3], [0.6, 0.4, 0.7], [0.4, 0.27, 0.5]])
    assert np.allclose(to_coded(act, PAPER), [[-1, -1, -1], [1, 1, 1], [0, 0, 0]], atol=1e-14)
    assert np.allclose(to_actual(np.ones(3), PAPER), [0.6, 0.4, 0.7])  # a single row works too


def test_factor_and_coding_errors():
    with pytest.raises(ValueError, match=r"low < high"):
        Factor("soil_soil.restitution", 0.6, 0.2)
    with pytest.raises(ValueError, match=r"Factor\('x'\): low = 'a'.*finite number"):
        Factor("x", "a", 1.0)
    with pytest.raises(ValueError, match=r"to_actual: coded.shape = \(2, 2\).*\(n, 3\)"):
        to_actual(np.zeros((2, 2)), PAPER)
    with pytest.raises(ValueError, match=r"distinct names.*fix: remove the repeated x"):
        full_factorial([Factor("x", 0, 1), Factor("x", 0, 2)])
    # a parameters table as in configs/paper.yaml
    fs = make_factors({"a.b": {"low": 0.3, "high": 0.7}, "c.d": (0.0, 1.0)})
    assert fs == (Factor("a.b", 0.3, 0.7), Factor("c.d", 0.0, 1.0))


# --------------------------------------------------------------------------- central composite

# the 2^3 factorial in standard (Yates) order, the first rows of every 3-factor CCD
YATES3 = [
    [-1, -1, -1],
    [+1, -1, -1],
    [-1, +1, -1],
    [+1, +1, -1],
    [-1, -1, +1],
    [+1, -1, +1],
    [-1, +1, +1],
    [+1, +1, +1],
]

CCD3_TEXTBOOK = np.array(YATES3 + [
    [-A3, 0, 0],
    [+A3, 0, 0],
    [0, -A3, 0],
    [0, +A3, 0],
    [0, 0, -A3],
    [0, 0, +A3],
    [0, 0, 0],
    [0, 0, 0],
    [0, 0, 0],
    [0, 0, 0],
    [0, 0, 0],
    [0, 0, 0],
])


def test_ccd3_rotatable_matches_textbook_table():
    d = central_composite(unit_factors(3))
    assert d.n_runs == 20 and d.kind == "central_composite"
    assert abs(d.alpha - 1.681792830507429) < 1e-12
    assert abs(d.alpha - 1.68179) < 1e-5
    assert np.allclose(d.coded, CCD3_TEXTBOOK, rtol=0, atol=1e-12)
    assert d.point_type == ("factorial",) * 8 + ("axial",) * 6 + ("center",) * 6
    axial = d.coded[np.array(d.point_type) == "axial"]
    assert np.allclose(np.sort(np.abs(axial).max(axis=1)), A3)


def test_ccd3_rotatable_prediction_variance_depends_only_on_radius():
    rng = np.random.default_rng(12345)
    dirs = rng.normal(size=(5, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    for r in (0.5, 1.0, 1.5):
        v = prediction_variance(central_composite(unit_factors(3)).coded, r * dirs)
        assert np.ptp(v) < 1e-9, (r, v)
    # control: a face-centred CCD is not rotatable, and the check notices
    v_face = prediction_variance(central_composite(unit_factors(3), alpha="face").coded, dirs)
    assert np.ptp(v_face) > 1e-3


def test_ccd_alpha_values():
    assert abs(central_composite(unit_factors(2)).alpha - 2 ** 0.5) < 1e-12  # 1.41421
    assert abs(central_composite(unit_factors(4)).alpha - 2.0) < 1e-12
    assert central_composite(unit_factors(3), alpha="face").alpha == 1.0
    assert central_composite(unit_factors(3), alpha=1.5).alpha == 1.5
    # orthogonal: ((sqrt(F + 2k + n0) - sqrt(F))^2 F / 4)^(1/4)
    assert abs(central_composite(unit_factors(2), alpha="orthogonal", center=1).alpha - 1.0) < 1e-12
    a = central_composite(unit_factors(3), alpha="orthogonal", center=1).alpha
    assert abs(a - 1.2154116895322593) < 1e-12 and round(a, 3) == 1.215
    a = central_composite(unit_factors(3), alpha="orthogonal", center=6).alpha
    assert abs(a - 1.5246492450189186) < 1e-12


@pytest.mark.parametrize("k, n0", [(2, 1), (3, 1), (3, 6), (4, 2)])
def test_ccd_orthogonal_alpha_makes_quadratic_columns_orthogonal(k, n0):
    X = central_composite(unit_factors(k), alpha="orthogonal", center=n0).coded
    Q = X ** 2 - (X ** 2).mean(axis=0)
    G = Q.T @ Q
    assert np.allclose(G - np.diag(np.diag(G)), 0, atol=1e-10)
    # and a rotatable one (with these centre points) is not orthogonal, so the check bites
    Xr = central_composite(unit_factors(k), alpha=1.3 if k == 2 else 2.2, center=n0).coded
    Qr = Xr ** 2 - (Xr ** 2).mean(axis=0)
    Gr = Qr.T @ Qr
    assert np.abs(Gr - np.diag(np.diag(Gr))).max() > 1e-3


def test_ccd_inscribed_puts_axial_points_on_the_range():
    d = central_composite(PAPER, axial_within_range=True)
    assert abs(d.alpha - A3) < 1e-12
    axial = d.coded[np.array(d.point_type) == "axial"]
    assert np.allclose(np.abs(axial).sum(axis=1), 1.0)
    fact = d.coded[np.array(d.point_type) == "factorial"]
    assert np.allclose(np.abs(fact), 1 / A3)
    act = d.actual
    lows, highs = np.array([f.low for f in PAPER]), np.array([f.high for f in PAPER])
    assert np.all(act >= lows - 1e-12) and np.all(act <= highs + 1e-12)


def test_paper_ccd_axial_static_friction_outside_range():
    d = central_composite(PAPER, alpha="rotatable", center=6)
    df = d.to_frame()
    assert list(df.columns[:2]) == ["run", "point_type"]
    assert df["run"].tolist() == list(range(1, 21))
    assert "soil_soil.static_friction (coded)" in df and "soil_soil.static_friction" in df
    ax = df[(df.point_type == "axial") & (df["soil_soil.static_friction (coded)"] != 0)]
    vals = np.sort(ax["soil_soil.static_friction"].to_numpy())
    assert np.allclose(vals, [0.5 - A3 * 0.2, 0.5 + A3 * 0.2], atol=1e-12)
    assert np.allclose(vals, [0.1636, 0.8364], atol=5e-5)
    # the factorial points are exactly the ranges' ends, the centre points their middles
    fact = df[df.point_type == "factorial"]
    assert set(np.round(fact["soil_soil.rolling_friction"], 12)) == {0.14, 0.4}
    assert np.allclose(df[df.point_type == "center"]["soil_soil.restitution"], 0.4)


def test_ccd_with_fractional_factorial_part():
    d = central_composite(unit_factors(5), fraction={"E": "ABCD"}, center=1)
    assert d.n_runs == 16 + 10 + 1
    assert abs(d.alpha - 2.0) < 1e-12  # 16 ** (1/4)
    assert d.meta["resolution"] == 5


@pytest.mark.parametrize("kwargs, match", [
    ({"center": -1}, r"central_composite: center = -1 is not allowed; allowed: an integer >= 0 "
                     r"\(the number of centre points\); fix: "),
    ({"center": 2.5}, r"center = 2.5"),
    ({"alpha": "spherical"}, r"alpha = 'spherical'.*'rotatable', 'orthogonal', 'face'"),
    ({"alpha": -1.0}, r"alpha = -1.0"),
    ({"alpha": 0.5, "axial_within_range": True}, r"alpha >= 1 with axial_within_range"),
])
def test_ccd_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        central_composite(unit_factors(3), **kwargs)


# --------------------------------------------------------------------------- Box-Behnken

BBD3_TEXTBOOK = np.array([
    [-1, -1, 0],
    [+1, -1, 0],
    [-1, +1, 0],
    [+1, +1, 0],
    [-1, 0, -1],
    [+1, 0, -1],
    [-1, 0, +1],
    [+1, 0, +1],
    [0, -1, -1],
    [0, +1, -1],
    [0, -1, +1],
    [0, +1, +1],
    [0, 0, 0],
    [0, 0, 0],
    [0, 0, 0],
], dtype=float)


def test_box_behnken_k3_matches_textbook_table():
    d = box_behnken(unit_factors(3))
    assert np.array_equal(d.coded, BBD3_TEXTBOOK)
    assert d.point_type == ("edge",) * 12 + ("center",) * 3


@pytest.mark.parametrize("k, edges", [(4, 24), (5, 40)])
def test_box_behnken_k4_k5_sizes(k, edges):
    d = box_behnken(unit_factors(k), center=2)
    assert d.n_runs == edges + 2
    assert np.all(np.count_nonzero(d.coded[:edges], axis=1) == 2)
    assert len({tuple(r) for r in d.coded[:edges]}) == edges


def test_box_behnken_errors():
    with pytest.raises(ValueError, match=r"box_behnken: number of factors = 2.*k >= 3"):
        box_behnken(unit_factors(2))
    with pytest.raises(ValueError, match=r"box_behnken: center = -2"):
        box_behnken(unit_factors(3), center=-2)


# --------------------------------------------------------------------------- factorials


def test_full_factorial_2cubed_yates_order():
    expected = np.array(YATES3, dtype=float)
    d = full_factorial(unit_factors(3))
    assert np.array_equal(d.coded, expected)


def test_full_factorial_three_levels():
    d = full_factorial(unit_factors(2), levels=3)
    assert d.n_runs == 9
    assert np.array_equal(d.coded[:4], [[-1, -1], [0, -1], [1, -1], [-1, 0]])
    assert len({tuple(r) for r in d.coded}) == 9
    with pytest.raises(ValueError, match=r"full_factorial: levels = 4.*2 or 3"):
        full_factorial(unit_factors(2), levels=4)


def test_fractional_factorial_2_4_1():
    d = fractional_factorial(unit_factors(4), {"D": "ABC"})
    X = d.coded
    assert d.n_runs == 8
    assert np.array_equal(X[:, :3], full_factorial(unit_factors(3)).coded)
    assert np.array_equal(X[:, 3], X[:, 0] * X[:, 1] * X[:, 2])
    assert np.array_equal(X.T @ X, 8 * np.eye(4))  # main effects orthogonal
    assert d.meta["defining_relation"] == ["ABCD"] and d.meta["resolution"] == 4
    # the same by index and by name, and a negated word
    assert np.array_equal(fractional_factorial(unit_factors(4), {3: "ABC"}).coded, X)
    assert np.array_equal(fractional_factorial(unit_factors(4), {"x4": "abc"}).coded, X)
    neg = fractional_factorial(unit_factors(4), {"D": "-ABC"}).coded
    assert np.array_equal(neg[:, 3], -X[:, 3])


def test_fractional_factorial_resolution_iii():
    d = fractional_factorial(unit_factors(5), {"D": "AB", "E": "AC"})
    assert d.n_runs == 8
    assert d.meta["defining_relation"] == ["ABD", "ACE", "BCDE"] and d.meta["resolution"] == 3
    assert np.array_equal(d.coded.T @ d.coded, 8 * np.eye(5))


@pytest.mark.parametrize("gens, match", [
    ({"D": "ABX"}, r"generators\[D\] = 'ABX'.*'X' is not a factor letter"),
    ({"D": "AAB"}, r"A appears twice"),
    ({"D": "A"}, r"copy of a main effect"),
    ({"D": "ABE", "E": "ABC"}, r"generators\[D\] = .ABE.*E is itself a generated factor"),
    ({"D": "AB", "E": "AB"}, r"factors D and E get the same column"),
    ({"Q": "AB"}, r"generator key = 'Q'"),
    ({"D": 12}, r"generators\[D\] = 12"),
    ({}, r"generators = \{\}"),
])
def test_fractional_factorial_bad_words(gens, match):
    with pytest.raises(ValueError, match=match):
        fractional_factorial(unit_factors(5), gens)


# --------------------------------------------------------------------------- Plackett-Burman


def test_plackett_burman_12_runs_for_11_factors():
    d = plackett_burman(unit_factors(11))
    X = d.coded
    assert X.shape == (12, 11)
    assert np.array_equal(X.T @ X, 12 * np.eye(11))
    assert np.array_equal(X.sum(axis=0), np.zeros(11))
    assert np.array_equal(X[-1], -np.ones(11))
    assert np.array_equal(X[1], np.roll(X[0], 1))


@pytest.mark.parametrize("k, N", [(3, 4), (7, 8), (5, 8), (15, 16), (19, 20), (23, 24), (8, 12)])
def test_plackett_burman_sizes_and_orthogonality(k, N):
    X = plackett_burman(unit_factors(k)).coded
    assert X.shape == (N, k)
    assert np.array_equal(X.T @ X, N * np.eye(k))


def test_plackett_burman_too_many_factors():
    with pytest.raises(ValueError, match=r"plackett_burman: number of factors = 24"):
        plackett_burman(unit_factors(24))


# --------------------------------------------------------------------------- space filling


@pytest.mark.parametrize("optimize", [True, False])
def test_latin_hypercube_strata_and_seed(optimize):
    n = 20
    d = latin_hypercube(PAPER, n, seed=1, optimize=optimize)
    X = d.coded
    assert X.shape == (n, 3) and np.all(X >= -1) and np.all(X <= 1)
    for j in range(3):
        strata = np.floor((X[:, j] + 1) / 2 * n).astype(int)
        assert sorted(strata) == list(range(n))
    assert np.array_equal(latin_hypercube(PAPER, n, seed=1, optimize=optimize).coded, X)
    assert not np.allclose(latin_hypercube(PAPER, n, seed=2, optimize=optimize).coded, X)
    assert d.point_type == ("lhs",) * n


def test_sobol_16_points_reproducible():
    d = sobol(PAPER, 16, seed=7)
    assert d.coded.shape == (16, 3) and np.all(np.abs(d.coded) <= 1)
    assert np.array_equal(sobol(PAPER, 16, seed=7).coded, d.coded)
    assert not np.allclose(sobol(PAPER, 16, seed=8).coded, d.coded)
    # balance: 16 points, one in each of the 16 intervals of width 1/8 per coordinate
    for j in range(3):
        assert sorted(np.floor((d.coded[:, j] + 1) / 2 * 16).astype(int)) == list(range(16))


def test_sobol_warns_when_n_not_power_of_two():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sobol(PAPER, 10, seed=0)
    msgs = [str(w.message) for w in caught]
    assert len(msgs) == 1 and "n = 10 is not a power of 2" in msgs[0] and "16" in msgs[0]


def test_space_filling_errors():
    with pytest.raises(ValueError, match=r"latin_hypercube: n = 0"):
        latin_hypercube(PAPER, 0, seed=1)
    with pytest.raises(ValueError, match=r"latin_hypercube: seed = -3"):
        latin_hypercube(PAPER, 5, seed=-3)
    with pytest.raises(ValueError, match=r"sobol: seed = None"):
        sobol(PAPER, 8, seed=None)


# --------------------------------------------------------------------------- make_design


def test_make_design_builds_the_same_designs():
    d = make_design({"kind": "central_composite", "alpha": "rotatable", "center": 6}, PAPER)
    assert np.array_equal(d.coded, central_composite(PAPER).coded)
    d = make_design({"kind": "latin_hypercube", "n": 20, "seed": 1}, PAPER)
    assert np.array_equal(d.coded, latin_hypercube(PAPER, 20, 1).coded)
    d = make_design({"kind": "fractional_factorial", "generators": {"D": "ABC"}}, unit_factors(4))
    assert d.n_runs == 8
    d = make_design({"kind": "box_behnken"}, {"a.b": (0, 1), "c.d": (0, 1), "e.f": (0, 1)})
    assert d.n_runs == 15
    assert isinstance(d, Design)


@pytest.mark.parametrize("spec, match", [
    ({"kind": "central_composite", "centre": 6},
     r"central_composite.centre = 6 is not allowed; allowed: keys alpha, center, fraction, "
     r"axial_within_range.*did you mean 'center'"),
    ({"kind": "latin_hypercube", "n": 20, "seed": 1, "optimise": True}, r"latin_hypercube.optimise"),
    ({"kind": "ccd"}, r"make_design: kind = 'ccd' is not allowed; allowed: full_factorial, .*central_composite"),
    ({"kind": "latin_hypercub", "n": 4, "seed": 0}, r"did you mean 'latin_hypercube'"),
    ({"alpha": "rotatable"}, r"a 'kind' key"),
    ({"kind": "latin_hypercube", "n": 20}, r"fix: add seed"),
    ({"kind": "central_composite", "center": -1}, r"central_composite: center = -1"),
])
def test_make_design_errors_name_the_key(spec, match):
    with pytest.raises(ValueError, match=match):
        make_design(spec, PAPER)
