"""Random sequential placement of particles, compiled: the inner loop of `dem.insertion`.

`place_batch` places the particles of one insertion batch: for each particle the template the
mixture needs next (the largest mass deficit, as `dem.mixture.Mixture.next_index`), then up to
``max_attempts`` random centres (uniform in the region, kept a bounding radius inside it) and
orientations (uniform, Shoemake's method), the first whose spheres overlap no sphere already in the
simulation or placed before it. Overlaps are found in a hash grid of cells (a cell per bounding
diameter of the largest particle), so a placement costs the same whatever the number of particles.

Random numbers come from a SplitMix64 stream (Steele, Lea & Flood 2014) seeded per batch from the
simulation's generator: explicit state, no global random state, the same for every thread count.
"""

from __future__ import annotations

import math

import numpy as np

from .integrate_math import quat_rotate_vec
from .jit import kernel

REGION_BOX = 0
REGION_CYLINDER = 1

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@kernel
def _uniform(state):
    """Next double in [0, 1) of the SplitMix64 stream whose state is state[0]."""
    state[0] += _GOLDEN
    z = state[0]
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@kernel
def _cell_hash(ix, iy, iz, size):
    h = (ix * 73856093) ^ (iy * 19349663) ^ (iz * 83492791)
    return ((h % size) + size) % size


@kernel
def _cell(x, cell):
    return int(math.floor(x / cell))


@kernel
def _grid_add(head, nxt, gx, gr, n, x, y, z, r, cell):
    size = head.shape[0]
    b = _cell_hash(_cell(x, cell), _cell(y, cell), _cell(z, cell), size)
    gx[n, 0] = x
    gx[n, 1] = y
    gx[n, 2] = z
    gr[n] = r
    nxt[n] = head[b]
    head[b] = n


@kernel
def _overlaps(head, nxt, gx, gr, x, y, z, r, cell):
    size = head.shape[0]
    cx, cy, cz = _cell(x, cell), _cell(y, cell), _cell(z, cell)
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            for dz in range(-1, 2):
                k = head[_cell_hash(cx + dx, cy + dy, cz + dz, size)]
                while k >= 0:
                    s = r + gr[k]
                    ex = x - gx[k, 0]
                    ey = y - gx[k, 1]
                    ez = z - gx[k, 2]
                    if ex * ex + ey * ey + ez * ez < s * s:
                        return True
                    k = nxt[k]
    return False


@kernel
def _next_kind(counts, masses, fractions):
    """The template with the largest mass deficit (first of equals), as Mixture.next_index."""
    total = 0.0
    for k in range(counts.shape[0]):
        total += counts[k] * masses[k]
    best = -1
    best_d = -math.inf
    for k in range(counts.shape[0]):
        if fractions[k] > 0.0:
            d = (fractions[k] * (total + masses[k]) - counts[k] * masses[k]) / masses[k]
            if best < 0 or d > best_d:
                best = k
                best_d = d
    return best


@kernel
def place_batch(
    seed, xs, rs, alive, cell, region_kind, region, offsets, radii, nsph, bounding, masses, fractions,
    counts, inserted_mass, target_count, target_mass, n_max, max_attempts, random_orientation,
):
    """Place up to ``n_max`` particles of one batch.

    Parameters
    ----------
    seed : int, the batch's random stream
    xs (ns, 3), rs (ns,), alive (ns,) bool : the spheres already in the simulation
    cell : hash grid cell (m), at least the largest sphere diameter
    region_kind : REGION_BOX (region = lower 3, upper 3) or REGION_CYLINDER (region = centre 3,
        radius, height, 0)
    offsets (k, s_max, 3), radii (k, s_max), nsph (k,) : sphere offsets in the body frame (m),
        radii (m) and sphere count of each mixture template
    bounding (k,), masses (k,), fractions (k,) : bounding radius about the centre of mass (m),
        particle mass (kg) and target mass fraction of each template
    counts (k,) int64 : particles of each template inserted so far (updated in place)
    inserted_mass : kg inserted so far; target_count (-1: none) or target_mass (kg, < 0: none)
    max_attempts, random_orientation : as `dem.insertion.Insertion`

    Returns
    -------
    (n_placed, kinds (n_max,), centres (n_max, 3), quaternions (n_max, 4), status) with status
    0 = n_max placed, 1 = the target count or mass is reached, 2 = a particle found no room.
    """
    ns = xs.shape[0]
    cap = ns + n_max * offsets.shape[1] + 1
    size = 1
    while size < 2 * cap:
        size *= 2
    head = np.full(size, -1, dtype=np.int64)
    nxt = np.empty(cap, dtype=np.int64)
    gx = np.empty((cap, 3))
    gr = np.empty(cap)
    n_grid = 0
    for s in range(ns):
        if alive[s]:
            _grid_add(head, nxt, gx, gr, n_grid, xs[s, 0], xs[s, 1], xs[s, 2], rs[s], cell)
            n_grid += 1
    state = np.empty(1, dtype=np.uint64)
    state[0] = np.uint64(seed)
    kinds = np.empty(n_max, dtype=np.int64)
    centres = np.empty((n_max, 3))
    quats = np.empty((n_max, 4))
    inserted = 0
    for c in range(counts.shape[0]):
        inserted += counts[c]
    mass = inserted_mass
    status = 0
    n = 0
    pts = np.empty((offsets.shape[1], 3))
    while n < n_max:
        k = _next_kind(counts, masses, fractions)
        if (target_count >= 0 and inserted >= target_count) or (
                target_mass >= 0.0 and mass + 0.5 * masses[k] >= target_mass):
            status = 1
            break
        m = bounding[k]
        placed = False
        q0, q1, q2, q3 = 1.0, 0.0, 0.0, 0.0
        px = py = pz = 0.0
        for a in range(max_attempts):
            u0, u1, u2 = _uniform(state), _uniform(state), _uniform(state)
            if region_kind == REGION_BOX:
                px = region[0] + m + (region[3] - region[0] - 2.0 * m) * u0
                py = region[1] + m + (region[4] - region[1] - 2.0 * m) * u1
                pz = region[2] + m + (region[5] - region[2] - 2.0 * m) * u2
            else:
                rho = (region[3] - m) * math.sqrt(u0)
                phi = 2.0 * math.pi * u1
                px = region[0] + rho * math.cos(phi)
                py = region[1] + rho * math.sin(phi)
                pz = region[2] + m + (region[4] - 2.0 * m) * u2
            if random_orientation:
                v0, v1, v2 = _uniform(state), _uniform(state), _uniform(state)
                sa, sb = math.sqrt(1.0 - v0), math.sqrt(v0)
                t1, t2 = 2.0 * math.pi * v1, 2.0 * math.pi * v2
                q0, q1, q2, q3 = sb * math.cos(t2), sa * math.sin(t1), sa * math.cos(t1), sb * math.sin(t2)
            free = True
            for s in range(nsph[k]):
                ox, oy, oz = quat_rotate_vec(q0, q1, q2, q3, offsets[k, s, 0], offsets[k, s, 1], offsets[k, s, 2])
                pts[s, 0] = px + ox
                pts[s, 1] = py + oy
                pts[s, 2] = pz + oz
                if _overlaps(head, nxt, gx, gr, pts[s, 0], pts[s, 1], pts[s, 2], radii[k, s], cell):
                    free = False
                    break
            if free:
                placed = True
                break
        if not placed:
            status = 2
            break
        for s in range(nsph[k]):
            _grid_add(head, nxt, gx, gr, n_grid, pts[s, 0], pts[s, 1], pts[s, 2], radii[k, s], cell)
            n_grid += 1
        kinds[n] = k
        centres[n, 0] = px
        centres[n, 1] = py
        centres[n, 2] = pz
        quats[n, 0] = q0
        quats[n, 1] = q1
        quats[n, 2] = q2
        quats[n, 3] = q3
        counts[k] += 1
        inserted += 1
        mass += masses[k]
        n += 1
    return n, kinds, centres, quats, status


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """The low 21 bits of each v spread to every third bit (for 3-d Morton keys)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def morton_order(points: np.ndarray, cell: float) -> np.ndarray:
    """Order (a permutation) of ``points`` (n, 3) along the Z-order curve of cells of size ``cell``.

    Bodies numbered in this order lie near their neighbours in memory, so the pair loop reads its
    partners from cache; inserted particles get it (a random placement order would scatter them).
    """
    if points.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    c = np.floor((points - points.min(axis=0)) / cell).astype(np.int64)
    key = _spread_bits(c[:, 0]) | (_spread_bits(c[:, 1]) << np.uint64(1)) | (_spread_bits(c[:, 2]) << np.uint64(2))
    return np.argsort(key, kind="stable")


def padded_spheres(templates) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-template sphere layouts as padded tables, the form `place_batch` reads.

    ``templates``: a sequence of (body-frame offsets (n, 3) m, radii (n,) m), or None for an entry
    not needed (left empty). Returns (offsets (k, s_max, 3), radii (k, s_max), counts (k,) int64).
    """
    s_max = max((len(t[1]) for t in templates if t is not None), default=1)
    offsets = np.zeros((len(templates), s_max, 3))
    radii = np.zeros((len(templates), s_max))
    counts = np.zeros(len(templates), dtype=np.int64)
    for k, t in enumerate(templates):
        if t is not None:
            n = len(t[1])
            counts[k] = n
            offsets[k, :n] = t[0]
            radii[k, :n] = t[1]
    return offsets, radii, counts
