"""Where a time step goes: each kernel of the compiled time loop timed alone on a simulation's state.

`kernel_times` calls the kernels of `dem.loop.run_segment` one by one, in the loop's order, on
copies of the simulation's current arrays (the simulation itself is not advanced), each many times,
and reports the best mean time per call. The sum is close to the wall time of a step when neighbour
rebuilds are rare; `rebuild` is listed per call (multiply by rebuilds / steps for its share).
`surrogate-cal bench --kernels` prints the table for the settled bench bed.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from . import jit
from .forces import body_forces, sphere_pair_forces, wall_totals
from .integrate import drift, kick
from .loop import NL_FIELDS, rebuild
from .walls.motion import advance_walls, max_wall_displacement


def kernel_times(sim, calls: int = 50, rounds: int = 7) -> dict[str, float]:
    """Microseconds per call of each kernel of a time step, on a copy of ``sim``'s state.

    Parameters
    ----------
    sim : a `dem.simulation.Simulation` that has run (it has neighbour lists).
    calls, rounds : each kernel is called ``calls`` times per round; the best round counts.

    Returns
    -------
    {kernel name: microseconds per call}, in the order the time loop calls them (``kick`` runs
    twice per step; ``step`` is the sum of one step's kernels without ``rebuild``).
    """
    if sim._nl is None:
        raise ValueError("kernel_times needs a simulation that has run: call sim.run(...) first")
    jit.set_threads(sim._auto_threads())
    s = copy.copy(sim)
    for name, value in vars(sim).items():
        if isinstance(value, np.ndarray):
            setattr(s, name, value.copy())
    nl = tuple(a.copy() for a in sim._nl)
    f = dict(zip(NL_FIELDS, nl))
    tang, roll = s.contact.codes[1], s.contact.codes[2]
    err = np.zeros(4, dtype=np.int64)
    dt = s.dt
    t_now = s.time

    def pairs():
        sphere_pair_forces(
            f["start"], f["nbr"], f["hist"], s.xs, s.vs, s.ws, s.rs, s.sbody, s.smat, s.salive, s.xb,
            s.bmass, s.table, tang, roll, dt, s.safety.max_overlap_fraction, f["fs"], f["ts"], f["trs"],
            f["ms"], f["rslot"], f["pj"], f["ptouch"], err,
        )

    def bodies():
        body_forces(
            s.bstart, s.balive, s.xb, s.lb, s.wb, s.bq, s.bprin, s.bclump, s.bmass, s.gravity,
            f["rstart"], f["fs"], f["ts"], f["trs"], f["ms"], f["pj"], f["ptouch"],
            f["wstart"], f["welem"], f["whist"], f["wtouch"], f["wf"], f["wcp"], s.etype, s.geo, s.ewall,
            s.wmat, s.wvel, s.wom, s.wpivot, s.xs, s.vs, s.ws, s.rs, s.smat, s.salive, s.table, tang, roll,
            dt, s.safety.max_overlap_fraction, s.fb, s.tb, err,
        )

    def check():
        dmax = np.sqrt(np.max(s.disp2)) if s.disp2.shape[0] > 0 else 0.0
        if len(s.walls):
            dmax += max_wall_displacement(s.wq, s.wt, f["wq_ref"], f["wt_ref"], s.wradius, s.lower, s.upper, s.mstart)
        return dmax

    kernels = {
        "kick": lambda: kick(s.vb, s.lb, s.wb, s.fb, s.tb, s.bmass, s.bprin, s.bq, s.bclump, s.balive, 0.5 * dt),
        "drift": lambda: drift(
            s.xb, s.vb, s.lb, s.wb, s.bq, s.bprin, s.bclump, s.balive, s.bstart, s.boff, s.xs, s.vs, s.ws,
            s.salive, f["xs_ref"], s.disp2, dt, s.lower, s.upper, s.safety.max_speed ** 2, err,
        ),
        "advance_walls": lambda: advance_walls(
            t_now, dt, s.mstart, s.mtimes, s.mvel, s.momg, s.mctr, s.wq, s.wt, s.wvel, s.wom, s.wpivot,
            s.wref_local, s.wref, s.estart, s.etype, s.geo_local, s.geo,
        ),
        "neighbour_check": check,
        "sphere_pair_forces": pairs,
        "body_forces": bodies,
        "wall_totals": lambda: wall_totals(
            f["welem"], f["wtouch"], f["wf"], f["wcp"], s.ewall, s.wref, len(s.walls), s.wall_f, s.wall_t,
        ),
        "rebuild": lambda: rebuild(
            nl, s.xs, s.rs, s.sbody, s.salive, s.skin, s.lower, s.upper, s.cell_size, s._r_max, s.etype,
            s.geo, s.wq, s.wt,
        ),
    }
    out = {}
    for name, fn in kernels.items():
        fn()  # compiled or loaded already by the run; this call touches the data
        best = np.inf
        for _ in range(rounds):
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            best = min(best, (time.perf_counter() - t0) / calls)
        out[name] = best * 1e6
    out["step"] = sum(v for k, v in out.items() if k != "rebuild") + out["kick"]
    return out
