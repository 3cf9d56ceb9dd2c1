#!/usr/bin/env python3
"""Cross-check of the project's repose *experiment* against LIGGGHTS 3.8 (issue 3).

Runs the LIGGGHTS peer case tools/liggghts/in.pile for several insertion seeds, and the
project's `repose` experiment set to the same apparatus, spheres and LIGGGHTS-compatible rolling
option (configs/liggghts_pile.yaml) for as many seeds; measures every final state with the
project's procedure (`experiments.measure.repose.measure_repose`, the settings of the config's
``experiments.repose.measure`` section, spheres above the funnel outlet left out) and prints one
JSON object; ``--markdown`` adds a table for docs/liggghts_pile.md.

    python tools/liggghts_repose_crosscheck.py --seeds 5 --markdown

LIGGGHTS runs one rank at a time (``--nprocs``); ``--jobs 2`` runs a LIGGGHTS and one of our runs
side by side (the wall times are then not comparable, the angles are).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from liggghts_pile_compare import PEER_DIR_DEFAULT, TSIM, read_liggghts_dump, run_liggghts  # noqa: E402

CONFIG = ROOT / "configs" / "liggghts_pile.yaml"
OUT = ROOT / "out" / "liggghts_repose_crosscheck"
# primes > 10000, none equal to the particle template / distribution seeds of common.liggghts (15485863,
# 32452843), which LIGGGHTS refuses
LIGGGHTS_SEEDS = [32452867, 179424673, 49979687, 86028121, 104395301, 122949829, 141650963, 160481219]


def measure_settings():
    from experiments import get_experiment
    from experiments.config import load_config, resolve

    cfg = resolve(load_config(CONFIG), "repose", None, (), get_experiment("repose").Settings)
    return cfg.settings


def measure_state(pos, rad, settings) -> dict:
    from experiments.measure.repose import measure_repose

    m = settings.measure
    meas = measure_repose(pos, rad, axis_point=(0.0, 0.0), floor_z=0.0, n_directions=m.n_directions,
                          first_direction_deg=m.first_direction_deg, plane_half_width=m.plane_half_width,
                          bin_width=m.bin_width, fit_lo=m.fit_lo, fit_hi=m.fit_hi,
                          base_z_max=settings.funnel.outlet_height)
    return {"angle_deg": meas.angle_deg, "angles_deg": list(meas.angles_deg), "pile_height_m": meas.pile_height_m,
            "n_spheres": meas.n_spheres, "warnings": list(meas.warnings)}


def one_liggghts(seed: int, nprocs: int, reuse: bool) -> dict:
    keep = OUT / "liggghts" / f"seed_{seed}"
    dump = keep / "pile_run_final.dump"
    if reuse and dump.exists():
        info = {"dump": str(dump), "wall_seconds": None, "loop_seconds": None}
    else:
        try:
            info = run_liggghts(PEER_DIR_DEFAULT, keep, TSIM, nprocs, seed)
        except RuntimeError as exc:
            return {"seed": seed, "error": str(exc)[-500:]}
    state = read_liggghts_dump(info["dump"])
    pos = np.column_stack([state["x"], state["y"], state["z"]])
    return {"seed": seed, **measure_state(pos, state["radius"], measure_settings()),
            "wall_seconds": info["wall_seconds"], "loop_seconds": info.get("loop_seconds")}


def one_ours(seed: int, reuse: bool) -> dict:
    from experiments.registry import ExperimentResult
    from experiments.run import run_experiment

    out = OUT / "ours" / f"seed_{seed}"
    if reuse and (out / "result.json").exists():
        res = ExperimentResult(**json.loads((out / "result.json").read_text()))
    else:
        res = run_experiment(CONFIG, "repose", None, (), seed, out)
    d = res.details
    return {"seed": seed, "angle_deg": res.value, "angles_deg": d["angles_deg"], "pile_height_m": d["pile_height_m"],
            "n_spheres": d["n_spheres_on_pile"], "wall_seconds": res.wall_seconds,
            "steps": res.simulation["steps"], "warnings": res.warnings}


def summary(rows: list[dict]) -> dict:
    rows = [r for r in rows if "error" not in r]
    a = np.array([r["angle_deg"] for r in rows], dtype=float)
    h = np.array([r["pile_height_m"] for r in rows], dtype=float)
    return {"n": len(rows), "mean_deg": float(a.mean()), "sd_deg": float(a.std(ddof=1)) if len(a) > 1 else None,
            "mean_height_mm": float(h.mean() * 1e3)}


def markdown(res: dict) -> str:
    lines = ["| run | LIGGGHTS seed | LIGGGHTS angle (deg) | H (mm) | our seed | our angle (deg) | H (mm) |",
             "|---|---|---|---|---|---|---|"]
    for k, (a, b) in enumerate(zip(res["liggghts"], res["ours"]), start=1):
        if "error" in a:
            lines.append(f"| {k} | {a['seed']} | failed (LIGGGHTS error) | | {b['seed']} | {b['angle_deg']:.1f} | "
                         f"{b['pile_height_m'] * 1e3:.1f} |")
            continue
        lines.append(f"| {k} | {a['seed']} | {a['angle_deg']:.1f} | {a['pile_height_m'] * 1e3:.1f} | {b['seed']} | "
                     f"{b['angle_deg']:.1f} | {b['pile_height_m'] * 1e3:.1f} |")
    sl, so = res["summary"]["liggghts"], res["summary"]["ours"]
    lines.append(f"| mean ± sd | | {sl['mean_deg']:.1f} ± {sl['sd_deg']:.1f} | {sl['mean_height_mm']:.1f} | | "
                 f"{so['mean_deg']:.1f} ± {so['sd_deg']:.1f} | {so['mean_height_mm']:.1f} |")
    d = res["summary"]["difference"]
    lines.append("")
    lines.append(f"Difference of the means (ours - LIGGGHTS): {d['mean_deg']:+.1f} ± {d['se_deg']:.1f} deg (standard error).")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="runs per code (default 5)")
    ap.add_argument("--nprocs", type=int, default=1, help="LIGGGHTS MPI ranks (default 1)")
    ap.add_argument("--jobs", type=int, default=1, help="runs side by side (default 1)")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--reuse", action="store_true", help="re-measure finished runs found under out/ instead of re-running")
    args = ap.parse_args(argv)
    n = args.seeds
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        lig = [pool.submit(one_liggghts, s, args.nprocs, args.reuse) for s in LIGGGHTS_SEEDS[:n]]
        ours = [pool.submit(one_ours, s, args.reuse) for s in range(1, n + 1)]
        lig_rows = [f.result() for f in lig]
        our_rows = [f.result() for f in ours]
    sl, so = summary(lig_rows), summary(our_rows)
    se = float(np.hypot((sl["sd_deg"] or 0) / np.sqrt(sl["n"]), (so["sd_deg"] or 0) / np.sqrt(so["n"])))
    res = {"config": str(CONFIG.relative_to(ROOT)), "liggghts": lig_rows, "ours": our_rows,
           "summary": {"liggghts": sl, "ours": so, "difference": {"mean_deg": so["mean_deg"] - sl["mean_deg"], "se_deg": se}}}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "crosscheck.json").write_text(json.dumps(res, indent=2))
    print(json.dumps(res))
    if args.markdown:
        print()
        print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
