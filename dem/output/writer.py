"""Writes a running simulation to disk: particle states (CSV/Parquet), wall forces, VTK for ParaView.

Layout of an output folder::

    particles/bodies_000000.csv    one row per live body (id, template, position, velocity, ...)
    particles/spheres_000000.csv   one row per live sphere (body, radius, position, velocity)
    walls_force.csv                per wall-force sample: time, wall, instantaneous and mean force/torque
    vtk/particles_000000.vtp       spheres as points with radius, velocity, body id
    vtk/wall_<name>_000000.vtp     each wall as a triangle mesh at that time
    series.pvd                     ParaView collection of all VTK files (open this one)
    run.json                       what ran: scene, seed, versions, step, counters, wall time
"""

from __future__ import annotations

import csv
import logging
from pathlib import Path

import numpy as np

from . import vtk

log = logging.getLogger(__name__)


def _write_table(path: Path, table: dict[str, np.ndarray], fmt: str) -> None:
    if fmt == "parquet":
        try:
            import pandas as pd

            pd.DataFrame(table).to_parquet(path.with_suffix(".parquet"), index=False)
            return
        except ImportError as exc:  # pyarrow missing
            from core.errors import ConfigError

            raise ConfigError(
                "outputs.format: 'parquet' needs pyarrow; install it with `pip install pyarrow` "
                "(or `pip install surrogate-cal[parquet]`), or use format: csv"
            ) from exc
    keys = list(table)
    n = len(next(iter(table.values()))) if keys else 0
    with open(path.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(keys)
        cols = [table[k] for k in keys]
        for r in range(n):
            w.writerow([repr(float(c[r])) if np.issubdtype(np.asarray(c).dtype, np.floating) else int(c[r]) for c in cols])


def write_vtk_frame(sim, folder: Path, particles: str, wall: str, spheres: dict | None = None) -> list[tuple]:
    """Write the simulation's live spheres and its walls, as they are now, as VTK polydata.

    ``particles`` is the spheres' file name and ``wall`` a pattern with ``{wall}`` for each wall's
    name, both relative to ``folder``; ``spheres`` is `Simulation.sphere_table()` if already taken.
    Returns the ParaView collection entries ``(time, file, part)`` for `vtk.write_pvd`.
    """
    folder = Path(folder)
    s = sim.sphere_table() if spheres is None else spheres
    pos = np.column_stack([s["x"], s["y"], s["z"]])
    vel = np.column_stack([s["v_x"], s["v_y"], s["v_z"]])
    vtk.write_particles(folder / particles, pos, s["radius"],
                        {"velocity": vel, "speed": np.linalg.norm(vel, axis=1), "body": s["body"]})
    entries = [(sim.time, particles, 0)]
    for part, (wname, tri) in enumerate(sim.wall_triangles(), start=1):
        name = wall.format(wall=wname)
        vtk.write_mesh(folder / name, tri)
        entries.append((sim.time, name, part))
    return entries


class OutputWriter:
    """Callbacks for `Simulation.run` that write snapshots and wall-force samples under ``out``."""

    def __init__(self, out: str | Path, fmt: str = "csv", write_vtk: bool = True):
        self.out = Path(out)
        self.fmt = fmt
        self.write_vtk = write_vtk
        (self.out / "particles").mkdir(parents=True, exist_ok=True)
        if write_vtk:
            (self.out / "vtk").mkdir(parents=True, exist_ok=True)
        self._pvd: list[tuple[float, str, int]] = []
        self._index = 0
        self._wall_file = None
        self._wall_writer = None
        self._last_snapshot_step = None

    def snapshot(self, sim) -> None:
        if self._last_snapshot_step == sim.step:
            return
        self._last_snapshot_step = sim.step
        k = self._index
        self._index += 1
        bodies = sim.body_table()
        _write_table(self.out / "particles" / f"bodies_{k:06d}", bodies, self.fmt)
        spheres = sim.sphere_table()
        _write_table(self.out / "particles" / f"spheres_{k:06d}", spheres, self.fmt)
        if self.write_vtk:
            self._pvd += write_vtk_frame(sim, self.out, f"vtk/particles_{k:06d}.vtp",
                                         f"vtk/wall_{{wall}}_{k:06d}.vtp", spheres)
            vtk.write_pvd(self.out / "series.pvd", self._pvd)

    def wall_sample(self, names: list[str]):
        """A callback for wall samples that appends rows to walls_force.csv."""
        if self._wall_file is None:
            self._wall_file = open(self.out / "walls_force.csv", "w", newline="")
            self._wall_writer = csv.writer(self._wall_file)
            self._wall_writer.writerow(
                ["time", "wall", "fx", "fy", "fz", "tx", "ty", "tz",
                 "mean_fx", "mean_fy", "mean_fz", "mean_tx", "mean_ty", "mean_tz"]
            )

        def cb(sample):
            for w, name in enumerate(names):
                self._wall_writer.writerow(
                    [repr(sample.time), name, *map(float, sample.force[w]), *map(float, sample.torque[w]),
                     *map(float, sample.mean_force[w]), *map(float, sample.mean_torque[w])]
                )
            self._wall_file.flush()

        return cb

    def close(self) -> None:
        if self._wall_file is not None:
            self._wall_file.close()
            self._wall_file = None
