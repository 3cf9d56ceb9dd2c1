"""The LIGGGHTS back end (``engine: {kind: liggghts, ranks: 1}``): a lab test run by LIGGGHTS 3.8.

The test's apparatus is built exactly as for this package's engine (`exp.build`: walls,
insertion, templates, domain, time step), and that description is written as a LIGGGHTS input
deck (`deck`):

- materials -> atom types (the soil's first), Young's modulus Y = 2 G (1 + nu), Poisson ratio;
  the interaction coefficients per type pair (``coefficientRestitution``, ``coefficientFriction``,
  ``coefficientRollingFriction``, ``cohesionEnergyDensity``, ``coefficientRollingViscousDamping``);
- the contact model string: ``gran model hertz tangential history``, ``rolling_friction cdt``
  or ``epsd`` (type C), ``cohesion sjkr`` where any
  pair has cohesion (the same law: F = k A with A the exact lens or wall circle, friction limited
  by the repulsive force only, LIGGGHTS' default ``tangential_reduce off``);
- every wall as an STL mesh (`dem.walls.tessellate`, 96 segments around cones and discs) with
  ``fix mesh/surface`` and one ``fix wall/gran`` over all meshes;
- the insertion as ``fix insert/rate/region`` (mass and mass rate, batches every ``interval``,
  the start velocity) of single-sphere templates in the mix's mass fractions;
- the settling rule of the test's ``settle`` section as a loop in the deck: every
  ``check_interval`` the kinetic energy per particle is printed and compared, from
  ``min_time`` after the last insertion batch on, up to ``max_time``;
- the final state dumped and read back; the test's own read-out measures it
  (`experiments.measure`), so both engines are read the same way; or, after the settling, the
  test's own procedure in the deck (the sliding test's tilt: `experiments.engines.liggghts_sliding`).

Refused, by name, because LIGGGHTS (the public 3.8) cannot express it: clumps (multi-sphere
templates: multisphere is in the premium version only), EDEM's type A rolling friction (use
``contact.rolling: cdt``), tangential none (LIGGGHTS' no_history still damps), JKR surface
energy, walls moving during the settling, a settling region other than ``all``;
and the tests that have no deck yet (`PROCEDURES`).

The run is serial (``liggghts -in``) or ``mpirun -np ranks``; its work folder holds the deck, the
meshes, the log and the dumps (kept under the run's output folder, or with ``engine.keep_files``).
"""

from __future__ import annotations

import functools
import math
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from core.errors import ConfigError, SimulationError

N_SEGMENTS = 96
DECK = "in.surrogate_cal"
LOG = "log.liggghts"
FINAL_DUMP = "final.dump"
CHECK = "SURROGATE_CAL_CHECK"
ROLLING = {"cdt": "cdt", "type_c": "epsd"}


def _next_prime(n: int) -> int:
    n = max(10007, int(n))
    while any(n % p == 0 for p in range(2, int(math.isqrt(n)) + 1)):
        n += 1
    return n


def seeds_for(seed: int, n: int = 3) -> tuple[int, ...]:
    """``n`` distinct primes > 10000 and below 2^31 (LIGGGHTS' rule for its random seeds) from a
    run's seed: the insertion's, the distribution's, then one per particle template."""
    out = [_next_prime(100_003 + (int(seed) * 104_729) % 2_000_000_000)]
    while len(out) < n:
        out.append(_next_prime(out[-1] + 1))
    return tuple(out)


@functools.cache
def liggghts_version(executable: str) -> str:
    """The version line LIGGGHTS prints (``liggghts -h``: "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0,
    compiled ...)"), part of every LIGGGHTS run's key, so that runs of another build are not reused.
    Run in a temporary folder with ``-log none`` (it writes nothing). An executable that is missing or
    prints no version line is an error: a key made without the version would not find the stored runs."""
    import subprocess
    import tempfile

    path = shutil.which(executable)
    fix = ("install LIGGGHTS (Debian/Ubuntu: apt-get install liggghts openmpi-bin) or set engine.executable to its "
           "path; LIGGGHTS runs are keyed by its version line, so even reading their store needs it")
    if path is None:
        raise ConfigError(f"engine.executable: {executable!r} is not on PATH; allowed: the LIGGGHTS executable; fix: {fix}")
    try:
        with tempfile.TemporaryDirectory(prefix="surrogate-cal-liggghts-version-") as tmp:
            text = subprocess.run([path, "-log", "none", "-h"], capture_output=True, text=True, timeout=120,
                                  stdin=subprocess.DEVNULL, cwd=tmp).stdout
    except (OSError, subprocess.SubprocessError) as exc:
        raise ConfigError(f"engine.executable: {executable!r} ({path}) did not print its version ({type(exc).__name__}: "
                          f"{exc}); allowed: a LIGGGHTS executable that answers -h; fix: {fix}") from None
    line = next((ln.strip() for ln in text.splitlines() if ln.startswith("LIGGGHTS")), None)
    if line is None:
        raise ConfigError(f"engine.executable: {executable!r} ({path}) printed no 'LIGGGHTS (Version ...)' line for -h; "
                          f"allowed: a LIGGGHTS executable; fix: {fix}")
    return line


def refuse(key: str, got, allowed: str, fix: str) -> None:
    raise ConfigError(f"engine.kind liggghts: {key}: {got} cannot be expressed in LIGGGHTS 3.8; allowed: {allowed}; "
                      f"fix: {fix}")


@dataclass(frozen=True)
class Deck:
    """A LIGGGHTS input deck: its text, the STL meshes it reads ({file name: triangles}), the atom
    type of each material, and what the run needs to read its log."""

    text: str
    meshes: dict
    types: dict
    dt: float
    check_steps: int
    n_particles: int  # what the insertion places


def check_expressible(cfg, sim) -> None:
    """Refuse what LIGGGHTS cannot express (module docstring), naming the key."""
    c = cfg.common
    if c.contact.tangential == "none":
        refuse("contact.tangential", "'none'", "mindlin (tangential history)",
               "contact.tangential: mindlin (LIGGGHTS' tangential no_history still applies a damping force "
               "limited by friction, where ours applies none)")
    if c.contact.rolling not in (*ROLLING, "none"):
        refuse("contact.rolling", repr(c.contact.rolling), "cdt (LIGGGHTS' rolling_friction cdt), type_c (epsd) or none",
               "contact.rolling: cdt (for equal spheres it gives half the torque of EDEM's type A at the same "
               "coefficient: docs/engines.md)")
    for name, spec in c.interactions.items():
        if spec.surface_energy:
            refuse(f"interactions.{name}.surface_energy", spec.surface_energy, "0 (public LIGGGHTS has no JKR model; "
                   "cohesion sjkr is the linear cohesion)", f"set interactions.{name}.surface_energy: 0, or use "
                   "cohesion instead")
    for t in sim.templates:
        if len(t.radii) != 1:
            refuse(f"templates.{t.name.split('@')[0]}", f"a clump of {len(t.radii)} spheres",
                   "single spheres (multi-sphere clumps are in LIGGGHTS premium only)",
                   "use a config of single-sphere templates for the LIGGGHTS back end, or engine.kind: dem")
    for w in sim.walls:
        if w.motion:
            refuse(f"walls.{w.name}", "a wall moving during the settling", "fixed walls while the soil settles (a "
                   "test's own motion after it, such as the sliding test's tilt, is written by that test's deck)",
                   "engine.kind: dem for tests whose walls move from the start")


def _coeff_matrix(common, types: dict, field: str, default: float) -> list[list[float]]:
    n = len(types)
    mat = [[None] * n for _ in range(n)]
    for spec in common.interactions.values():
        a, b = spec.materials
        if a in types and b in types:
            v = float(getattr(spec, field))
            mat[types[a] - 1][types[b] - 1] = mat[types[b] - 1][types[a] - 1] = v
    # pairs without an interaction never touch (wall-wall): any value will do
    return [[default if v is None else v for v in row] for row in mat]


def _pair_lines(common, types: dict, rolling: str | None, cohesion: bool) -> list[str]:
    n = len(types)
    rows = [("m3", "coefficientRestitution", "restitution", 0.5),
            ("m4", "coefficientFriction", "static_friction", 0.5)]
    if rolling:
        rows.append(("m5", "coefficientRollingFriction", "rolling_friction", 0.0))
    if rolling == "epsd":
        rows.append(("m6", "coefficientRollingViscousDamping", "rolling_damping", 0.0))
    if cohesion:
        rows.append(("m7", "cohesionEnergyDensity", "cohesion", 0.0))
    out = []
    for fid, prop, field, default in rows:
        m = _coeff_matrix(common, types, field, default)
        vals = " ".join(f"{m[i][j]:.10g}" for i in range(n) for j in range(n))
        out.append(f"fix {fid} all property/global {prop} peratomtypepair {n} {vals}")
    return out


def model_string(common) -> tuple[str, str | None, bool]:
    """(the ``gran`` model string, the rolling model or None, cohesion on) of the shared config."""
    rolling = ROLLING.get(common.contact.rolling)
    cohesion = any(spec.cohesion for spec in common.interactions.values())
    parts = ["model hertz", "tangential history"]
    if cohesion:
        parts.append("cohesion sjkr")
    if rolling:
        parts.append(f"rolling_friction {rolling}")
    return " ".join(parts), rolling, cohesion


def atom_types(common) -> dict[str, int]:
    """LIGGGHTS atom type of each material: the soil's 1, the others in the config's order."""
    soil = common.soil.material
    return {n: k + 1 for k, n in enumerate([soil] + [n for n in common.materials if n != soil])}


def contact_lines(common, types: dict[str, int]) -> tuple[list[str], str]:
    """The lines that set the materials and the contact model (``fix m1 ... youngsModulus`` with
    Y = 2 G (1 + nu), ``poissonsRatio``, the pair matrices, ``pair_style gran``), and the ``gran``
    model string the walls repeat."""
    mats = common.materials
    gstring, rolling, cohesion = model_string(common)
    young = [2.0 * mats[n].shear_modulus * (1.0 + mats[n].poisson_ratio) for n in types]
    lines = ["hard_particles yes"] if max(young) > 1e9 else []
    lines += [
        f"fix m1 all property/global youngsModulus peratomtype {' '.join(f'{y:.10g}' for y in young)}",
        f"fix m2 all property/global poissonsRatio peratomtype {' '.join(f'{mats[n].poisson_ratio:.10g}' for n in types)}",
        *_pair_lines(common, types, rolling, cohesion),
        f"pair_style gran {gstring}", "pair_coeff * *",
    ]
    return lines, gstring


def _region_line(region) -> str:
    from dem.insertion import CylinderRegion

    if isinstance(region, CylinderRegion):
        cx, cy, z0 = region.center
        return (f"region insreg cylinder z {cx:.10g} {cy:.10g} {region.radius:.10g} {z0:.10g} "
                f"{z0 + region.height:.10g} units box")
    lo, hi = region.lower, region.upper
    return (f"region insreg block {lo[0]:.10g} {hi[0]:.10g} {lo[1]:.10g} {hi[1]:.10g} {lo[2]:.10g} {hi[2]:.10g} "
            "units box")


def deck(cfg, sim, settle, seed: int, tail=None) -> Deck:
    """The input deck of a built, prepared ``sim`` (one insertion, fixed walls) with the settling
    rule ``settle`` (a `SettleSettings`). What follows the settling: the final state dumped, or
    ``tail(context)``'s lines (a test's own procedure, e.g. the sliding test's tilt; ``context``: a
    `DeckContext`)."""
    from dem.mass_properties import mass_properties
    from dem.walls.tessellate import elements_triangles

    check_expressible(cfg, sim)
    if settle.region != "all":
        refuse("settle.region", repr(settle.region), "all", "set the test's settle.region: all for LIGGGHTS")
    if len(sim.insertions) != 1:
        refuse("insertions", f"{len(sim.insertions)} insertions", "one", "engine.kind: dem")
    types = atom_types(cfg.common)
    mats = {m.name: m for m in sim.materials}
    contact, gstring = contact_lines(cfg.common, types)
    dt = float(sim.dt)
    lo, hi = sim.lower, sim.upper
    ins = sim.insertions[0]
    s_ins, s_dist, *s_tpl = seeds_for(seed, 2 + len(ins.mixture))
    rho = mats[ins.material].density
    lines = [
        "# written by surrogate-cal (experiments.engines.liggghts) from the test's config; do not edit",
        "units si", "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
        "communicate single vel yes", "processors * * 1",
        f"region domain block {lo[0]:.10g} {hi[0]:.10g} {lo[1]:.10g} {hi[1]:.10g} {lo[2]:.10g} {hi[2]:.10g} units box",
        f"create_box {len(types)} domain",
        f"neighbor {sim.skin:.10g} bin", "neigh_modify delay 0",
        *contact,
        f"timestep {dt!r}",  # exactly our step: the deck counts steps
    ]
    g = np.asarray(sim.gravity, float)
    gn = float(np.linalg.norm(g))
    if gn > 0:
        gx, gy, gz = g / gn
        lines.append(f"fix gravi all gravity {gn:.10g} vector {gx:.10g} {gy:.10g} {gz:.10g}")
    meshes = {}
    for k, w in enumerate(sim.walls):
        tri, _ = elements_triangles(w.etype, w.geo, lo, hi, N_SEGMENTS)
        fname = f"wall_{k}_{re.sub('[^A-Za-z0-9_]', '_', w.name)}.stl"
        meshes[fname] = tri
        lines.append(f"fix w{k} all mesh/surface file {fname} type {types[w.material]}")
    if sim.walls:
        ids = " ".join(f"w{k}" for k in range(len(sim.walls)))
        lines.append(f"fix walls all wall/gran {gstring} mesh n_meshes {len(sim.walls)} meshes {ids}")
    # the mix: one sphere template per class, weighted by mass fraction
    tpl_ids, weights, masses = [], [], []
    for j, (tname, frac) in enumerate(ins.mixture.items()):
        t = sim.templates[sim.template_index[tname]]
        r = float(t.radii[0])
        tid = f"pts{j + 1}"
        lines.append(f"fix {tid} all particletemplate/sphere {s_tpl[j]} atom_type {types[ins.material]} "
                     f"density constant {rho:.10g} radius constant {r:.10g}")
        tpl_ids.append(tid)
        weights.append(float(frac))
        masses.append(mass_properties(t, rho).mass)
    pairs = " ".join(f"{t} {w:.10g}" for t, w in zip(tpl_ids, weights))
    lines.append(f"fix pdd all particledistribution/discrete {s_dist} {len(tpl_ids)} {pairs}")
    mean_mass = 1.0 / sum(w / m for w, m in zip(weights, masses) if w > 0)
    # as many particles as ours: the count, or the mass in particles of the mean mass (ours stops at
    # the particle that brings the total nearest the target)
    n_total = int(ins.count) if ins.count is not None else max(1, int(round(ins.mass / mean_mass)))
    start_step = int(round(ins.start / dt))
    check_steps = max(1, int(round(settle.check_interval / dt)))
    max_checks = max(1, math.ceil((settle.max_time - 1e-12) / (check_steps * dt)))
    if ins.rate:
        every = max(1, int(round(ins.interval / dt)))
        rate = float(ins.rate)
    else:  # all at once: one batch, never retried (LIGGGHTS would retry every insert_every steps)
        every = start_step + check_steps * max_checks + 1
        rate = n_total / (every * dt)
    vx, vy, vz = ins.velocity
    start = f" start {start_step}" if start_step >= 1 else ""  # LIGGGHTS refuses start 0
    lines += [
        _region_line(ins.region),
        f"fix ins all insert/rate/region seed {s_ins} distributiontemplate pdd nparticles {n_total} "
        f"particlerate {rate!r} insert_every {every}{start} overlapcheck yes maxattempt {int(ins.max_attempts)} "
        f"all_in yes vel constant {vx:.10g} {vy:.10g} {vz:.10g} region insreg",
        "fix integr all nve/sphere",
        "compute rke all erotate/sphere",
    ]
    # the settling rule of experiments.setup.run_until_settled, in steps: a check every check_steps;
    # 'done' is the first check at which LIGGGHTS has inserted all n_total (its own count, f_ins[1]);
    # met at a check min_steps or more after that with KE per particle below the threshold; at most
    # max_checks checks
    min_steps = max(0, math.ceil((settle.min_time - 1e-12) / dt))
    energy = {"total": "(ke+c_rke)", "translational": "ke", "rotational": "c_rke"}[settle.energy]
    lines += [
        "thermo_style custom step time atoms ke c_rke cpu",
        f"thermo {check_steps}", "thermo_modify lost ignore norm no", "compute_modify thermo_temp dynamic yes",
        "variable s equal step", "variable n equal atoms",
        "variable nins equal f_ins[1]", "variable mins equal f_ins[2]",
        f"variable kepp equal {energy}/(atoms+1e-300)",  # (max() is a vector function in LIGGGHTS)
        "variable sdone equal -1",
        f'variable met equal "v_sdone >= 0 && step >= v_sdone + {min_steps} && v_kepp < {settle.ke_per_particle!r}"',
        "label settle", f"variable k loop {max_checks}",
        f"  run {check_steps} post no",
        f'  if "${{sdone}} < 0 && ${{nins}} >= {n_total}" then "variable sdone delete" "variable sdone equal ${{s}}"',
        f'  print "{CHECK} ${{s}} ${{kepp}} ${{n}} ${{nins}} ${{mins}} ${{met}}"',
        '  if "${met} == 1" then "jump SELF done"',
        "next k", "jump SELF settle",
        "label done",
    ]
    if tail is None:
        lines += dump_now("dfin", FINAL_DUMP)
    else:
        lines += tail(DeckContext(dt, {w.name: f"w{k}" for k, w in enumerate(sim.walls)}, types))
    return Deck("\n".join(lines) + "\n", meshes, types, dt, check_steps, n_total)


@dataclass(frozen=True)
class DeckContext:
    """What a test's own deck lines need: the time step, the mesh fix of each wall ({wall name:
    fix id}) and the atom types."""

    dt: float
    wall_fix: dict
    types: dict


def dump_now(dump_id: str, fname: str) -> list[str]:
    """Lines that write the state now (a one-frame dump of every atom) and end that dump."""
    return [f"dump {dump_id} all custom 1 {fname} id type x y z vx vy vz radius mass", "run 0", f"undump {dump_id}"]


def read_frames(path: Path) -> list[tuple[int, dict[str, np.ndarray]]]:
    """Every frame of a LIGGGHTS custom dump: (time step, {column name: array}), in file order."""
    text = Path(path).read_text().splitlines()
    frames, i = [], 0
    while i < len(text):
        if not text[i].startswith("ITEM: TIMESTEP"):
            i += 1
            continue
        step, n = int(text[i + 1]), int(text[i + 3])
        head = next(k for k in range(i, len(text)) if text[k].startswith("ITEM: ATOMS"))
        cols = text[head].split()[2:]
        rows = np.array([ln.split() for ln in text[head + 1: head + 1 + n]], dtype=float).reshape(n, len(cols))
        frames.append((step, {c: rows[:, k] for k, c in enumerate(cols)}))
        i = head + 1 + n
    return frames


def read_dump(path: Path) -> dict[str, np.ndarray]:
    """The columns of the last frame of a LIGGGHTS custom dump ({name: array})."""
    return read_frames(path)[-1][1]


def read_log(path: Path) -> dict:
    """The settling checks (step, KE per particle, atoms, particles and mass inserted, rule met),
    LIGGGHTS' version line and its ERROR lines, from the log."""
    text = Path(path).read_text(errors="replace") if Path(path).is_file() else ""
    # step, KE per particle, atoms, inserted (count, mass), rule met (1/0)
    checks = [tuple(float(x) for x in ln.split()[1:7]) for ln in text.splitlines() if ln.startswith(CHECK + " ")]
    version = next((ln.strip() for ln in text.splitlines() if ln.startswith("LIGGGHTS")), None)
    return {"checks": checks, "version": version, "errors": [ln.strip() for ln in text.splitlines() if ln.startswith("ERROR")]}


def launcher(spec, deck_path: str) -> list[str]:
    exe = [spec.executable, "-in", deck_path, "-log", LOG]  # (-screen none crashes LIGGGHTS 3.8 in mesh/surface)
    if spec.ranks > 1:
        return [spec.mpirun, *spec.mpirun_args, "-np", str(spec.ranks), *exe]
    return exe


def run_liggghts(exp, cfg, seed: int, out: Path | None, progress=None):
    """One run of ``exp`` on LIGGGHTS; returns its `ExperimentResult`."""
    from dem.walls.stl import write_stl
    from experiments.engines.command import run_process, work_folder
    from experiments.setup import SettleOutcome

    if exp.name not in PROCEDURES:
        raise ConfigError(f"engine.kind liggghts: the {exp.name} test has no LIGGGHTS deck yet; allowed: "
                          f"{', '.join(PROCEDURES)}; fix: engine.kind: dem for {exp.name}")
    spec = cfg.common.engine
    t0 = time.perf_counter()
    s = cfg.settings
    sim = exp.build(cfg, seed).prepare()
    proc = PROCEDURES[exp.name](cfg)
    d = deck(cfg, sim, s.settle, seed, proc.tail)
    if shutil.which(spec.executable) is None:
        raise ConfigError(f"engine.executable: {spec.executable!r} is not on PATH; allowed: the LIGGGHTS 3.8 "
                          "executable; fix: install it (Debian/Ubuntu: apt-get install liggghts openmpi-bin) or "
                          "set engine.executable to its path")
    with work_folder(None if out is None else Path(out) / "liggghts", spec, "surrogate-cal-liggghts-") as (work, kept):
        (work / DECK).write_text(d.text, encoding="utf-8")
        for fname, tri in d.meshes.items():
            write_stl(work / fname, tri, binary=False, name=fname)
        argv = launcher(spec, DECK)
        if progress is not None:
            progress("liggghts", 0.0, f"{spec.ranks} rank(s)")
        code, stdout, stderr = run_process(argv, work, None, spec, "LIGGGHTS")
        log = read_log(work / LOG)
        if code != 0 or not (work / proc.result_file).is_file():
            msg = "; ".join(log["errors"]) or (stderr or stdout or "").strip()[-800:] or "(no message)"
            where = f"deck {work / DECK}" if kept else \
                "set engine.keep_files: true to keep the deck and its log"
            raise SimulationError(f"LIGGGHTS failed (exit status {code}; {where}): {msg}")
        checks = log["checks"]
        last = checks[-1] if checks else (0.0, math.nan, 0.0, 0.0, 0.0, 0.0)
        settle = SettleOutcome(bool(last[5] == 1.0), float(last[0] * d.dt), float(last[1]),
                               tuple((c[0] * d.dt, c[1]) for c in checks))
        inserted = float(last[4])  # LIGGGHTS' own total (f_ins[2])
        warnings = []
        if int(last[3]) < d.n_particles:
            warnings.append(f"LIGGGHTS inserted {int(last[3])} of {d.n_particles} particles (the insertion region "
                            f"was full); the sample is smaller than ours would be")
        details = {"engine": {"kind": "liggghts", "version": log["version"], "ranks": spec.ranks,
                              "argv": argv, "dt": d.dt, "steps": int(last[0]), "atom_types": d.types,
                              "particles_inserted": int(last[3]),
                              "work": str(work) if kept else None}}
        state = proc.read(work, d, settle, inserted, details["engine"])
        if progress is not None:
            progress("liggghts", 1.0, f"{details['engine']['steps']} steps")
        return exp.read_out(cfg, seed, t0, state, out, None, details, warnings)


@dataclass(frozen=True)
class Procedure:
    """How a test runs on LIGGGHTS after the settling: the deck's lines (``tail``, a function of a
    `DeckContext`; None = dump the final state), the file whose presence shows the run got there,
    and ``read(work, deck, settle, inserted, engine_details)``: the state the test's ``read_out``
    measures (it may add to the engine's details)."""

    tail: object
    result_file: str
    read: object


def _repose(cfg) -> Procedure:
    def read(work, d, settle, inserted, engine):
        from experiments.repose import PileState

        atoms = read_dump(work / FINAL_DUMP)
        pos = np.column_stack([atoms["x"], atoms["y"], atoms["z"]]) if len(atoms.get("x", [])) else np.zeros((0, 3))
        radii = atoms.get("radius", np.zeros(0))
        return PileState(pos, radii, atoms.get("id", np.arange(len(radii))).astype(np.int64), inserted,
                         float(np.sum(atoms.get("mass", np.zeros(0)))), settle)

    return Procedure(None, FINAL_DUMP, read)


def _sliding(cfg) -> Procedure:
    from experiments.engines.liggghts_sliding import procedure

    return procedure(cfg)


PROCEDURES = {"repose": _repose, "sliding": _sliding}  # the tests with a LIGGGHTS deck
