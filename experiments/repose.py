"""Virtual angle-of-repose test: soil poured through a funnel onto a plate (the paper's test 1).

Procedure
---------
1. A particle factory above the funnel inserts ``sample.mass`` of the soil mix at ``fill.rate``
   (kg/s) into a cylinder just above the funnel's top rim; the particles start at ``fill.speed``
   downwards. The funnel (a cone: top and outlet diameter, height, outlet height above the plate) is
   open, so the soil flows out while it is filled, as in the paper's EDEM set-up (a factory above the
   funnel). With a fill rate above the outlet's discharge rate the funnel runs full, as in a lab
   funnel that is filled and then opened.
2. The soil forms a pile on the plate (a square of ``plate.size``); particles that roll off its
   edge fall out of the domain and are removed.
3. Settling: once every particle is in, the run goes on until the kinetic energy per particle is
   below ``settle.ke_per_particle`` (checked every ``settle.check_interval``, not before
   ``settle.min_time``), or until ``settle.max_time`` (then a warning says the pile had not settled).
4. Measurement (`experiments.measure.repose.measure_repose`): the free surface in
   ``measure.n_directions`` (>= 4) vertical half-planes through the funnel axis, 360/n degrees apart,
   a least-squares line through the flank between ``fit_lo`` and ``fit_hi`` of the pile height; the
   angle is the mean over the directions (the paper's 4 readings 90 deg apart). Spheres above the
   funnel outlet (still in the funnel) are not part of the pile; a warning reports them. Two other
   read-outs are reported beside it where they apply (``readouts_deg`` in the result details):
   ``fixed_base``, atan(H / R_base) with H the tallest sphere top on the base disc (the fixed-base
   method's own read-out; it resolves about one diameter of apex height: up to cos^2 d / R_base rad), and
   ``cone``, one line through a height map of the whole free surface (`cone_fit`). ``measure.readout``
   picks the value; with ``flank`` on a fixed base, a heap too low for a flank (2-4 diameters) is
   read by ``fixed_base`` with a warning instead of failing.
5. Outputs: ``repose_side_view.png`` (the pile in the planes of direction 0 and 180 deg with the
   fitted lines, like the paper's Fig. 5a), ``repose_profiles.csv`` (every direction's surface
   profile), ``repose_final.pvd`` with the VTK files of the final state, and ``result.json``.
"""

from __future__ import annotations

import csv
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from dem import plausible as pl
from core.errors import ConfigError, MeasurementError
from dem.insertion import CylinderRegion
from core.validation import Int, Model, Real, Vec2, fail
from dem.walls import primitives as P

from .config import ResolvedConfig
from .measure.repose import cone_fit, fixed_base_angle, measure_repose, plot_repose
from .registry import ConditionAlias, ExperimentResult, register
from .setup import (
    SettleOutcome,
    SettleSettings,
    OutputSettings,
    WallMesh,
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


class ReposeSample(Model):
    mass: Annotated[Real, pl.SAMPLE_MASS] = Field(0.2, gt=0, description="soil mass poured (kg)")


class Funnel(Model):
    """A conical funnel on the vertical axis through the plate centre."""

    top_diameter: Annotated[Real, pl.LENGTH_LAB] = Field(0.1, gt=0, description="inner diameter at the top rim (m)")
    outlet_diameter: Annotated[Real, pl.LENGTH_LAB] = Field(0.04, gt=0, description="inner diameter of the outlet (m)")
    height: Annotated[Real, pl.LENGTH_LAB] = Field(0.06, gt=0, description="height from outlet to top rim (m)")
    outlet_height: Annotated[Real, pl.LENGTH_LAB] = Field(0.1, gt=0, description="height of the outlet above the plate (m)")
    material: str = Field(description="wall material")
    stl: Optional[WallMesh] = Field(
        None, description="the funnel as the user's own STL mesh instead of the analytic shape "
                          "(the sizes above still place the factory and the read-outs)")

    @model_validator(mode="after")
    def _narrowing(self) -> Funnel:
        if not self.outlet_diameter < self.top_diameter:
            fail(
                "outlet_diameter must be smaller than top_diameter",
                got={"top_diameter": self.top_diameter, "outlet_diameter": self.outlet_diameter},
                allowed="0 < outlet_diameter < top_diameter",
                fix="correct one of the two diameters",
                sub="outlet_diameter",
            )
        return self


class Plate(Model):
    size: Annotated[Vec2, pl.LENGTH_LAB] = Field((0.3, 0.3), description="plate side lengths along x and y (m)")
    material: str = Field(description="plate material")
    stl: Optional[WallMesh] = Field(
        None, description="the plate (its top surface at z = 0) as the user's own STL mesh instead of the analytic shape "
                          "(size still sets the domain)")


class Base(Model):
    """The fixed-base method: the pile forms on a disc smaller than the heap would be; the excess
    falls off its edge (and leaves the domain), so the heap's toe is the disc's rim."""

    radius: Annotated[Real, pl.LENGTH_LAB] = Field(gt=0, description="radius of the base disc (m)")
    material: Optional[str] = Field(None, description="disc material; null = the plate's")
    stl: Optional[WallMesh] = Field(
        None, description="the base (its top surface at z = 0) as the user's own STL mesh instead of the analytic shape "
                          "(radius still sets the domain and the read-outs)")


class Fill(Model):
    rate: Annotated[Real, pl.FLOW_RATE] = Field(0.5, gt=0, description="factory rate (kg/s)")
    interval: Real = Field(0.01, gt=0, description="time between factory batches (s)")
    region_height: Real = Field(0.04, gt=0, description="height of the factory cylinder (m)")
    region_bottom: Optional[Real] = Field(
        None, gt=0, description="height of the factory cylinder's bottom above the plate (m); null = 2 mm above the rim"
    )
    region_radius: Optional[Real] = Field(
        None, gt=0, description="radius of the factory cylinder (m); null = the rim radius less 10 % of a particle"
    )
    speed: Annotated[Real, pl.SPEED] = Field(0.5, ge=0, description="initial downward speed of new particles (m/s)")


class ReposeMeasure(Model):
    readout: Literal["flank", "fixed_base", "cone"] = Field(
        "flank", description="the read-out that is the test's value: flank (a line through the flank in each "
        "vertical half-plane, the paper's), fixed_base (atan(H / R_base), the fixed-base method's own; needs "
        "base), cone (one line through the whole free surface, every azimuth); each that applies is reported. "
        "With flank on a fixed base, a heap too low for a flank reads by fixed_base, with a warning")
    n_directions: Int = Field(4, ge=4, description="vertical half-planes read (>= 4, 360/n deg apart)")
    axis: Literal["funnel", "centroid"] = Field(
        "funnel", description="the heap's axis the read-outs turn about: the funnel's (x = y = 0), or the "
                              "centroid of the spheres on the heap (a heap that formed off the funnel axis)")
    exclude_above: Optional[Real] = Field(
        None, gt=0, description="spheres with centre above this height (m) are not on the heap; null = the funnel "
                                "outlet's height (those still in the funnel)")
    first_direction_deg: Real = Field(0.0, description="azimuth of the first half-plane (deg, 0 = +x)")
    fit_lo: Real = Field(0.2, ge=0, lt=1, description="lower end of the flank fit, fraction of pile height")
    fit_hi: Real = Field(0.8, gt=0, le=1, description="upper end of the flank fit, fraction of pile height")
    bin_width: Optional[Real] = Field(None, gt=0, description="radial bin (m); null = one median sphere diameter")
    plane_half_width: Optional[Real] = Field(None, gt=0, description="half width of a reading plane (m); null = two diameters")

    @model_validator(mode="after")
    def _window(self) -> ReposeMeasure:
        if not self.fit_lo < self.fit_hi:
            fail("fit_lo must be below fit_hi", got={"fit_lo": self.fit_lo, "fit_hi": self.fit_hi},
                  allowed="0 <= fit_lo < fit_hi <= 1", fix="e.g. fit_lo: 0.2, fit_hi: 0.8", sub="fit_lo")
        return self


class ReposeSettings(OutputSettings):
    sample: ReposeSample = Field(default_factory=ReposeSample)
    funnel: Funnel
    plate: Plate
    base: Optional[Base] = Field(None, description="fixed-base method: a disc instead of the plate; null = plate")
    fill: Fill = Field(default_factory=Fill)
    settle: SettleSettings = Field(default_factory=SettleSettings)
    measure: ReposeMeasure = Field(default_factory=ReposeMeasure)
    domain_margin: Annotated[Real, pl.LENGTH_LAB] = Field(
        0.02, gt=0, description="how far the domain reaches beyond the plate or base, and below it (m); a particle "
                                "that leaves the domain is removed (a deep margin keeps those falling off a fixed base)")

    @model_validator(mode="after")
    def _readout_needs_its_apparatus(self) -> ReposeSettings:
        if self.measure.readout == "fixed_base" and self.base is None:
            fail("the fixed_base read-out needs a fixed base", got=self.measure.readout,
                 allowed="flank or cone on a plate; fixed_base with experiments.repose.base.radius",
                 fix="set base: {radius: ...} or choose readout: flank", sub="measure.readout")
        return self



@register
class Repose:
    """Angle of repose from a funnel pour (see the module docstring)."""

    name = "repose"
    quantity = "angle_of_repose"
    quantity_aliases = ("angle", "angle_deg", "repose_angle")  # what labs write in a measurements CSV
    unit = "deg"
    Settings = ReposeSettings
    # lab-unit names of its conditions, for measurements CSVs (surrogate_cal.loop.measurements)
    aliases = {
        "mass_g": ConditionAlias("sample.mass", 1e-3, "g -> kg", "sample mass"),
        "outlet_diameter_mm": ConditionAlias("funnel.outlet_diameter", 1e-3, "mm -> m", "funnel outlet diameter"),
        "base_radius_mm": ConditionAlias("base.radius", 1e-3, "mm -> m", "radius of the base the pile forms on"),
    }

    def build(self, cfg: ResolvedConfig, seed: int, threads: int | None = None):
        s: ReposeSettings = cfg.settings
        f = s.funnel
        z_top = f.outlet_height + f.height
        r_top = 0.5 * f.top_diameter
        # particles whose centre leaves the domain are removed: those that roll off the plate
        margin = s.domain_margin
        if s.base is not None:
            hx = hy = max(s.base.radius, r_top) + margin
        else:
            hx = max(0.5 * s.plate.size[0], r_top) + margin
            hy = max(0.5 * s.plate.size[1], r_top) + margin
        lower = (-hx, -hy, -margin)
        z_region = s.fill.region_bottom if s.fill.region_bottom is not None else z_top + 0.002
        upper = (hx, hy, max(z_top, z_region + s.fill.region_height) + 0.03)
        sim = lab_simulation(cfg, (lower, upper), seed, threads)
        if s.base is not None:
            material = s.base.material or s.plate.material
            sim.add_wall(mesh_wall(cfg, "plate", material, s.base.stl, "experiments.repose.base.stl") if s.base.stl
                         else P.disc("plate", material, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), s.base.radius))
        else:
            sim.add_wall(mesh_wall(cfg, "plate", s.plate.material, s.plate.stl, "experiments.repose.plate.stl")
                         if s.plate.stl else
                         P.rectangle("plate", s.plate.material, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0),
                                     tuple(s.plate.size)))
        sim.add_wall(mesh_wall(cfg, "funnel", f.material, f.stl, "experiments.repose.funnel.stl") if f.stl else
                     P.cone("funnel", f.material, (0.0, 0.0, f.outlet_height), (0.0, 0.0, 1.0), f.height,
                            0.5 * f.outlet_diameter, r_top))
        soil = soil_particles(cfg)
        r_region = s.fill.region_radius or r_top - 0.1 * soil.max_bounding_radius
        if r_region <= 2.0 * soil.max_bounding_radius:
            key = "fill.region_radius" if s.fill.region_radius else "funnel.top_diameter"
            raise ConfigError(
                f"experiments.repose.{key}: the factory cylinder (radius {r_region:g} m) is too narrow for particles "
                f"of bounding radius {soil.max_bounding_radius:g} m; allowed: a radius > {2 * soil.max_bounding_radius:.3g} m"
            )
        region = CylinderRegion((0.0, 0.0, z_region), r_region, s.fill.region_height)
        sim.add_insertion(soil_insertion(cfg, "factory", region, s.sample.mass, s.fill.rate, s.fill.interval,
                                         (0.0, 0.0, -s.fill.speed)))
        return sim

    @staticmethod
    def _on_base(s: "ReposeSettings"):
        """The settling region ``on_base``: body centres above the plate or the fixed-base disc and below
        the funnel outlet."""
        def mask(x):
            inside = (np.hypot(x[:, 0], x[:, 1]) <= s.base.radius if s.base is not None else
                      (np.abs(x[:, 0]) <= 0.5 * s.plate.size[0]) & (np.abs(x[:, 1]) <= 0.5 * s.plate.size[1]))
            return inside & (x[:, 2] >= 0.0) & (x[:, 2] <= s.funnel.outlet_height)
        return mask

    def run(self, cfg: ResolvedConfig, seed: int, out: Path | None = None, progress=None,
            threads: int | None = None) -> ExperimentResult:
        t_start = time.perf_counter()
        s: ReposeSettings = cfg.settings
        sim = self.build(cfg, seed, threads)
        recorder = movie_recorder(s, out)
        settle = run_until_settled(sim, s.settle, progress, "pour and settle", recorder, {"on_base": self._on_base(s)},
                                   "experiments.repose.settle")
        sph = sim.sphere_table()
        pile = PileState(np.column_stack([sph["x"], sph["y"], sph["z"]]), sph["radius"], sph["body"],
                         sim.inserted_mass, float(np.sum(sim.bmass[sim.balive])), settle)
        return self.read_out(cfg, seed, t_start, pile, out, sim)

    def read_out(self, cfg: ResolvedConfig, seed: int, t_start: float, pile: "PileState", out: Path | None,
                 sim=None, details: dict | None = None, warnings: list[str] | None = None) -> ExperimentResult:
        """The result of a poured, settled pile, whichever engine made it (``sim``: this package's
        simulation, for its VTK files and summary; None for another engine, whose ``details`` and
        ``warnings`` are added)."""
        s: ReposeSettings = cfg.settings
        pos, radii = pile.pos, pile.radii
        m = s.measure
        top_z = _exclude_above(s)
        axis = _axis(s, pos, top_z)
        meas, flank_error = None, None
        try:
            meas = measure_repose(
                pos, radii, axis_point=axis, floor_z=0.0, n_directions=m.n_directions,
                first_direction_deg=m.first_direction_deg, plane_half_width=m.plane_half_width,
                bin_width=m.bin_width, fit_lo=m.fit_lo, fit_hi=m.fit_hi, base_z_max=top_z,
            )
        except ValueError as exc:
            flank_error = str(exc)
        readouts, why_not = _readouts(s, pos, radii, meas, flank_error, axis, top_z)
        warnings = list(cfg.warnings) + list(warnings or [])
        value_by = m.readout
        if readouts.get(value_by) is None and m.readout == "flank" and readouts.get("fixed_base") is not None:
            value_by = "fixed_base"  # a heap on a fixed base too low for a flank: the method's own read-out
            warnings.append(f"the flank cannot be read ({flank_error}); the value is the fixed-base angle "
                            f"atan(H / R_base) = {readouts['fixed_base']:.2f} deg instead (measure.readout: "
                            "fixed_base makes that the rule)")
        if readouts.get(value_by) is None:
            in_funnel = int(np.sum(pos[:, 2] > s.funnel.outlet_height))
            hint = (f" {in_funnel} of {len(pos)} spheres are still in the funnel: the outlet jammed; widen "
                    f"experiments.repose.funnel.outlet_diameter (now {s.funnel.outlet_diameter:g} m)"
                    if in_funnel > 0.2 * len(pos) else
                    " Pour more soil (experiments.repose.sample.mass) or check the funnel and plate sizes.")
            raise MeasurementError(f"repose (seed {seed}): the pile cannot be read: {why_not[value_by]}.{hint}") from None
        # (the measurement's own note on spheres above the outlet is replaced by the clearer one below)
        if meas is not None:
            warnings += [w for w in meas.warnings if "above base_z_max" not in w]
        warnings += settle_warning("pile", s.settle, pile.settle)
        n_in_funnel = int(np.sum(pos[:, 2] > s.funnel.outlet_height))
        if n_in_funnel:
            warnings.append(f"{n_in_funnel} spheres stayed in the funnel (the outlet jammed or the run "
                            f"ended before it emptied)")
        inserted, mass_on_plate = pile.inserted_mass, pile.remaining_mass
        lost = inserted - mass_on_plate
        if lost > 0.05 * inserted and s.base is None:
            warnings.append(f"{lost * 1e3:.1f} g of {inserted * 1e3:.1f} g fell off the plate; the pile's toe may be "
                            f"cut: enlarge experiments.repose.plate.size (now {list(s.plate.size)} m)")
        files = {}
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            if meas is not None:
                files["side_view_png"] = str(plot_repose(meas, pos, radii, out / "repose_side_view.png"))
                files["profiles_csv"] = str(_write_profiles(meas, out / "repose_profiles.csv"))
            sph = {"body": pile.body, "radius": radii, "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2]}
            files["spheres_csv"] = str(_write_spheres(sph, out / "repose_final_spheres.csv"))
            if s.vtk and sim is not None:
                files.update(write_state_vtk(sim, out, "repose_final"))
        top = float(np.max(pos[:, 2] + radii)) if len(pos) else 0.0
        settle = pile.settle
        details = {
            "angles_deg": list(meas.angles_deg) if meas is not None else [],
            "directions_deg": list(meas.directions_deg) if meas is not None else [],
            "angle_std_deg": meas.angle_std_deg if meas is not None else None,
            "pile_height_m": meas.pile_height_m if meas is not None else top,
            "n_spheres_on_pile": meas.n_spheres if meas is not None else int(len(pos) - n_in_funnel),
            "mass_inserted_kg": inserted,
            "mass_remaining_kg": mass_on_plate,
            "settled": settle.settled,
            "settle_time_s": settle.time,
            "ke_per_particle_J": settle.ke_per_particle,
            "readout": value_by,
            "readouts_deg": readouts,
            "readouts_not_defined": why_not,
            "measurement": meas.to_dict() if meas is not None else None,
            **(details or {}),
        }
        return finish(self, cfg, seed, t_start, readouts[value_by], sim, details, warnings, files, out)


@dataclass(frozen=True, eq=False)
class PileState:
    """A settled pile as any engine leaves it: sphere centres (n, 3) and radii (m), the body each
    sphere belongs to, the mass inserted and the mass still in the domain (kg), the settling."""

    pos: np.ndarray
    radii: np.ndarray
    body: np.ndarray
    inserted_mass: float
    remaining_mass: float
    settle: SettleOutcome


def _exclude_above(s: "ReposeSettings") -> float:
    """The height above which a sphere is not on the heap (``measure.exclude_above``, else the outlet's)."""
    return s.measure.exclude_above if s.measure.exclude_above is not None else s.funnel.outlet_height


def _axis(s: "ReposeSettings", pos: np.ndarray, top_z: float) -> tuple[float, float]:
    """The axis the read-outs turn about: the funnel's, or the centroid (x, y) of the spheres below
    ``top_z`` and above the floor (``measure.axis``)."""
    if s.measure.axis == "funnel":
        return (0.0, 0.0)
    on = (pos[:, 2] <= top_z) & (pos[:, 2] >= 0.0)
    if not on.any():
        return (0.0, 0.0)
    return (float(pos[on, 0].mean()), float(pos[on, 1].mean()))


def _readouts(s: "ReposeSettings", pos, radii, meas, flank_error, axis: tuple[float, float],
              top_z: float) -> tuple[dict, dict]:
    """Every read-out of the settled heap that is defined for it ({name: angle in deg or None}) and,
    for each that is not, why ({name: reason}): flank (from ``meas``), fixed_base (with a base),
    cone (the whole surface, bounded by the base's rim where there is one)."""
    m = s.measure
    values, why = {"flank": None if meas is None else meas.angle_deg}, {}
    if meas is None:
        why["flank"] = flank_error
    if s.base is not None:
        try:
            values["fixed_base"], _ = fixed_base_angle(pos, radii, s.base.radius, axis_point=axis,
                                                       base_z_max=top_z)
        except ValueError as exc:
            values["fixed_base"], why["fixed_base"] = None, str(exc)
    else:
        values["fixed_base"], why["fixed_base"] = None, "no fixed base (the heap forms on a plate)"
    try:
        values["cone"] = cone_fit(pos, radii, axis_point=axis, cell=m.bin_width, fit_lo=m.fit_lo, fit_hi=m.fit_hi,
                                  base_z_max=top_z,
                                  r_limit=None if s.base is None else s.base.radius).angle_deg
    except ValueError as exc:
        values["cone"], why["cone"] = None, str(exc)
    return values, why


def _write_spheres(sph: dict, path: Path) -> Path:
    """The settled spheres (body, radius, x, y, z), so the pile can be re-measured another way."""
    cols = ["body", "radius", "x", "y", "z"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for row in zip(*(sph[c] for c in cols)):
            w.writerow([int(row[0])] + [float(v) for v in row[1:]])
    return path


def _write_profiles(meas, path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["direction_deg", "r_m", "surface_z_m", "fitted"])
        for d in meas.directions:
            for r, z, f in zip(d.profile_r, d.profile_z, d.fitted):
                w.writerow([d.azimuth_deg, float(r), float(z), int(bool(f))])
    return path
