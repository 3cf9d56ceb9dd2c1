"""Validation table: the model at the config's parameters against field or lab values, per condition.

The paper's Table 10 compares the simulated draft force of its opener with field measurements at
5, 6 and 7 km/h (relative errors). `validate` does this for any rows of a measurements CSV
(`surrogate_cal.loop.measurements`; e.g. ``test = draft``, condition ``speed_kmh``, quantity
``draft_force``): each row's DEM set-up runs with ``seeds`` (through the results store, so a rerun
is free) at the parameters the config states (after a calibration: ``--set`` them, or give the
calibrated config), and the table lists measured value and uncertainty, simulated mean and seed
spread, the relative error and the standardised difference
``z = (simulated - measured) / sqrt(sigma^2 + sd^2 / n_seeds)``. The paper's field values are not
in our copy: the user brings them.
"""

from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from surrogate_cal.loop.measurements import load_measurements
from surrogate_cal.runs.sweep import Point, run_sweep

if TYPE_CHECKING:
    from surrogate_cal.study import Study


def _condition_text(conditions) -> str:
    return ", ".join(f"{k.split('.')[-1]} = {v:g}" if isinstance(v, (int, float)) else f"{k} = {v}"
                     for k, v in conditions) or "(config)"


def validate(study: "Study", measurements_path: str | os.PathLike, seeds=(1,), tests=None, overrides=(),
             workers: int | None = None, progress=None) -> dict:
    """Run every measurement row (of ``tests``, default all) at the config's parameters (plus
    ``overrides``, (dotted name, value) pairs) with ``seeds``; returns ``{"rows": [...], ...}``
    and writes ``validation.csv``, ``validation.png`` and ``validation.html`` under ``out``."""
    raw, preset, out = study.raw, study.preset, study.out
    out.mkdir(parents=True, exist_ok=True)
    ms = load_measurements(measurements_path, raw, preset=preset)
    if tests:
        ms = [m for m in ms if m.test in set(tests)]
    if not ms:
        raise ValueError(f"{measurements_path}: no rows of the test(s) {', '.join(tests or [])} to validate")
    store = study.store
    seeds = [int(s) for s in seeds]
    rows = []
    for m in ms:
        params = {**dict(overrides), **dict(m.overrides)}
        pts = [Point.make(m.test, params, s) for s in seeds]
        label = f"validate {m.test} line {m.line}"
        summ = run_sweep(raw, pts, store, preset=preset, workers=workers,
                         max_run_seconds=study.max_run_seconds,
                         progress=None if progress is None else (lambda sm, rem, eta: progress(label, sm, rem, eta)))
        vals = [(store.get(k) or {}).get("value") for k in summ.keys]
        v = np.array([x for x in vals if x is not None], float)
        mean = float(v.mean()) if v.size else float("nan")
        sd = float(v.std(ddof=1)) if v.size > 1 else float("nan")
        noise = (sd * sd / v.size) if v.size > 1 else 0.0
        z = (mean - m.value) / math.sqrt(m.sigma ** 2 + noise) if (m.sigma > 0 or noise > 0) else float("nan")
        rows.append({
            "line": m.line, "test": m.test, "quantity": m.quantity, "role": m.role,
            "conditions": dict(m.conditions), "condition_text": _condition_text(m.conditions),
            "measured": m.value, "measured_sigma": m.sigma, "simulated_mean": mean, "simulated_sd": sd,
            "seeds": seeds, "values": v.tolist(), "failed": summ.failed,
            "relative_error": (mean - m.value) / m.value if m.value else float("nan"), "z": z,
        })
    result = {"rows": rows, "config": str(raw.get("_source")), "preset": preset if preset is not None
              else raw.get("default_preset"), "measurements": str(measurements_path), "seeds": seeds,
              "overrides": [list(o) for o in overrides]}
    from dem.versions import software_versions

    result["versions"] = software_versions()
    _write(out, result)
    return result


def _write(out: Path, result: dict) -> None:
    import pandas as pd

    from core.figures import pyplot, save_png

    df = pd.DataFrame([{k: r[k] for k in ("line", "test", "quantity", "condition_text", "measured", "measured_sigma",
                                          "simulated_mean", "simulated_sd", "relative_error", "z", "failed")}
                       for r in result["rows"]])
    df.to_csv(out / "validation.csv", index=False)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(df))
    ax.errorbar(x - 0.1, df["measured"], yerr=2 * df["measured_sigma"], fmt="o", label="measured (2 sigma)")
    ax.errorbar(x + 0.1, df["simulated_mean"], yerr=2 * df["simulated_sd"].fillna(0), fmt="s",
                label="DEM (2 sd over seeds)")
    ax.set_xticks(x, [f"{t}\n{c}" for t, c in zip(df["test"], df["condition_text"])], fontsize=8)
    ax.set_ylabel(", ".join(sorted(set(df["quantity"]))))
    ax.legend(fontsize=8)
    ax.set_title("simulated vs measured")
    save_png(fig, out / "validation.png")
    body = "".join(
        f"<tr><td>{r['line']}</td><td>{html.escape(r['test'])}</td><td>{html.escape(r['condition_text'])}</td>"
        f"<td>{r['measured']:.4g} &plusmn; {r['measured_sigma']:.2g}</td>"
        f"<td>{r['simulated_mean']:.4g} &plusmn; {r['simulated_sd']:.2g}</td>"
        f"<td>{100 * r['relative_error']:+.1f} %</td><td>{r['z']:+.2f}</td><td>{r['failed']}</td></tr>"
        for r in result["rows"])
    page = f"""<!doctype html><html><head><meta charset="utf-8"><title>Validation</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:2em auto}}td,th{{border:1px solid #ccc;padding:.3em .6em}}
table{{border-collapse:collapse}}</style></head><body>
<h1>Simulated vs measured</h1>
<p>Config {html.escape(result['config'])}, preset {html.escape(str(result['preset']))}, seeds {result['seeds']},
measurements {html.escape(result['measurements'])}; overrides {html.escape(json.dumps(result['overrides']))}.
Relative error = (simulated - measured) / measured; z = (simulated - measured) / sqrt(sigma^2 + sd^2 / seeds).</p>
<table><tr><th>line</th><th>test</th><th>condition</th><th>measured</th><th>simulated (sd over seeds)</th>
<th>relative error</th><th>z</th><th>failed runs</th></tr>{body}</table>
<p><img src="validation.png" alt="simulated vs measured"></p>
<h2>Provenance</h2><pre>{html.escape(json.dumps(result['versions'], indent=1))}</pre></body></html>"""
    (out / "validation.html").write_text(page)
    (out / "validation.json").write_text(json.dumps(result, indent=1, default=float))
