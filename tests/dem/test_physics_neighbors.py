"""Neighbour search equals brute force, and a running simulation never misses a contact.

`build_sphere_pairs` must return exactly the pairs (i < j) of live spheres of different bodies
with |x_i - x_j| < r_i + r_j + skin; `build_wall_pairs` exactly the (sphere, element) pairs with
distance < r + skin (planes: also > -(r + skin), they are one-sided). In a simulation the Verlet
list may be stale by up to skin/2 of travel per sphere, but every pair actually in contact must
be in it, and it must be rebuilt far less often than every step.
"""

from __future__ import annotations

import numpy as np
import pytest

from dem.insertion import BoxRegion, Insertion
from dem.neighbors import build_sphere_pairs, build_wall_pairs, grid_dims
from dem.templates import ClumpTemplate, builtin_template
from dem.walls import primitives as P
from dem.walls.elements import PLANE
from dem.walls.geometry import closest_point
from helpers.physics import make_sim, nl_field

LOWER = np.array([-0.02, -0.02, -0.01])
UPPER = np.array([0.02, 0.01, 0.03])


def _pairs_from_csr(start, nbr):
    out = set()
    for i in range(start.shape[0] - 1):
        row = nbr[start[i]:start[i + 1]]
        assert np.all(np.diff(row) > 0), "rows must be sorted ascending (history merge needs it)"
        for j in row:
            # each pair is held once, by the sphere the balanced ownership rule names
            assert (i < j) == ((i + int(j)) % 2 == 0), "pair held by the wrong sphere"
            pair = (min(i, int(j)), max(i, int(j)))
            assert pair not in out, "pair listed twice"
            out.add(pair)
    return out


def _brute_sphere_pairs(xs, rs, body, alive, skin):
    d = np.linalg.norm(xs[:, None, :] - xs[None, :, :], axis=2)
    cut = rs[:, None] + rs[None, :] + skin
    n = xs.shape[0]
    return {
        (i, j)
        for i in range(n)
        for j in range(i + 1, n)
        if alive[i] and alive[j] and body[i] != body[j] and d[i, j] < cut[i, j]
    }


def _random_config(rng, n, r_lo, r_hi):
    rs = rng.uniform(r_lo, r_hi, n)
    xs = LOWER + (UPPER - LOWER) * rng.random((n, 3))
    # bodies: runs of 1-3 consecutive spheres share a body (clump members are never paired)
    body = np.zeros(n, dtype=np.int64)
    b = k = 0
    while k < n:
        size = int(rng.integers(1, 4))
        body[k:k + size] = b
        b += 1
        k += size
    alive = rng.random(n) > 0.1
    return xs, rs, body, alive


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("skin", [0.0, 2e-4, 1e-3, 4e-3])
def test_sphere_pairs_equal_brute_force(seed, skin):
    """Random radii (0.5-2.5 mm), 400 spheres (dense enough for many pairs), 10 % dead, runs of
    1-3 spheres in one body, skins 0-4 mm, cell size = 2 r_max + skin and a larger one: the CSR list
    equals the O(n^2) set exactly, each pair once (under the owner), rows sorted."""
    rng = np.random.default_rng(seed)
    xs, rs, body, alive = _random_config(rng, 400, 5e-4, 2.5e-3)
    ref = _brute_sphere_pairs(xs, rs, body, alive, skin)
    assert len(ref) > 50
    for cell in (2 * rs.max() + skin, 3.1 * rs.max() + skin):
        dims = grid_dims(LOWER, UPPER, cell)
        start, nbr = build_sphere_pairs(xs, rs, body, alive, skin, LOWER, cell, dims)
        assert start.shape == (xs.shape[0] + 1,)
        assert _pairs_from_csr(start, nbr) == ref


def test_rows_longer_than_the_build_buffer_equal_brute_force():
    """The one-pass build keeps PAIR_ROW_CAP partners (WALL_ROW_CAP elements) a sphere in its
    buffer and visits a longer row again: a 6 mm sphere among 300 spheres of 0.5 mm (it holds about
    half of its ~100 pairs) and a sphere inside 20 discs round it give rows far over the caps; both
    lists equal brute force."""
    from dem.neighbors import PAIR_ROW_CAP, WALL_ROW_CAP

    rng = np.random.default_rng(7)
    n = 301
    xs = np.empty((n, 3))
    xs[0] = (0.0, -0.005, 0.01)
    d = rng.normal(size=(n - 1, 3))
    xs[1:] = xs[0] + d / np.linalg.norm(d, axis=1)[:, None] * rng.uniform(0.0062, 0.009, (n - 1, 1))
    rs = np.full(n, 5e-4)
    rs[0] = 6e-3
    body = np.arange(n, dtype=np.int64)
    alive = np.ones(n, dtype=bool)
    skin = 5e-4
    ref = _brute_sphere_pairs(xs, rs, body, alive, skin)
    cell = 2 * rs.max() + skin
    start, nbr = build_sphere_pairs(xs, rs, body, alive, skin, LOWER, cell, grid_dims(LOWER, UPPER, cell))
    assert int(start[1] - start[0]) > 2 * PAIR_ROW_CAP
    assert _pairs_from_csr(start, nbr) == ref

    centre = np.array([0.0, -0.005, 0.01])
    walls = [P.disc(f"d{k}", "steel", tuple(centre + 0.0012 * np.array([np.cos(a), np.sin(a), 0.3])),
                    (np.cos(a), np.sin(a), 0.3), 0.003)
             for k, a in enumerate(np.linspace(0.0, 2 * np.pi, 20, endpoint=False))]
    etype, geo = _stack(walls)
    xw, rw, aw = centre[None, :].copy(), np.array([1e-3]), np.ones(1, dtype=bool)
    ref = _brute_wall_pairs(xw, rw, aw, skin, etype, geo)
    assert len(ref) > 2 * WALL_ROW_CAP
    r_max = 1e-3
    cell = 2 * r_max + skin
    start, elems = build_wall_pairs(xw, rw, aw, skin, etype, geo, LOWER, UPPER, cell, grid_dims(LOWER, UPPER, cell), r_max)
    assert {(0, int(e)) for e in elems} == ref and elems.shape[0] == len(ref)
    assert np.all(np.diff(elems) > 0)


def _walls():
    return [
        P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)),
        P.box("box", "steel", (-0.015, -0.015, 0.0), (0.015, 0.008, 0.02)),
        P.cylinder("cyl", "steel", (0.005, -0.005, 0.0), (0, 0, 1), 0.006, 0.015, bottom=True),
        P.disc("disc", "steel", (-0.01, 0.0, 0.01), (0.3, 0.2, 1.0), 0.004),
        P.cone("cone", "steel", (0.0, 0.0, 0.012), (0, 0, 1), 0.01, 0.002, 0.008),
    ]


def _stack(walls):
    etype = np.concatenate([w.etype for w in walls]).astype(np.int64)
    geo = np.vstack([w.geo for w in walls])
    return etype, geo


def _brute_wall_pairs(xs, rs, alive, skin, etype, geo):
    out = set()
    for s in range(xs.shape[0]):
        if not alive[s]:
            continue
        for e in range(etype.shape[0]):
            d = closest_point(etype[e], geo[e], xs[s, 0], xs[s, 1], xs[s, 2])[6]
            if d < rs[s] + skin and (etype[e] != PLANE or d > -rs[s] - skin):
                out.add((s, e))
    return out


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("skin", [0.0, 5e-4, 2e-3])
def test_wall_pairs_equal_brute_force(seed, skin):
    """Plane, box (6 rectangles), cylinder + bottom disc, tilted disc, cone; 300 random spheres: the
    sphere-element list equals the brute-force set exactly."""
    rng = np.random.default_rng(10 + seed)
    xs, rs, _, alive = _random_config(rng, 300, 5e-4, 2.5e-3)
    etype, geo = _stack(_walls())
    ref = _brute_wall_pairs(xs, rs, alive, skin, etype, geo)
    assert len(ref) > 30
    r_max = float(rs.max())
    cell = 2 * r_max + skin
    dims = grid_dims(LOWER, UPPER, cell)
    start, elems = build_wall_pairs(xs, rs, alive, skin, etype, geo, LOWER, UPPER, cell, dims, r_max)
    got = set()
    for s in range(xs.shape[0]):
        for e in elems[start[s]:start[s + 1]]:
            got.add((s, int(e)))
    assert len(got) == elems.shape[0], "duplicate (sphere, element) entries"
    assert got == ref


def test_no_contact_missed_during_a_pour():
    """Pour of 150 spheres (1.5 and 2 mm, G = 1e7 Pa) and 10 square_four clumps into an open box on a floor, 0.25 s,
    checked at 25 moments: every sphere pair of different bodies with |x_i - x_j| < r_i + r_j is in
    the current list (neighbour_state() start/nbr), every sphere touching a wall element (distance < r) is in
    the wall list (neighbour_state() wstart/welem), and the list holds only pairs within the cut-off of the
    last build; rebuilds < 10 % of the steps."""
    sim = make_sim(
        e=0.3, mu_s=0.5, mu_r=0.1, tangential="mindlin", rolling="type_a", gravity=(0, 0, -9.81),
        domain=((-0.03, -0.03, -0.01), (0.03, 0.03, 0.09)), g_soil=1e7,
    )
    sim.add_template(ClumpTemplate.sphere("small", 0.0015))
    sim.add_template(ClumpTemplate.sphere("big", 0.002))
    sim.add_template(builtin_template("square_four"))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    sim.add_wall(P.box("box", "steel", (-0.015, -0.015, 0.0), (0.015, 0.015, 0.08),
                       faces=("x_min", "x_max", "y_min", "y_max")))
    sim.add_insertion(Insertion("spheres", "soil", {"small": 0.5, "big": 0.5},
                                BoxRegion((-0.013, -0.013, 0.005), (0.013, 0.013, 0.045)), count=150,
                                velocity=(0, 0, -0.5)))
    sim.add_insertion(Insertion("clumps", "soil", {"square_four": 1.0},
                                BoxRegion((-0.014, -0.014, 0.05), (0.014, 0.014, 0.08)), count=10))
    checks = []

    def check(s):
        xs, rs, body, alive = s.xs, s.rs, s.sbody, s.salive
        listed = _pairs_from_csr(nl_field(s, "start"), nl_field(s, "nbr"))
        touching = _brute_sphere_pairs(xs, rs, body, alive, 0.0)
        missing = touching - listed
        assert not missing, f"t = {s.time:.4f} s: contacts not in the list: {sorted(missing)[:5]}"
        # nothing listed beyond the cut-off at the build positions
        xr = nl_field(s, "xs_ref")
        for i, j in listed:
            assert np.linalg.norm(xr[i] - xr[j]) < rs[i] + rs[j] + s.skin
        wlisted = set()
        wstart, welem = nl_field(s, "wstart"), nl_field(s, "welem")
        for i in range(xs.shape[0]):
            for e in welem[wstart[i]:wstart[i + 1]]:
                wlisted.add((i, int(e)))
        wtouch = _brute_wall_pairs(xs, rs, alive, 0.0, s.etype, s.geo)
        assert not (wtouch - wlisted), f"t = {s.time:.4f} s: wall contacts missing"
        checks.append((len(touching), len(wtouch)))

    sim.run(0.25, snapshot_every=0.01, on_snapshot=check)
    assert len(checks) >= 25
    assert sim.stats.inserted == {"spheres": 150, "clumps": 10}
    assert sim.n_alive == 160
    n_sphere_contacts = [c[0] for c in checks]
    n_wall_contacts = [c[1] for c in checks]
    assert max(n_sphere_contacts) > 100 and max(n_wall_contacts) > 30, "the pour must form contacts"
    assert 0 < sim.stats.rebuilds < 0.1 * sim.stats.steps
