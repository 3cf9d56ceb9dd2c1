"""Virtual soil-bin test: the draft force of a furrow opener (the paper's field validation, Table 10).

Procedure
---------
1. The soil bin, a box ``bin.length`` (x, the travel direction) x ``bin.width`` (y) with a floor at
   z = 0 and four side walls of ``bin.material``, is filled by pouring: the soil mix, its templates
   scaled by ``scale.particles`` (coarse particles, see below), rains at ``fill.rate`` from a slab
   ``fill.gap`` above the final surface until the mass of a bed ``bin.soil_depth`` deep at solid
   fraction ``fill.packing`` plus ``fill.surplus`` has been poured; it settles (``fill.settle``);
   the bed is levelled (bodies whose centre lies above ``soil_depth`` are removed, as a scraper
   would) and settles for ``fill.resettle_time`` more.
2. The settled bed is saved (``bed_cache``, default ``$SURROGATE_CAL_CACHE/beds`` or
   ``~/.cache/surrogate-cal/beds``) under a hash of everything it depends on: the materials,
   interactions, contact model, effects, time step, templates and soil mix (the resolved shared
   config), the bin, fill and scale settings and the seed. Every speed, depth and tool that shares
   these reuses it; a run always starts from the saved file (the first one too), so a run is the
   same whether or not the bed was cached. Contact history (tangential springs) is not saved: the
   reloaded bed settles for ``start_delay`` before the tool moves.
3. The tool (a parametric opener, `experiments.opener`, or an STL file) stands at its working
   ``depth`` in a pit dug across the front of the bin: its rearmost point ``start_gap`` from the
   front wall, the soil removed up to ``pit_gap`` ahead of its tip (bodies whose bounding sphere
   reaches into that slab), as a soil bin's start trench. The pit's face slumps for
   ``start_delay``; then the tool moves at ``speed_kmh`` at constant depth, enters the face and
   goes on until its tip is ``end_gap`` from the far wall. (A tool lowered or ramped into the bed
   instead presses its flat underside down like a punch and jams the bed against the floor.)
   The pass may set its own overlap limit (``max_overlap_fraction``; null = ``safety``'s). The
   default case needs none: the spheres that once passed 25 % and 40 % at the wedge's nose were
   a contact bug (a graze on a neighbouring triangle's edge hid the real edge contact; fixed in
   `dem.forces`, docs/experiments.md, "draft").
4. The force of the soil on the tool is sampled every ``sample_interval`` (the mean over that
   interval); draft and vertical force are their means over the steady window, which starts
   when the tip has passed the pit's face by ``entry_length`` and lasts ``window_length`` of travel
   (default: until the end; see `experiments.measure.draft`), with the
   fluctuation and the standard error of the mean.
5. Outputs: ``draft_force.png`` (force against time with the window), ``draft_views.png`` (top and
   side view of the soil coloured by particle speed at the middle of the window: the paper's
   Fig. 7), ``draft_furrow.png`` and the furrow's depth and width at ``section_x`` (default: the
   middle of the window) after the pass, ``draft_series.csv``, VTK files of the bed, the middle of
   the pass and the end state, and ``result.json``.

Scaling
-------
The paper's bin (1500 x 500 x 300 mm) with its 2-3 mm particles holds on the order of a million
clumps, far beyond a 2-core machine. The default (configs/paper.yaml) is a smaller bin with a
smaller opener and particles ``scale.particles`` times the calibrated ones; the contact parameters
are unchanged. Coarse-graining this way keeps the bulk friction (the friction coefficients are
size-free), but the tool is then only a few particles wide, which adds fluctuation and a
size-dependent bias: compare two scales before trusting the absolute value (the closing note of
issue 7 and docs/experiments.md give one such comparison). For a gravity-dominated (passive
earth-pressure) draft the force on a geometrically similar tool scales with the length scale
cubed; the speed-dependent part (soil accelerated by the tool, ~ rho v^2 w d) with its square, so a
scaled tool's draft is not the full-size tool's: validate with field values of the same tool. The
paper scale stays available: ``bin``, ``tool``, ``depth`` and ``scale.particles: 1``.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field

from dem import plausible as pl
from core.errors import ConfigError
from dem.insertion import BoxRegion
from core.validation import Model, Real, Vec3
from dem.walls import primitives as P
from dem.walls.motion import MotionSegment
from dem.walls.stl import read_stl

from .config import ResolvedConfig
from .measure.draft import furrow, plot_force, plot_furrow, plot_views, steady_force, surface_profile
from .opener import OpenerGeometry, opener_mesh
from .registry import ConditionAlias, register
from .setup import (
    OutputSettings,
    SettleOutcome,
    SettleSettings,
    lab_simulation,
    finish,
    run_until_settled,
    settle_warning,
    soil_insertion,
    soil_particles,
    write_state_vtk,
)

BED_FORMAT = 1  # bump when the bed file or the way a bed is made changes


class DraftBin(Model):
    length: Annotated[Real, pl.LENGTH_LAB] = Field(0.6, gt=0, description="inside length along the travel direction x (m)")
    width: Annotated[Real, pl.LENGTH_LAB] = Field(0.25, gt=0, description="inside width across the travel y (m)")
    soil_depth: Annotated[Real, pl.LENGTH_LAB] = Field(0.1, gt=0, description="depth of the levelled soil bed (m)")
    material: str = Field(description="material of the bin's floor and walls")


class DraftFill(Model):
    packing: Real = Field(0.55, gt=0.1, lt=0.8, description="solid volume fraction assumed to size the poured mass")
    surplus: Real = Field(0.15, ge=0, le=1, description="extra fraction poured, scraped off when levelling")
    rate: Optional[Real] = Field(None, gt=0, description="pouring rate (kg/s); null = what the slab takes (10 % solid per pass of its height)")
    interval: Real = Field(0.01, gt=0, description="time between pouring batches (s)")
    gap: Real = Field(0.02, ge=0, description="bottom of the pouring slab above the bed's surface (m)")
    height: Real = Field(0.06, gt=0, description="height of the pouring slab (m)")
    speed: Annotated[Real, pl.SPEED] = Field(1.0, ge=0, description="downward speed of poured particles (m/s)")
    settle: SettleSettings = Field(
        default_factory=lambda: SettleSettings(ke_per_particle=1e-6, check_interval=0.05, min_time=0.1, max_time=2.0))
    resettle_time: Real = Field(0.05, ge=0, description="settling after levelling and after reloading a bed (s)")


class DraftScale(Model):
    particles: Real = Field(1.0, gt=0, le=10, description="factor on every soil template's size (coarse particles)")


class DraftTool(Model):
    shape: Literal["opener", "stl"] = Field("opener", description="parametric opener, or an STL file")
    shank_width: Real = 0.02
    shank_length: Real = 0.06
    height: Real = 0.25
    rake_angle_deg: Real = 90.0
    point: Literal["flat", "wedge"] = "flat"
    wedge_half_angle_deg: Real = 30.0
    wing_span: Real = 0.0
    wing_thickness: Real = 0.004
    wing_length: Real = 0.08
    stl: Optional[str] = Field(None, description="STL file (shape: stl); relative to the config file's folder")
    stl_scale: Real = Field(1.0, gt=0, description="factor on the STL coordinates (0.001 for a file in mm)")
    rotate_deg: Vec3 = Field((0.0, 0.0, 0.0), description="STL rotation about x, then y, then z (deg)")
    material: str = Field(description="tool material")


class DraftSettings(OutputSettings):
    bin: DraftBin
    fill: DraftFill = Field(default_factory=DraftFill)
    scale: DraftScale = Field(default_factory=DraftScale)
    tool: DraftTool
    speed_kmh: Real = Field(6.0, gt=0, le=40, description="travel speed (km/h)")
    depth: Annotated[Real, pl.LENGTH_LAB] = Field(0.06, gt=0, description="working depth of the tool's tip below the surface (m)")
    pit_gap: Real = Field(0.03, ge=0, description="soil removed this far ahead of the tip at the start (m)")
    start_delay: Real = Field(0.1, ge=0, description="settling of the reloaded bed and the pit before the tool moves (s)")
    start_gap: Real = Field(0.02, ge=0, description="rear of the tool from the front wall at the start (m)")
    entry_length: Real = Field(0.08, ge=0, description="travel into the pit's face left out of the steady window (m)")
    window_length: Optional[Real] = Field(None, gt=0, description="travel in the steady window (m); the pass ends "
                                          "there; null = until end_gap")
    end_gap: Real = Field(0.08, ge=0, description="tip's final distance from the far wall (m)")
    sample_interval: Real = Field(0.002, gt=0, description="force sampling interval (s)")
    max_overlap_fraction: Optional[Real] = Field(
        None, gt=0, lt=1, description="overlap limit of the pass as a fraction of a sphere's radius (null = "
                                      "safety.max_overlap_fraction)")
    section_x: Optional[Real] = Field(None, description="x of the furrow cross-section (m); null = middle of the window")
    bed_cache: Optional[str] = Field(None, description="folder of saved beds; null = the user cache")


def tool_mesh(tool: DraftTool, source: str | None = None) -> np.ndarray:
    """The tool's triangles (n, 3, 3) in its own frame: travel +x, tip (lowest, foremost point) at
    the origin, centred on y = 0."""
    if tool.shape == "opener":
        g = OpenerGeometry(tool.shank_width, tool.shank_length, tool.height, tool.rake_angle_deg, tool.point,
                           tool.wedge_half_angle_deg, tool.wing_span, tool.wing_thickness, tool.wing_length)
        return opener_mesh(g)
    if not tool.stl:
        raise ConfigError("experiments.draft.tool.stl: None is not allowed with shape: stl; allowed: a path to an "
                          "STL file; fix: give the file, or use shape: opener")
    path = Path(tool.stl)
    if not path.is_absolute() and source and Path(source).exists():
        path = Path(source).resolve().parent / path
    if not path.exists():
        raise ConfigError(f"experiments.draft.tool.stl: {str(path)!r} does not exist; allowed: an STL file; fix: "
                          "give its path relative to the config file")
    tri = read_stl(path, scale=tool.stl_scale)
    rx, ry, rz = (math.radians(a) for a in tool.rotate_deg)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    R = (np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]]) @ np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
         @ np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]]))
    tri = tri @ R.T
    pts = tri.reshape(-1, 3)
    shift = np.array([pts[:, 0].max(), 0.5 * (pts[:, 1].min() + pts[:, 1].max()), pts[:, 2].min()])
    return tri - shift


# ----------------------------------------------------------------------------------------------
# The bed: fill, level, save; reload
# ----------------------------------------------------------------------------------------------


def bed_key(cfg: ResolvedConfig, seed: int) -> str:
    """Hash of everything the settled bed depends on (see the module docstring)."""
    keep = cfg.shared_data()
    sec = cfg.data["experiments"]["draft"]
    keep["draft_bed"] = {k: sec.get(k) for k in ("bin", "fill", "scale")}
    keep["bed_format"] = BED_FORMAT
    keep["seed"] = int(seed)
    return hashlib.sha256(json.dumps(keep, sort_keys=True, default=str).encode()).hexdigest()


def bed_folder(s: DraftSettings) -> Path:
    if s.bed_cache:
        return Path(s.bed_cache)
    root = os.environ.get("SURROGATE_CAL_CACHE")
    return Path(root) / "beds" if root else Path.home() / ".cache" / "surrogate-cal" / "beds"


def _bin_walls(sim, b: DraftBin, top: float) -> None:
    sim.add_wall(P.box("bin", b.material, (0.0, -0.5 * b.width, 0.0), (b.length, 0.5 * b.width, top),
                       faces=("x_min", "x_max", "y_min", "y_max", "z_min")))


def make_bed(cfg: ResolvedConfig, seed: int, threads=None, progress=None) -> dict:
    """Fill, settle and level a bed (steps 1 of the module docstring); returns its arrays."""
    s: DraftSettings = cfg.settings
    b, f = s.bin, s.fill
    scale = s.scale.particles
    rho = cfg.common.materials[cfg.common.soil.material].density
    top = b.soil_depth + f.gap + f.height
    margin = 0.05
    sim = lab_simulation(cfg, ((-margin, -0.5 * b.width - margin, -margin),
                                 (b.length + margin, 0.5 * b.width + margin, top + margin)), seed, threads, scale)
    _bin_walls(sim, b, top)
    mass = b.length * b.width * b.soil_depth * f.packing * rho * (1.0 + f.surplus)
    rb = soil_particles(cfg, scale).max_bounding_radius
    region = BoxRegion((0.0, -0.5 * b.width, b.soil_depth + f.gap), (b.length, 0.5 * b.width, top))
    if 2 * rb >= min(b.length, b.width, f.height):
        raise ConfigError(f"experiments.draft.fill.height: {f.height!r} m is not allowed with particles of bounding "
                          f"radius {rb:.3g} m; allowed: more than a particle diameter; fix: raise it or lower "
                          f"experiments.draft.scale.particles")
    rate = f.rate
    if rate is None:  # a slab at 10 % solid fraction, renewed each time the particles fall its height
        rate = 0.1 * rho * b.length * b.width * f.height * max(f.speed, 0.2) / f.height
    sim.add_insertion(soil_insertion(cfg, "pour", region, mass, rate, f.interval, (0.0, 0.0, -f.speed),
                                     template_scale=scale))
    t0 = time.perf_counter()
    outcome = run_until_settled(sim, f.settle, progress, "fill the bin", where="experiments.draft.fill.settle")
    poured = sim.inserted_mass
    removed = sim.remove_bodies(sim.xb[:, 2] > b.soil_depth)
    if f.resettle_time > 0:
        sim.run(f.resettle_time)
    a = sim.balive
    names = np.array([sim.templates[t].name for t in sim.btemplate[a]])
    kept = float(sim.bmass[a].sum())
    return {
        "template": names, "x": sim.xb[a].copy(), "q": sim.bq[a].copy(), "v": sim.vb[a].copy(),
        "w": sim.wb[a].copy(),
        "info": {"poured_kg": poured, "kept_kg": kept, "removed_bodies": removed, "bodies": int(a.sum()),
                 "spheres": int(sim.salive.sum()), "settled": outcome.settled, "settle_time_s": outcome.time,
                 "ke_per_particle_J": outcome.ke_per_particle,
                 "bulk_density_kg_m3": kept / (b.length * b.width * b.soil_depth),
                 "fill_wall_seconds": time.perf_counter() - t0, "fill_steps": sim.stats.steps,
                 "time_step_s": sim.dt},
    }


def load_or_make_bed(cfg: ResolvedConfig, seed: int, threads=None, progress=None) -> tuple[dict, Path, bool]:
    """The saved bed for (cfg, seed), made and saved first if there is none: (bed, file, reused)."""
    s: DraftSettings = cfg.settings
    path = bed_folder(s) / f"bed_{bed_key(cfg, seed)[:24]}.npz"
    reused = path.exists()
    if not reused:
        bed = make_bed(cfg, seed, threads, progress)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp.npz")
        np.savez(tmp, template=bed["template"], x=bed["x"], q=bed["q"], v=bed["v"], w=bed["w"],
                 info=json.dumps(bed["info"]))
        os.replace(tmp, path)  # atomic: parallel workers making the same bed never see half a file
    with np.load(path, allow_pickle=False) as z:
        bed = {k: z[k] for k in ("template", "x", "q", "v", "w")}
        bed["info"] = json.loads(str(z["info"]))
    return bed, path, reused


def pass_plan(s: DraftSettings, tool: np.ndarray) -> dict:
    """Positions (m) and times (s) of the pass: tool start and end x of the tip, speed, entry."""
    t_len = float(-tool[..., 0].min())
    v = s.speed_kmh / 3.6
    x_start = s.start_gap + t_len
    x_end = s.bin.length - s.end_gap
    t0 = s.start_delay
    x_face = x_start + s.pit_gap
    if s.window_length is not None:
        x_end = min(x_end, x_face + s.entry_length + s.window_length)
    return {"v": v, "x_start": x_start, "x_end": x_end, "t0": t0, "x_face": x_face,
            "t_face": t0 + s.pit_gap / v, "t_end": t0 + (x_end - x_start) / v, "tool_length": t_len,
            "x_window": x_face + s.entry_length}


def build_pass(cfg: ResolvedConfig, seed: int, bed: dict, tool: np.ndarray, threads=None):
    """The pass simulation: the bin, the tool with its prescribed motion and the reloaded bed
    (not yet resettled); returns (sim, pass_plan)."""
    s: DraftSettings = cfg.settings
    b = s.bin
    plan = pass_plan(s, tool)
    t_h = float(tool[..., 2].max())
    top = b.soil_depth - s.depth + t_h + 0.05
    margin = 0.05
    sim = lab_simulation(cfg, ((-margin, -0.5 * b.width - margin, -margin),
                                 (b.length + margin, 0.5 * b.width + margin, top + margin)), seed, threads,
                           s.scale.particles)
    _bin_walls(sim, b, top)
    # the start pit: no body whose bounding sphere reaches ahead of the face
    rb = soil_particles(cfg, s.scale.particles).max_bounding_radius
    keep = bed["x"][:, 0] - rb > plan["x_face"]
    plan["pit_removed"] = int((~keep).sum())
    sim.add_bodies(bed["template"][keep], cfg.common.soil.material, bed["x"][keep], bed["q"][keep], bed["v"][keep],
                   bed["w"][keep])
    sim.add_wall(P.mesh("tool", s.tool.material, tool + np.array([plan["x_start"], 0.0, b.soil_depth - s.depth])))
    sim.set_wall_motion("tool", [MotionSegment(plan["t0"], plan["t_end"], (plan["v"], 0.0, 0.0))])
    sim._check_pairs(cfg.common.soil.material)
    if s.max_overlap_fraction is not None:
        sim.safety = replace(sim.safety, max_overlap_fraction=float(s.max_overlap_fraction))
    return sim, plan


# ----------------------------------------------------------------------------------------------
# The experiment
# ----------------------------------------------------------------------------------------------


@register
class Draft:
    """Draft force of a tool pulled through a soil bin (see the module docstring)."""

    name = "draft"
    quantity = "draft_force"
    quantity_aliases = ("force", "force_n", "draft")  # what labs write in a measurements CSV
    unit = "N"
    Settings = DraftSettings
    # lab-unit names of its conditions, for measurements CSVs (surrogate_cal.loop.measurements)
    aliases = {"speed_kmh": ConditionAlias("speed_kmh", 1.0, "km/h", "tool speed of the draft test")}

    def run(self, cfg: ResolvedConfig, seed: int, out: Path | None = None, progress=None,
            threads: int | None = None):
        t_start = time.perf_counter()
        s: DraftSettings = cfg.settings
        b = s.bin
        warnings = list(cfg.warnings)
        tool = tool_mesh(s.tool, cfg.source)
        t_len = float(-tool[..., 0].min())  # tool length behind the tip
        t_h = float(tool[..., 2].max())
        if s.depth > t_h:
            raise ConfigError(f"experiments.draft.depth: {s.depth!r} m is not allowed; allowed: at most the tool's "
                              f"height ({t_h:.3g} m); fix: a smaller depth or a taller tool")
        if s.depth >= b.soil_depth:
            raise ConfigError(f"experiments.draft.depth: {s.depth!r} m is not allowed; allowed: less than the bed's "
                              f"depth (experiments.draft.bin.soil_depth = {b.soil_depth:g} m); fix: a smaller depth "
                              f"or a deeper bed")
        half_w = 0.5 * float(np.ptp(tool[..., 1]))
        if half_w >= 0.5 * b.width:
            raise ConfigError(f"experiments.draft.tool: the tool is {2 * half_w:.3g} m wide, not less than the bin "
                              f"(experiments.draft.bin.width = {b.width:g} m); fix: a narrower tool or a wider bin")
        plan = pass_plan(s, tool)
        x_win0 = plan["x_window"]
        if x_win0 >= plan["x_end"]:
            raise ConfigError(
                f"experiments.draft.bin.length: {b.length!r} m is too short for start_gap + tool length + pit_gap + "
                f"entry_length + end_gap = {x_win0 + s.end_gap:.3g} m; fix: lengthen the bin or shorten those")

        bed, bed_file, reused = load_or_make_bed(cfg, seed, threads, progress)
        if not bed["info"]["settled"]:
            info = bed["info"]
            warnings += settle_warning("soil bed", s.fill.settle,
                                       SettleOutcome(False, info["settle_time_s"], info["ke_per_particle_J"], ()))

        # the pass
        sim, plan = build_pass(cfg, seed, bed, tool, threads)
        v, t0, t_end, x_start, x_end = (plan[k] for k in ("v", "t0", "t_end", "x_start", "x_end"))
        scale = s.scale.particles
        itool = [w.name for w in sim.walls].index("tool")
        files: dict[str, str] = {}
        if t0 > 0:
            sim.run(t0)
        xs_before = sim.xs[sim.salive].copy()
        r_before = sim.rs[sim.salive].copy()
        if out is not None and s.vtk:
            files.update(write_state_vtk(sim, Path(out), "draft_bed"))

        win = (t0 + (x_win0 - x_start) / v, t_end)
        t_mid = 0.5 * (win[0] + win[1])
        samples: list[tuple[float, float, float, float]] = []

        def on_sample(ws):
            fx, fy, fz = ws.mean_force[itool]
            samples.append((ws.time, fx, fy, fz))

        def on_progress(sim_, frac):
            if progress is not None:
                fx = samples[-1][1] if samples else 0.0
                progress("pass", min(1.0, (sim_.time - t0) / (t_end - t0)),
                         f"tool at x = {x_start + v * max(sim_.time - t0, 0):.3f} m, draft {-fx:.1f} N")

        sim.run(t_mid - sim.time, wall_every=s.sample_interval, on_wall_sample=on_sample, on_progress=on_progress)
        mid_xs, mid_vs = sim.xs[sim.salive].copy(), sim.vs[sim.salive].copy()
        mid_tool = sim.wall_triangles()[itool][1]
        if out is not None and s.vtk:
            files.update(write_state_vtk(sim, Path(out), "draft_mid"))
        sim.run(t_end - sim.time, wall_every=s.sample_interval, on_wall_sample=on_sample, on_progress=on_progress)

        arr = np.array(samples, dtype=float).reshape(-1, 4)
        t, fx, fy, fz = arr.T
        meas = steady_force(t, fx, fz, win)
        warnings += list(meas.warnings)

        # furrow section (behind the tool, in the steady window)
        d_med = 2.0 * soil_particles(cfg, scale).median_bounding_radius
        xsec = s.section_x if s.section_x is not None else 0.5 * (x_win0 + x_end) - 0.5 * t_len
        edges = np.arange(-0.5 * b.width, 0.5 * b.width + 1e-12, max(d_med, b.width / 200))
        ymid = 0.5 * (edges[:-1] + edges[1:])
        slab = 2.0 * d_med
        before = surface_profile(xs_before, r_before, xsec, slab, edges)
        after = surface_profile(sim.xs[sim.salive], sim.rs[sim.salive], xsec, slab, edges)
        fur = furrow(ymid, before, after, xsec, tolerance=0.5 * d_med)

        frontal = _frontal_width(tool, s.depth)
        if out is not None:
            out = Path(out)
            out.mkdir(parents=True, exist_ok=True)
            title = f"draft at {s.speed_kmh:g} km/h, depth {s.depth * 1e3:.0f} mm"
            files["force_png"] = str(plot_force(t, fx, fz, meas, plan["t_face"], out / "draft_force.png", title))
            files["views_png"] = str(plot_views(mid_xs, mid_vs, mid_tool, out / "draft_views.png", title,
                                                slab=max(2 * half_w, 2 * d_med)))
            files["furrow_png"] = str(plot_furrow(fur, out / "draft_furrow.png", title))
            files["series_csv"] = str(_write_series(t, fx, fy, fz, out / "draft_series.csv"))
            if s.vtk:
                files.update(write_state_vtk(sim, out, "draft_final"))
        details = {
            "speed_kmh": s.speed_kmh, "speed_m_s": v, "depth_m": s.depth,
            "draft_N": meas.draft_N, "vertical_N": meas.vertical_N, "draft_sd_N": meas.draft_sd_N,
            "vertical_sd_N": meas.vertical_sd_N, "draft_sem_N": meas.draft_sem_N,
            "vertical_sem_N": meas.vertical_sem_N, "lateral_N": float(np.mean(fy[(t >= win[0]) & (t <= win[1])])),
            "window_s": list(win), "window_x_m": [x_win0, x_end], "face_reached_s": plan["t_face"], "pit_removed_bodies": plan["pit_removed"],
            "n_samples_window": meas.n_samples, "trend_N": meas.trend_N,
            "tool_width_m": 2 * half_w, "tool_length_m": t_len, "frontal_width_m": frontal,
            "particle_scale": scale, "median_particle_diameter_m": d_med,
            "furrow": fur.to_dict(), "bed_file": str(bed_file), "bed_reused": reused, "bed": bed["info"],
            "time_s": t, "force_x_N": fx, "force_y_N": fy, "force_z_N": fz,
        }
        return finish(self, cfg, seed, t_start, meas.draft_N, sim, details, warnings, files, out)


def _frontal_width(tool: np.ndarray, depth: float) -> float:
    """Width of the tool across y below the working depth's surface (m)."""
    below = tool[..., 2] <= depth + 1e-12
    ys = tool[..., 1][below]
    return float(np.ptp(ys)) if ys.size else 0.0


def _write_series(t, fx, fy, fz, path: Path) -> Path:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "force_x_N", "force_y_N", "force_z_N", "draft_N"])
        for row in zip(t, fx, fy, fz):
            w.writerow([float(row[0]), float(row[1]), float(row[2]), float(row[3]), -float(row[1])])
    return path


__all__ = ["Draft", "DraftSettings", "tool_mesh", "bed_key", "make_bed", "load_or_make_bed"]
