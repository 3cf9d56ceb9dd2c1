"""The `surrogate-cal` command line: a thin layer over the Python API.

Library code raises `ConfigError` / `SimulationError`; here they become a one-line message on
stderr and exit code 2 (bad input) or 3 (unstable run).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

from . import __version__


def _progress():
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), TextColumn("{task.percentage:>5.1f}%"),
        TimeElapsedColumn(), TextColumn("eta"), TimeRemainingColumn(), transient=False,
        disable=not sys.stderr.isatty(), console=None,
    )


def cmd_simulate(args) -> int:
    from dem.runner import run_scene
    from dem.scene import load_scene

    scene = load_scene(args.scene)
    with _progress() as prog:
        task = prog.add_task(f"simulate {scene.name}", total=1.0)
        res = run_scene(scene, args.out, threads=args.threads,
                        on_progress=lambda sim, f: prog.update(task, completed=f))
    summary = {
        "scene": scene.name, "out": str(res.out), "steps": res.steps, "simulated_time": res.time,
        "dt": res.dt, "bodies": res.bodies, "removed": res.removed, "neighbour_rebuilds": res.rebuilds,
        "wall_seconds": res.wall_seconds, "compute_seconds": res.compute_seconds,
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{scene.name}: {res.steps} steps ({res.time:.4g} s simulated, dt {res.dt:.3g} s), "
              f"{res.bodies} bodies, {res.removed} removed, {res.wall_seconds:.1f} s wall time; "
              f"outputs in {res.out} (open series.pvd in ParaView)")
    return 0


def cmd_bench(args) -> int:
    from dem.bench import run_bench

    with _progress() as prog:
        task = prog.add_task("bench (in.bench)", total=1.0)
        res = run_bench(threads=args.threads, n_spheres=args.spheres, fill_steps=args.fill_steps,
                        bench_steps=args.steps, on_progress=lambda f: prog.update(task, completed=f))
    if args.json:
        print(json.dumps(res))
    else:
        print(f"in.bench: {res['spheres']} spheres, {res['steps']} steps on {res['threads']} thread(s): "
              f"{res['seconds']:.2f} s -> {res['sphere_steps_per_s']:.3e} sphere-steps/s "
              f"(quasi-static segment {res['segments'][2]['sphere_steps_per_s']:.3e}); "
              f"{res['neighbour_pairs_per_sphere']:.2f} neighbour pairs/sphere; "
              f"compile/load {res['compile_or_load_seconds']:.1f} s")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="surrogate-cal",
        description="Calibrate DEM contact parameters against lab tests (compact numba DEM engine).",
    )
    p.add_argument("--version", action="version", version=f"surrogate-cal {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log progress details")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("simulate", help="run a scene file (YAML) and write particle states, wall forces and VTK")
    s.add_argument("scene", help="scene file, e.g. scenes/demo_pile.yaml")
    s.add_argument("--out", default="out/simulate", help="output folder (default: out/simulate)")
    s.add_argument("--threads", type=int, default=None, help="numba threads (default: the scene's, else all cores)")
    s.add_argument("--json", action="store_true", help="print one JSON object with the run summary")
    s.set_defaults(func=cmd_simulate)

    b = sub.add_parser("bench", help="engine throughput on the LIGGGHTS in.bench case (sphere-steps/s)")
    b.add_argument("--threads", type=int, default=None, help="numba threads (default: all cores)")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--spheres", type=int, default=3000, help=argparse.SUPPRESS)
    b.add_argument("--fill-steps", type=int, default=30000, help=argparse.SUPPRESS)
    b.add_argument("--steps", type=int, default=20000, help=argparse.SUPPRESS)
    b.set_defaults(func=cmd_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    from dem.errors import ConfigError, SimulationError

    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"surrogate-cal: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"surrogate-cal: simulation failed: {exc}", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
