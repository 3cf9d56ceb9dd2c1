"""The sliding test on LIGGGHTS: its tilt as deck lines, and the tilt's dumps read back.

After the settling (`experiments.engines.liggghts.deck`), the plate turns at ``tilt.speed_deg_s``
about the hinge line (``fix move/mesh ... rotate``), the single-speed tilt of the DEM engine
(``tilt.fast_speed_deg_s: null``, ``tilt.acceleration_deg_s2: null``): the same steps, the same
samples every ``measure.sample_every_deg``. Every sample the deck dumps the soil and decides, from
the displacements along the plate it computes itself, whether the mass-weighted median has passed
the threshold (more than half of the soil's mass moved further than it; a particle that left the
domain is left out, so the deck's decision never comes before the read-out's); it stops
``measure.stop_after_deg`` past that, or at ``max_angle_deg``.
The dumps are then read back here and measured by the sliding test's own read-out
(`experiments.sliding.Sliding.read_out`, `experiments.measure.sliding.sliding_angle`), so both
engines are read alike; the deck's own decision only ends the run.

Refused, by name: the two-speed tilt (it goes back to in-memory states, which a LIGGGHTS deck
cannot do), a ramp of the tilt rate, and the mean as the statistic (the deck decides on the median).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from core.errors import SimulationError

SETTLED_DUMP = "settled.dump"
TILT_DUMP = "tilt.dump"
END_DUMP = "tilt_end.dump"
TILT = "SURROGATE_CAL_TILT"
FMT_TILT = "%d %.12g %.12g %.12g"  # (LIGGGHTS' default %g keeps 6 digits)
FMT_SETTLED = "%d %d %.12g %.12g %.12g %.12g %.12g %.12g %.12g %.12g"


def check_tilt(cfg) -> None:
    """Refuse the parts of the sliding test this back end cannot run (module docstring)."""
    from experiments.engines.liggghts import refuse

    t, m = cfg.settings.tilt, cfg.settings.measure
    if t.fast_speed_deg_s is not None:
        refuse("experiments.sliding.tilt.fast_speed_deg_s", t.fast_speed_deg_s,
               "null (the single-speed tilt: the two-speed tilt goes back to saved in-memory states)",
               "set experiments.sliding.tilt.fast_speed_deg_s: null and acceleration_deg_s2: null (the angle is "
               "read at the same tilt.speed_deg_s either way)")
    if t.acceleration_deg_s2 is not None:
        refuse("experiments.sliding.tilt.acceleration_deg_s2", t.acceleration_deg_s2,
               "null (the plate turns at tilt.speed_deg_s from the start)",
               "set experiments.sliding.tilt.acceleration_deg_s2: null")
    if m.statistic != "median":
        refuse("experiments.sliding.measure.statistic", repr(m.statistic), "median (the deck stops on it)",
               "set experiments.sliding.measure.statistic: median")


def steps(cfg, dt: float) -> tuple[int, int, int]:
    """(steps per sample, samples, steps after the last full sample) of the tilt to max_angle_deg."""
    s = cfg.settings
    omega = math.radians(s.tilt.speed_deg_s)
    per_sample = max(1, int(round(math.radians(s.measure.sample_every_deg) / omega / dt)))
    total = max(1, int(round(math.radians(s.tilt.max_angle_deg) / omega / dt)))
    n_full, rest = divmod(total, per_sample)
    return per_sample, n_full, rest


def tilt_tail(cfg, threshold: float):
    """The deck's lines after the settling (a ``tail`` for `experiments.engines.liggghts.deck`)."""
    from experiments.sliding import hinge_x

    s = cfg.settings
    t = s.tilt

    def tail(ctx) -> list[str]:
        n, n_full, rest = steps(cfg, ctx.dt)
        hx = hinge_x(s)
        rad_per_step, deg_per_step = math.radians(t.speed_deg_s) * ctx.dt, t.speed_deg_s * ctx.dt
        stop = s.measure.stop_after_deg - 1e-9  # (if compares numbers only: the sum in a variable)
        check = [
            f'  print "{TILT} ${{s}} ${{thd}} ${{moved}}"',
            '  if "${cross} < 0 && ${moved} > 0.5" then "variable cross delete" "variable cross equal ${thd}"',
            '  if "${stop} == 1" then "jump SELF tilted"',
        ]
        lines = [
            "unfix ins",  # nothing is inserted during the tilt (ours inserts none after the settling either)
            # the tilt begins at a multiple of the sample interval: dumps, thermo and checks on the same steps
            f"variable rr equal step-floor(step/{n})*{n}",
            f"variable pad equal ({n}-v_rr)-floor(({n}-v_rr)/{n})*{n}",
            "run ${pad} post no",
            "variable S0 equal ${s}",
            f"variable th equal (step-${{S0}})*{rad_per_step!r}",
            f"variable thd equal (step-${{S0}})*{deg_per_step!r}",
            # x along the plate (from the hinge, in the plate's frame); its start stored; the mass moved
            # more than the threshold down the slope
            f"variable xl atom (x-{hx!r})*cos(v_th)+z*sin(v_th)",
            "variable ma atom mass",
            "fix x0 all store/state 0 v_xl",
            "variable dl atom f_x0-v_xl",
            f"variable mv atom v_ma*(v_dl>{threshold!r})",
            "compute cmv all reduce sum v_mv",
            "compute cma all reduce sum v_ma",
            "thermo_style custom step time atoms ke c_rke c_cmv c_cma cpu",
            "thermo_modify lost ignore norm no",  # (a new thermo_style resets it: lost atoms would be an error)
            f"thermo {n}",
            f"dump dset all custom 1 {SETTLED_DUMP} id type x y z vx vy vz radius mass",
            f'dump_modify dset format "{FMT_SETTLED}"',
            "run 0",
            "undump dset",
            "variable mnow equal c_cma",
            "variable M0 equal ${mnow}",
            # the mass moved past the threshold of the particles still in the domain: a lost particle does
            # not count, so the deck never sees the crossing before the read-out does (which keeps a lost
            # particle's last displacement); it only decides when to stop
            "variable moved equal c_cmv/v_M0",
            f"fix tilt all move/mesh mesh {ctx.wall_fix['plate']} rotate origin {hx!r} 0 0 axis 0 -1 0 "
            f"period {360.0 / t.speed_deg_s!r}",
            f"dump dtilt all custom {n} {TILT_DUMP} id x y z",
            f'dump_modify dtilt format "{FMT_TILT}"',
            "variable cross equal -1",
            f'variable stop equal "v_cross >= 0 && v_thd >= v_cross + {stop!r}"',
            "label tilt", f"variable j loop {n_full}",
            f"  run {n} post no", *check,
            "next j", "jump SELF tilt",
        ]
        if rest:  # the last part sample, to max_angle_deg, dumped too
            lines += [f"run {rest} post no", *check, "undump dtilt",
                      f"dump dend all custom 1 {END_DUMP} id x y z", f'dump_modify dend format "{FMT_TILT}"', "run 0"]
        return lines + ["label tilted"]

    return tail


def read_tilt(work: Path, cfg, dt: float, threshold: float, settle, inserted_mass: float):
    """The `TiltSeries` of a LIGGGHTS tilt from its dumps (module docstring) and the deck's own
    crossing (deg, None if it saw none)."""
    from experiments.engines.liggghts import read_frames
    from experiments.sliding import TiltSeries, _weighted_median, hinge_x

    s = cfg.settings
    if not (work / SETTLED_DUMP).is_file():
        raise SimulationError(f"LIGGGHTS wrote no {SETTLED_DUMP}: the run ended before the tilt")
    step0, start = read_frames(work / SETTLED_DUMP)[0]
    ids0 = start["id"].astype(np.int64)
    order = np.argsort(ids0)
    ids0, mass = ids0[order], start["mass"][order]
    hx = hinge_x(s)
    local0 = start["x"][order] - hx
    last = np.zeros(len(ids0))
    angles, disp = [0.0], [0.0]
    frames = [f for name in (TILT_DUMP, END_DUMP) if (work / name).is_file() for f in read_frames(work / name)]
    frames.sort(key=lambda f: f[0])
    seen = set()
    for step, cols in frames:
        if step <= step0 or step in seen:
            continue
        seen.add(step)
        theta = math.radians(s.tilt.speed_deg_s) * (step - step0) * dt
        ids = cols["id"].astype(np.int64)
        k = np.searchsorted(ids0, ids)
        ok = (k < len(ids0)) & (ids0[np.minimum(k, len(ids0) - 1)] == ids)  # (the tilt inserts none)
        xl = (cols["x"][ok] - hx) * math.cos(theta) + cols["z"][ok] * math.sin(theta)
        last[k[ok]] = local0[k[ok]] - xl  # a particle that left keeps its last displacement
        angles.append(math.degrees(theta))
        disp.append(_weighted_median(last, mass))
    protocol = {"protocol": "single-speed", "fast_speed_deg_s": None, "acceleration_deg_s2": None,
                "precursor_m": None, "restored": False, "slow_from_deg": 0.0, "checkpoints": 0, "discarded_steps": 0}
    series = TiltSeries(np.asarray(angles), np.asarray(disp), threshold, float(mass.sum()), len(ids0),
                        inserted_mass, settle, protocol)
    return series, step0


def tilt_log(log_text: str) -> tuple[float | None, int | None]:
    """(the plate angle, deg, at which the deck saw the median pass the threshold, None if never;
    the time step of the tilt's last sample) from the log."""
    crossing, step = None, None
    for ln in log_text.splitlines():
        if ln.startswith(TILT + " "):
            _, st, deg, moved = ln.split()[:4]
            step = int(float(st))
            if crossing is None and float(moved) > 0.5:
                crossing = float(deg)
    return crossing, step


def procedure(cfg):
    """The sliding test's `experiments.engines.liggghts.Procedure`: refused parts checked, the tilt's
    lines, its dumps read into a `TiltSeries`; the deck's own crossing and the last step go into the
    engine's details."""
    from experiments.engines.liggghts import LOG, Procedure
    from experiments.sliding import threshold

    check_tilt(cfg)
    thr = threshold(cfg)

    def read(work, d, settle, inserted, engine):
        series, _ = read_tilt(work, cfg, d.dt, thr, settle, inserted)
        crossing, last_step = tilt_log((work / LOG).read_text(errors="replace"))
        if last_step is not None:
            engine["steps"] = last_step
        engine["deck_crossing_deg"] = crossing
        return series

    return Procedure(tilt_tail(cfg, thr), SETTLED_DUMP, read)
