"""The simulation object: composes state, walls, insertion, neighbour lists and the compiled loop.

It holds no physics itself (that is in `dem.contact`, `dem.forces`, `dem.integrate`); it owns the
arrays, turns user objects into the flat arrays the kernels read, runs the compiled loop in
segments between events (insertion batches, snapshots, wall-force samples, progress updates) and
turns kernel error flags into `SimulationError`.

Determinism: with the same inputs and seed, a run is bit-identical, whatever the thread count:
the insertion draws from one ``numpy.random.Generator(seed)``, and no kernel depends on the order
in which threads finish (see `dem.forces`). This holds for one binary on one machine; another CPU
or numba/LLVM version may round differently.
"""

from __future__ import annotations

import logging
import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from . import deadline, jit
from .contact.models import ContactModel
from core.errors import ConfigError, SimulationError
from .forces import ERR_NAN, ERR_OVERLAP, ERR_SPEED
from .insertion import Inserter, Insertion, quat_to_matrix
from .placement import padded_spheres
from .integrate import sphere_kinematics
from .loop import C_REBUILDS, C_REMOVED, C_STEPS, NL_FIELDS, empty_lists, run_segment
from .materials import Interaction, Material, interaction_table, rayleigh_time
from .mass_properties import mass_properties
from .mixture import Mixture
from .templates import ClumpTemplate
from .walls.elements import GEO_WIDTH
from .walls.motion import MotionSegment, segment_arrays
from .walls.primitives import Wall

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TimeStep:
    """How the time step is chosen: an explicit ``value`` (s) or a fraction of the Rayleigh step."""

    value: float | None = None
    rayleigh_fraction: float = 0.25
    max_rayleigh_fraction: float = 0.4


@dataclass(frozen=True)
class Safety:
    """Limits beyond which a run is declared unstable."""

    max_overlap_fraction: float = 0.25
    max_speed: float = 50.0


@dataclass
class RunStats:
    """Counters of a run (cumulative over `Simulation.run` calls)."""

    steps: int = 0
    rebuilds: int = 0
    removed: int = 0
    compute_seconds: float = 0.0
    inserted: dict = field(default_factory=dict)


@dataclass
class WallSample:
    """Force (N) and torque (N m) the particles exert on each wall: instantaneous and the mean
    over the steps since the previous sample."""

    time: float
    force: np.ndarray
    torque: np.ndarray
    mean_force: np.ndarray
    mean_torque: np.ndarray


class Simulation:
    """A DEM simulation of spheres and clumps between walls.

    Parameters
    ----------
    domain : ((xlo, ylo, zlo), (xhi, yhi, zhi)) in m; bodies whose centre leaves it are removed.
    materials, interactions : lists of `Material` and `Interaction`.
    contact : `ContactModel` (sub-model names).
    gravity : (3,) m/s2.
    time_step : `TimeStep`.
    skin : neighbour skin (m); default half the smallest sphere radius.
    safety : `Safety`.
    seed : int, seeds every random choice (insertion).
    threads : numba threads (None = automatic: 1 for small systems, else all cores).
    """

    def __init__(
        self,
        domain,
        materials: list[Material],
        interactions: list[Interaction],
        contact: ContactModel | None = None,
        gravity=(0.0, 0.0, -9.81),
        time_step: TimeStep | None = None,
        skin: float | None = None,
        safety: Safety | None = None,
        seed: int | None = 0,
        threads: int | None = None,
    ):
        self.lower = np.asarray(domain[0], dtype=float)
        self.upper = np.asarray(domain[1], dtype=float)
        if self.lower.shape != (3,) or self.upper.shape != (3,) or np.any(self.upper <= self.lower):
            raise ConfigError(f"domain: lower {domain[0]} must be below upper {domain[1]} on every axis")
        names = [m.name for m in materials]
        if len(set(names)) != len(names):
            raise ConfigError(f"materials: duplicate names in {names}")
        self.materials = list(materials)
        self.material_index = {m.name: k for k, m in enumerate(materials)}
        self.interactions = list(interactions)
        self.table = interaction_table(self.materials, self.interactions)
        self.contact = contact or ContactModel()
        self.gravity = np.asarray(gravity, dtype=float)
        self.time_step_spec = time_step or TimeStep()
        self.skin_setting = skin
        self.safety = safety or Safety()
        self.seed = 0 if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.threads = threads
        self.templates: list[ClumpTemplate] = []
        self.template_index: dict[str, int] = {}
        self.walls: list[Wall] = []
        self.insertions: list[Insertion] = []
        self._inserters: list[Inserter] = []
        self.time = 0.0
        self.step = 0
        self.stats = RunStats()
        self.dt: float | None = None
        self.rayleigh: float | None = None
        self._init_arrays()
        self._built = False

    # ------------------------------------------------------------------ building
    def add_template(self, template: ClumpTemplate) -> int:
        """Register a particle template; returns its index."""
        if template.name in self.template_index:
            if self.templates[self.template_index[template.name]] != template:
                raise ConfigError(f"templates: two different templates are named {template.name!r}")
            return self.template_index[template.name]
        self.template_index[template.name] = len(self.templates)
        self.templates.append(template)
        return len(self.templates) - 1

    def add_wall(self, wall: Wall) -> int:
        """Add a wall (before the first run); returns its index."""
        if self._built:
            raise ConfigError("walls must be added before the simulation first runs")
        if wall.material not in self.material_index:
            raise ConfigError(f"walls.{wall.name}.material: {wall.material!r} is not defined; defined: {sorted(self.material_index)}")
        if any(w.name == wall.name for w in self.walls):
            raise ConfigError(f"walls: two walls are named {wall.name!r}")
        self.walls.append(wall)
        return len(self.walls) - 1

    def set_wall_motion(self, name: str, motion: list[MotionSegment]) -> None:
        """Give wall ``name`` a new prescribed motion from now on (also after the run started).

        The wall keeps its present pose; the segments replace any not yet run and must not start
        before the current simulated time. This is how a test moves a wall once a phase of its own
        choosing has ended (a plate tilts after the soil has settled).
        """
        idx = [k for k, w in enumerate(self.walls) if w.name == name]
        if not idx:
            raise ConfigError(f"walls: no wall named {name!r}; walls: {[w.name for w in self.walls]}")
        for seg in motion:
            if seg.start < self.time - 1e-12:
                raise ConfigError(
                    f"walls.{name}.motion: a segment starts at {seg.start:.6g} s, before the current "
                    f"time {self.time:.6g} s; allowed: start >= {self.time:.6g} s"
                )
        k = idx[0]
        self.walls[k] = self.walls[k].with_motion(list(motion))
        if self._built:
            (self.mstart, self.mtimes, self.mvel, self.momg, self.mctr) = segment_arrays(
                [list(w.motion) for w in self.walls]
            )

    def wall_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(rotation matrix (3, 3), translation (3,)) of wall ``name`` now: world = R @ x0 + t."""
        k = [w.name for w in self.walls].index(name)
        if not self._built:
            return np.eye(3), np.zeros(3)
        q = self.wq[k]
        rot = quat_to_matrix(q)
        return rot, self.wt[k].copy()

    def add_insertion(self, insertion: Insertion) -> None:
        """Add an insertion; templates named in its mixture must have been added."""
        if insertion.material not in self.material_index:
            raise ConfigError(
                f"insertions.{insertion.name}.material: {insertion.material!r} is not defined; defined: {sorted(self.material_index)}"
            )
        missing = [t for t in insertion.mixture if t not in self.template_index]
        if missing:
            raise ConfigError(
                f"insertions.{insertion.name}.mixture: templates {missing} are not defined; defined: {sorted(self.template_index)}"
            )
        mat = self.materials[self.material_index[insertion.material]]
        props = [mass_properties(self.templates[self.template_index[t]], mat.density) for t in insertion.mixture]
        mixture = Mixture(dict(insertion.mixture), [p.mass for p in props])
        tids = [self.template_index[t] for t in insertion.mixture]
        self.insertions.append(insertion)
        self._inserters.append(Inserter(insertion, tids, [p.mass for p in props], [p.bounding_radius for p in props], mixture))
        self._check_pairs(insertion.material)

    def add_body(self, template: str | int, material: str, position, velocity=(0, 0, 0),
                 quaternion=(1, 0, 0, 0), angular_velocity=(0, 0, 0)) -> int:
        """Place one body directly (tests, prepared packings). Returns its index."""
        tid = template if isinstance(template, int) else self.template_index[template]
        mid = self.material_index[material]
        self._check_pairs(material)
        self._append_bodies([tid], np.asarray(position, float), np.asarray(quaternion, float), mid,
                            np.asarray(velocity, float), np.asarray(angular_velocity, float))
        return self.n_bodies - 1

    def add_bodies(self, templates, material: str, positions, quaternions, velocities=None,
                   angular_velocities=None) -> None:
        """Place many bodies at once (a saved packing): ``templates`` (n,) template names or ids,
        ``positions`` (n, 3) m, ``quaternions`` (n, 4), ``velocities`` and ``angular_velocities``
        (n, 3) (default zero)."""
        pos = np.asarray(positions, float).reshape(-1, 3)
        n = pos.shape[0]
        quat = np.asarray(quaternions, float).reshape(n, 4)
        vel = np.zeros((n, 3)) if velocities is None else np.asarray(velocities, float).reshape(n, 3)
        omg = np.zeros((n, 3)) if angular_velocities is None else np.asarray(angular_velocities, float).reshape(n, 3)
        tids = []
        for t in templates:
            if isinstance(t, (int, np.integer)):
                tids.append(int(t))
            elif t in self.template_index:
                tids.append(self.template_index[t])
            else:
                raise ConfigError(f"add_bodies: template {t!r} is not known; known: {', '.join(self.template_index)}")
        if len(tids) != n:
            raise ConfigError(f"add_bodies: {len(tids)} templates for {n} positions; give one per body")
        mid = self.material_index[material]
        self._check_pairs(material)
        self._append_bodies(tids, pos, quat, mid, vel, omg)

    def remove_bodies(self, mask) -> int:
        """Remove the live bodies where ``mask`` (n_bodies,) is True (e.g. levelling a bed);
        returns how many were removed. They stay in the arrays as dead bodies."""
        m = np.asarray(mask, dtype=np.bool_) & self.balive
        self.balive[m] = False
        dead = m[self.sbody]
        self.salive[dead] = False
        self._force_rebuild = True
        return int(m.sum())

    def _check_pairs(self, particle_material: str) -> None:
        i = self.material_index[particle_material]
        needed = [m.name for m in self.materials if m.name == particle_material] + [w.material for w in self.walls]
        for name in needed:
            if np.isnan(self.table[i, self.material_index[name], 0]):
                raise ConfigError(
                    f"interactions: no interaction for the pair ({particle_material}, {name}); add "
                    f"{{materials: [{particle_material}, {name}], restitution: ..., static_friction: ..., rolling_friction: ...}}"
                )

    # ------------------------------------------------------------------ arrays
    def _init_arrays(self) -> None:
        z3 = lambda n=0: np.zeros((n, 3))  # noqa: E731
        self.xb, self.vb, self.lb, self.wb = z3(), z3(), z3(), z3()
        self.bq = np.zeros((0, 4))
        self.bprin = z3()
        self.bmass = np.zeros(0)
        self.bclump = np.zeros(0, dtype=np.bool_)
        self.balive = np.zeros(0, dtype=np.bool_)
        self.bstart = np.zeros(1, dtype=np.int64)
        self.btemplate = np.zeros(0, dtype=np.int64)
        self.bmaterial = np.zeros(0, dtype=np.int64)
        self.fb, self.tb = z3(), z3()
        self.boff, self.xs, self.vs, self.ws = z3(), z3(), z3(), z3()
        self.rs = np.zeros(0)
        self.sbody = np.zeros(0, dtype=np.int64)
        self.smat = np.zeros(0, dtype=np.int64)
        self.salive = np.zeros(0, dtype=np.bool_)
        self.disp2 = np.zeros(0)
        self._nl = None
        self._force_rebuild = True

    @property
    def n_bodies(self) -> int:
        return self.xb.shape[0]

    @property
    def n_spheres(self) -> int:
        return self.xs.shape[0]

    @property
    def insertions_done(self) -> bool:
        """True once every insertion has placed all its particles."""
        return all(ins.done for ins in self._inserters)

    @property
    def inserted_mass(self) -> float:
        """Mass (kg) placed by all insertions so far (bodies added with `add_body` not included)."""
        return float(sum(ins.inserted_mass for ins in self._inserters))

    @property
    def n_alive(self) -> int:
        return int(np.count_nonzero(self.balive))

    def _append_bodies(self, tids, pos, quats, mid: int, velocity, omega=np.zeros(3)) -> None:
        """Append bodies of templates ``tids`` (n,) at centres ``pos`` (n, 3) with orientations
        ``quats`` (n, 4) (normalised here), velocities and angular velocities (3,) or (n, 3)."""
        tids = np.asarray(tids, dtype=np.int64).reshape(-1)
        nnew = tids.shape[0]
        if nnew == 0:
            return
        pos = np.asarray(pos, float).reshape(nnew, 3)
        quats = np.asarray(quats, float).reshape(nnew, 4)
        mat = self.materials[mid]
        nb0 = self.n_bodies
        velocity = np.broadcast_to(np.asarray(velocity, float), (nnew, 3))
        omega = np.broadcast_to(np.asarray(omega, float), (nnew, 3))
        used = np.unique(tids)
        props = {int(t): mass_properties(self.templates[int(t)], mat.density) for t in used}
        n_t = len(self.templates)
        t_off, t_rad, t_n = padded_spheres(
            [(props[t].body_offsets, props[t].radii) if t in props else None for t in range(n_t)])
        s_max = t_off.shape[1]
        t_prin = np.zeros((n_t, 3))
        t_mass = np.zeros(n_t)
        t_clump = np.zeros(n_t, dtype=bool)
        for t, pr in props.items():
            t_prin[t] = np.asarray(pr.principal_moments, dtype=float)
            t_mass[t] = pr.mass
            t_clump[t] = pr.radii.shape[0] > 1 or bool(np.any(pr.body_offsets != 0))
        bq = quats / np.linalg.norm(quats, axis=1)[:, None]
        prin = t_prin[tids]
        lb = np.zeros((nnew, 3))
        for n in np.flatnonzero(np.any(omega != 0.0, axis=1)):  # L = R I R^T omega
            rot = quat_to_matrix(bq[n])
            lb[n] = rot @ (prin[n] * (rot.T @ omega[n]))
        rows = {"xb": pos, "vb": velocity, "lb": lb, "wb": omega, "bq": bq, "bprin": prin,
                "bmass": t_mass[tids], "bclump": t_clump[tids], "btemplate": tids}
        counts = t_n[tids]
        sphere_mask = np.arange(s_max)[None, :] < counts[:, None]  # (n, s_max)
        soff = [t_off[tids][sphere_mask]]
        srad = [t_rad[tids][sphere_mask]]
        sbody = [np.repeat(np.arange(nb0, nb0 + nnew), counts)]
        cat = lambda a, b: np.concatenate([a, np.asarray(b, dtype=a.dtype).reshape((-1,) + a.shape[1:])])  # noqa: E731
        for k, v in rows.items():
            setattr(self, k, cat(getattr(self, k), v))
        self.balive = cat(self.balive, [True] * nnew)
        self.bmaterial = cat(self.bmaterial, [mid] * nnew)
        self.fb = cat(self.fb, np.zeros((nnew, 3)))
        self.tb = cat(self.tb, np.zeros((nnew, 3)))
        self.bstart = np.concatenate([self.bstart, self.bstart[-1] + np.cumsum(counts)]).astype(np.int64)
        ns_new = int(counts.sum())
        self.boff = cat(self.boff, np.vstack(soff))
        self.rs = cat(self.rs, np.concatenate(srad))
        self.sbody = cat(self.sbody, np.concatenate(sbody))
        self.smat = cat(self.smat, [mid] * ns_new)
        self.salive = cat(self.salive, [True] * ns_new)
        for k in ("xs", "vs", "ws"):
            setattr(self, k, cat(getattr(self, k), np.zeros((ns_new, 3))))
        self.disp2 = cat(self.disp2, np.zeros(ns_new))
        sphere_kinematics(self.xb, self.vb, self.wb, self.bq, self.bclump, self.balive, self.bstart,
                          self.boff, self.xs, self.vs, self.ws, self.salive)
        if self._nl is not None:
            nl = list(self._nl)
            k = NL_FIELDS.index("xs_ref")
            nl[k] = np.vstack([nl[k], np.full((ns_new, 3), np.inf)])
            self._nl = tuple(nl)
        self._force_rebuild = True

    def prepare(self) -> "Simulation":
        """Freeze the walls and choose the time step (done by the first `run` otherwise).

        After this, `dt` and `rayleigh` are set and no more walls can be added.
        """
        if not self._built:
            self._build()
        return self

    def _build(self) -> None:
        """Freeze walls into arrays and choose the time step (first run)."""
        walls = self.walls
        self.etype = np.concatenate([w.etype for w in walls]).astype(np.int64) if walls else np.zeros(0, np.int64)
        self.geo_local = np.vstack([w.geo for w in walls]) if walls else np.zeros((0, GEO_WIDTH))
        self.geo = self.geo_local.copy()
        self.ewall = np.concatenate([np.full(w.etype.shape[0], k) for k, w in enumerate(walls)]).astype(np.int64) if walls else np.zeros(0, np.int64)
        self.estart = np.concatenate([[0], np.cumsum([w.etype.shape[0] for w in walls])]).astype(np.int64)
        nw = len(walls)
        self.wmat = np.array([self.material_index[w.material] for w in walls], dtype=np.int64)
        self.wq = np.tile([1.0, 0.0, 0.0, 0.0], (nw, 1))
        self.wt = np.zeros((nw, 3))
        self.wvel = np.zeros((nw, 3))
        self.wom = np.zeros((nw, 3))
        self.wpivot = np.zeros((nw, 3))
        self.wref_local = np.array([w.reference_point for w in walls], dtype=float).reshape(nw, 3)
        self.wref = self.wref_local.copy()
        self.wradius = np.array([w.extent_radius for w in walls], dtype=float)
        (self.mstart, self.mtimes, self.mvel, self.momg, self.mctr) = segment_arrays([list(w.motion) for w in walls])
        self.wall_f = np.zeros((nw, 3))
        self.wall_t = np.zeros((nw, 3))
        self.wall_f_sum = np.zeros((nw, 3))
        self.wall_t_sum = np.zeros((nw, 3))
        self._wall_sum_steps = 0
        self._choose_time_step()
        self._r_max = max((float(np.max(t.radii)) for t in self.templates), default=0.0)
        r_min = self._r_min_sphere
        self.skin = float(self.skin_setting) if self.skin_setting is not None else 0.5 * r_min
        if not (self.skin > 0):
            raise ConfigError(f"neighbor.skin: {self.skin_setting!r} is not allowed; allowed: > 0 m")
        self.cell_size = 2.0 * self._r_max + self.skin
        self._built = True

    def _choose_time_step(self) -> None:
        used = set()
        for ins in self._inserters:
            for tid in ins.template_ids:
                used.add((tid, self.material_index[ins.spec.material]))
        for tid, mid in zip(self.btemplate, self.bmaterial):
            used.add((int(tid), int(mid)))
        if not used:
            raise ConfigError("the simulation has no particles and no insertion; add an insertion")
        best = math.inf
        r_min = math.inf
        for tid, mid in used:
            r = float(np.min(self.templates[tid].radii))
            r_min = min(r_min, r)
            best = min(best, rayleigh_time(r, self.materials[mid]))
        self._r_min_sphere = r_min
        self.rayleigh = best
        spec = self.time_step_spec
        if not (0 < spec.max_rayleigh_fraction <= 1):
            raise ConfigError(f"time_step.max_rayleigh_fraction: {spec.max_rayleigh_fraction!r} is not allowed; allowed: (0, 1]")
        if spec.value is None:
            if not (0 < spec.rayleigh_fraction <= spec.max_rayleigh_fraction):
                raise ConfigError(
                    f"time_step.rayleigh_fraction: {spec.rayleigh_fraction!r} is not allowed; allowed: "
                    f"0 < fraction <= max_rayleigh_fraction = {spec.max_rayleigh_fraction}"
                )
            self.dt = spec.rayleigh_fraction * best
        else:
            dt = float(spec.value)
            safe = spec.max_rayleigh_fraction * best
            if not (dt > 0 and math.isfinite(dt)):
                raise ConfigError(f"time_step.value: {spec.value!r} is not allowed; allowed: a step > 0 s")
            if dt > safe * (1 + 1e-12):
                raise ConfigError(
                    f"time_step.value: {dt:.4g} s is {dt / best:.1%} of the Rayleigh step {best:.4g} s "
                    f"(smallest sphere radius {r_min:.4g} m); allowed: at most "
                    f"max_rayleigh_fraction = {spec.max_rayleigh_fraction:.0%}, i.e. <= {safe:.4g} s. "
                    f"Use time_step.value <= {safe:.4g} s (25 % is {0.25 * best:.4g} s)"
                )
            self.dt = dt

    # ------------------------------------------------------------------ running
    def _insert_due(self) -> None:
        due = [ins for ins in self._inserters if ins.next_time() <= self.time + 1e-12]
        if not due:
            return
        spheres = {}
        for ins in due:
            for tid in ins.template_ids:
                if tid not in spheres:
                    p = mass_properties(self.templates[tid], self.materials[self.material_index[ins.spec.material]].density)
                    spheres[tid] = (np.asarray(p.body_offsets), np.asarray(p.radii))
            tids, pos, quats = ins.batch(self.time, self.rng, self.xs, self.rs, self.salive, max(2.0 * self._r_max, 1e-9), spheres)
            self._append_bodies(tids, pos, quats, self.material_index[ins.spec.material], np.asarray(ins.spec.velocity, float))
            self.stats.inserted[ins.spec.name] = ins.inserted

    def _next_insertion_step(self) -> int:
        t = min((ins.next_time() for ins in self._inserters), default=math.inf)
        if not math.isfinite(t):
            return 2**62
        return max(self.step + 1, int(math.ceil(t / self.dt - 1e-9)))

    def run(self, duration: float, *, snapshot_every: float | None = None, wall_every: float | None = None,
            on_snapshot=None, on_wall_sample=None, on_progress=None, chunk_steps: int = 2000) -> RunStats:
        """Advance the simulation by ``duration`` seconds.

        Parameters
        ----------
        duration : s.
        snapshot_every : s between calls of ``on_snapshot(sim)`` (also called at the end).
        wall_every : s between wall-force samples passed to ``on_wall_sample(WallSample)``; the
            run ends with a sample of the remaining steps if they do not fill an interval.
        on_progress : called as ``on_progress(sim, fraction_done)`` after every segment.
        chunk_steps : longest compiled segment (steps) between progress updates.
        """
        if not (duration >= 0 and math.isfinite(duration)):
            raise ConfigError(f"duration: {duration!r} is not allowed; allowed: a finite time >= 0 s")
        self.prepare()
        self.threads_used = jit.set_threads(self._auto_threads())
        dt = self.dt
        end_step = self.step + int(round(duration / dt))
        first_step = self.step
        snap_n = None if snapshot_every is None else max(1, int(round(snapshot_every / dt)))
        wall_n = None if wall_every is None else max(1, int(round(wall_every / dt)))
        tang, roll = self.contact.codes[1], self.contact.codes[2]
        err = np.zeros(4, dtype=np.int64)
        counters = np.zeros(3, dtype=np.int64)
        while self.step < end_step:
            self._insert_due()
            if self._nl is None:
                self._nl = empty_lists(self.n_spheres, len(self.walls), self.contact.history_width)
            stop = min(end_step, self._next_insertion_step(), self.step + chunk_steps)
            if snap_n:
                stop = min(stop, (self.step // snap_n + 1) * snap_n)
            if wall_n:
                stop = min(stop, (self.step // wall_n + 1) * wall_n)
            n = stop - self.step
            t0 = _time.perf_counter()
            self._nl = run_segment(
                n, self.time, dt, self._force_rebuild, self._nl,
                self.xb, self.vb, self.lb, self.wb, self.bq, self.bprin, self.bmass,
                self.bclump, self.balive, self.bstart, self.fb, self.tb,
                self.boff, self.xs, self.vs, self.ws, self.rs, self.sbody, self.smat, self.salive, self.disp2,
                self.etype, self.ewall, self.geo_local, self.geo, self.estart, self.wmat, self.wq, self.wt,
                self.wvel, self.wom, self.wpivot, self.wref_local, self.wref, self.wradius,
                self.mstart, self.mtimes, self.mvel, self.momg, self.mctr,
                self.wall_f, self.wall_t, self.wall_f_sum, self.wall_t_sum,
                self.table, self.gravity, tang, roll, self.lower, self.upper, self.skin, self.cell_size,
                self._r_max, self.safety.max_overlap_fraction, self.safety.max_speed, err, counters,
            )
            self.stats.compute_seconds += _time.perf_counter() - t0
            jit.check_threading_layer()
            self._force_rebuild = False
            done = int(counters[C_STEPS])
            counters[C_STEPS] = 0
            self.step += done
            self.time = self.step * dt
            self._wall_sum_steps += done
            self.stats.steps += done
            self.stats.rebuilds += int(counters[C_REBUILDS])
            self.stats.removed += int(counters[C_REMOVED])
            counters[C_REBUILDS] = counters[C_REMOVED] = 0
            if err[0]:
                raise self._error(err)
            deadline.check(f"at step {self.step} (t = {self.time:.6g} s)")
            if wall_n and self.step % wall_n == 0 and on_wall_sample is not None:
                on_wall_sample(self._wall_sample())
            if snap_n and self.step % snap_n == 0 and self.step < end_step and on_snapshot is not None:
                on_snapshot(self)
            if on_progress is not None:
                on_progress(self, (self.step - first_step) / max(end_step - first_step, 1))
        if wall_n and on_wall_sample is not None and self._wall_sum_steps > 0:
            on_wall_sample(self._wall_sample())  # the last, possibly shorter, interval
        if on_snapshot is not None:
            on_snapshot(self)
        return self.stats

    AUTO_THREADS_MIN_SPHERES = 6000

    def _auto_threads(self) -> int | None:
        """The thread count for this run: the given one, else 1 for small systems (below
        AUTO_THREADS_MIN_SPHERES spheres, where parallel regions cost more than they save and a
        busy second core makes every step wait), else all cores. Results do not depend on it."""
        if self.threads is not None:
            return self.threads
        pending = 0
        for ins in self._inserters:
            if not ins.done:
                n_sph = max(len(self.templates[t].radii) for t in ins.template_ids)
                if ins.spec.count is not None:
                    pending += (ins.spec.count - ins.inserted) * n_sph
                else:
                    pending += int((ins.spec.mass - ins.inserted_mass) / float(np.min(ins.masses))) * n_sph
        return 1 if self.n_spheres + pending < self.AUTO_THREADS_MIN_SPHERES else None

    def _wall_sample(self) -> WallSample:
        n = max(self._wall_sum_steps, 1)
        s = WallSample(self.time, self.wall_f.copy(), self.wall_t.copy(), self.wall_f_sum / n, self.wall_t_sum / n)
        self.wall_f_sum[:] = 0.0
        self.wall_t_sum[:] = 0.0
        self._wall_sum_steps = 0
        return s

    def _error(self, err: np.ndarray) -> SimulationError:
        flags, idx, it = int(err[0]), int(err[1]), int(err[2])
        step = self.step  # the loop stopped right after the failing step
        t = step * self.dt
        body = int(self.sbody[idx]) if 0 <= idx < self.n_spheres else -1
        where = f"at step {step} (t = {t:.6g} s), body {body}"
        if 0 <= idx < self.n_spheres and np.all(np.isfinite(self.xs[idx])):
            where += " at ({:.4g}, {:.4g}, {:.4g}) m".format(*self.xs[idx])
        partner = int(err[3])
        if flags & ERR_OVERLAP and 0 < partner <= self.n_spheres:
            where += f" (sphere {idx}) against body {int(self.sbody[partner - 1])} (sphere {partner - 1})"
        elif flags & ERR_OVERLAP and -len(self.walls) <= partner < 0:
            where += f" (sphere {idx}) against wall {self.walls[-partner - 1].name!r}"
        frac = self.dt / self.rayleigh if self.rayleigh else float("nan")
        if flags & ERR_NAN:
            msg = (f"the run became unstable {where}: a velocity is NaN. The time step "
                   f"{self.dt:.3g} s ({frac:.0%} of Rayleigh) is probably too large for the contact "
                   f"stiffness, or particles were created overlapping; reduce time_step.rayleigh_fraction")
        elif flags & ERR_OVERLAP:
            msg = (f"the run became unstable {where}: an overlap exceeded "
                   f"{self.safety.max_overlap_fraction:.0%} of the sphere radius. Reduce the time step "
                   f"(now {frac:.0%} of Rayleigh), the impact speeds, or raise the shear modulus; or allow "
                   f"more with safety.max_overlap_fraction")
        elif flags & ERR_SPEED:
            msg = (f"the run became unstable {where}: a speed exceeded safety.max_speed = "
                   f"{self.safety.max_speed} m/s. Usually the time step (now {frac:.0%} of Rayleigh) is "
                   f"too large; reduce time_step.rayleigh_fraction or check wall motions")
        else:
            msg = f"the run failed {where} (error flags {flags})"
        return SimulationError(msg, step=step, time=t)

    # ------------------------------------------------------------------ results
    def kinetic_energy(self, mask: np.ndarray | None = None) -> tuple[float, float]:
        """(translational, rotational) kinetic energy of live bodies (J), summed in index order;
        ``mask`` (bool per body) narrows them to some of the live ones."""
        a = self.balive if mask is None else self.balive & mask
        trans = 0.5 * float(np.sum(self.bmass[a] * np.sum(self.vb[a] ** 2, axis=1)))
        rot = 0.5 * float(np.sum(np.sum(self.wb[a] * self.lb[a], axis=1)))
        return trans, rot

    def body_table(self) -> dict[str, np.ndarray]:
        """Live bodies: id, template, material, position, velocity, angular velocity, quaternion."""
        a = np.nonzero(self.balive)[0]
        out = {"id": a, "template": self.btemplate[a], "material": self.bmaterial[a], "mass": self.bmass[a]}
        for name, arr in (("x", self.xb), ("v", self.vb), ("omega", self.wb)):
            for c, ax in enumerate("xyz"):
                out[f"{name}_{ax}" if name != "x" else ax] = arr[a, c]
        for c in range(4):
            out[f"q{c}"] = self.bq[a, c]
        return out

    def sphere_table(self) -> dict[str, np.ndarray]:
        """Live spheres: body id, radius, position, velocity."""
        a = np.nonzero(self.salive)[0]
        out = {"body": self.sbody[a], "radius": self.rs[a]}
        for c, ax in enumerate("xyz"):
            out[ax] = self.xs[a, c]
        for c, ax in enumerate("xyz"):
            out[f"v_{ax}"] = self.vs[a, c]
        return out

    def neighbour_state(self) -> dict[str, np.ndarray]:
        """The current neighbour lists and per-pair state by name (see `dem.loop`); empty before
        the first run. For diagnostics and tests; the arrays are the live ones."""
        if self._nl is None:
            return {}
        return dict(zip(NL_FIELDS, self._nl))

    def wall_triangles(self, n_segments: int = 48):
        """Current wall geometry as triangles, per wall: list of (name, (m, 3, 3))."""
        from .walls.tessellate import elements_triangles

        self.prepare()
        out = []
        for k, w in enumerate(self.walls):
            e0, e1 = self.estart[k], self.estart[k + 1]
            tri, _ = elements_triangles(self.etype[e0:e1], self.geo[e0:e1], self.lower, self.upper, n_segments)
            out.append((w.name, tri))
        return out
