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
   raising its +x end at ``tilt.speed_deg_s`` up to ``tilt.max_angle_deg``. Down-slope is -x in the
   plate's own frame.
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
   ``measure.stop_after_deg`` past the crossing (or at ``max_angle_deg``: then NaN and a warning).
6. Outputs: ``sliding_slip.png`` (displacement vs plate angle with the threshold and the angle),
   ``sliding_series.csv``, VTK files of the settled and the final state, and ``result.json``.
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path
from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from dem.errors import ConfigError, MeasurementError
from dem.insertion import BoxRegion
from dem.scene import Bool, Int, Real, Vec2, _fail, _Model
from dem.walls import primitives as P
from dem.walls.motion import MotionSegment

from .config import ResolvedConfig
from .measure.sliding import default_threshold, plot_sliding, sliding_angle
from .registry import ExperimentResult, register
from .setup import (
    SettleSettings,
    OutputSettings,
    advance,
    build_simulation,
    finish,
    movie_recorder,
    run_until_settled,
    settle_warning,
    soil_insertion,
    soil_particles,
    write_state_vtk,
)


class SlidingSample(_Model):
    mass: Optional[Real] = Field(0.1, gt=0, description="soil mass (kg); or give count")
    count: Optional[Int] = Field(None, gt=0, description="number of particles instead of a mass")
    random_orientation: Bool = Field(True, description="random initial particle orientations")

    @model_validator(mode="after")
    def _one(self) -> SlidingSample:
        if (self.mass is None) == (self.count is None):
            _fail("give exactly one of mass and count", got={"mass": self.mass, "count": self.count},
                  allowed="mass: kg > 0, or count: particles > 0 (set the other to null)",
                  fix="set one of the two to null")
        return self


class SlidingPlate(_Model):
    length: Real = Field(0.25, gt=0, description="plate length along the slope (m)")
    width: Real = Field(0.2, gt=0, description="plate width across the slope (m)")
    material: str = Field(description="plate material")


class Deposit(_Model):
    size: Vec2 = Field((0.06, 0.06), description="factory box footprint along x and y (m)")
    bottom_height: Real = Field(0.01, ge=0, description="factory box bottom above the plate (m)")
    height: Real = Field(0.05, gt=0, description="factory box height (m)")
    rate: Optional[Real] = Field(0.5, gt=0, description="factory rate (kg/s); null = all at once")
    interval: Real = Field(0.01, gt=0, description="time between factory batches (s)")
    speed: Real = Field(0.5, ge=0, description="initial downward speed of new particles (m/s)")


class Tilt(_Model):
    speed_deg_s: Real = Field(2.0, gt=0, description="tilt rate (deg/s)")
    max_angle_deg: Real = Field(45.0, gt=0, lt=90, description="largest plate angle (deg)")


class SlidingMeasure(_Model):
    threshold: Optional[Real] = Field(0.002, gt=0, description="displacement threshold (m); null = one median particle diameter")
    sample_every_deg: Real = Field(0.1, gt=0, description="read-out interval (deg of tilt)")
    stop_after_deg: Real = Field(1.0, ge=0, description="tilt this far past the crossing, then stop (deg)")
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
    unit = "deg"
    Settings = SlidingSettings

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
        rise = L * math.sin(math.radians(s.tilt.max_angle_deg))
        lower = (-0.5 * L - 0.1, -0.5 * W - 0.03, -0.05)
        upper = (0.5 * L + 0.03, 0.5 * W + 0.03, rise + top + 0.05)
        sim = build_simulation(cfg, (lower, upper), seed, threads)
        sim.add_wall(P.rectangle("plate", s.plate.material, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0), (L, W)))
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
        settle = run_until_settled(sim, s.settle, progress, "deposit and settle", recorder)
        warnings = list(cfg.warnings)
        warnings += settle_warning("soil", s.settle, settle)
        inserted = sim.inserted_mass
        on_plate = float(np.sum(sim.bmass[sim.balive]))
        if inserted - on_plate > 0.05 * inserted:
            warnings.append(f"{(inserted - on_plate) * 1e3:.1f} g of {inserted * 1e3:.1f} g fell off the plate before "
                            f"the tilt; enlarge the plate or lower experiments.sliding.deposit")
        files: dict[str, str] = {}
        if out is not None and s.vtk:
            files.update(write_state_vtk(sim, Path(out), "sliding_settled"))

        # the tilt, from now on
        omega = math.radians(s.tilt.speed_deg_s)
        t0 = sim.time
        t_end = t0 + math.radians(s.tilt.max_angle_deg) / omega
        hinge = (-0.5 * s.plate.length, 0.0, 0.0)
        sim.set_wall_motion("plate", [MotionSegment(t0, t_end, (0.0, 0.0, 0.0), (0.0, -omega, 0.0), hinge)])

        alive0 = sim.balive.copy()
        mass = sim.bmass[alive0]
        total = float(mass.sum())
        if total <= 0:
            raise MeasurementError(f"sliding (seed {seed}): no particles on the plate after settling; check "
                                   f"experiments.sliding.sample and .deposit")
        local0 = self._local(sim)[alive0]
        last = np.zeros(int(alive0.sum()))
        angles, disp = [0.0], [0.0]
        dt_sample = math.radians(s.measure.sample_every_deg) / omega
        thr = s.measure.threshold
        if thr is None:
            soil = soil_particles(cfg)
            thr = default_threshold([soil.median_bounding_radius])
        crossed_at = None
        while sim.time < t_end - 1e-12:
            advance(sim, min(dt_sample, t_end - sim.time), recorder)
            now = self._local(sim)[alive0]
            alive = sim.balive[alive0]
            last[alive] = local0[alive, 0] - now[alive, 0]  # +x of the plate is up-slope
            d = _weighted_median(last, mass) if s.measure.statistic == "median" else float(np.sum(mass * last) / total)
            ang = math.degrees(omega * (sim.time - t0))
            angles.append(ang)
            disp.append(d)
            if progress is not None:
                progress("tilt", min(1.0, ang / s.tilt.max_angle_deg), f"plate {ang:.1f} deg, slip {d * 1e3:.2f} mm")
            if crossed_at is None and d > thr:
                crossed_at = ang
            if crossed_at is not None and ang >= crossed_at + s.measure.stop_after_deg - 1e-9:
                break
        angles_a, disp_a = np.asarray(angles), np.asarray(disp)
        meas = sliding_angle(angles_a, disp_a, thr)
        warnings.extend(meas.warnings)
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            files["slip_png"] = str(plot_sliding(meas, angles_a, disp_a, out / "sliding_slip.png"))
            files["series_csv"] = str(_write_series(angles_a, disp_a, out / "sliding_series.csv"))
            if s.vtk:
                files.update(write_state_vtk(sim, out, "sliding_final"))
        details = {
            "threshold_m": thr,
            "statistic": s.measure.statistic,
            "tilt_speed_deg_s": s.tilt.speed_deg_s,
            "bracket_deg": meas.bracket_deg,
            "plate_angle_deg": angles_a,
            "displacement_m": disp_a,
            "soil_mass_kg": total,
            "n_particles": int(alive0.sum()),
            "settled": settle.settled,
            "settle_time_s": settle.time,
            "ke_per_particle_J": settle.ke_per_particle,
            "measurement": meas.to_dict(),
        }
        return finish(self, cfg, seed, t_start, meas.angle_deg, sim, details, warnings, files, out)

    @staticmethod
    def _local(sim) -> np.ndarray:
        """Body centres in the plate's own frame (x0 = R^T (x - t))."""
        rot, trans = sim.wall_pose("plate")
        return (sim.xb - trans) @ rot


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
