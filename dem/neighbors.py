"""Neighbour search: a cell grid and Verlet lists with a skin, rebuilt only when needed.

Sphere pairs are kept in a half list in CSR form: every pair of spheres of different bodies within
r_i + r_j + skin is listed once, under the sphere that owns it (`_owns`: balanced between the two),
as ``nbr[start[i]:start[i+1]]``, partners sorted ascending. Sphere-wall
pairs use the same form with element indices. Per-pair state (tangential displacement) lives in
arrays aligned with these lists; `transfer_history` carries it over to a new list by merging the
sorted rows, so a rebuild never loses a contact's history.

The list is valid while no sphere has moved more than skin/2 since the build (and no wall point
more than skin minus the largest sphere displacement); the time loop checks this every step.

All kernels write only to their own output rows, so results do not depend on the thread count.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from .jit import kernel, parallel_kernel
from .walls.elements import PLANE
from .walls.geometry import closest_point, element_aabb


@kernel
def grid_dims(lower, upper, cell_size):
    """Number of cells per axis (at least 1) for a grid of ``cell_size`` (m) over the domain."""
    dims = np.empty(3, dtype=np.int64)
    for k in range(3):
        n = int((upper[k] - lower[k]) / cell_size)
        dims[k] = max(n, 1)
    return dims


@kernel
def _cell_coord(x, lower, cell_size, dim):
    c = int((x - lower) / cell_size)
    if c < 0:
        return 0
    if c >= dim:
        return dim - 1
    return c


@kernel
def bin_spheres(xs, alive, lower, cell_size, dims):
    """Counting sort of live spheres into cells.

    Returns
    -------
    cell_start : (n_cells + 1,) int64
    cell_items : (n_live,) int64, sphere indices grouped by cell, ascending within a cell
    sphere_cell : (n_spheres,) int64, cell of each sphere (-1 if dead)
    """
    ns = xs.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    sphere_cell = np.full(ns, -1, dtype=np.int64)
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(ns):
        if alive[i]:
            cx = _cell_coord(xs[i, 0], lower[0], cell_size, dims[0])
            cy = _cell_coord(xs[i, 1], lower[1], cell_size, dims[1])
            cz = _cell_coord(xs[i, 2], lower[2], cell_size, dims[2])
            c = (cz * dims[1] + cy) * dims[0] + cx
            sphere_cell[i] = c
            counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    cell_items = np.empty(counts[ncell], dtype=np.int64)
    fill = counts[:ncell].copy()
    for i in range(ns):
        c = sphere_cell[i]
        if c >= 0:
            cell_items[fill[c]] = i
            fill[c] += 1
    return cell_start, cell_items, sphere_cell


@kernel
def _owns(i, j):
    """Whether sphere i (not j) holds the pair (i, j) in the half list.

    The lower index owns pairs with an even index sum, the higher one the others, so every sphere
    holds about half of its pairs whatever its index. (With "the lower index owns", the first
    spheres would hold most pairs and the parallel pair loop would split its work 3:1.)
    """
    return (i < j) == ((i + j) % 2 == 0)


@kernel
def _visit_pairs(i, xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, out, write_at):
    """Count (write_at < 0) or write the partners j of the pairs sphere i owns; returns the count."""
    c = sphere_cell[i]
    cx = c % dims[0]
    cy = (c // dims[0]) % dims[1]
    cz = c // (dims[0] * dims[1])
    n = 0
    xi, yi, zi, ri, bi = xs[i, 0], xs[i, 1], xs[i, 2], rs[i], body[i]
    for dz in range(-1, 2):
        z = cz + dz
        if z < 0 or z >= dims[2]:
            continue
        for dy in range(-1, 2):
            y = cy + dy
            if y < 0 or y >= dims[1]:
                continue
            for dx in range(-1, 2):
                x = cx + dx
                if x < 0 or x >= dims[0]:
                    continue
                cc = (z * dims[1] + y) * dims[0] + x
                for k in range(cell_start[cc], cell_start[cc + 1]):
                    j = cell_items[k]
                    if j == i or not _owns(i, j) or body[j] == bi or not alive[j]:
                        continue
                    ddx = xs[j, 0] - xi
                    ddy = xs[j, 1] - yi
                    ddz = xs[j, 2] - zi
                    cut = ri + rs[j] + skin
                    if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                        if write_at >= 0:
                            out[write_at + n] = j
                        n += 1
    if write_at >= 0:
        # insertion sort of the (short) row so rows are ascending for history merging
        for a in range(write_at + 1, write_at + n):
            v = out[a]
            b = a - 1
            while b >= write_at and out[b] > v:
                out[b + 1] = out[b]
                b -= 1
            out[b + 1] = v
    return n


@parallel_kernel
def _count_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, counts):
    dummy = np.empty(0, dtype=np.int64)
    for i in prange(xs.shape[0]):
        if alive[i]:
            counts[i + 1] = _visit_pairs(
                i, xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, dummy, -1
            )
        else:
            counts[i + 1] = 0


@parallel_kernel
def _fill_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, start, nbr):
    for i in prange(xs.shape[0]):
        if alive[i]:
            _visit_pairs(i, xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, nbr, start[i])


@kernel
def build_sphere_pairs(xs, rs, body, alive, skin, lower, cell_size, dims):
    """Half Verlet list of sphere pairs (CSR, each pair once). Returns (start (ns+1,), nbr (n_pairs,))."""
    cell_start, cell_items, sphere_cell = bin_spheres(xs, alive, lower, cell_size, dims)
    ns = xs.shape[0]
    start = np.zeros(ns + 1, dtype=np.int64)
    _count_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, start)
    for i in range(ns):
        start[i + 1] += start[i]
    nbr = np.empty(start[ns], dtype=np.int64)
    _fill_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell, start, nbr)
    return start, nbr


@kernel
def reverse_index(start, nbr, ns):
    """Slots of the pairs grouped by their second member j, in pair order within a group.

    Returns (rstart (ns+1,), rslot (n_pairs,)): the pairs where sphere j is the partner have the
    slots rstart[j]:rstart[j+1]; rslot[k] is the slot of pair k.
    """
    rstart = np.zeros(ns + 1, dtype=np.int64)
    for k in range(nbr.shape[0]):
        rstart[nbr[k] + 1] += 1
    for j in range(ns):
        rstart[j + 1] += rstart[j]
    fill = rstart[:ns].copy()
    rslot = np.empty(nbr.shape[0], dtype=np.int64)
    for i in range(ns):
        for k in range(start[i], start[i + 1]):
            j = nbr[k]
            rslot[k] = fill[j]
            fill[j] += 1
    return rstart, rslot


@parallel_kernel
def transfer_history(old_start, old_nbr, old_hist, new_start, new_nbr, new_hist):
    """Copy per-pair state rows from the old list to the new one (zeros for new pairs).

    Rows of both lists must be sorted ascending. Spheres beyond the old list (inserted since) get
    zeros.
    """
    n_old = old_start.shape[0] - 1
    width = new_hist.shape[1]
    for i in prange(new_start.shape[0] - 1):
        a = old_start[i] if i < n_old else 0
        a_end = old_start[i + 1] if i < n_old else 0
        for k in range(new_start[i], new_start[i + 1]):
            j = new_nbr[k]
            while a < a_end and old_nbr[a] < j:
                a += 1
            if a < a_end and old_nbr[a] == j:
                for c in range(width):
                    new_hist[k, c] = old_hist[a, c]
            else:
                for c in range(width):
                    new_hist[k, c] = 0.0


@kernel
def bin_elements(etype, geo, lower, upper, cell_size, dims, margin):
    """Register each wall element in every cell its bounding box (grown by ``margin``) touches.

    Returns (cell_start (n_cells+1,), cell_elems) with element indices ascending within a cell.
    """
    ne = etype.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    box = np.empty(6)
    lo = np.empty((ne, 3), dtype=np.int64)
    hi = np.empty((ne, 3), dtype=np.int64)
    counts = np.zeros(ncell + 1, dtype=np.int64)
    for e in range(ne):
        element_aabb(etype[e], geo[e], lower, upper, box)
        empty = False
        for k in range(3):
            a = box[k] - margin
            b = box[3 + k] + margin
            if b < lower[k] or a > upper[k]:
                empty = True
            lo[e, k] = _cell_coord(a, lower[k], cell_size, dims[k])
            hi[e, k] = _cell_coord(b, lower[k], cell_size, dims[k])
        if empty:
            lo[e, 0] = 1
            hi[e, 0] = 0
        for z in range(lo[e, 2], hi[e, 2] + 1):
            for y in range(lo[e, 1], hi[e, 1] + 1):
                for x in range(lo[e, 0], hi[e, 0] + 1):
                    counts[(z * dims[1] + y) * dims[0] + x + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    cell_start = counts.copy()
    fill = counts[:ncell].copy()
    cell_elems = np.empty(counts[ncell], dtype=np.int64)
    for e in range(ne):
        for z in range(lo[e, 2], hi[e, 2] + 1):
            for y in range(lo[e, 1], hi[e, 1] + 1):
                for x in range(lo[e, 0], hi[e, 0] + 1):
                    c = (z * dims[1] + y) * dims[0] + x
                    cell_elems[fill[c]] = e
                    fill[c] += 1
    return cell_start, cell_elems


@kernel
def _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, out, write_at):
    c = sphere_cell[i]
    n = 0
    for k in range(cell_start[c], cell_start[c + 1]):
        e = cell_elems[k]
        res = closest_point(etype[e], geo[e], xs[i, 0], xs[i, 1], xs[i, 2])
        d = res[6]
        if d < rs[i] + skin and (etype[e] != PLANE or d > -rs[i] - skin):
            if write_at >= 0:
                out[write_at + n] = e
            n += 1
    return n


@parallel_kernel
def _count_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, counts):
    dummy = np.empty(0, dtype=np.int64)
    for i in prange(xs.shape[0]):
        if alive[i]:
            counts[i + 1] = _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, dummy, -1)
        else:
            counts[i + 1] = 0


@parallel_kernel
def _fill_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, start, nbr):
    for i in prange(xs.shape[0]):
        if alive[i]:
            _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, nbr, start[i])


@kernel
def build_wall_pairs(xs, rs, alive, skin, etype, geo, lower, upper, cell_size, dims, r_max):
    """Sphere-element Verlet list (CSR by sphere). Returns (start (ns+1,), elems (n_pairs,))."""
    ns = xs.shape[0]
    start = np.zeros(ns + 1, dtype=np.int64)
    if etype.shape[0] == 0:
        return start, np.empty(0, dtype=np.int64)
    _, _, sphere_cell = bin_spheres(xs, alive, lower, cell_size, dims)
    cell_start, cell_elems = bin_elements(etype, geo, lower, upper, cell_size, dims, r_max + skin)
    _count_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, start)
    for i in range(ns):
        start[i + 1] += start[i]
    nbr = np.empty(start[ns], dtype=np.int64)
    _fill_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, start, nbr)
    return start, nbr
