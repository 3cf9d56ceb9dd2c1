#!/usr/bin/env python3
"""Side-by-side cross-check of our engine against LIGGGHTS 3.8 on the peer pile case.

The case is tools/liggghts/in.pile (3000 spheres poured through a conical funnel onto a
steel plate, 1.5 s simulated); scenes/liggghts_pile.yaml is the same case in our scene format.
This script

(a) runs LIGGGHTS (``liggghts -in in.pile -var tsim 1.5``) in a temporary folder holding copies of
    the peer files and a funnel STL written by make_funnel_stl.py, unless ``--liggghts-dump FILE``
    names an existing final dump;
(b) runs our scene (``surrogate-cal simulate scenes/liggghts_pile.yaml --out ... --json``), unless
    ``--ours-dir DIR`` names an existing output folder of that command;
(c) measures both final states with the same procedure (see `measure_pile`);
(d) prints one JSON object (one line); with ``--markdown`` a markdown table for
    docs/liggghts_pile.md follows it.

The two runs are done one after the other, never at the same time (they would share the cores
and distort both wall-clock times).

Angle of repose (`measure_pile`): spheres with centre below ``--floor-zmax`` (default 0.095 m,
just below the funnel outlet at z = 0.10 m) are "on the floor"; the others are still in the
funnel. Around the funnel axis (x = y = 0; ``--centre centroid`` uses the floor spheres' centroid)
the floor spheres are split into azimuthal sectors (4 by default, centred on +x, +y, -x, -y) and,
in each sector, into radial bins (``--bin``, default one sphere diameter = 4 mm). The free-surface
height of a bin is the largest z + r of its spheres. The pile height H is the largest z + r of all
floor spheres (the floor is z = 0). In each sector a straight line is fitted (least squares,
height against bin-centre radius) to the flank between 20 % and 80 % of H (the flank fit of the
peer README): the consecutive bins from the outermost bin higher than 0.8 H outwards down to the
last bin at or above 0.2 H. (Simply taking every bin whose height lies in the window is not robust:
the pile has a flat top of about the funnel-outlet radius, and its few-sphere bins near the axis
can dip below 0.8 H and drag the fit flat; single spheres scattered beyond the toe are excluded the
same way.) The angle is atan(-slope). The mean over sectors is reported, and the angle of a single
fit to the flank bins of all sectors pooled.

Usage::

    python tools/liggghts_pile_compare.py                      # run both, print JSON
    python tools/liggghts_pile_compare.py --markdown           # ... and print the markdown report
    python tools/liggghts_pile_compare.py --liggghts-dump out/liggghts_pile_compare/liggghts/pile_run_final.dump \
        --ours-dir out/liggghts_pile_compare/ours --markdown   # re-measure without re-running
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PEER_DIR_DEFAULT = ROOT / "tools" / "liggghts"
SCENE_DEFAULT = ROOT / "scenes" / "liggghts_pile.yaml"
OUT_DEFAULT = ROOT / "out" / "liggghts_pile_compare"
NPART = 3000
TSIM = 1.5


# --------------------------------------------------------------------------------------------------
# Reading final states
# --------------------------------------------------------------------------------------------------


def read_liggghts_dump(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Last snapshot of a LIGGGHTS ``dump custom`` text file (ITEM: headers).

    Returns a dict with x, y, z, radius, vx, vy, vz (and every other dumped column) as arrays, plus
    'time_step' (int) of that snapshot.
    """
    lines = Path(path).read_text().splitlines()
    snap = None
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        if line.startswith("ITEM: TIMESTEP"):
            step = int(lines[i + 1].split()[0])
            i += 2
            continue
        if line.startswith("ITEM: NUMBER OF ATOMS"):
            n = int(lines[i + 1].split()[0])
            i += 2
            continue
        if line.startswith("ITEM: ATOMS"):
            cols = line.split()[2:]
            rows = [lines[i + 1 + k].split() for k in range(n)]
            data = np.array(rows, dtype=float).reshape(n, len(cols))
            snap = {c: data[:, k] for k, c in enumerate(cols)}
            snap["time_step"] = step
            i += 1 + n
            continue
        i += 1
    if snap is None:
        raise ValueError(f"{path}: no 'ITEM: ATOMS' section found")
    for need in ("x", "y", "z", "radius"):
        if need not in snap:
            raise ValueError(f"{path}: column {need!r} missing (have {list(snap)})")
    return snap


def read_ours(out_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """Final sphere state of a `surrogate-cal simulate` output folder (last particles/spheres_*.csv)."""
    files = sorted(Path(out_dir, "particles").glob("spheres_*.csv"))
    if not files:
        raise FileNotFoundError(f"{out_dir}/particles/spheres_*.csv: none found")
    import csv

    with open(files[-1], newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    data = np.array(body, dtype=float).reshape(len(body), len(head))
    t = {c: data[:, k] for k, c in enumerate(head)}
    return {"x": t["x"], "y": t["y"], "z": t["z"], "radius": t["radius"],
            "vx": t["v_x"], "vy": t["v_y"], "vz": t["v_z"]}


# --------------------------------------------------------------------------------------------------
# Measurement (identical for both engines)
# --------------------------------------------------------------------------------------------------


def _sector_label(k: int, n: int) -> str:
    deg = 360.0 * k / n
    names = {0: "+x", 90: "+y", 180: "-x", 270: "-y", 45: "+x+y", 135: "-x+y", 225: "-x-y", 315: "+x-y"}
    return names.get(int(round(deg)) if abs(deg - round(deg)) < 1e-9 else -1, f"{deg:g}deg")


def _fit(rho: np.ndarray, h: np.ndarray):
    if len(rho) < 2 or np.ptp(rho) == 0:
        return None, None, len(rho)
    slope, icpt = np.polyfit(rho, h, 1)
    return float(slope), float(icpt), len(rho)


def measure_pile(state: dict, *, n_sectors: int = 4, bin_width: float = 0.004, floor_zmax: float = 0.095,
                 lo: float = 0.2, hi: float = 0.8, centre: str = "axis", n_inserted: int = NPART) -> dict:
    """Angle of repose and pile figures of one final state (see the module docstring)."""
    x, y, z, r = (np.asarray(state[k], dtype=float) for k in ("x", "y", "z", "radius"))
    v = np.sqrt(sum(np.asarray(state[k], dtype=float) ** 2 for k in ("vx", "vy", "vz"))) if "vx" in state else None
    floor = z < floor_zmax
    xf, yf, zf, rf = x[floor], y[floor], z[floor], r[floor]
    cx, cy = (float(xf.mean()), float(yf.mean())) if centre == "centroid" else (0.0, 0.0)
    top = zf + rf
    height = float(top.max())
    dx, dy = xf - cx, yf - cy
    rho = np.hypot(dx, dy)
    phi = np.mod(np.arctan2(dy, dx) + math.pi / n_sectors, 2 * math.pi)
    sector = np.minimum((phi / (2 * math.pi / n_sectors)).astype(int), n_sectors - 1)
    rbin = (rho / bin_width).astype(int)
    h_lo, h_hi = lo * height, hi * height
    per = []
    pooled_r, pooled_h = [], []
    for k in range(n_sectors):
        m = sector == k
        bins = np.unique(rbin[m])
        surf = np.array([top[m & (rbin == b)].max() for b in bins])
        rc = (bins + 0.5) * bin_width
        # the flank: from the outermost bin above hi * H outwards, over consecutive non-empty bins,
        # down to the last bin at or above lo * H (the toe). The plateau under the funnel and the
        # sparsely sampled bins near the axis (which can dip below hi * H) and stray spheres
        # beyond the toe stay out of the fit.
        sel = np.zeros(len(bins), dtype=bool)
        above = np.nonzero(surf > h_hi)[0]
        j = (above[-1] if len(above) else int(np.argmax(surf))) + 1
        while j < len(bins) and surf[j] >= h_lo and bins[j] == bins[j - 1] + 1:
            sel[j] = True
            j += 1
        slope, icpt, nb = _fit(rc[sel], surf[sel])
        ang = None if slope is None else math.degrees(math.atan(-slope))
        per.append({
            "sector": _sector_label(k, n_sectors),
            "angle_deg": ang,
            "bins_fitted": nb,
            "fit_r_range_m": [float(rc[sel].min()), float(rc[sel].max())] if nb else None,
            "spheres": int(m.sum()),
            "toe_radius_m": float(rc[sel].max()) if nb else None,
        })
        pooled_r.extend(rc[sel])
        pooled_h.extend(surf[sel])
    angles = [p["angle_deg"] for p in per if p["angle_deg"] is not None]
    toes = [p["toe_radius_m"] for p in per if p["toe_radius_m"] is not None]
    slope, _, _ = _fit(np.asarray(pooled_r), np.asarray(pooled_h))
    out = {
        "angle_mean_deg": float(np.mean(angles)) if angles else None,
        "angle_std_deg": float(np.std(angles, ddof=1)) if len(angles) > 1 else None,
        "angle_pooled_deg": None if slope is None else math.degrees(math.atan(-slope)),
        "per_sector": per,
        "pile_height_m": height,
        "spheres_total": int(len(z)),
        "spheres_on_floor": int(floor.sum()),
        "spheres_in_funnel": int((~floor).sum()),
        "spheres_inserted": int(n_inserted),
        "spheres_lost": int(n_inserted - len(z)),
        "pile_centroid_xy_m": [float(xf.mean()), float(yf.mean())],
        "fit_centre_xy_m": [cx, cy],
        "mean_radius_reach_m": float(np.mean(toes)) if toes else None,
    }
    if v is not None:
        out["floor_speed_mean_m_s"] = float(v[floor].mean())
        out["floor_speed_max_m_s"] = float(v[floor].max())
    return out


# --------------------------------------------------------------------------------------------------
# Running the two engines
# --------------------------------------------------------------------------------------------------


def run_liggghts(peer_dir: Path, keep: Path, tsim: float, nprocs: int, seed: int | None = None) -> dict:
    """Run in.pile in a temporary folder; copy the final dump and the log into ``keep``.

    ``seed`` replaces the insertion seed of in.pile in the copy (LIGGGHTS wants a prime > 10000).
    """
    keep.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="liggghts_pile_") as tmp:
        tmp = Path(tmp)
        for name in ("common.liggghts", "in.pile", "make_funnel_stl.py"):
            shutil.copy(peer_dir / name, tmp / name)
        if seed is not None:
            text = (tmp / "in.pile").read_text()
            text, n = re.subn(r"(insert/rate/region\s+seed\s+)\d+", rf"\g<1>{seed}", text)
            if n != 1:
                raise RuntimeError("in.pile: could not find the insert/rate/region seed to replace")
            (tmp / "in.pile").write_text(text)
        subprocess.run([sys.executable, "make_funnel_stl.py", "funnel.stl"], cwd=tmp, check=True,
                       stdout=subprocess.DEVNULL)
        cmd = ["liggghts", "-in", "in.pile", "-var", "tsim", f"{tsim:g}", "-log", "log.liggghts",
               "-echo", "none"]  # (not -screen none: LIGGGHTS 3.8 then crashes reading the STL)
        if nprocs > 1:
            cmd = ["mpirun", "--allow-run-as-root", "-np", str(nprocs)] + cmd
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        log_text = (tmp / "log.liggghts").read_text() if (tmp / "log.liggghts").exists() else ""
        (keep / "log.liggghts").write_text(log_text)
        if proc.returncode != 0:
            raise RuntimeError(f"LIGGGHTS failed (rc {proc.returncode}):\n{proc.stdout[-3000:]}\n"
                               f"{proc.stderr[-3000:]}\n{log_text[-3000:]}")
        dump = tmp / "pile_run_final.dump"
        shutil.copy(dump, keep / dump.name)
    return {"dump": str(keep / "pile_run_final.dump"), "command": " ".join(cmd), "wall_seconds": wall,
            **liggghts_log_info(log_text)}


def liggghts_log_info(log_text: str) -> dict:
    """Loop time (s) and ranks of the main run, and the number of spheres inserted, from a log."""
    loops = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs", log_text)
    ins = re.findall(r"a total of (\d+) particle templates", log_text)
    return {"loop_seconds": float(loops[0][0]) if loops else None,
            "nprocs": int(loops[0][1]) if loops else None,
            "inserted": int(ins[-1]) if ins else None}


def run_ours(scene: Path, out: Path, threads: int | None) -> dict:
    """`surrogate-cal simulate SCENE --out OUT --json` as a subprocess (wall time includes start-up)."""
    exe = shutil.which("surrogate-cal")
    cmd = ([exe] if exe else [sys.executable, "-m", "surrogate_cal.cli"]) + [
        "simulate", str(scene), "--out", str(out), "--json"]
    if threads is not None:
        cmd += ["--threads", str(threads)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"our engine failed (rc {proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    summary = None
    for line in reversed(proc.stdout.splitlines()):
        line = line.strip()
        if line.startswith("{"):
            summary = json.loads(line)
            break
    return {"out": str(out), "command": " ".join(["surrogate-cal"] + cmd[-(len(cmd) - (1 if exe else 3)):]),
            "process_wall_seconds": wall, "summary": summary}


def engine_identity() -> dict:
    """Which engine code runs: git commit, whether dem/ has uncommitted edits, and the hash of the
    kernel sources that keys the numba cache (dem.jit). The working tree may change while a run
    goes on (others edit it), so main() takes this before and after our run."""
    def git(*a):
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True, timeout=30).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            return None
    try:
        code = "from dem.jit import _engine_source_hash as h; print(h())"
        src = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                             timeout=120).stdout.strip() or None
    except (OSError, subprocess.SubprocessError):
        src = None
    return {"git_commit": git("rev-parse", "--short", "HEAD"), "dem_dirty": bool(git("status", "--porcelain", "dem")),
            "kernel_source_hash": src}


def _ours_record(out: Path) -> dict:
    p = out / "run.json"
    if not p.exists():
        return {}
    rec = json.loads(p.read_text())
    keep = ("dt", "rayleigh_step", "steps", "simulated_time", "bodies_alive", "bodies_removed", "inserted",
            "neighbour_rebuilds", "wall_seconds", "compute_seconds", "threads", "versions")
    return {k: rec.get(k) for k in keep}


# --------------------------------------------------------------------------------------------------
# Report
# --------------------------------------------------------------------------------------------------


def _f(x, fmt="{:.1f}"):
    return "-" if x is None else fmt.format(x)


def markdown(res: dict) -> str:
    L, O = res["liggghts"]["measure"], res["ours"]["measure"]
    lines = ["| quantity | ours | LIGGGHTS 3.8 | ours - LIGGGHTS |", "|---|---|---|---|"]
    for a, b in zip(O["per_sector"], L["per_sector"]):
        d = None if a["angle_deg"] is None or b["angle_deg"] is None else a["angle_deg"] - b["angle_deg"]
        lines.append(f"| angle, sector {a['sector']} (deg) | {_f(a['angle_deg'])} | {_f(b['angle_deg'])} | {_f(d, '{:+.1f}')} |")
    for key, name, fmt in (("angle_mean_deg", "**angle, mean of sectors (deg)**", "{:.1f}"),
                           ("angle_std_deg", "angle, std over sectors (deg)", "{:.1f}"),
                           ("angle_pooled_deg", "angle, one fit to all sectors (deg)", "{:.1f}")):
        d = None if O[key] is None or L[key] is None else O[key] - L[key]
        lines.append(f"| {name} | {_f(O[key], fmt)} | {_f(L[key], fmt)} | {_f(d, '{:+.1f}')} |")
    mm = lambda v: None if v is None else 1000 * v  # noqa: E731
    lines.append(f"| pile height (mm) | {_f(mm(O['pile_height_m']))} | {_f(mm(L['pile_height_m']))} | "
                 f"{_f(mm(O['pile_height_m'] - L['pile_height_m']), '{:+.1f}')} |")
    to_, tl_ = O["mean_radius_reach_m"], L["mean_radius_reach_m"]
    lines.append(f"| flank end (toe, last bin >= 20 % height), mean radius (mm) | {_f(mm(to_))} | {_f(mm(tl_))} | "
                 f"{_f(None if None in (to_, tl_) else mm(to_ - tl_), '{:+.1f}')} |")
    for key, name in (("spheres_on_floor", "spheres on the floor"), ("spheres_in_funnel", "spheres left in the funnel"),
                      ("spheres_lost", "spheres lost (left the domain)")):
        lines.append(f"| {name} | {O[key]} | {L[key]} | {O[key] - L[key]:+d} |")
    lines.append(f"| pile centroid x, y (mm) | {mm(O['pile_centroid_xy_m'][0]):+.1f}, {mm(O['pile_centroid_xy_m'][1]):+.1f} | "
                 f"{mm(L['pile_centroid_xy_m'][0]):+.1f}, {mm(L['pile_centroid_xy_m'][1]):+.1f} | |")
    if "floor_speed_max_m_s" in O and "floor_speed_max_m_s" in L:
        lines.append(f"| floor spheres, mean / max speed (m/s) | {O['floor_speed_mean_m_s']:.2g} / {O['floor_speed_max_m_s']:.2g} | "
                     f"{L['floor_speed_mean_m_s']:.2g} / {L['floor_speed_max_m_s']:.2g} | |")
    tl, to = res["liggghts"].get("timing", {}), res["ours"].get("timing", {})
    if tl or to:
        ow = to.get("process_wall_seconds") or to.get("wall_seconds")
        lines.append(f"| wall-clock, whole run (s) | {_f(ow)} | {_f(tl.get('wall_seconds'))} | |")
        lines.append(f"| time stepping only (s) | {_f(to.get('compute_seconds'))} (compute) | {_f(tl.get('loop_seconds'))} (loop time) | |")
        lines.append(f"| cores | {to.get('threads', '-')} thread(s) | {tl.get('nprocs', '-')} rank(s) | |")
    p = res["procedure"]
    lines.append("")
    lines.append(f"Procedure: {p['sectors']} sectors, radial bins of {1000 * p['bin_width_m']:g} mm, flank fit between "
                 f"{100 * p['fit_lo']:g} % and {100 * p['fit_hi']:g} % of the pile height, centre = {p['centre']}, "
                 f"floor spheres = centre z < {1000 * p['floor_zmax_m']:g} mm.")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--liggghts-dump", help="use this LIGGGHTS final dump instead of running LIGGGHTS")
    ap.add_argument("--ours-dir", help="use this `surrogate-cal simulate` output folder instead of running our engine")
    ap.add_argument("--scene", default=str(SCENE_DEFAULT), help="our scene (default scenes/liggghts_pile.yaml)")
    ap.add_argument("--peer-dir", default=str(PEER_DIR_DEFAULT), help="folder with in.pile, common.liggghts, make_funnel_stl.py")
    ap.add_argument("--out", default=str(OUT_DEFAULT), help="where both runs' final states are kept")
    ap.add_argument("--tsim", type=float, default=TSIM, help="simulated time for LIGGGHTS (s); our scene's duration is 1.5 s")
    ap.add_argument("--np", type=int, default=1, help="LIGGGHTS MPI ranks (default 1)")
    ap.add_argument("--liggghts-seed", type=int, default=None,
                    help="replace in.pile's insertion seed (a prime > 10000) for a seed-scatter run")
    ap.add_argument("--ours-seed", type=int, default=None, help="run our scene with this seed instead of its own")
    ap.add_argument("--threads", type=int, default=None, help="our numba threads (default: the scene's, 1)")
    ap.add_argument("--sectors", type=int, default=4, help="azimuthal sectors (default 4)")
    ap.add_argument("--bin", type=float, default=0.004, help="radial bin width (m, default 0.004)")
    ap.add_argument("--floor-zmax", type=float, default=0.095, help="spheres with centre below this z are on the floor (m)")
    ap.add_argument("--fit-lo", type=float, default=0.2)
    ap.add_argument("--fit-hi", type=float, default=0.8)
    ap.add_argument("--centre", choices=("axis", "centroid"), default="axis")
    ap.add_argument("--markdown", action="store_true", help="also print a markdown report after the JSON line")
    args = ap.parse_args(argv)

    out = Path(args.out)
    mopts = dict(n_sectors=args.sectors, bin_width=args.bin, floor_zmax=args.floor_zmax, lo=args.fit_lo,
                 hi=args.fit_hi, centre=args.centre)
    res = {"case": "tools/liggghts/in.pile, 3000 spheres, 1.5 s",
           "procedure": {"sectors": args.sectors, "bin_width_m": args.bin, "floor_zmax_m": args.floor_zmax,
                         "fit_lo": args.fit_lo, "fit_hi": args.fit_hi, "centre": args.centre},
           "liggghts": {}, "ours": {}}

    # (a) LIGGGHTS, then (b) ours: one after the other
    if args.liggghts_dump:
        dump = args.liggghts_dump
        log = Path(dump).with_name("log.liggghts")
        res["liggghts"]["timing"] = liggghts_log_info(log.read_text()) if log.exists() else {}
    else:
        print(f"running LIGGGHTS in.pile (tsim {args.tsim:g} s, {args.np} rank(s)) ...", file=sys.stderr)
        t = run_liggghts(Path(args.peer_dir), out / "liggghts", args.tsim, args.np, args.liggghts_seed)
        t["seed"] = args.liggghts_seed
        dump = t.pop("dump")
        res["liggghts"]["timing"] = t
    res["liggghts"]["dump"] = str(dump)
    if args.ours_dir:
        ours_dir = Path(args.ours_dir)
        rec = _ours_record(ours_dir)
        res["ours"]["timing"] = {"compute_seconds": rec.get("compute_seconds"), "wall_seconds": rec.get("wall_seconds"),
                                 "threads": rec.get("threads")}
    else:
        print(f"running our engine on {args.scene} ...", file=sys.stderr)
        ours_dir = out / "ours"
        before = engine_identity()
        scene_path = Path(args.scene)
        if args.ours_seed is not None:  # the same scene with another seed (mesh path made absolute)
            import yaml
            from dem.scene import load_scene

            d = load_scene(scene_path).to_dict()
            d["seed"] = args.ours_seed
            out.mkdir(parents=True, exist_ok=True)
            scene_path = out / f"scene_seed{args.ours_seed}.yaml"
            scene_path.write_text(yaml.safe_dump(d, sort_keys=False))
        t = run_ours(scene_path, ours_dir, args.threads)
        after = engine_identity()
        res["ours"]["engine"] = before
        if after != before:
            res["ours"]["engine_changed_during_run"] = after
            print("warning: the engine sources changed during our run; rerun for a clean result", file=sys.stderr)
        rec = _ours_record(ours_dir)
        res["ours"]["timing"] = {"process_wall_seconds": t["process_wall_seconds"], "wall_seconds": rec.get("wall_seconds"),
                                 "compute_seconds": rec.get("compute_seconds"), "threads": rec.get("threads"),
                                 "command": t["command"]}
    res["ours"]["dir"] = str(ours_dir)
    res["ours"]["run"] = {k: v for k, v in rec.items() if k not in ("wall_seconds", "compute_seconds")}

    # (c) the same measurement on both
    lstate = read_liggghts_dump(dump)
    res["liggghts"]["measure"] = measure_pile(lstate, n_inserted=res["liggghts"]["timing"].get("inserted") or NPART,
                                              **mopts)
    res["liggghts"]["final_step"] = int(lstate["time_step"])
    inserted = rec.get("inserted") or NPART
    if isinstance(inserted, dict):  # run.json: insertion name -> count
        inserted = sum(inserted.values())
    res["ours"]["measure"] = measure_pile(read_ours(ours_dir), n_inserted=inserted, **mopts)
    L, O = res["liggghts"]["measure"], res["ours"]["measure"]
    res["difference"] = {
        "angle_mean_deg": None if None in (O["angle_mean_deg"], L["angle_mean_deg"]) else O["angle_mean_deg"] - L["angle_mean_deg"],
        "pile_height_m": O["pile_height_m"] - L["pile_height_m"],
    }

    # (d) output
    print(json.dumps(res, default=str))
    if args.markdown:
        print()
        print(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
