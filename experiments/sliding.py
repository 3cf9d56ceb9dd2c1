"""Virtual sliding-angle test: soil on a tilting 65Mn steel plate (the paper's test 2).

Procedure
---------
1. A flat rectangular plate (``plate.length`` along the slope, ``plate.width`` across) lies at
   z = 0, centred on the origin, its length along x. A particle factory (a box of ``deposit.size``
   from ``deposit.bottom_height`` to ``bottom_height + height`` above the plate centre) inserts
   ``sample.mass`` of the soil mix (or ``sample.count`` particles) at ``deposit.rate`` (kg/s; null =
   all at once), as in the paper's EDEM set-up (a factory above the plate, 100 g).
2. Settling: as in the repose test (kinetic energy per particle below a threshold, or a maximum
   time; a warning if it had not settled).
3. Tilt: the plate turns about the horizontal line along y through its lower edge (x = -length/2),
   raising its +x end up to ``tilt.max_angle_deg``. Down-slope is -x in the plate's own frame. The
   angle is always read at ``tilt.speed_deg_s``, the slow rate; steps where nothing can change it are
   not spent (docs/experiments.md, "sliding"):

   - fast: the plate tilts at ``tilt.fast_speed_deg_s``, and every ``tilt.checkpoint_every_deg`` the
     whole simulation is saved in memory (a deep copy), until the read-out (step 4) passes
     ``tilt.precursor_fraction`` of the threshold: the soil has started to move;
   - back: the run returns to the latest saved state from which, after the ramp down to the slow
     rate, the slow tilt begins at least ``tilt.margin_deg`` below the angle where the fast tilt
     passed the precursor (to the tilt's start if none is that low); the fast samples after it are
     dropped from the series and kept in the details (``discarded_*``);
   - slow: from there at ``tilt.speed_deg_s`` through the crossing (step 5). If the fast tilt reaches
     ``max_angle_deg`` without the precursor, the last ``margin_deg`` are tilted slowly all the same.

   Every change of rate (the start, fast to slow) is a ramp of at most ``tilt.acceleration_deg_s2``
   in steps of 0.1 deg/s: an abrupt stop of the fast plate would throw the soil off it (40 deg/s at
   0.125 m from the hinge is 87 mm/s; the soil's elastic overlap on the plate under its weight is
   below a micrometre). The slow-down is also held to the soil's unloading (`ramp_stairs`): a plate
   slowing its rotation relieves the soil of part of its weight, as if it were steeper, and the
   ramp is shaped so that the soil never bears more than the angle at which the slow tilt begins
   (with a constant 400 deg/s2 it bore 1-1.7 deg more, and on the paper preset the soil ran ahead
   of the single-speed tilt's from the end of the ramp on). ``fast_speed_deg_s: null`` and
   ``acceleration_deg_s2: null`` give the single-speed tilt of before. The details record the protocol, where the precursor was passed, the state restored,
   where the slow tilt began, where it passed the precursor itself, the checkpoints taken and the
   steps discarded (the run's step count includes them).
4. Read-out, every ``measure.sample_every_deg`` of tilt: the soil's displacement relative to the
   plate, the mass-weighted *median* of the down-slope displacements, in the plate's frame, of the
   particles present when the tilt began (a particle that falls off the plate keeps the displacement
   it had when it left the domain): half of the soil has moved at least that far. This is the bulk
   motion a person watches for. The median, not the mean: elongated clumps lying alone at the edge
   of the heap roll about their long axis (resisted only by rolling friction) many degrees before
   the bulk slides; on the fast preset with the paper's optimum 6-20 % of the particles had moved
   2 mm between 10 and 14 deg while the bulk slid at 16-18 deg, and the mean crossed 2 mm at
   14 deg, the median at 16 deg. ``measure.statistic: mean`` gives the mean.
5. The sliding angle (`experiments.measure.sliding.sliding_angle`) is the plate angle at which that
   displacement first exceeds ``measure.threshold`` (default 2 mm in configs/paper.yaml: a fraction
   of a grain, far above the elastic creep before sliding, and reached within a fraction of a degree
   after the onset at these tilt rates; null = one median particle diameter). The tilt stops
   ``measure.stop_after_deg`` past the crossing (or at ``max_angle_deg``: then NaN, a warning and
   ``censored_above``, the largest angle reached: the sliding angle lies above it); a
   crossing before the slow rate was reached, or a read-out already past the precursor where the slow
   tilt began, is a warning to raise ``tilt.margin_deg``.
6. Outputs: ``sliding_slip.png`` (displacement vs plate angle with the threshold and the angle),
   ``sliding_series.csv``, VTK files of the settled and the final state, and ``result.json``.
"""

from __future__ import annotations

import copy
import csv
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from core.errors import ConfigError, MeasurementError
from dem import plausible as pl
from dem.insertion import BoxRegion
from core.validation import Bool, Int, Model, Real, Vec2, fail
from dem.walls import primitives as P
from dem.walls.motion import MotionSegment

from .config import ResolvedConfig
from .measure.sliding import default_threshold, plot_sliding, sliding_angle
from .registry import ConditionAlias, ExperimentResult, register
from .setup import (
    SettleSettings,
    OutputSettings,
    WallMesh,
    advance,
    lab_simulation,
    finish,
    mesh_wall,
    movie_recorder,
    run_until_settled,
    settle_warning,
    soil_insertion,
    soil_particles,
    write_state_vtk,
)


class SlidingSample(Model):
    mass: Annotated[Optional[Real], pl.SAMPLE_MASS] = Field(0.1, gt=0, description="soil mass (kg); or give count")
    count: Annotated[Optional[Int], pl.COUNT] = Field(None, gt=0, description="number of particles instead of a mass")
    random_orientation: Bool = Field(True, description="random initial particle orientations")

    @model_validator(mode="after")
    def _one(self) -> SlidingSample:
        if (self.mass is None) == (self.count is None):
            fail("give exactly one of mass and count", got={"mass": self.mass, "count": self.count},
                  allowed="mass: kg > 0, or count: particles > 0 (set the other to null)",
                  fix="set one of the two to null")
        return self


class SlidingPlate(Model):
    length: Annotated[Real, pl.LENGTH_LAB] = Field(0.25, gt=0, description="plate length along the slope (m)")
    width: Annotated[Real, pl.LENGTH_LAB] = Field(0.2, gt=0, description="plate width across the slope (m)")
    material: str = Field(description="plate material")
    stl: Optional[WallMesh] = Field(
        None, description="the plate (flat, its top surface at z = 0 before the tilt) as the user's own STL mesh instead of the analytic shape "
                          "(length and width still place the hinge, the deposit and the read-out)")


class Deposit(Model):
    size: Annotated[Vec2, pl.LENGTH_LAB] = Field((0.06, 0.06), description="factory box footprint along x and y (m)")
    bottom_height: Real = Field(0.01, ge=0, description="factory box bottom above the plate (m)")
    height: Annotated[Real, pl.LENGTH_LAB] = Field(0.05, gt=0, description="factory box height (m)")
    rate: Annotated[Optional[Real], pl.FLOW_RATE] = Field(0.5, gt=0, description="factory rate (kg/s); null = all at once")
    interval: Real = Field(0.01, gt=0, description="time between factory batches (s)")
    speed: Annotated[Real, pl.SPEED] = Field(0.5, ge=0, description="initial downward speed of new particles (m/s)")


class Tilt(Model):
    speed_deg_s: Annotated[Real, pl.TILT_RATE] = Field(2.0, gt=0, description="tilt rate where the angle is read (deg/s): the slow tilt")
    max_angle_deg: Real = Field(45.0, gt=0, lt=90, description="largest plate angle (deg)")
    fast_speed_deg_s: Optional[Real] = Field(
        40.0, gt=0, description="tilt rate below the onset of motion (deg/s), above speed_deg_s; "
        "null = tilt at speed_deg_s all the way (single speed)")
    acceleration_deg_s2: Optional[Real] = Field(
        400.0, gt=0, description="the tilt rate changes at most this fast (deg/s2), in steps of 0.1 deg/s; a "
        "slow-down also no faster than the soil's unloading allows (docs/experiments.md); null = at once")
    precursor_fraction: Real = Field(
        0.25, gt=0, lt=1, description="the fast tilt ends when the read-out passes this fraction of "
        "measure.threshold")
    margin_deg: Real = Field(
        2.5, gt=0, description="the slow tilt (after the ramp down from the fast rate) begins at least "
        "this far below the angle where the fast tilt passed the precursor (deg)")
    checkpoint_every_deg: Real = Field(0.2, gt=0, description="the fast tilt keeps a saved state every this many deg")
    hinge_x: Optional[Real] = Field(
        None, description="where the tilt axis crosses the plate's length, from its centre (m): the axis is the line "
                          "across the plate there, in its surface; null = the lower edge (-length/2), 0 = the "
                          "centre line")

    @model_validator(mode="after")
    def _fast_above_slow(self) -> Tilt:
        if self.fast_speed_deg_s is not None and not self.fast_speed_deg_s > self.speed_deg_s:
            fail(f"must be above speed_deg_s = {self.speed_deg_s:g}", got=self.fast_speed_deg_s,
                  allowed=f"fast_speed_deg_s > speed_deg_s = {self.speed_deg_s:g} (deg/s), or null for a "
                          f"single-speed tilt",
                  fix="raise fast_speed_deg_s or set it to null", sub="fast_speed_deg_s")
        return self


class SlidingMeasure(Model):
    threshold: Optional[Real] = Field(0.002, gt=0, description="displacement threshold (m); null = one median particle diameter")
    sample_every_deg: Real = Field(0.1, gt=0, description="read-out interval (deg of tilt)")
    stop_after_deg: Real = Field(0.2, ge=0, description="tilt this far past the crossing, then stop (deg)")
    statistic: Literal["median", "mean"] = Field(
        "median", description="mass-weighted median (default) or mean of the particles' down-slope displacements"
    )


class SlidingSettings(OutputSettings):
    sample: SlidingSample = Field(default_factory=SlidingSample)
    plate: SlidingPlate
    deposit: Deposit = Field(default_factory=Deposit)
    settle: SettleSettings = Field(default_factory=SettleSettings)
    tilt: Tilt = Field(default_factory=Tilt)
    measure: SlidingMeasure = Field(default_factory=SlidingMeasure)



@register
class Sliding:
    """Sliding angle on a tilting plate (see the module docstring)."""

    name = "sliding"
    quantity = "sliding_angle"
    quantity_aliases = ("angle", "angle_deg")  # what labs write in a measurements CSV
    unit = "deg"
    Settings = SlidingSettings
    # lab-unit names of its conditions, for measurements CSVs (surrogate_cal.loop.measurements)
    aliases = {
        "mass_g": ConditionAlias("sample.mass", 1e-3, "g -> kg", "sample mass"),
        "tilt_speed_deg_s": ConditionAlias("tilt.speed_deg_s", 1.0, "deg/s", "plate tilt speed"),
    }

    def build(self, cfg: ResolvedConfig, seed: int, threads: int | None = None):
        s: SlidingSettings = cfg.settings
        L, W = s.plate.length, s.plate.width
        d = s.deposit
        if d.size[0] > L or d.size[1] > W:
            raise ConfigError(
                f"experiments.sliding.deposit.size: {list(d.size)} m is larger than the plate "
                f"({L:g} x {W:g} m); allowed: at most the plate size"
            )
        top = d.bottom_height + d.height
        hx = hinge_x(s)
        sin_max = math.sin(math.radians(s.tilt.max_angle_deg))
        rise, drop = (0.5 * L - hx) * sin_max, (0.5 * L + hx) * sin_max  # the +x end up, the -x end down
        lower = (-0.5 * L - 0.1, -0.5 * W - 0.03, -drop - 0.05)
        upper = (0.5 * L + 0.03, 0.5 * W + 0.03, rise + top + 0.05)
        sim = lab_simulation(cfg, (lower, upper), seed, threads)
        sim.add_wall(mesh_wall(cfg, "plate", s.plate.material, s.plate.stl, "experiments.sliding.plate.stl")
                     if s.plate.stl else
                     P.rectangle("plate", s.plate.material, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (L, W)))
        region = BoxRegion((-0.5 * d.size[0], -0.5 * d.size[1], d.bottom_height), (0.5 * d.size[0], 0.5 * d.size[1], top))
        ins = soil_insertion(cfg, "factory", region, s.sample.mass, d.rate,
                             d.interval, (0.0, 0.0, -d.speed), count=s.sample.count,
                             random_orientation=s.sample.random_orientation)
        sim.add_insertion(ins)
        return sim

    def run(self, cfg: ResolvedConfig, seed: int, out: Path | None = None, progress=None,
            threads: int | None = None) -> ExperimentResult:
        t_start = time.perf_counter()
        s: SlidingSettings = cfg.settings
        sim = self.build(cfg, seed, threads)
        recorder = movie_recorder(s, out)
        L, W = s.plate.length, s.plate.width
        on_base = {"on_base": lambda x: (np.abs(x[:, 0]) <= 0.5 * L) & (np.abs(x[:, 1]) <= 0.5 * W) & (x[:, 2] >= 0.0)}
        settle = run_until_settled(sim, s.settle, progress, "deposit and settle", recorder, on_base,
                                   "experiments.sliding.settle")
        files: dict[str, str] = {}
        if out is not None and s.vtk:
            files.update(write_state_vtk(sim, Path(out), "sliding_settled"))

        # the tilt, from now on
        alive0 = sim.balive.copy()
        mass = sim.bmass[alive0]
        if float(mass.sum()) <= 0:
            raise MeasurementError(f"sliding (seed {seed}): no particles on the plate after settling; check "
                                   f"experiments.sliding.sample and .deposit")
        thr = threshold(cfg)
        inserted = sim.inserted_mass  # (before the tilt, as the warning on soil fallen off it says)
        tilt = _TiltRun(sim, s, thr, alive0, mass, self._local(sim)[alive0], recorder, progress)
        tilt.run()
        sim = tilt.sim  # the state the slow tilt ended in (a restored copy in the two-speed protocol)
        series = TiltSeries(np.asarray(tilt.angles), np.asarray(tilt.disp), thr, float(mass.sum()),
                            int(alive0.sum()), inserted, settle, tilt.details(),
                            tilt.slow_from_deg if tilt.two_speed else None, tuple(tilt.warnings))
        if out is not None and s.vtk:
            files.update(write_state_vtk(sim, Path(out), "sliding_final"))
        return self.read_out(cfg, seed, t_start, series, out, sim, files=files)

    def read_out(self, cfg: ResolvedConfig, seed: int, t_start: float, series: "TiltSeries", out: Path | None,
                 sim=None, details: dict | None = None, warnings: list[str] | None = None,
                 files: dict[str, str] | None = None) -> ExperimentResult:
        """The result of a tilt, whichever engine ran it (``sim``: this package's simulation, for its
        summary; None for another engine, whose ``details`` and ``warnings`` are added)."""
        s: SlidingSettings = cfg.settings
        warnings = list(cfg.warnings) + list(warnings or [])
        warnings += settle_warning("soil", s.settle, series.settle)
        inserted, on_plate = series.inserted_mass, series.mass
        if inserted - on_plate > 0.05 * inserted:
            warnings.append(f"{(inserted - on_plate) * 1e3:.1f} g of {inserted * 1e3:.1f} g fell off the plate before "
                            f"the tilt; enlarge the plate or lower experiments.sliding.deposit")
        warnings.extend(series.warnings)
        angles_a, disp_a = series.angles, series.disp
        meas = sliding_angle(angles_a, disp_a, series.threshold)
        warnings.extend(meas.warnings)
        files = dict(files or {})
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            files["slip_png"] = str(plot_sliding(meas, angles_a, disp_a, out / "sliding_slip.png",
                                                 slow_from_deg=series.slow_from_deg))
            files["series_csv"] = str(_write_series(angles_a, disp_a, out / "sliding_series.csv"))
        settle = series.settle
        details = {
            "threshold_m": series.threshold,
            "statistic": s.measure.statistic,
            "tilt_speed_deg_s": s.tilt.speed_deg_s,
            **series.protocol,
            "bracket_deg": meas.bracket_deg,
            "plate_angle_deg": angles_a,
            "displacement_m": disp_a,
            "soil_mass_kg": series.mass,
            "n_particles": series.n_particles,
            "settled": settle.settled,
            "settle_time_s": settle.time,
            "ke_per_particle_J": settle.ke_per_particle,
            "measurement": meas.to_dict(),
            **(details or {}),
        }
        # no crossing up to the largest angle: the sliding angle lies above the angle reached (censored)
        censored = float(angles_a[-1]) if not np.isfinite(meas.angle_deg) else None
        return finish(self, cfg, seed, t_start, meas.angle_deg, sim, details, warnings, files, out,
                      censored_above=censored)

    @staticmethod
    def _local(sim) -> np.ndarray:
        """Body centres in the plate's own frame (x0 = R^T (x - t))."""
        rot, trans = sim.wall_pose("plate")
        return (sim.xb - trans) @ rot


def hinge_x(s: "SlidingSettings") -> float:
    """x of the tilt axis (``tilt.hinge_x``, default the lower edge), checked to lie on the plate."""
    L = s.plate.length
    hx = -0.5 * L if s.tilt.hinge_x is None else float(s.tilt.hinge_x)
    if not -0.5 * L <= hx <= 0.5 * L:
        raise ConfigError(f"experiments.sliding.tilt.hinge_x: {hx:g} m is off the plate; allowed: -{0.5 * L:g} .. "
                          f"{0.5 * L:g} m (half the plate length either side of its centre); fix: a position on it")
    return hx


def threshold(cfg: ResolvedConfig) -> float:
    """The displacement threshold (m): ``measure.threshold``, else one median particle diameter."""
    thr = cfg.settings.measure.threshold
    if thr is None:
        thr = default_threshold([soil_particles(cfg).median_bounding_radius])
    return float(thr)


@dataclass(frozen=True, eq=False)
class TiltSeries:
    """A tilt as any engine leaves it: the plate angles (deg) and the read-out's displacements (m)
    from the start of the tilt, the threshold (m), the soil's mass (kg) and particle count on the
    plate when the tilt began, the mass inserted, the settling, the protocol's details, where the
    slow rate began (two-speed tilt; None otherwise) and the protocol's warnings."""

    angles: np.ndarray
    disp: np.ndarray
    threshold: float
    mass: float
    n_particles: int
    inserted_mass: float
    settle: object  # SettleOutcome
    protocol: dict
    slow_from_deg: float | None = None
    warnings: tuple[str, ...] = ()


RAMP_STAIR_DEG_S = 0.1  # a change of tilt rate is run as steps of this many deg/s (tilt.acceleration_deg_s2)
RESTORE_ATTEMPTS = 4  # slow tilts from 1, 1.5, 2, 2.5 margins below the precursor; then from the start


def ramp_stairs(v: float, target: float, angle: float, acceleration: float | None, dt: float, g: float,
                reach: float) -> list[tuple[float, int]]:
    """The (rate deg/s, time steps) of a change of tilt rate from ``v`` to ``target`` deg/s that starts
    at plate angle ``angle`` (deg): steps of RAMP_STAIR_DEG_S at ``acceleration`` deg/s2 (none if
    that is None), each run at its new rate.

    A slow-down is also held to the unloading limit. A plate whose rotation slows at alpha (rad/s2)
    relieves the soil at r from the hinge of alpha r of the normal part of its weight: the soil then
    bears the equivalent of the plate angle theta + alpha r sin(theta) / g (rad). Falling exponentially
    to the target, d(rate)/dt = -c (rate - target) with c = sqrt(g / (r sin theta)) (r = ``reach``,
    the soil's farthest distance from the hinge, m; g in m/s2), that excess is never more than the
    angle the ramp has still to turn, (rate - target) / c: the soil never bears more than the angle
    at which the slow tilt begins. (Capped by ``acceleration``.)
    """
    if acceleration is None or v == target:
        return []
    out = []
    while v != target:
        a = acceleration
        if target < v:
            sin = math.sin(math.radians(angle))
            if sin > 0 and reach > 0:
                a = min(acceleration, math.sqrt(g / (reach * sin)) * (v - target))
        dv = min(RAMP_STAIR_DEG_S, abs(target - v))
        n = max(1, int(round(dv / a / dt)))
        v = v + dv if target > v else v - dv
        if abs(target - v) < 1e-12:
            v = target
        out.append((v, n))
        angle += v * n * dt
    return out


@dataclass
class _Checkpoint:
    """A saved state of the fast tilt: the simulation and the read-out's bookkeeping."""

    sim: object
    angle: float
    speed: float
    slow_at: float  # the plate angle where the slow rate is reached from here (after the ramp down)
    n_samples: int
    last: np.ndarray
    steps: int


class _TiltRun:
    """The tilt and its read-out (see the module docstring, step 3): single speed, or fast with
    in-memory checkpoints up to the precursor, then back to a checkpoint and slow.

    ``angle`` is the plate angle (deg), accumulated from the rates run (each constant-rate stretch
    counted from its own start, so a single-speed tilt reads omega * (t - t0) as before); ``speed``
    the present rate (deg/s). After `run`, ``sim`` is the simulation the slow tilt ended in,
    ``angles``/``disp`` the series the angle is read from.
    """

    def __init__(self, sim, s: SlidingSettings, thr: float, alive0, mass, local0, recorder, progress):
        self.sim, self.s, self.thr = sim, s, float(thr)
        self.alive0, self.mass, self.total, self.local0 = alive0, mass, float(mass.sum()), local0
        self.recorder, self.progress = recorder, progress
        t = s.tilt
        self.two_speed = t.fast_speed_deg_s is not None
        self.precursor = t.precursor_fraction * self.thr if self.two_speed else None
        self.hinge = (hinge_x(s), 0.0, 0.0)
        self.g = float(np.linalg.norm(sim.gravity))
        # the soil's farthest reach from the hinge axis (plate frame: x from the lower edge, z up)
        self.reach = float(np.max(np.hypot(local0[:, 0] - self.hinge[0], local0[:, 2])))
        self.angle, self.speed = 0.0, 0.0
        self.last = np.zeros(int(alive0.sum()))
        self.angles, self.disp = [0.0], [0.0]
        self.crossed_at = None
        self._in_ramp = False
        self.phase = "slow"
        self.checkpoints: list[_Checkpoint] = []
        self.n_checkpoints = 0
        self.trigger_deg = None  # where the fast tilt passed the precursor (None: never)
        self.restored_to = None
        self.slow_from_deg = 0.0  # where the constant slow rate began
        self.restored_index = None  # the series' sample of the restored state; the slow tilt's follow
        self.slow_precursor_deg = None
        self.restores: list[float] = []  # the angles of the states restored, in order
        self.retry_notes: list[str] = []
        self.discarded_angles: list[float] = []
        self.discarded_disp: list[float] = []
        self.warnings: list[str] = []

    # ---------------------------------------------------------------- the protocol
    def run(self) -> None:
        t = self.s.tilt
        if not self.two_speed:
            self._slow_tilt()
            return
        self.phase = "fast"
        self._checkpoint()
        stopped = self._ramp(t.fast_speed_deg_s, self._fast_sample)
        if not stopped:
            stopped = self._constant(t.fast_speed_deg_s, self._fast_sample)
        if not stopped:  # the fast tilt reached max_angle_deg without the precursor: read it slowly anyway
            self.trigger_deg = None
        reference = self.trigger_deg if self.trigger_deg is not None else self.angle
        self.phase = "slow"
        for attempt in range(RESTORE_ATTEMPTS + 1):
            # margin_deg below the precursor, then half a margin further each time, last the tilt's start
            back = t.margin_deg * (1.0 + 0.5 * attempt)
            if not self._restore(reference - back if attempt < RESTORE_ATTEMPTS else None):
                break  # (already at the tilt's start)
            self._slow_tilt()
            if not self._moved_before_slow():
                break
            if attempt < RESTORE_ATTEMPTS and self.restored_to > 0.0:
                self.retry_notes.append(
                    f"restored to {self.restored_to:.2f} deg, the read-out passed the precursor "
                    f"({self.precursor:.3g} m) at {self.slow_precursor_deg:.2f} deg, before the slow rate was "
                    f"reached at {self.slow_planned_deg:.2f} deg: went back further")
        if self._moved_before_slow():
            self.warnings.append(
                f"even tilted slowly from the start the read-out passed the precursor ({self.precursor:.3g} m) at "
                f"{self.slow_precursor_deg:.2f} deg, not after the slow rate was reached at "
                f"{self.slow_from_deg:.2f} deg; lower experiments.sliding.tilt.acceleration_deg_s2 or raise "
                f"precursor_fraction (now {t.precursor_fraction:g})")

    def _moved_before_slow(self) -> bool:
        """Had the soil moved the precursor distance (or crossed) before the slow rate was reached?"""
        first = self.slow_precursor_deg if self.slow_precursor_deg is not None else self.crossed_at
        return first is not None and first <= self.slow_from_deg + 1e-9

    def _slow_tilt(self) -> None:
        t = self.s.tilt
        self.crossed_at = self.slow_precursor_deg = None
        self._in_ramp = True
        stopped = self._ramp(t.speed_deg_s, self._slow_sample)
        self._in_ramp = False
        self.slow_from_deg = self.angle
        if not stopped:
            self._constant(t.speed_deg_s, self._slow_sample)

    def _fast_sample(self, d: float) -> bool:
        if d > self.precursor:
            self.trigger_deg = self.angle
            return True
        # (half a sample of slack: a sample's angle is rounded to whole time steps)
        due = self.checkpoints[-1].angle + self.s.tilt.checkpoint_every_deg - 0.5 * self.s.measure.sample_every_deg
        if self.angle >= due:
            self._checkpoint()
        return False

    def _slow_sample(self, d: float) -> bool:
        if self.precursor is not None and self.slow_precursor_deg is None and d > self.precursor:
            self.slow_precursor_deg = self.angle
            if self._in_ramp:  # moved before the slow rate was reached: this attempt is over
                return True
        if self.crossed_at is None and d > self.thr:
            self.crossed_at = self.angle
        return self.crossed_at is not None and self.angle >= self.crossed_at + self.s.measure.stop_after_deg - 1e-9

    # ---------------------------------------------------------------- checkpoints
    def _checkpoint(self) -> None:
        """Save the state now; drop the saved states no later restore can want: every later
        precursor lies above the present angle, and a restore goes back at most 2.5 margins (or to
        the tilt's start, which is always kept)."""
        slow_at = self.angle + self._ramp_angle(self.speed, self.s.tilt.speed_deg_s, self.angle)
        self.checkpoints.append(_Checkpoint(copy.deepcopy(self.sim), self.angle, self.speed, slow_at,
                                            len(self.angles), self.last.copy(), self.sim.stats.steps))
        self.n_checkpoints += 1
        deepest = self.s.tilt.margin_deg * (1.0 + 0.5 * (RESTORE_ATTEMPTS - 1))
        below = [k for k, c in enumerate(self.checkpoints) if c.slow_at <= self.angle - deepest + 1e-9]
        if below and below[-1] > 1:
            del self.checkpoints[1:below[-1]]  # the tilt's start stays: the last resort

    def _restore(self, slow_by: float | None) -> bool:
        """Go back to (a copy of) the latest checkpoint from which the slow rate is reached, after the
        ramp down, at or below ``slow_by`` deg (the tilt's start if None or if none is), and earlier
        than the state restored last; False (nothing done) if that was the tilt's start."""
        earlier = [c for c in self.checkpoints if self.restored_to is None or c.angle < self.restored_to - 1e-9]
        if not earlier:
            return False
        ok = [c for c in earlier if slow_by is not None and c.slow_at <= slow_by + 1e-9]
        c = ok[-1] if ok else earlier[0]
        live = self.sim
        if self.restored_to is None:  # the fast tilt's samples past the state restored
            self.discarded_angles = self.angles[c.n_samples:]
            self.discarded_disp = self.disp[c.n_samples:]
        sim = copy.deepcopy(c.sim)  # the checkpoint stays as it was, for a further restore
        sim.stats = live.stats  # the run's cost counts every step computed, the discarded ones too
        self.sim, self.angle, self.speed, self.last = sim, c.angle, c.speed, c.last.copy()
        del self.angles[c.n_samples:], self.disp[c.n_samples:]
        self.restored_to = c.angle
        self.slow_planned_deg = c.slow_at
        self.restores.append(c.angle)
        self.restored_index = c.n_samples - 1
        if self.recorder is not None:
            self.recorder.rewind(sim.time)
        return True

    # ---------------------------------------------------------------- motion and read-out
    def _constant(self, speed: float, on_sample) -> bool:
        """Tilt at ``speed`` deg/s up to max_angle_deg, a sample every measure.sample_every_deg;
        True if ``on_sample(displacement)`` asked to stop."""
        sim, s = self.sim, self.s
        omega = math.radians(speed)
        t_a, ang_a = sim.time, self.angle
        if ang_a >= s.tilt.max_angle_deg - 1e-9:
            return False
        t_end = t_a + math.radians(s.tilt.max_angle_deg - ang_a) / omega
        sim.set_wall_motion("plate", [MotionSegment(t_a, t_end, (0.0, 0.0, 0.0), (0.0, -omega, 0.0), self.hinge)])
        self.speed = speed
        dt_sample = math.radians(s.measure.sample_every_deg) / omega
        while sim.time < t_end - 1e-12:
            duration = min(dt_sample, t_end - sim.time)
            if round(duration / sim.dt) < 1:  # less than half a step to go: the end
                break
            advance(sim, duration, self.recorder)
            self.angle = ang_a + math.degrees(omega * (sim.time - t_a))
            if on_sample(self._sample()):
                return True
        return False

    def _stairs(self, v: float, target: float, angle: float) -> list[tuple[float, int]]:
        return ramp_stairs(v, target, angle, self.s.tilt.acceleration_deg_s2, self.sim.dt, self.g, self.reach)

    def _ramp_angle(self, v: float, target: float, angle: float) -> float:
        """The plate angle (deg) a ramp from ``v`` to ``target`` deg/s starting at ``angle`` turns."""
        return float(sum(rate * n for rate, n in self._stairs(v, target, angle))) * self.sim.dt

    def _ramp(self, target: float, on_sample) -> bool:
        """Change the rate from ``speed`` to ``target`` deg/s (`_stairs`; at once if
        tilt.acceleration_deg_s2 is null), sampling about every measure.sample_every_deg and at the
        end; True if ``on_sample`` asked to stop."""
        stairs = self._stairs(self.speed, target, self.angle)
        if not stairs:
            self.speed = target
            return False
        sim, s = self.sim, self.s
        sampled = self.angles[-1]
        for v, n in stairs:
            if self.angle >= s.tilt.max_angle_deg - 1e-9:
                break
            omega = math.radians(v)
            t_a = sim.time
            sim.set_wall_motion("plate", [MotionSegment(t_a, t_a + n * sim.dt, (0.0, 0.0, 0.0), (0.0, -omega, 0.0),
                                                        self.hinge)])
            advance(sim, n * sim.dt, self.recorder)
            self.angle += math.degrees(omega * (sim.time - t_a))
            self.speed = v
            if self.speed == target or self.angle >= sampled + s.measure.sample_every_deg - 1e-9:
                sampled = self.angle
                if on_sample(self._sample()):
                    return True
        return False

    def _sample(self) -> float:
        """The read-out now (step 4 of the module docstring), appended to the series."""
        sim, s = self.sim, self.s
        now = Sliding._local(sim)[self.alive0]
        alive = sim.balive[self.alive0]
        self.last[alive] = self.local0[alive, 0] - now[alive, 0]  # +x of the plate is up-slope
        if s.measure.statistic == "median":
            d = _weighted_median(self.last, self.mass)
        else:
            d = float(np.sum(self.mass * self.last) / self.total)
        self.angles.append(self.angle)
        self.disp.append(d)
        if self.progress is not None:
            self.progress("tilt", min(1.0, self.angle / s.tilt.max_angle_deg),
                          f"plate {self.angle:.1f} deg ({self.phase}), slip {d * 1e3:.2f} mm")
        return d

    def details(self) -> dict:
        t = self.s.tilt
        return {
            "protocol": "two-speed" if self.two_speed else "single-speed",
            "fast_speed_deg_s": t.fast_speed_deg_s,
            "acceleration_deg_s2": t.acceleration_deg_s2,
            "precursor_m": self.precursor,
            "precursor_deg": self.trigger_deg,
            "restored": self.restored_to is not None,
            "restored_to_deg": self.restored_to,
            "restores_deg": list(self.restores),
            "restore_notes": list(self.retry_notes),
            "slow_from_deg": self.slow_from_deg,
            "restored_index": self.restored_index,
            "slow_precursor_deg": self.slow_precursor_deg,
            "checkpoints": self.n_checkpoints,
            "discarded_steps": int(self.sim.stats.steps - self.sim.step),  # computed, then gone back on
            "discarded_plate_angle_deg": np.asarray(self.discarded_angles),
            "discarded_displacement_m": np.asarray(self.discarded_disp),
        }


def _weighted_median(x: np.ndarray, w: np.ndarray) -> float:
    """The value that half of the weight lies at or below (lower weighted median)."""
    order = np.argsort(x, kind="stable")
    cum = np.cumsum(w[order])
    return float(x[order][np.searchsorted(cum, 0.5 * cum[-1])])


def _write_series(angles, disp, path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["plate_angle_deg", "displacement_m"])
        for a, d in zip(angles, disp):
            w.writerow([float(a), float(d)])
    return path
