"""The compiled placement kernel (dem/placement.py) against plain NumPy references."""

import numpy as np
import pytest

from dem.placement import REGION_BOX, REGION_CYLINDER, _next_kind, _uniform, place_batch
from dem.mass_properties import mass_properties
from dem.mixture import Mixture
from dem.templates import builtin_template

MASK64 = (1 << 64) - 1


def splitmix64_reference(seed: int, n: int) -> np.ndarray:
    """SplitMix64 (Steele, Lea & Flood 2014) in Python integers, as doubles in [0, 1)."""
    out, x = [], seed
    for _ in range(n):
        x = (x + 0x9E3779B97F4A7C15) & MASK64
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
        z ^= z >> 31
        out.append((z >> 11) * 2.0**-53)
    return np.array(out)


def test_uniform_stream_is_splitmix64():
    state = np.array([12345], dtype=np.uint64)
    got = np.array([_uniform(state) for _ in range(2000)])
    np.testing.assert_array_equal(got, splitmix64_reference(12345, 2000))
    assert 0.0 <= got.min() and got.max() < 1.0 and abs(got.mean() - 0.5) < 0.02


def test_next_kind_follows_the_mixture_rule():
    rng = np.random.default_rng(3)
    fractions, masses = np.array([0.5, 0.0, 0.3, 0.2]), np.array([1e-4, 2e-4, 3e-4, 5e-5])
    counts = np.zeros(4, dtype=np.int64)
    agree = 0
    for _ in range(500):
        per = counts * masses
        deficit = np.where(fractions > 0, (fractions * (per.sum() + masses) - per) / masses, -np.inf)
        k = _next_kind(counts, masses, fractions)
        # the largest deficit; a near tie may go either way at rounding level (fused multiply-add)
        assert fractions[k] > 0 and deficit[k] >= deficit.max() - 1e-9 * abs(deficit.max())
        agree += k == int(np.argmax(deficit))
        k = k if rng.random() < 0.8 else int(rng.choice([0, 2, 3]))  # also off-plan records
        counts[k] += 1
    assert agree >= 450


def test_record_many_equals_record_one_by_one():
    a, b = (Mixture({"x": 0.6, "y": 0.4}, [1.0, 2.0]) for _ in range(2))
    idx = [0, 1, 1, 0, 0, 1, 0]
    for k in idx:
        a.record(k)
    b.record_many(idx)
    np.testing.assert_array_equal(a.counts, b.counts)


def _templates(names, density=1250.0):
    props = [mass_properties(builtin_template(n), density) for n in names]
    s_max = max(p.radii.shape[0] for p in props)
    off, rad = np.zeros((len(props), s_max, 3)), np.zeros((len(props), s_max))
    nsph = np.array([p.radii.shape[0] for p in props], dtype=np.int64)
    for k, p in enumerate(props):
        off[k, : nsph[k]] = p.body_offsets
        rad[k, : nsph[k]] = p.radii
    bounding = np.array([p.bounding_radius for p in props])
    return off, rad, nsph, bounding, np.array([p.mass for p in props])


def _spheres(centres, quats, kinds, off, rad, nsph):
    """World positions and radii of every placed sphere (NumPy reference of the kernel's rotation)."""
    pts, rs = [], []
    for c, q, k in zip(centres, quats, kinds):
        w, x, y, z = q
        rot = np.array([
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ])
        pts.append(c + off[k, : nsph[k]] @ rot.T)
        rs.append(rad[k, : nsph[k]])
    return np.vstack(pts), np.concatenate(rs)


@pytest.mark.parametrize("region_kind", [REGION_BOX, REGION_CYLINDER])
def test_placed_particles_overlap_nothing_and_stay_in_the_region(region_kind):
    off, rad, nsph, bounding, masses = _templates(["dual_sphere", "square_four", "straight_four"])
    fractions = np.array([0.3, 0.3, 0.4])
    # spheres already there: a layer the new particles must avoid
    rng = np.random.default_rng(0)
    xs = np.column_stack([rng.uniform(-0.02, 0.02, 60), rng.uniform(-0.02, 0.02, 60), rng.uniform(0.0, 0.01, 60)])
    rs = np.full(60, 0.003)
    alive = np.ones(60, dtype=bool)
    alive[::7] = False  # dead spheres do not count
    if region_kind == REGION_BOX:
        region = np.array([-0.025, -0.025, 0.0, 0.025, 0.025, 0.05])
    else:
        region = np.array([0.0, 0.0, 0.0, 0.025, 0.05, 0.0])
    counts = np.zeros(3, dtype=np.int64)
    n, kinds, centres, quats, status = place_batch(
        99, xs, rs, alive, 2 * rad.max(), region_kind, region, off, rad, nsph, bounding, masses, fractions,
        counts, 0.0, 200, -1.0, 200, 500, True,
    )
    assert n > 50 and status in (0, 1, 2)
    kinds, centres, quats = kinds[:n], centres[:n], quats[:n]
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(counts, np.bincount(kinds, minlength=3))
    pts, prs = _spheres(centres, quats, kinds, off, rad, nsph)
    owner = np.repeat(np.arange(n), nsph[kinds])
    # brute force: no two spheres of different new particles overlap, none overlaps a live old one
    d = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
    other = owner[:, None] != owner[None, :]
    assert np.all(d[other] >= (prs[:, None] + prs[None, :])[other] * (1 - 1e-12))
    d_old = np.linalg.norm(pts[:, None, :] - xs[None, alive, :], axis=2)
    assert np.all(d_old >= prs[:, None] + rs[None, alive] - 1e-15)
    # every particle's bounding sphere inside the region
    m = bounding[kinds]
    if region_kind == REGION_BOX:
        assert np.all(centres - m[:, None] >= region[:3] - 1e-15) and np.all(centres + m[:, None] <= region[3:] + 1e-15)
    else:
        assert np.all(np.hypot(centres[:, 0], centres[:, 1]) + m <= region[3] + 1e-15)
        assert np.all(centres[:, 2] - m >= region[2] - 1e-15) and np.all(centres[:, 2] + m <= region[4] + 1e-15)


def test_same_seed_same_batch_and_mass_target_closest():
    off, rad, nsph, bounding, masses = _templates(["dual_sphere"])
    args = (np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=bool), 2 * rad.max(), REGION_BOX,
            np.array([-0.05, -0.05, 0.0, 0.05, 0.05, 0.1]), off, rad, nsph, bounding, masses, np.array([1.0]))
    target = 10.4 * masses[0]
    a = place_batch(5, *args, np.zeros(1, dtype=np.int64), 0.0, -1, target, 1000, 100, True)
    b = place_batch(5, *args, np.zeros(1, dtype=np.int64), 0.0, -1, target, 1000, 100, True)
    c = place_batch(6, *args, np.zeros(1, dtype=np.int64), 0.0, -1, target, 1000, 100, True)
    assert a[0] == b[0] == 10 and a[4] == 1  # 10 particles are closest to 10.4 particle masses
    np.testing.assert_array_equal(a[2][:10], b[2][:10])
    assert not np.array_equal(a[2][:10], c[2][:10])


def test_morton_order_keeps_neighbours_close():
    """Points of a grid in Z-order: a permutation, and on average far closer to the point before
    them than in a random order."""
    from dem.placement import morton_order

    g = np.stack(np.meshgrid(*[np.arange(16)] * 3, indexing="ij"), axis=-1).reshape(-1, 3) * 1.0
    rng = np.random.default_rng(0)
    g = g[rng.permutation(len(g))]
    order = morton_order(g, 1.0)
    np.testing.assert_array_equal(np.sort(order), np.arange(len(g)))
    step = np.linalg.norm(np.diff(g[order], axis=0), axis=1).mean()
    assert step < 2.0 < np.linalg.norm(np.diff(g, axis=0), axis=1).mean()
