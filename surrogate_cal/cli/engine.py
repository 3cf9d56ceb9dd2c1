"""Commands that run the engine directly: `simulate` (a scene file), `bench`, `experiment` (one lab test)."""

from __future__ import annotations

import json

from surrogate_cal.cli.common import progress_bars


def cmd_simulate(args) -> int:
    from dem.runner import run_scene
    from dem.scene import load_scene

    scene = load_scene(args.scene)
    with progress_bars() as prog:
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

    with progress_bars() as prog:
        task = prog.add_task("bench (in.bench)", total=1.0)
        res = run_bench(threads=args.threads, n_spheres=args.spheres, fill_steps=args.fill_steps,
                        bench_steps=args.steps, on_progress=lambda f: prog.update(task, completed=f),
                        kernels=args.kernels, tile_order=args.tile_order)
    if args.json:
        print(json.dumps(res))
    else:
        print(f"in.bench: {res['spheres']} spheres, {res['steps']} steps on {res['threads']} thread(s): "
              f"{res['seconds']:.2f} s -> {res['sphere_steps_per_s']:.3e} sphere-steps/s "
              f"(quasi-static segment {res['segments'][2]['sphere_steps_per_s']:.3e}); "
              f"{res['neighbour_pairs_per_sphere']:.2f} neighbour pairs/sphere; "
              f"compile/load {res['compile_or_load_seconds']:.1f} s; insertion {res['insertion_seconds']:.1f} s; "
              f"{res['state_bytes_per_sphere']:.0f} bytes of engine state per sphere")
        for name, us in res.get("kernel_us", {}).items():
            print(f"  {name:20s} {us:9.1f} us per call")
    return 0


def cmd_experiment(args) -> int:
    from experiments.config import parse_assignment
    from pathlib import Path

    from experiments.run import run_experiment, run_replicates

    from experiments.conditions import resolve_alias

    sets = [resolve_alias(args.name, *parse_assignment(text)) for text in (args.set or [])]
    if getattr(args, "engine", None):
        sets.append(("engine.kind", args.engine))
    out = args.out or f"out/{args.name}"
    with progress_bars() as prog:
        tasks: dict[str, int] = {}

        def progress(phase: str, fraction: float, message: str) -> None:
            if phase not in tasks:
                tasks[phase] = prog.add_task(f"{args.name}: {phase}", total=1.0)
            prog.update(tasks[phase], completed=fraction, description=f"{args.name}: {phase} ({message})")

        if args.replicates > 1:
            seed0 = args.seed if args.seed is not None else _config_seed(args.config)
            seeds = list(range(seed0, seed0 + args.replicates))
            results, summary = run_replicates(args.config, args.name, seeds, preset=args.preset, sets=sets,
                                              out=out, progress=progress, threads=args.threads)
        else:
            results = [run_experiment(args.config, args.name, preset=args.preset, sets=sets, seed=args.seed,
                                      out=out, progress=progress, threads=args.threads)]
            summary = None
    if summary is not None:
        first = results[0]
        payload = {
            "experiment": first.experiment, "quantity": first.quantity, "value": summary["mean"],
            "std": summary["std"], "unit": first.unit, "preset": first.preset, "seed": summary["seeds"],
            "wall_seconds": sum(r.wall_seconds for r in results), "replicates": summary,
            "runs": [r.to_dict() for r in results],
        }
        (Path(out) / "replicates.json").write_text(json.dumps(payload, indent=2, allow_nan=False) + "\n")
        if args.json:
            print(json.dumps(payload, allow_nan=False))
        else:
            vals = ", ".join("nan" if v is None else f"{v:.2f}" for v in summary["values"])
            std = "n/a" if summary["std"] is None else f"{summary['std']:.2f}"
            mean = "n/a" if summary["mean"] is None else f"{summary['mean']:.2f}"
            print(f"{first.experiment}: {first.quantity} = {mean} +- {std} {first.unit} (sd over seeds "
                  f"{summary['seeds']}: {vals}); preset {first.preset}; files in {out}")
        return 0
    res = results[0]
    if args.json:
        print(res.to_json())
    else:
        extra = ""
        if "angles_deg" in res.details:
            extra = " (directions: " + ", ".join(f"{a:.1f}" for a in res.details["angles_deg"]) + ")"
        print(f"{res.experiment}: {res.quantity} = {res.value:.2f} {res.unit}{extra}; preset {res.preset}, "
              f"seed {res.seed}, {res.wall_seconds:.1f} s wall time; files in {out}")
        for w in res.warnings:
            print(f"  warning: {w}")
    return 0


def _config_seed(path) -> int:
    from experiments.config import load_config

    seed = load_config(path).get("seed", 1)
    return int(seed) if isinstance(seed, int) else 1
