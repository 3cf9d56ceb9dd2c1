"""What every virtual test shares: a `Simulation` from a resolved config, the soil's insertion by
mass at a rate, the settling phase, and the final state as VTK for ParaView."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np

from dem import plausible as pl
from dem.build import engine_interactions, template_from_spec
from dem.contact.models import ContactModel
from dem.insertion import Insertion
from dem.materials import Material
from dem.output import vtk
from dem.output.writer import write_vtk_frame
from core.errors import ConfigError
from core.validation import Bool, Model, Real, Vec3
from dem.simulation import Safety, Simulation, TimeStep
from dem.walls import primitives as P
from dem.mass_properties import mass_properties
from pydantic import Field

from .config import ResolvedConfig


class SettleSettings(Model):
    """When a granular assembly counts as settled: the kinetic energy per particle (``energy``:
    translational + rotational, or one of them; J) of the particles in ``region`` is below
    ``ke_per_particle`` at a check, or ``max_time`` has passed. ``region: all`` counts every
    particle in the domain; ``on_base`` only those resting on the test's base (repose: above the
    plate or the fixed-base disc, below the funnel outlet; sliding: above the plate), the rule of a lab
    whose spheres falling past a fixed base's rim would otherwise keep the energy high."""

    ke_per_particle: Real = Field(1e-8, gt=0, description="kinetic energy per particle threshold (J)")
    region: Literal["all", "on_base"] = Field(
        "all", description="which particles the rule looks at: all, or on_base (those on the test's base)")
    energy: Literal["total", "translational", "rotational"] = Field(
        "total", description="which kinetic energy is compared: total, translational or rotational")
    check_interval: Real = Field(0.05, gt=0, description="time between checks (s)")
    min_time: Annotated[Real, pl.TIME_LAB] = Field(0.1, ge=0, description="shortest settling time after the last insertion (s)")
    max_time: Annotated[Real, pl.TIME_LAB] = Field(3.0, gt=0, description="longest settling time (s); a warning if reached")


class WallMesh(Model):
    """A wall of the apparatus as the user's own triangle mesh (STL), placed by
    x_world = R(rotate_deg) (scale x_file) + translate; the analytic sizes of the part are still read
    (they place the insertion and the read-outs), so give them to match the mesh."""

    file: str = Field(description="STL file, absolute or relative to the config file's folder")
    scale: Real = Field(1.0, gt=0, description="factor from file units to m (0.001 for a file in mm)")
    translate: Vec3 = Field((0.0, 0.0, 0.0), description="translation applied last (m)")
    rotate_deg: Vec3 = Field((0.0, 0.0, 0.0), description="intrinsic x-y-z Euler angles (deg), before translate")


def mesh_wall(cfg: ResolvedConfig, name: str, material: str, mesh: WallMesh, key: str):
    """The wall ``name`` from the user's mesh (``key``: its config key, for messages)."""
    from dem.build import placed_triangles

    path = cfg.path_of(mesh.file)
    if not path.is_file():
        raise ConfigError(f"{key}.file: STL file not found: {path} (got {mesh.file!r}); allowed: an STL file, absolute "
                          f"or relative to the config file's folder; fix: correct the path")
    return P.mesh(name, material, placed_triangles(path, mesh.scale, mesh.rotate_deg, mesh.translate))


class OutputSettings(Model):
    """Output settings every virtual test has (its Settings schema derives from this)."""

    movie: Optional[Real] = Field(
        None, gt=0, description="simulated time between VTK movie frames (s), written to OUT/movie; null = none"
    )
    vtk: Bool = Field(True, description="write the test's end states (settled, final) as VTK files")


def lab_simulation(cfg: ResolvedConfig, domain, seed: int, threads: int | None = None,
                     template_scale: float = 1.0) -> Simulation:
    """A Simulation with the config's materials, interactions, contact model, time step and the
    soil's templates, each scaled by ``template_scale`` (a coarse-particle test such as the soil
    bin; walls and insertions are added by the experiment)."""
    c = cfg.common
    mats = [Material(n, m.density, m.shear_modulus, m.poisson_ratio) for n, m in c.materials.items()]
    inters = engine_interactions(c.interactions.values())
    ts = c.time_step
    sim = Simulation(
        domain=domain,
        materials=mats,
        interactions=inters,
        contact=ContactModel(c.contact.normal, c.contact.tangential, c.contact.rolling),
        gravity=tuple(c.gravity),
        time_step=TimeStep(ts.value, ts.rayleigh_fraction, ts.max_rayleigh_fraction),
        skin=c.neighbor.skin,
        safety=Safety(c.safety.max_overlap_fraction, c.safety.max_speed),
        seed=seed,
        threads=threads if threads is not None else c.threads,
    )
    for name, spec, _ in c.soil_mix():
        sim.add_template(template_from_spec(name, _scaled(spec, template_scale)))
    return sim


def _scaled(spec, factor: float):
    return spec if factor == 1.0 else spec.model_copy(update={"scale": spec.scale * factor})


@dataclass(frozen=True)
class SoilParticles:
    """Mass, bounding radius and sphere count of the soil mix (per particle, mixture averages)."""

    mean_mass: float  # kg per particle, number-weighted for the given mass fractions
    max_bounding_radius: float  # m
    median_bounding_radius: float  # m, of the templates weighted by number
    spheres_per_particle: float


def soil_particles(cfg: ResolvedConfig, template_scale: float = 1.0) -> SoilParticles:
    c = cfg.common
    rho = c.materials[c.soil.material].density
    fr, masses, bound, nsph = [], [], [], []
    for name, spec, f in c.soil_mix():
        tpl = template_from_spec(name, _scaled(spec, template_scale))
        p = mass_properties(tpl, rho)
        fr.append(f)
        masses.append(p.mass)
        bound.append(p.bounding_radius)
        nsph.append(len(tpl.radii))
    fr, masses, bound, nsph = map(np.asarray, (fr, masses, bound, nsph))
    numbers = fr / masses  # particles per kg of each template
    w = numbers / numbers.sum()
    order = np.argsort(bound)
    cum = np.cumsum(w[order])
    median = float(bound[order][np.searchsorted(cum, 0.5)])
    return SoilParticles(float(1.0 / numbers.sum()), float(bound.max()), median, float(np.sum(w * nsph)))


def soil_insertion(cfg: ResolvedConfig, name: str, region, mass: float | None, rate_kg_s: float | None,
                   interval: float, velocity=(0.0, 0.0, 0.0), start: float = 0.0, count: int | None = None,
                   random_orientation: bool = True, template_scale: float = 1.0) -> Insertion:
    """Insert ``mass`` kg (or ``count`` particles) of the soil mix into ``region`` at ``rate_kg_s``
    (None = all at once); ``template_scale`` as given to `lab_simulation`."""
    c = cfg.common
    rate = None
    if rate_kg_s is not None:
        rate = rate_kg_s / soil_particles(cfg, template_scale).mean_mass
    return Insertion(
        name=name, material=c.soil.material, mixture={n: f for n, _, f in c.soil_mix()}, region=region,
        mass=mass, count=count, rate=rate, start=start, interval=interval, velocity=tuple(velocity),
        random_orientation=random_orientation,
    )


def per_particle_ke(sim: Simulation, settle: SettleSettings | None = None, regions: dict | None = None) -> float:
    """Kinetic energy per particle (J) as ``settle`` counts it (default: total, every live particle).
    ``regions``: name -> mask of the live bodies' centres (n, 3) -> bool (n,), the test's named regions."""
    if settle is None or (settle.region == "all" and settle.energy == "total"):
        n = sim.n_alive
        if n == 0:
            return 0.0
        t, r = sim.kinetic_energy()
        return (t + r) / n
    mask = sim.balive.copy()
    if settle.region != "all":
        mask[mask] = np.asarray(regions[settle.region](sim.xb[mask]), bool)
    n = int(mask.sum())
    if n == 0:
        return 0.0
    t, r = sim.kinetic_energy(mask)
    return {"total": t + r, "translational": t, "rotational": r}[settle.energy] / n


@dataclass(frozen=True)
class SettleOutcome:
    settled: bool
    time: float  # s of settling after the phase began
    ke_per_particle: float  # J at the end
    checks: tuple[tuple[float, float], ...]  # (simulated time, KE per particle)


class Recorder:
    """VTK snapshots of particles and walls every ``every`` s of simulated time under ``out``
    (``movie_NNNNN_*.vtp`` and ``movie.pvd`` for ParaView). Pass it as ``on_snapshot`` with
    ``snapshot_every=every`` to `Simulation.run`; calls in between are ignored."""

    def __init__(self, out: Path, every: float):
        self.out = Path(out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.every = float(every)
        self.next_time = 0.0
        self.entries: list[tuple[float, str, int]] = []
        self.count = 0

    def __call__(self, sim: Simulation) -> None:
        if sim.time + 1e-9 < self.next_time:
            return
        self.next_time = sim.time + self.every * (1 - 1e-6)
        k = self.count
        self.count += 1
        self.entries += write_vtk_frame(sim, self.out, f"movie_{k:05d}_particles.vtp",
                                        f"movie_{k:05d}_wall_{{wall}}.vtp")
        vtk.write_pvd(self.out / "movie.pvd", self.entries)

    def rewind(self, time: float) -> None:
        """Forget the frames after simulated ``time`` (a test went back to a saved state): their
        files are deleted and the collection rewritten; recording goes on from ``time``."""
        gone = [e for e in self.entries if e[0] > time + 1e-12]
        for _, name, _ in gone:
            (self.out / name).unlink(missing_ok=True)
        self.entries = [e for e in self.entries if e[0] <= time + 1e-12]
        self.next_time = (self.entries[-1][0] + self.every * (1 - 1e-6)) if self.entries else 0.0
        vtk.write_pvd(self.out / "movie.pvd", self.entries)

    def run(self, sim: Simulation, duration: float) -> None:
        if self.count == 0:
            self(sim)  # the first frame: the state before the recorded run
        sim.run(duration, snapshot_every=self.every, on_snapshot=self)


def movie_recorder(settings: OutputSettings, out: Path | None) -> "Recorder | None":
    """The recorder a test's ``movie`` setting asks for (None without a movie or an output folder)."""
    return Recorder(Path(out) / "movie", settings.movie) if (out is not None and settings.movie) else None


def advance(sim: Simulation, duration: float, recorder: Recorder | None = None) -> None:
    """`sim.run(duration)`, writing movie frames when a recorder is given."""
    if recorder is None:
        sim.run(duration)
    else:
        recorder.run(sim, duration)


def run_until_settled(sim: Simulation, settle: SettleSettings, progress=None, phase: str = "settle",
                      recorder: Recorder | None = None, regions: dict | None = None,
                      where: str = "experiments.<test>.settle") -> SettleOutcome:
    """Run until every insertion is done and the kinetic energy per particle (of the particles and
    the energy ``settle`` names, `per_particle_ke`) has fallen below the threshold (checked every
    ``check_interval``, at least ``min_time`` after the last insertion), or ``max_time`` after the
    start of this phase. ``regions``: the test's named regions (name -> mask of body centres)."""
    regions = regions or {}
    if settle.region != "all" and settle.region not in regions:
        raise ConfigError(f"{where}.region: {settle.region!r} is not defined for this test; allowed: "
                          f"{', '.join(['all', *regions])}; fix: region: all")
    t0 = sim.time
    t_done = None
    checks = []
    while True:
        advance(sim, settle.check_interval, recorder)
        ke = per_particle_ke(sim, settle, regions)
        checks.append((sim.time, ke))
        if t_done is None and sim.insertions_done:
            t_done = sim.time
        elapsed = sim.time - t0
        if progress is not None:
            progress(phase, min(1.0, elapsed / settle.max_time), f"t = {sim.time:.2f} s, KE/particle = {ke:.2e} J")
        if t_done is not None and sim.time - t_done >= settle.min_time - 1e-12 and ke < settle.ke_per_particle:
            return SettleOutcome(True, elapsed, ke, tuple(checks))
        if elapsed >= settle.max_time - 1e-12:
            return SettleOutcome(False, elapsed, ke, tuple(checks))


def write_state_vtk(sim: Simulation, out: Path, stem: str) -> dict[str, str]:
    """The current particles and walls as VTK polydata for ParaView; returns {label: path}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = write_vtk_frame(sim, out, f"{stem}_particles.vtp", f"{stem}_wall_{{wall}}.vtp")
    pvd = out / f"{stem}.pvd"
    vtk.write_pvd(pvd, entries)
    return {f"{stem}_particles_vtk": str(out / entries[0][1]), f"{stem}_pvd": str(pvd)}


def finish(exp, cfg: ResolvedConfig, seed: int, t_start: float, value: float, sim: Simulation | None,
           details: dict, warnings: list[str], files: dict[str, str], out: Path | None, unit: str | None = None,
           censored_above: float | None = None):
    """The `ExperimentResult` of a run (with versions, config hash and simulation summary), written
    to ``out/result.json`` when ``out`` is given; ``unit`` overrides the experiment's own;
    ``censored_above``: the read-out was not reached and the quantity lies above it (value NaN)."""
    import time

    from dem.versions import software_versions

    from .registry import ExperimentResult

    result = ExperimentResult(
        experiment=exp.name, quantity=exp.quantity, value=float(value), unit=unit or exp.unit,
        preset=cfg.preset, seed=int(seed), wall_seconds=time.perf_counter() - t_start,
        config_hash=cfg.config_hash, parameters=cfg.parameters(), details=details, warnings=list(warnings),
        files=dict(files), config_source=cfg.source, overrides=dict(cfg.overrides),
        versions=software_versions(), simulation={} if sim is None else simulation_summary(sim),
        censored_above=None if censored_above is None else float(censored_above),
    )
    if out is not None:
        result.files["result_json"] = str(Path(out) / "result.json")
        result.write(Path(out))
    return result


def settle_warning(what: str, settle: SettleSettings, outcome: SettleOutcome) -> list[str]:
    if outcome.settled:
        return []
    return [
        f"the {what} had not settled after settle.max_time = {settle.max_time:g} s (KE per particle "
        f"{outcome.ke_per_particle:.3g} J > {settle.ke_per_particle:.3g} J); raise settle.max_time"
    ]


def simulation_summary(sim: Simulation) -> dict:
    return {
        "time_step_s": sim.dt,
        "rayleigh_step_s": sim.rayleigh,
        "rayleigh_fraction": sim.dt / sim.rayleigh,
        "steps": sim.stats.steps,
        "simulated_s": sim.time,
        "bodies": int(sim.n_bodies),
        "spheres": int(sim.n_spheres),
        "bodies_alive": int(sim.n_alive),
        "removed": int(sim.stats.removed),
        "rebuilds": int(sim.stats.rebuilds),
        "compute_seconds": sim.stats.compute_seconds,
        "threads": getattr(sim, "threads_used", None),
    }
