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
    return (i < j) == ((i + j) & 1 == 0)  # (indices are >= 0: the parity by a mask)


@kernel
def _visit_pairs(i, xs, rs, body, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, out, write_at, cap):
    """Count the partners j of the pairs sphere i owns and (write_at >= 0) write the first ``cap``
    of them at out[write_at:], ascending; returns the count (a count above ``cap``: the row
    written is incomplete). The candidates are read in cell order (``cpos``: x, y, z, r and
    ``cbody`` of ``cell_items``, `cell_ordered`), the three cells of a stencil row as one run."""
    c = sphere_cell[i]
    cx = c % dims[0]
    cy = (c // dims[0]) % dims[1]
    cz = c // (dims[0] * dims[1])
    x_lo = max(cx - 1, 0)
    x_hi = min(cx + 1, dims[0] - 1)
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
            row = (z * dims[1] + y) * dims[0]
            for k in range(cell_start[row + x_lo], cell_start[row + x_hi + 1]):
                j = cell_items[k]
                # (the binned spheres are the live ones)
                if j == i or not _owns(i, j) or cbody[k] == bi:
                    continue
                ddx = cpos[k, 0] - xi
                ddy = cpos[k, 1] - yi
                ddz = cpos[k, 2] - zi
                cut = ri + cpos[k, 3] + skin
                if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                    if write_at >= 0 and n < cap:
                        out[write_at + n] = j
                    n += 1
    if write_at >= 0:
        # insertion sort of the (short) row so rows are ascending for history merging
        for a in range(write_at + 1, write_at + min(n, cap)):
            v = out[a]
            b = a - 1
            while b >= write_at and out[b] > v:
                out[b + 1] = out[b]
                b -= 1
            out[b + 1] = v
    return n


@parallel_kernel
def cell_ordered(xs, rs, body, cell_items):
    """Positions and radii (n_live, 4) and bodies (n_live,) of the binned spheres in cell order, so
    that a stencil's candidates are read in sequence."""
    m = cell_items.shape[0]
    cpos = np.empty((m, 4))
    cbody = np.empty(m, dtype=np.int64)
    for k in prange(m):
        j = cell_items[k]
        cpos[k, 0] = xs[j, 0]
        cpos[k, 1] = xs[j, 1]
        cpos[k, 2] = xs[j, 2]
        cpos[k, 3] = rs[j]
        cbody[k] = body[j]
    return cpos, cbody


# partners a row holds in the one-pass build's buffer; a longer row is found again in the second
# pass (same result, one more visit of that sphere's cells)
PAIR_ROW_CAP = 16
WALL_ROW_CAP = 8


@parallel_kernel
def _gather_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, cap, buf,
                         counts):
    for i in prange(xs.shape[0]):
        if alive[i]:
            counts[i + 1] = _visit_pairs(
                i, xs, rs, body, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, buf, i * cap, cap
            )
        else:
            counts[i + 1] = 0


@parallel_kernel
def _place_sphere_pairs(xs, rs, body, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, cap, buf, start, nbr):
    for i in prange(xs.shape[0]):
        n = start[i + 1] - start[i]
        if n <= cap:
            for k in range(n):
                nbr[start[i] + k] = buf[i * cap + k]
        else:
            _visit_pairs(i, xs, rs, body, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, nbr, start[i], n)


@kernel
def sphere_pairs_in_cells(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell):
    """`build_sphere_pairs` on spheres already binned (`bin_spheres`): one visit of each sphere's
    cells into a buffer of PAIR_ROW_CAP partners a sphere, then the rows packed (a longer row is
    visited again). Returns (start (ns+1,), nbr (n_pairs,))."""
    ns = xs.shape[0]
    cap = PAIR_ROW_CAP
    buf = np.empty(ns * cap, dtype=np.int64)
    start = np.zeros(ns + 1, dtype=np.int64)
    cpos, cbody = cell_ordered(xs, rs, body, cell_items)
    _gather_sphere_pairs(xs, rs, body, alive, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, cap, buf,
                         start)
    for i in range(ns):
        start[i + 1] += start[i]
    nbr = np.empty(start[ns], dtype=np.int64)
    _place_sphere_pairs(xs, rs, body, skin, dims, cell_start, cell_items, cpos, cbody, sphere_cell, cap, buf, start, nbr)
    return start, nbr


@kernel
def build_sphere_pairs(xs, rs, body, alive, skin, lower, cell_size, dims):
    """Half Verlet list of sphere pairs (CSR, each pair once). Returns (start (ns+1,), nbr (n_pairs,))."""
    cell_start, cell_items, sphere_cell = bin_spheres(xs, alive, lower, cell_size, dims)
    return sphere_pairs_in_cells(xs, rs, body, alive, skin, dims, cell_start, cell_items, sphere_cell)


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
def _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, out, write_at, cap):
    """Count the elements near sphere i and (write_at >= 0) write the first ``cap`` of them at
    out[write_at:], ascending (cells list their elements ascending); returns the count."""
    c = sphere_cell[i]
    n = 0
    for k in range(cell_start[c], cell_start[c + 1]):
        e = cell_elems[k]
        res = closest_point(etype[e], geo[e], xs[i, 0], xs[i, 1], xs[i, 2])
        d = res[6]
        if d < rs[i] + skin and (etype[e] != PLANE or d > -rs[i] - skin):
            if write_at >= 0 and n < cap:
                out[write_at + n] = e
            n += 1
    return n


@parallel_kernel
def _gather_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, cap, buf, counts):
    for i in prange(xs.shape[0]):
        if alive[i]:
            counts[i + 1] = _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, buf, i * cap, cap)
        else:
            counts[i + 1] = 0


@parallel_kernel
def _place_wall_pairs(xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, cap, buf, start, nbr):
    for i in prange(xs.shape[0]):
        n = start[i + 1] - start[i]
        if n <= cap:
            for k in range(n):
                nbr[start[i] + k] = buf[i * cap + k]
        else:
            _visit_walls(i, xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, nbr, start[i], n)


@kernel
def wall_pairs_in_cells(xs, rs, alive, skin, etype, geo, lower, upper, cell_size, dims, r_max, sphere_cell):
    """`build_wall_pairs` on spheres already binned (``sphere_cell`` from `bin_spheres`), one visit a
    sphere as `sphere_pairs_in_cells`. Returns (start (ns+1,), elems (n_pairs,))."""
    ns = xs.shape[0]
    start = np.zeros(ns + 1, dtype=np.int64)
    if etype.shape[0] == 0:
        return start, np.empty(0, dtype=np.int64)
    cell_start, cell_elems = bin_elements(etype, geo, lower, upper, cell_size, dims, r_max + skin)
    cap = WALL_ROW_CAP
    buf = np.empty(ns * cap, dtype=np.int64)
    _gather_wall_pairs(xs, rs, alive, skin, etype, geo, sphere_cell, cell_start, cell_elems, cap, buf, start)
    for i in range(ns):
        start[i + 1] += start[i]
    nbr = np.empty(start[ns], dtype=np.int64)
    _place_wall_pairs(xs, rs, skin, etype, geo, sphere_cell, cell_start, cell_elems, cap, buf, start, nbr)
    return start, nbr


@kernel
def build_wall_pairs(xs, rs, alive, skin, etype, geo, lower, upper, cell_size, dims, r_max):
    """Sphere-element Verlet list (CSR by sphere). Returns (start (ns+1,), elems (n_pairs,))."""
    _, _, sphere_cell = bin_spheres(xs, alive, lower, cell_size, dims)
    return wall_pairs_in_cells(xs, rs, alive, skin, etype, geo, lower, upper, cell_size, dims, r_max, sphere_cell)
