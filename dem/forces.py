"""Contact force kernels: the sphere-pair loop, wall contacts and the gather onto bodies.

The physics of a contact is `dem.contact.law.contact_law`, the same for sphere pairs and walls;
this module supplies each contact's geometry (overlap, normal, contact-point velocities,
effective radius and mass) and sums the results onto spheres, bodies and walls.

Two passes keep the result independent of the thread count (no atomics, no races):

1. `sphere_pair_forces` (parallel over spheres i) evaluates every listed pair (i, j) once; it
   sums what acts on i into per-sphere totals (only the thread owning i writes them) and stores
   what acts on j in the pair's slot. Slots are laid out by partner j (`rslot`, from
   `dem.neighbors.reverse_index`), so that the second pass reads them in sequence.
2. `body_forces` (parallel over bodies) adds, for every sphere of a body, the slots of the pairs
   where it is j (contiguous, in pair order), evaluates its wall contacts, adds
   gravity and the capped type A rolling torque, and writes the body force and torque. Wall-contact
   forces go to per-pair slots too; `wall_totals` sums them per wall in a fixed order.

Sign conventions: n points from j (or the wall) to i; forces are those acting on i.
"""

from __future__ import annotations

import math

from numba import prange

from .contact.cohesion import lens_area, wall_area
from .contact.law import contact_law
from .contact.models import ROLL_TYPE_A, ROLL_TYPE_C
from .contact.rolling import type_a_magnitude
from .jit import kernel, parallel_kernel
from .materials import P_COH, P_MU_R
from .walls.elements import TRIANGLE
from .integrate_math import omega_from_l
from .walls.geometry import FEATURE_EDGE, closest_point

# error codes (bit flags) reported by kernels; the Python side turns them into SimulationError
ERR_NAN = 1
ERR_OVERLAP = 2
ERR_SPEED = 4
PJ_WIDTH = 9  # columns of the per-pair partner slot (see sphere_pair_forces)



@parallel_kernel
def sphere_pair_forces(
    start, nbr, hist, xs, vs, ws, rs, sbody, smat, salive, xb, bmass, table,
    tang_code, roll_code, dt, max_overlap, fs, ts, trs, ms, rslot, pj, ptouch, err,
):
    """Evaluate all listed sphere pairs; results go to the per-pair slots.

    Parameters (arrays are float64 unless said)
    ----------
    start (ns+1,) int64, nbr (np,) int64 : half Verlet list (pairs owned by i, partners j)
    hist (np, w) : contact history per pair, updated in place: the tangential displacement (0:3, m),
        with type C rolling its stored moment (3:6, N m); w = ContactModel.history_width (3 or 6:
        a narrower history keeps the pair arrays in cache)
    xs, vs, ws (ns, 3) : sphere centre, velocity (m/s) and angular velocity (rad/s)
    rs (ns,) : radius (m); sbody, smat (ns,) int64 : owning body, material; salive (ns,) bool
    xb (nb, 3) : body centres of mass; bmass (nb,) kg
    table (n_mat, n_mat, P) : interaction table (dem.materials)
    tang_code, roll_code : sub-model codes (dem.contact.models)
    dt : time step (s); max_overlap : allowed overlap as a fraction of the smaller radius
    fs, ts, trs (ns, 3), ms (ns,) : per sphere i, the sum over the pairs it owns of the
        force, the tangential torque about its centre, the cdt rolling torque and the type A
        rolling moment over the pairs it owns (only the thread handling i writes them)
    rslot (np,) int64 : slot of pair k in pj and ptouch (slots grouped by partner j)
    pj (np, PJ_WIDTH) : per slot, what acts on j: force (0:3), tangential torque about j's centre
        (3:6), cdt or type C rolling torque (6:9), or the type A rolling moment (6)
    ptouch (np,) uint8 : per slot, 1 if the pair is in contact, else 0 (pj is then stale)
    err (4,) int64 : [flags, sphere index, -, overlap partner: sphere + 1, or -(wall + 1)]
    """
    ns = xs.shape[0]
    hw = hist.shape[1]
    for i in prange(ns):
        sfx = sfy = sfz = 0.0
        stx = sty = stz = 0.0
        srx = sry = srz = 0.0
        smr = 0.0
        for k in range(start[i], start[i + 1]):
            q = rslot[k]
            ptouch[q] = 0
            j = nbr[k]
            if not (salive[i] and salive[j]):
                continue
            dx = xs[i, 0] - xs[j, 0]
            dy = xs[i, 1] - xs[j, 1]
            dz = xs[i, 2] - xs[j, 2]
            d2 = dx * dx + dy * dy + dz * dz
            ri = rs[i]
            rj = rs[j]
            rsum = ri + rj
            if d2 >= rsum * rsum:
                if hist[k, 0] != 0.0 or hist[k, 1] != 0.0 or hist[k, 2] != 0.0 or (
                        hw > 3 and (hist[k, 3] != 0.0 or hist[k, 4] != 0.0 or hist[k, 5] != 0.0)):
                    for c in range(hw):
                        hist[k, c] = 0.0
                continue
            d = math.sqrt(d2)
            delta = rsum - d
            if d > 0.0:
                nx, ny, nz = dx / d, dy / d, dz / d
            else:
                nx, ny, nz = 0.0, 0.0, 1.0
            if delta > max_overlap * min(ri, rj):
                err[0] |= ERR_OVERLAP
                err[1] = i
                err[3] = j + 1  # the partner: sphere j (walls: -(wall + 1))
            ci = ri - 0.5 * delta
            cj = rj - 0.5 * delta
            # relative velocity of the contact points: v_i - v_j - (c_i w_i + c_j w_j) x n
            wx = ci * ws[i, 0] + cj * ws[j, 0]
            wy = ci * ws[i, 1] + cj * ws[j, 1]
            wz = ci * ws[i, 2] + cj * ws[j, 2]
            vrx = vs[i, 0] - vs[j, 0] - (wy * nz - wz * ny)
            vry = vs[i, 1] - vs[j, 1] - (wz * nx - wx * nz)
            vrz = vs[i, 2] - vs[j, 2] - (wx * ny - wy * nx)
            bi = sbody[i]
            bj = sbody[j]
            mstar = bmass[bi] * bmass[bj] / (bmass[bi] + bmass[bj])
            rstar = ri * rj / rsum
            p = table[smat[i], smat[j]]
            area = lens_area(d2, ri, rj) if p[P_COH] > 0.0 else 0.0
            inertia_c = 0.0
            h3 = h4 = h5 = 0.0
            if roll_code == ROLL_TYPE_C:
                ai = bmass[bi] * ri * ri
                aj = bmass[bj] * rj * rj
                inertia_c = 1.4 * ai * aj / (ai + aj)
                h3, h4, h5 = hist[k, 3], hist[k, 4], hist[k, 5]
            (fx, fy, fz, ftx, fty, ftz, fel, rx, ry, rz,
             hist[k, 0], hist[k, 1], hist[k, 2], h3, h4, h5) = contact_law(
                delta, nx, ny, nz, vrx, vry, vrz,
                ws[i, 0] - ws[j, 0], ws[i, 1] - ws[j, 1], ws[i, 2] - ws[j, 2],
                rstar, mstar, area, inertia_c, p,
                hist[k, 0], hist[k, 1], hist[k, 2], h3, h4, h5, tang_code, roll_code, dt,
            )
            if roll_code == ROLL_TYPE_C:
                hist[k, 3], hist[k, 4], hist[k, 5] = h3, h4, h5
            # torque of the tangential force about each sphere centre: -c (n x F_t)
            cx = ny * ftz - nz * fty
            cy = nz * ftx - nx * ftz
            cz = nx * fty - ny * ftx
            tix, tiy, tiz = -ci * cx, -ci * cy, -ci * cz
            tjx, tjy, tjz = -cj * cx, -cj * cy, -cj * cz
            mri = 0.0
            mrj = 0.0
            if roll_code == ROLL_TYPE_A:
                # lever: contact point to each body's centre of mass
                qx = xs[i, 0] - ci * nx
                qy = xs[i, 1] - ci * ny
                qz = xs[i, 2] - ci * nz
                li = math.sqrt((qx - xb[bi, 0]) ** 2 + (qy - xb[bi, 1]) ** 2 + (qz - xb[bi, 2]) ** 2)
                lj = math.sqrt((qx - xb[bj, 0]) ** 2 + (qy - xb[bj, 1]) ** 2 + (qz - xb[bj, 2]) ** 2)
                mri = type_a_magnitude(p[P_MU_R], fel, li)
                mrj = type_a_magnitude(p[P_MU_R], fel, lj)
            sfx += fx
            sfy += fy
            sfz += fz
            stx += tix
            sty += tiy
            stz += tiz
            smr += mri
            srx += rx  # cdt / type C torque on i; j gets the opposite
            sry += ry
            srz += rz
            pj[q, 0] = -fx
            pj[q, 1] = -fy
            pj[q, 2] = -fz
            pj[q, 3] = tjx
            pj[q, 4] = tjy
            pj[q, 5] = tjz
            if roll_code == ROLL_TYPE_A:
                pj[q, 6] = mrj
            else:
                pj[q, 6] = -rx
                pj[q, 7] = -ry
                pj[q, 8] = -rz
            ptouch[q] = 1
        fs[i, 0] = sfx
        fs[i, 1] = sfy
        fs[i, 2] = sfz
        ts[i, 0] = stx
        ts[i, 1] = sty
        ts[i, 2] = stz
        trs[i, 0] = srx
        trs[i, 1] = sry
        trs[i, 2] = srz
        ms[i] = smr


@kernel
def _wall_contact(
    cx, cy, cz, nx, ny, nz, dist, sx, sy, sz, vx, vy, vz, ox, oy, oz, r, bx, by, bz, mass,
    wvx, wvy, wvz, wox, woy, woz, px, py, pz, p, h0, h1, h2, h3, h4, h5, tang_code, roll_code, dt,
):
    """Force of a wall element on a sphere (a pure function of the contact's state).

    Parameters: contact point c and unit normal n (from the wall to the sphere), distance of the
    sphere centre from c (m); sphere centre s, velocity v, angular velocity o, radius r; its body's
    centre of mass b and mass (kg); the wall's velocity field (velocity
    wv, angular velocity wo about the point p); the interaction row p (dem.materials); the stored
    tangential displacement h0-h2 and type C rolling moment h3-h5.

    Returns (fx, fy, fz, tx, ty, tz, m_roll, rx, ry, rz, h0, ..., h5): force on the sphere,
    tangential torque about its centre, type A rolling moment, cdt or type C rolling torque on the
    sphere and the updated history.
    """
    delta = r - dist
    c = r - 0.5 * delta
    # wall velocity at the contact point
    ux = cx - px
    uy = cy - py
    uz = cz - pz
    vwx = wvx + woy * uz - woz * uy
    vwy = wvy + woz * ux - wox * uz
    vwz = wvz + wox * uy - woy * ux
    vrx = vx - vwx - c * (oy * nz - oz * ny)
    vry = vy - vwy - c * (oz * nx - ox * nz)
    vrz = vz - vwz - c * (ox * ny - oy * nx)
    area = wall_area(r, dist) if p[P_COH] > 0.0 else 0.0
    # cdt, as LIGGGHTS' walls: the sphere's own angular velocity; type C: relative to the wall
    if roll_code == ROLL_TYPE_C:
        wrx, wry, wrz = ox - wox, oy - woy, oz - woz
    else:
        wrx, wry, wrz = ox, oy, oz
    (fx, fy, fz, ftx, fty, ftz, fel, rx, ry, rz, h0, h1, h2, h3, h4, h5) = contact_law(
        delta, nx, ny, nz, vrx, vry, vrz, wrx, wry, wrz, r, mass, area, 1.4 * mass * r * r, p,
        h0, h1, h2, h3, h4, h5, tang_code, roll_code, dt,
    )
    tx = -c * (ny * ftz - nz * fty)
    ty = -c * (nz * ftx - nx * ftz)
    tz = -c * (nx * fty - ny * ftx)
    m_roll = 0.0
    if roll_code == ROLL_TYPE_A:
        qx = sx - c * nx - bx
        qy = sy - c * ny - by
        qz = sz - c * nz - bz
        m_roll = type_a_magnitude(p[P_MU_R], fel, math.sqrt(qx * qx + qy * qy + qz * qz))
    return fx, fy, fz, tx, ty, tz, m_roll, rx, ry, rz, h0, h1, h2, h3, h4, h5


@kernel
def _deepest_pending(k0, k1, welem, wtouch, etype, geo, px, py, pz):
    """Index k in [k0, k1) of the nearest wall element still marked 2 (an edge or vertex contact
    not yet decided), or -1 when none is left."""
    best = -1
    best_d = math.inf
    for k in range(k0, k1):
        if wtouch[k] == 2:
            e = welem[k]
            d = closest_point(etype[e], geo[e], px, py, pz)[6]
            if d < best_d:
                best_d = d
                best = k
    return best


@kernel
def _capped_rolling_sphere(roll_code, mroll, rtx, rty, rtz, tx, ty, tz, lx, ly, lz, wx, wy, wz, dt):
    """`_capped_rolling` for a single sphere (isotropic inertia I): the same rule written without
    the inertia. With p = L + T dt (so omega_pred = p / I) the cap (omega_pred . h) I / dt is
    (p . h) / dt; for type A h = p / |p|; for cdt (h = -T_r / |T_r|) the test |T_r| > cap becomes
    |T_r|^2 dt > -(p . T_r): no square root and one division, for every sphere at every step.
    """
    px = lx + tx * dt
    py = ly + ty * dt
    pz = lz + tz * dt
    if roll_code == ROLL_TYPE_A:
        pl = math.sqrt(px * px + py * py + pz * pz)
        if pl <= 0.0:
            return tx, ty, tz
        mag = min(mroll, pl / dt) / pl
        return tx - mag * px, ty - mag * py, tz - mag * pz
    if wx * rtx + wy * rty + wz * rtz >= 0.0:
        return tx + rtx, ty + rty, tz + rtz  # drives the body, or it does not turn: no cap
    pr = -(px * rtx + py * rty + pz * rtz)  # |T_r| (p . h)
    if pr <= 0.0:
        return tx, ty, tz  # stale: the body would stop or turn back without it
    m2dt = (rtx * rtx + rty * rty + rtz * rtz) * dt
    if m2dt > pr:
        scale = pr / m2dt
        return tx + scale * rtx, ty + scale * rty, tz + scale * rtz
    return tx + rtx, ty + rty, tz + rtz


@kernel
def _capped_rolling(
    roll_code, mroll, rtx, rty, rtz, tx, ty, tz, lx, ly, lz, wx, wy, wz, clump, q0, q1, q2, q3, i1, i2, i3, dt,
):
    """Add a body's rolling-resistance torque to its other torque (tx, ty, tz), without reversal.

    Type A: the summed moment ``mroll`` acts against the direction the body would turn after this
    step without it. cdt: the summed torque (rtx, rty, rtz). Either is limited so that the body's
    rotation about the resisted direction h is stopped at most, never reversed:
    |T_r| <= (omega_pred . h) / (dt h.I^-1.h), omega_pred from L + T dt (dem.contact.rolling).
    A cdt torque that resisted the body's own current rotation (omega . h > 0) but whose direction
    is stale because the body will no longer turn that way (omega_pred . h <= 0) is dropped: with
    it a body at rest rocks for ever (period-2 chatter). A cdt torque that drives the body
    (omega . h <= 0, a neighbour's rotation passed on) is applied as it is.
    """
    if roll_code == ROLL_TYPE_C:  # an elastic spring-dashpot: no reversal cap
        return tx + rtx, ty + rty, tz + rtz
    if roll_code == ROLL_TYPE_A:
        if mroll <= 0.0:
            return tx, ty, tz
    elif rtx == 0.0 and rty == 0.0 and rtz == 0.0:
        return tx, ty, tz
    if not clump:
        return _capped_rolling_sphere(roll_code, mroll, rtx, rty, rtz, tx, ty, tz, lx, ly, lz, wx, wy, wz, dt)
    px = lx + tx * dt
    py = ly + ty * dt
    pz = lz + tz * dt
    if clump:
        ox, oy, oz = omega_from_l(q0, q1, q2, q3, i1, i2, i3, px, py, pz)
    else:
        ox, oy, oz = px / i1, py / i1, pz / i1
    if roll_code == ROLL_TYPE_A:
        w = math.sqrt(ox * ox + oy * oy + oz * oz)
        if w <= 0.0 or mroll <= 0.0:
            return tx, ty, tz
        hx, hy, hz = ox / w, oy / w, oz / w
        mag = mroll
    else:
        mag = math.sqrt(rtx * rtx + rty * rty + rtz * rtz)
        if mag <= 0.0:
            return tx, ty, tz
        hx, hy, hz = -rtx / mag, -rty / mag, -rtz / mag
    along = ox * hx + oy * hy + oz * hz
    if roll_code != ROLL_TYPE_A and wx * hx + wy * hy + wz * hz <= 0.0:
        return tx - mag * hx, ty - mag * hy, tz - mag * hz
    if along > 0.0:
        if clump:
            gx, gy, gz = omega_from_l(q0, q1, q2, q3, i1, i2, i3, hx, hy, hz)
            hih = hx * gx + hy * gy + hz * gz
        else:
            hih = 1.0 / i1
        cap = along / (dt * hih)
        if mag > cap:
            mag = cap
    else:
        mag = 0.0
    return tx - mag * hx, ty - mag * hy, tz - mag * hz


@parallel_kernel
def body_forces(
    bstart, balive, xb, lb, wb, bq, bprin, bclump, bmass, gravity,
    rstart, fs, ts, trs, ms, pj, ptouch,
    wstart, welem, whist, wtouch, wf, wcp, etype, geo, ewall, wmat, wvel, wom, wpivot,
    xs, vs, ws, rs, smat, salive, table, tang_code, roll_code, dt, max_overlap,
    fb, tb, err,
):
    """Gather pair slots, evaluate wall contacts, add gravity and rolling; write body F and T.

    fb, tb (nb, 3) : force (N) and torque about the centre of mass (N m) on each body.
    wtouch (n_wall_pairs,) uint8 : 1 where a wall pair is in contact (after mesh de-duplication).
    """
    nb = bstart.shape[0] - 1
    hw = whist.shape[1]
    for b in prange(nb):
        if not balive[b]:
            for c in range(3):
                fb[b, c] = 0.0
                tb[b, c] = 0.0
            continue
        fx = fy = fz = 0.0
        tx = ty = tz = 0.0
        rtx = rty = rtz = 0.0
        mroll = 0.0
        for s in range(bstart[b], bstart[b + 1]):
            # own pairs (summed by the pair kernel), then the pairs where s is the partner j
            sfx, sfy, sfz = fs[s, 0], fs[s, 1], fs[s, 2]
            stx, sty, stz = ts[s, 0], ts[s, 1], ts[s, 2]
            rtx += trs[s, 0]
            rty += trs[s, 1]
            rtz += trs[s, 2]
            mroll += ms[s]
            # weighted by the contact flag (exact: 1 x f + s = f + s, 0 x f + s = s for the finite
            # stale slots of pairs not in contact) instead of a branch that half of the slots
            # would mispredict
            for q in range(rstart[s], rstart[s + 1]):
                on = float(ptouch[q])
                sfx += on * pj[q, 0]
                sfy += on * pj[q, 1]
                sfz += on * pj[q, 2]
                stx += on * pj[q, 3]
                sty += on * pj[q, 4]
                stz += on * pj[q, 5]
                if roll_code == ROLL_TYPE_A:
                    mroll += on * pj[q, 6]
                else:
                    rtx += on * pj[q, 6]
                    rty += on * pj[q, 7]
                    rtz += on * pj[q, 8]
            # wall contacts: faces and analytic elements first, then mesh edges/vertices, deepest
            # first, that are not within a sphere radius of an accepted contact on the same wall.
            # Deepest first: a shallow graze on the edge of a neighbouring triangle (at a wedge's
            # nose: the diagonal of the face's other triangle) would otherwise be accepted first and
            # hide the real edge contact, which then grows unresisted (tests/dem/test_engine_walls.py)
            r = rs[s]
            for sweep in range(2):
                for kk in range(wstart[s], wstart[s + 1]):
                    k = kk
                    if sweep == 1:
                        k = _deepest_pending(wstart[s], wstart[s + 1], welem, wtouch, etype, geo,
                                             xs[s, 0], xs[s, 1], xs[s, 2])
                        if k < 0:
                            break
                    e = welem[k]
                    cx, cy, cz, nx, ny, nz, dist, feature = closest_point(
                        etype[e], geo[e], xs[s, 0], xs[s, 1], xs[s, 2]
                    )
                    is_edge = etype[e] == TRIANGLE and feature == FEATURE_EDGE
                    wtouch[k] = 0
                    if dist >= r:
                        for c in range(hw):
                            whist[k, c] = 0.0
                        continue
                    if sweep == 0 and is_edge:
                        wtouch[k] = 2  # mesh edge or vertex: decided in the second sweep
                        continue
                    if etype[e] == TRIANGLE:
                        # accepted contacts of this sphere keep their contact point in wcp; an edge
                        # or vertex contact within a radius of one is the same contact seen from a
                        # neighbouring triangle; a face contact is a duplicate only at the very same
                        # point (a sphere centred over a shared edge)
                        tol2 = r * r if is_edge else 1e-12 * r * r
                        dup = False
                        for k2 in range(wstart[s], wstart[s + 1]):
                            if wtouch[k2] == 1 and ewall[welem[k2]] == ewall[e]:
                                ddx = wcp[k2, 0] - cx
                                ddy = wcp[k2, 1] - cy
                                ddz = wcp[k2, 2] - cz
                                if ddx * ddx + ddy * ddy + ddz * ddz < tol2:
                                    dup = True
                                    break
                        if dup:
                            for c in range(hw):
                                whist[k, c] = 0.0
                            continue
                    if r - dist > max_overlap * r:
                        err[0] |= ERR_OVERLAP
                        err[1] = s
                        err[3] = -(ewall[e] + 1)
                    w = ewall[e]
                    h3 = h4 = h5 = 0.0
                    if hw > 3:
                        h3, h4, h5 = whist[k, 3], whist[k, 4], whist[k, 5]
                    (cfx, cfy, cfz, ctx, cty, ctz, cm, crx, cry, crz,
                     whist[k, 0], whist[k, 1], whist[k, 2], h3, h4, h5) = _wall_contact(
                        cx, cy, cz, nx, ny, nz, dist, xs[s, 0], xs[s, 1], xs[s, 2],
                        vs[s, 0], vs[s, 1], vs[s, 2], ws[s, 0], ws[s, 1], ws[s, 2], r,
                        xb[b, 0], xb[b, 1], xb[b, 2], bmass[b],
                        wvel[w, 0], wvel[w, 1], wvel[w, 2], wom[w, 0], wom[w, 1], wom[w, 2],
                        wpivot[w, 0], wpivot[w, 1], wpivot[w, 2], table[smat[s], wmat[w]],
                        whist[k, 0], whist[k, 1], whist[k, 2], h3, h4, h5, tang_code, roll_code, dt,
                    )
                    if hw > 3:
                        whist[k, 3], whist[k, 4], whist[k, 5] = h3, h4, h5
                    wf[k, 0] = cfx
                    wf[k, 1] = cfy
                    wf[k, 2] = cfz
                    wcp[k, 0] = cx
                    wcp[k, 1] = cy
                    wcp[k, 2] = cz
                    wtouch[k] = 1
                    sfx += cfx
                    sfy += cfy
                    sfz += cfz
                    stx += ctx
                    sty += cty
                    stz += ctz
                    mroll += cm
                    rtx += crx
                    rty += cry
                    rtz += crz
            # torque about the body's centre of mass: lever of the sphere centre plus own torque
            lx = xs[s, 0] - xb[b, 0]
            ly = xs[s, 1] - xb[b, 1]
            lz = xs[s, 2] - xb[b, 2]
            fx += sfx
            fy += sfy
            fz += sfz
            tx += stx + ly * sfz - lz * sfy
            ty += sty + lz * sfx - lx * sfz
            tz += stz + lx * sfy - ly * sfx
        m = bmass[b]
        fx += m * gravity[0]
        fy += m * gravity[1]
        fz += m * gravity[2]
        if roll_code != 0:
            tx, ty, tz = _capped_rolling(
                roll_code, mroll, rtx, rty, rtz, tx, ty, tz, lb[b, 0], lb[b, 1], lb[b, 2],
                wb[b, 0], wb[b, 1], wb[b, 2], bclump[b], bq[b, 0], bq[b, 1], bq[b, 2], bq[b, 3], bprin[b, 0], bprin[b, 1], bprin[b, 2], dt,
            )
        fb[b, 0] = fx
        fb[b, 1] = fy
        fb[b, 2] = fz
        tb[b, 0] = tx
        tb[b, 1] = ty
        tb[b, 2] = tz


@kernel
def wall_totals(welem, wtouch, wf, wcp, ewall, wref, n_walls, out_f, out_t):
    """Force (N) and torque (N m, about each wall's reference point) that the particles exert on
    each wall, summed in a fixed order. out_f, out_t (n_walls, 3) are overwritten."""
    for w in range(n_walls):
        for c in range(3):
            out_f[w, c] = 0.0
            out_t[w, c] = 0.0
    for k in range(welem.shape[0]):
        if wtouch[k] == 1:
            w = ewall[welem[k]]
            fx, fy, fz = -wf[k, 0], -wf[k, 1], -wf[k, 2]
            rx = wcp[k, 0] - wref[w, 0]
            ry = wcp[k, 1] - wref[w, 1]
            rz = wcp[k, 2] - wref[w, 2]
            out_f[w, 0] += fx
            out_f[w, 1] += fy
            out_f[w, 2] += fz
            out_t[w, 0] += ry * fz - rz * fy
            out_t[w, 1] += rz * fx - rx * fz
            out_t[w, 2] += rx * fy - ry * fx
