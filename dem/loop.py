"""The compiled time loop: runs a segment of steps with neighbour rebuilds inside it.

`run_segment` is one numba function; Python calls it once per segment (between insertion events,
output snapshots and progress updates, typically thousands of steps) and never inside a step.
Neighbour lists are rebuilt inside the loop when the skin is used up; because rebuilds allocate
new arrays, the list state travels as a tuple that the call returns.

The list state tuple ``nl`` holds, in order:
    start, nbr, hist, rstart, rslot, pj, ptouch, fs, ts, trs, ms    (sphere pairs; fs, ts, trs, ms per sphere)
    wstart, welem, whist, wtouch, wf, wcp                           (sphere-wall pairs)
    xs_ref (ns, 3), wq_ref (nw, 4), wt_ref (nw, 3)                   (poses at the last build)
"""

from __future__ import annotations

import numpy as np

from .forces import PJ_WIDTH, body_forces, sphere_pair_forces, wall_totals
from .integrate import drift, kick
from .jit import kernel
from .neighbors import bin_spheres, grid_dims, reverse_index, sphere_pairs_in_cells, transfer_history, wall_pairs_in_cells
from .walls.motion import advance_walls, max_wall_displacement

# names of the entries of the neighbour state tuple, in order (the docstring above explains them)
NL_FIELDS = (
    "start", "nbr", "hist", "rstart", "rslot", "pj", "ptouch", "fs", "ts", "trs", "ms",
    "wstart", "welem", "whist", "wtouch", "wf", "wcp",
    "xs_ref", "wq_ref", "wt_ref",
)

# indices into the int64 counters array returned by run_segment
C_STEPS = 0
C_REBUILDS = 1
C_REMOVED = 2


@kernel
def empty_lists(ns, nw, hist_width):
    """A neighbour state that forces a build at the first step (contact history of
    ``hist_width`` columns, `dem.contact.models.ContactModel.history_width`)."""
    z = np.zeros(ns + 1, dtype=np.int64)
    e = np.empty(0, dtype=np.int64)
    h = np.empty((0, hist_width))
    return (
        z, e, h, z.copy(), e.copy(), np.empty((0, PJ_WIDTH)), np.empty(0, dtype=np.uint8),
        np.zeros((ns, 3)), np.zeros((ns, 3)),
        np.zeros((ns, 3)), np.zeros(ns),
        z.copy(), e.copy(), h.copy(), np.empty(0, dtype=np.uint8), np.empty((0, 3)), np.empty((0, 3)),
        np.full((ns, 3), np.inf), np.zeros((nw, 4)), np.zeros((nw, 3)),
    )


@kernel
def particle_grid(xs, salive, lower, upper, cell_size):
    """Cell grid over the live spheres' bounding box (grown by a cell, clipped to the domain).

    Covering the particles rather than the whole domain keeps a rebuild's cost proportional to the
    particles, not to the domain's volume; a sparse cloud gets larger cells so the grid never has
    more than max(8 n, 4096) cells. Returns (lower (3,), upper (3,), cell_size, dims (3,)).
    """
    lo = upper.copy()
    hi = lower.copy()
    n = 0
    for i in range(xs.shape[0]):
        if salive[i]:
            n += 1
            for c in range(3):
                lo[c] = min(lo[c], xs[i, c])
                hi[c] = max(hi[c], xs[i, c])
    if n == 0:
        ext = max(upper[0] - lower[0], max(upper[1] - lower[1], upper[2] - lower[2]))
        return lower.copy(), upper.copy(), ext, np.ones(3, dtype=np.int64)
    for c in range(3):
        lo[c] = max(lower[c], lo[c] - cell_size)
        hi[c] = min(upper[c], hi[c] + cell_size)
        if hi[c] <= lo[c]:
            hi[c] = lo[c] + cell_size
    cs = cell_size
    dims = grid_dims(lo, hi, cs)
    limit = max(8 * n, 4096)
    while dims[0] * dims[1] * dims[2] > limit:
        cs *= 1.26
        dims = grid_dims(lo, hi, cs)
    return lo, hi, cs, dims


@kernel
def rebuild(nl, xs, rs, sbody, salive, skin, lower, upper, cell_size, r_max, etype, geo, wq, wt):
    """New sphere and wall lists at the current positions, history carried over."""
    lower, upper, cell_size, dims = particle_grid(xs, salive, lower, upper, cell_size)
    (start, nbr, hist, _rs, _rp, _pj, _pt, _fs, _ts, _trs, _ms,
     wstart, welem, whist, _wt, _wf, _wcp, _xr, _qr, _tr) = nl
    ns = xs.shape[0]
    cell_start, cell_items, sphere_cell = bin_spheres(xs, salive, lower, cell_size, dims)
    n_start, n_nbr = sphere_pairs_in_cells(xs, rs, sbody, salive, skin, dims, cell_start, cell_items, sphere_cell)
    n_hist = np.empty((n_nbr.shape[0], hist.shape[1]))
    transfer_history(start, nbr, hist, n_start, n_nbr, n_hist)
    rstart, rslot = reverse_index(n_start, n_nbr, ns)
    np_ = n_nbr.shape[0]
    w_start, w_elem = wall_pairs_in_cells(xs, rs, salive, skin, etype, geo, lower, upper, cell_size, dims, r_max,
                                          sphere_cell)
    w_hist = np.empty((w_elem.shape[0], whist.shape[1]))
    transfer_history(wstart, welem, whist, w_start, w_elem, w_hist)
    nw_ = w_elem.shape[0]
    return (
        n_start, n_nbr, n_hist, rstart, rslot,
        np.zeros((np_, PJ_WIDTH)), np.zeros(np_, dtype=np.uint8), np.zeros((ns, 3)), np.zeros((ns, 3)), np.zeros((ns, 3)), np.zeros(ns),
        w_start, w_elem, w_hist, np.zeros(nw_, dtype=np.uint8), np.zeros((nw_, 3)), np.zeros((nw_, 3)),
        xs.copy(), wq.copy(), wt.copy(),
    )


@kernel
def run_segment(
    n_steps, t0, dt, force_rebuild, nl,
    # bodies
    xb, vb, lb, wb, bq, bprin, bmass, bclump, balive, bstart, fb, tb,
    # spheres
    boff, xs, vs, ws, rs, sbody, smat, salive, disp2,
    # walls
    etype, ewall, geo_local, geo, estart, wmat, wq, wt, wvel, wom, wpivot, wref_local, wref, wradius,
    mstart, mtimes, mvel, momg, mctr, wall_f, wall_t, wall_f_sum, wall_t_sum,
    # model and domain
    table, gravity, tang_code, roll_code, lower, upper, skin, cell_size, r_max,
    max_overlap, max_speed, err, counters,
):
    """Advance ``n_steps`` steps from time t0 (s). Stops early when a kernel sets an error flag.

    wall_f_sum / wall_t_sum accumulate per-wall force and torque over the steps (for means).
    counters (int64) gets [steps done, neighbour rebuilds, bodies removed] added.
    Returns the (possibly rebuilt) neighbour state ``nl``.
    """
    half = 0.5 * dt
    max_speed2 = max_speed * max_speed
    need = force_rebuild
    n_walls = wq.shape[0]
    for it in range(n_steps):
        t = t0 + it * dt
        (start, nbr, hist, rstart, rslot, pj, ptouch, fs, ts, trs, ms,
         wstart, welem, whist, wtouch, wf, wcp, xs_ref, wq_ref, wt_ref) = nl
        kick(vb, lb, wb, fb, tb, bmass, bprin, bq, bclump, balive, half)
        removed = drift(
            xb, vb, lb, wb, bq, bprin, bclump, balive, bstart, boff, xs, vs, ws, salive, xs_ref,
            disp2, dt, lower, upper, max_speed2, err,
        )
        if err[0] != 0:
            err[2] = it
            break
        if removed > 0:
            counters[C_REMOVED] += removed
            need = True
        advance_walls(t, dt, mstart, mtimes, mvel, momg, mctr, wq, wt, wvel, wom, wpivot,
                      wref_local, wref, estart, etype, geo_local, geo)
        if not need:
            dmax = np.sqrt(np.max(disp2)) if disp2.shape[0] > 0 else 0.0
            if 2.0 * dmax > skin:
                need = True
            elif n_walls > 0 and dmax + max_wall_displacement(wq, wt, wq_ref, wt_ref, wradius, lower, upper, mstart) > skin:
                need = True
        if need:
            nl = rebuild(nl, xs, rs, sbody, salive, skin, lower, upper, cell_size, r_max, etype, geo, wq, wt)
            (start, nbr, hist, rstart, rslot, pj, ptouch, fs, ts, trs, ms,
             wstart, welem, whist, wtouch, wf, wcp, xs_ref, wq_ref, wt_ref) = nl
            counters[C_REBUILDS] += 1
            need = False
        sphere_pair_forces(
            start, nbr, hist, xs, vs, ws, rs, sbody, smat, salive, xb, bmass, table,
            tang_code, roll_code, dt, max_overlap, fs, ts, trs, ms, rslot, pj, ptouch, err,
        )
        body_forces(
            bstart, balive, xb, lb, wb, bq, bprin, bclump, bmass, gravity,
            rstart, fs, ts, trs, ms, pj, ptouch,
            wstart, welem, whist, wtouch, wf, wcp, etype, geo, ewall, wmat, wvel, wom, wpivot,
            xs, vs, ws, rs, smat, salive, table, tang_code, roll_code, dt, max_overlap,
            fb, tb, err,
        )
        kick(vb, lb, wb, fb, tb, bmass, bprin, bq, bclump, balive, half)
        if n_walls > 0:
            wall_totals(welem, wtouch, wf, wcp, ewall, wref, n_walls, wall_f, wall_t)
            for w in range(n_walls):
                for c in range(3):
                    wall_f_sum[w, c] += wall_f[w, c]
                    wall_t_sum[w, c] += wall_t[w, c]
        counters[C_STEPS] += 1
        if err[0] != 0:
            err[2] = it
            break
    return nl
