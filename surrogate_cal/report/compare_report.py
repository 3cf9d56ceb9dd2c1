"""The surrogate comparison report (``surrogate-cal compare``): HTML with PNG plots and CSV tables."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd

from surrogate_cal.report.html_parts import page_head, provenance_section
from surrogate_cal.report.calibration_report import _table


def metrics_frame(result: dict) -> pd.DataFrame:
    """One row per surrogate and response with the headline errors."""
    recs = []
    for r in result["rows"]:
        rec = {"response": r["response"], "surrogate": r["surrogate"], "kind": r["kind"],
               "loo_rmse": r["loo"]["rmse"], "loo_q2": r["loo"]["q2"], "loo_max": r["loo"]["max_error"],
               "loo_cover95": r["loo"].get("coverage95"),
               "kfold_rmse": r["kfold"]["rmse"], "kfold_q2": r["kfold"]["q2"]}
        h = r.get("held_out")
        rec.update({"held_out_rmse": h["rmse"] if h else np.nan, "held_out_q2": h["q2"] if h else np.nan,
                    "held_out_max": h["max_error"] if h else np.nan,
                    "held_out_cover95": h.get("coverage95", np.nan) if h else np.nan})
        o, v = r.get("optimum"), r.get("verification")
        rec["optimum_predicted"] = o["predicted"] if o else np.nan
        rec["verified"] = v["simulated_mean"] if v else np.nan
        rec["verified_error_%"] = 100 * v["relative_error"] if v else np.nan
        recs.append(rec)
    return pd.DataFrame(recs)


def verdicts(result: dict) -> list[str]:
    """Plain-language findings: best predictor per response (held-out if available, else LOO),
    whether the difference is larger than the DEM's own scatter, and sensitivity orders."""
    out = []
    df = metrics_frame(result)
    for name, d in result["designs"].items():
        sub = df[df.response == name]
        if sub.empty:
            continue
        col = "held_out_rmse" if sub["held_out_rmse"].notna().all() else "loo_rmse"
        ranked = sub.sort_values(col)
        best, worst = ranked.iloc[0], ranked.iloc[-1]
        what = "held-out runs" if col == "held_out_rmse" else "leave-one-out"
        noise = [r.get("describe", {}).get("fitted_noise_sd") for r in result["rows"]
                 if r["response"] == name and r["kind"] == "gp"]
        noise = next((x for x in noise if x is not None), None)
        text = (f"{name}: best predictor on {what}: {best.surrogate} (RMSE {best[col]:.3g}; worst "
                f"{worst.surrogate} {worst[col]:.3g}).")
        if noise is not None:
            if worst[col] - best[col] < noise:
                text += (f" The spread between surrogates is below the DEM's run-to-run scatter "
                         f"(GP noise sd {noise:.3g}): the data cannot tell them apart.")
            if best[col] <= 1.2 * noise:
                text += " The best one predicts as well as the DEM repeats itself."
        out.append(text)
        orders = {r["surrogate"]: r["sobol_order"] for r in result["rows"] if r["response"] == name}
        distinct = {tuple(o) for o in orders.values()}
        line = f"{name}: importance (total Sobol) " + "; ".join(f"{s}: {' > '.join(o)}" for s, o in orders.items())
        line += f"; ANOVA: {' > '.join(d['anova_order'])}"
        if d.get("reference_order"):
            ref = d["reference_order"]
            agree = [s for s, o in orders.items() if [f for f in o if f in ref] == ref]
            line += (f"; reference: {' > '.join(ref)} (agrees: {', '.join(agree) or 'none'})")
        if len(distinct) > 1:
            line += ". The surrogates disagree on the order: the small indices are not resolved by these runs."
        out.append(line)
    return out


def _plots(result: dict, out: Path) -> list[tuple[str, str]]:
    from core.figures import pyplot, save_png

    plt = pyplot()
    files = []
    names = list(result["designs"])
    surs = list(dict.fromkeys(r["surrogate"] for r in result["rows"]))
    for name in names:
        d = result["designs"][name]
        rows = [r for r in result["rows"] if r["response"] == name]
        fig, axes = plt.subplots(1, len(rows), figsize=(3.6 * len(rows), 3.6), dpi=110, squeeze=False)
        y = np.array(d["y"])
        yv = np.array(d["y_held_out"]) if d.get("y_held_out") else None
        for ax, r in zip(axes[0], rows):
            lp = r["loo_predictions"]
            ax.errorbar(y, lp["mean"], yerr=_bar95(lp["sd"]), fmt="o", ms=4, alpha=0.8, label="leave-one-out")
            if yv is not None and "held_out_predictions" in r:
                hp = r["held_out_predictions"]
                ax.errorbar(yv, hp["mean"], yerr=_bar95(hp["sd"]), fmt="^", ms=5, alpha=0.8, label="held-out")
            allv = np.concatenate([y, lp["mean"]] + ([yv] if yv is not None else []))
            lo, hi = float(allv.min()), float(allv.max())
            ax.plot([lo, hi], [lo, hi], "k--", lw=1)
            ax.set_title(f"{r['surrogate']}", fontsize=10)
            ax.set_xlabel(f"DEM {name}")
        axes[0][0].set_ylabel("surrogate (95 % bars)")
        axes[0][0].legend(fontsize=7)
        fig.tight_layout()
        files.append((str(save_png(fig, out / f"compare_parity_{name}.png")), f"{name}: predicted vs DEM"))
        # Sobol bars
        fac = d["factors"]
        fig, ax = plt.subplots(figsize=(1.2 + 1.4 * len(fac), 3.4), dpi=110)
        w = 0.8 / max(1, len(rows))
        for j, r in enumerate(rows):
            ax.bar(np.arange(len(fac)) + j * w, [r["sobol"]["total"][f] for f in fac], w, label=f"{r['surrogate']} total")
            ax.bar(np.arange(len(fac)) + j * w, [r["sobol"]["first"][f] for f in fac], w * 0.5, color="k", alpha=0.35)
        ax.set_xticks(np.arange(len(fac)) + 0.4 - w / 2)
        ax.set_xticklabels([f.split(".")[-1] for f in fac], fontsize=8)
        ax.set_ylabel("Sobol index (bar: total, dark: first)")
        ax.set_title(name, fontsize=10)
        ax.legend(fontsize=7)
        fig.tight_layout()
        files.append((str(save_png(fig, out / f"compare_sobol_{name}.png")), f"{name}: Sobol indices"))
    # LOO / held-out RMSE bars
    df = metrics_frame(result)
    fig, ax = plt.subplots(figsize=(1.5 + 1.6 * len(names), 3.4), dpi=110)
    w = 0.8 / max(1, len(surs))
    for j, s in enumerate(surs):
        sub = df[df.surrogate == s].set_index("response").reindex(names)
        ax.bar(np.arange(len(names)) + j * w, sub["loo_rmse"], w, label=f"{s} LOO")
        if sub["held_out_rmse"].notna().any():
            ax.plot(np.arange(len(names)) + j * w, sub["held_out_rmse"], "kv", ms=6)
    ax.set_xticks(np.arange(len(names)) + 0.4 - w / 2)
    ax.set_xticklabels(names)
    ax.set_ylabel("RMSE (bars LOO, triangles held-out)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    files.append((str(save_png(fig, out / "compare_errors.png")), "prediction errors"))
    return files


def _bar95(sd):
    return 1.959963984540054 * np.asarray(sd, float)


def write_compare_report(out: Path, result: dict, provenance: dict) -> Path:
    out = Path(out)
    df = metrics_frame(result)
    df.to_csv(out / "compare_metrics.csv", index=False)
    parts = [page_head("surrogate-cal: surrogate comparison"),
             f"<h1>Surrogate comparison (preset {html.escape(str(result['preset']))})</h1>"]
    parts.append("<h2>Findings</h2><ul>" + "".join(f"<li>{html.escape(v)}</li>" for v in verdicts(result)) + "</ul>")
    parts.append("<h2>Errors per surrogate and response</h2>" + _table(df.set_index("response")))
    parts.append("<p>LOO and k-fold: replicates of a point are left out together. cover95: fraction of DEM "
                 "values inside the 95 % predictive interval (should be near 0.95). Q2 = 1 - PRESS / SS.</p>")
    for png, caption in _plots(result, out):
        parts.append(f"<figure><img src='{Path(png).name}' alt='{html.escape(caption)}'>"
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    opt = []
    for r in result["rows"]:
        if "optimum" in r:
            opt.append({"response": r["response"], "surrogate": r["surrogate"], **r["optimum"]["parameters"],
                        "predicted": r["optimum"]["predicted"],
                        "verified": r.get("verification", {}).get("simulated_mean", np.nan),
                        "verified_sd": r.get("verification", {}).get("simulated_sd", np.nan),
                        "seeds": len(r.get("verification", {}).get("seeds", [])),
                        "decision": r.get("verification", {}).get("decision", ""),
                        "error_%": 100 * r.get("verification", {}).get("relative_error", np.nan),
                        "warnings": "; ".join(r["optimum"]["warnings"])})
    if opt:
        o = pd.DataFrame(opt)
        o.to_csv(out / "compare_optima.csv", index=False)
        parts.append("<h2>Each surrogate's optimum and its DEM verification</h2>" + _table(o.set_index("response")))
    for name, d in result["designs"].items():
        for w in d["warnings"]:
            parts.append(f"<p>warning: {html.escape(w)}</p>")
    parts.append(provenance_section(provenance))
    parts.append("</body></html>")
    path = out / "compare.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
