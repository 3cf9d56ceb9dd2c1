#!/usr/bin/env python3
"""The same lab tests at the same parameters on this package's engine and on LIGGGHTS 3.8, through
the back ends (experiments.engines), for docs/engines.md (issue 21, the cross-engine check).

Cases (single spheres, cdt rolling: what both engines express):
- ``funnel``: configs/liggghts_repose.yaml (preset settle: the 3000 spheres of the peer case poured
  through the funnel onto a plate, ended by the kinetic-energy settling rule);
- ``base30``, ``base45``: the same pour onto a fixed-base disc of radius 30 and 45 mm;
- ``pile``: configs/liggghts_pile.yaml, the peer case of docs/liggghts_pile.md (3000 spheres, 1.5 s);
- ``sliding``: configs/liggghts_sliding.yaml (40 g of single spheres on a 65Mn plate tilted at
  5 deg/s at one speed).

Every run's value is read by the test's own procedure (repose or sliding) on both engines. Prints one JSON object; ``--markdown``
adds the table: per case and engine the seeds' values, mean and sd, the wall time, and the
difference ours - LIGGGHTS with its standard error and in units of the seed spread.

    python tools/cross_engine.py --seeds 3 --jobs 2 --markdown            # about 30 min on 2 cores
    python tools/cross_engine.py --cases funnel --seeds 5 --jobs 2 --markdown
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CASES = {  # case: (test, config, preset, settings)
    "funnel": ("repose", "configs/liggghts_repose.yaml", "settle", ()),
    "base30": ("repose", "configs/liggghts_repose.yaml", "settle", (("experiments.repose.base", {"radius": 0.03}),)),
    "base45": ("repose", "configs/liggghts_repose.yaml", "settle", (("experiments.repose.base", {"radius": 0.045}),)),
    "pile": ("repose", "configs/liggghts_pile.yaml", None, ()),
    "sliding": ("sliding", "configs/liggghts_sliding.yaml", None, ()),
}
ENGINES = ("dem", "liggghts")


def one(case: str, engine: str, seed: int) -> dict:
    from experiments.run import run_experiment

    test, config, preset, sets = CASES[case]
    sets = tuple(sets) + (("engine.kind", engine),)
    t0 = time.perf_counter()
    try:
        r = run_experiment(str(ROOT / config), test, preset, sets, seed, None, threads=1)
    except Exception as exc:  # a failed run is a row of the table
        return {"case": case, "engine": engine, "seed": seed, "value": None, "error": f"{type(exc).__name__}: {exc}",
                "wall_seconds": time.perf_counter() - t0}
    d = r.details
    return {"case": case, "engine": engine, "seed": seed, "value": r.value, "wall_seconds": r.wall_seconds,
            "readout": d.get("readout"), "pile_height_m": d.get("pile_height_m"),
            "n_spheres_on_pile": d.get("n_spheres_on_pile"), "mass_remaining_kg": d.get("mass_remaining_kg"),
            "settled": d.get("settled"), "settle_time_s": d.get("settle_time_s"), "n_particles": d.get("n_particles"),
            "warnings": r.warnings}


def stats(vals: list[float]) -> tuple[float, float | None]:
    n = len(vals)
    m = sum(vals) / n
    sd = math.sqrt(sum((v - m) ** 2 for v in vals) / (n - 1)) if n > 1 else None
    return m, sd


def summary(rows: list[dict]) -> dict:
    out = {}
    for case in dict.fromkeys(r["case"] for r in rows):
        per = {}
        for eng in ENGINES:
            rs = [r for r in rows if r["case"] == case and r["engine"] == eng]
            vals = [r["value"] for r in rs if r["value"] is not None]
            m, sd = stats(vals) if vals else (None, None)
            per[eng] = {"values": vals, "mean": m, "sd": sd, "failed": [r for r in rs if r["value"] is None],
                        "wall_mean_s": sum(r["wall_seconds"] for r in rs) / max(len(rs), 1),
                        "height_mm": (1e3 * sum(r["pile_height_m"] for r in rs if r["value"] is not None)
                                      / max(len(vals), 1)) if vals and any(r.get("pile_height_m") for r in rs) else None}
        a, b = per["dem"], per["liggghts"]
        if a["sd"] is not None and b["sd"] is not None:
            diff = a["mean"] - b["mean"]
            se = math.sqrt(a["sd"] ** 2 / len(a["values"]) + b["sd"] ** 2 / len(b["values"]))
            pooled = math.sqrt((a["sd"] ** 2 + b["sd"] ** 2) / 2)
            per["difference"] = {"ours_minus_liggghts": diff, "se": se, "z": diff / se if se > 0 else None,
                                 "in_seed_sd": diff / pooled if pooled > 0 else None}
        out[case] = per
    return out


def markdown(summ: dict) -> str:
    lines = ["| case | engine | angle by seed (deg) | mean ± sd | pile height (mm; repose) | wall time a run | "
             "ours - LIGGGHTS ± SE (z; in seed sd) |", "|---|---|---|---|---|---|---|"]
    for case, per in summ.items():
        for eng in ENGINES:
            p = per[eng]
            vals = " ".join(f"{v:.2f}" for v in p["values"]) + (f" ({len(p['failed'])} failed)" if p["failed"] else "")
            ms = "" if p["mean"] is None else f"{p['mean']:.2f}" + ("" if p["sd"] is None else f" ± {p['sd']:.2f}")
            h = "" if p["height_mm"] is None else f"{p['height_mm']:.1f}"
            d = per.get("difference")
            diff = (f"{d['ours_minus_liggghts']:+.2f} ± {d['se']:.2f} ({d['z']:+.1f}; {d['in_seed_sd']:+.1f})"
                    if d and eng == "dem" else "")
            lines.append(f"| {case} | {'ours' if eng == 'dem' else 'LIGGGHTS'} | {vals} | {ms} | {h} | "
                         f"{p['wall_mean_s']:.0f} s | {diff} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="+", default=list(CASES), choices=list(CASES))
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--out", default=str(ROOT / "out" / "cross_engine.json"))
    args = ap.parse_args()
    tasks = [(c, e, s) for c in args.cases for s in range(1, args.seeds + 1) for e in ENGINES]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    partial = Path(args.out).with_suffix(".rows.jsonl")  # each run as it ends: a killed tool keeps them
    rows = []
    with ProcessPoolExecutor(args.jobs) as pool, open(partial, "a") as fh:
        futures = {pool.submit(one, *t): t for t in tasks}
        for f in as_completed(futures):
            rows.append(f.result())
            fh.write(json.dumps(rows[-1], default=str) + "\n")
            fh.flush()
    order = {t: k for k, t in enumerate(tasks)}
    rows.sort(key=lambda r: order[(r["case"], r["engine"], r["seed"])])
    summ = summary(rows)
    Path(args.out).write_text(json.dumps({"rows": rows, "summary": summ}, indent=1, default=str))
    print(json.dumps({"summary": summ}, default=str))
    if args.markdown:
        print(markdown(summ))
    return 0


if __name__ == "__main__":
    sys.exit(main())
