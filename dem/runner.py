"""Run a scene file end to end: build, simulate with progress, write outputs and a run record."""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

from .build import build_simulation
from .output.writer import OutputWriter
from .scene import Scene, load_scene
from .versions import software_versions


@dataclass(frozen=True)
class SceneResult:
    """What a scene run produced."""

    out: Path
    steps: int
    time: float
    dt: float
    bodies: int
    removed: int
    rebuilds: int
    wall_seconds: float
    compute_seconds: float


def scene_hash(scene: Scene) -> str:
    """SHA-256 of the scene's canonical JSON (identifies the exact configuration)."""
    return hashlib.sha256(json.dumps(scene.to_dict(), sort_keys=True, default=str).encode()).hexdigest()


def run_scene(path_or_scene, out, threads: int | None = None, on_progress=None) -> SceneResult:
    """Simulate a scene (file path or `Scene`) and write everything under ``out``."""
    scene = load_scene(path_or_scene) if not isinstance(path_or_scene, Scene) else path_or_scene
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    sim = build_simulation(scene, threads=threads)
    writer = OutputWriter(out, scene.outputs.format, scene.outputs.vtk)
    wall_every = scene.outputs.wall_force_interval or 1e-3
    try:
        sim.run(
            scene.duration,
            snapshot_every=scene.outputs.interval,
            wall_every=wall_every if sim.walls else None,
            on_snapshot=writer.snapshot,
            on_wall_sample=writer.wall_sample([w.name for w in sim.walls]),
            on_progress=on_progress,
        )
    finally:
        writer.close()
    wall = time.perf_counter() - t_start
    record = {
        "scene": scene.name,
        "scene_hash": scene_hash(scene),
        "seed": scene.seed,
        "threads": sim.threads_used,
        "versions": software_versions(),
        "dt": sim.dt,
        "rayleigh_step": sim.rayleigh,
        "steps": sim.stats.steps,
        "simulated_time": sim.time,
        "bodies_alive": sim.n_alive,
        "bodies_removed": sim.stats.removed,
        "inserted": sim.stats.inserted,
        "neighbour_rebuilds": sim.stats.rebuilds,
        "wall_seconds": wall,
        "compute_seconds": sim.stats.compute_seconds,
        "config": scene.to_dict(),
    }
    (out / "run.json").write_text(json.dumps(record, indent=2, default=str))
    return SceneResult(out, sim.stats.steps, sim.time, sim.dt, sim.n_alive, sim.stats.removed,
                       sim.stats.rebuilds, wall, sim.stats.compute_seconds)
