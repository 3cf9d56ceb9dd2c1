"""The calibration report: an HTML page with PNG plots and CSV tables (written by `write_report`)."""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np
import pandas as pd

from surrogate_cal.report.html_parts import page_head, provenance_section, table


_table = table  # the shared table of html_parts (other reports import it from here)


def _contour(plt, save_png, name, fit, design, i, j, at, target, out: Path) -> str:
    """Response surface over factors i, j (coded -1..1 = their ranges), the others held at ``at``
    (coded); the target value as a red line with its band dashed, the solution as a star."""
    from surrogate_cal.surrogates.rsm import LETTERS

    g = np.linspace(-1, 1, 61)
    A, B = np.meshgrid(g, g)
    X = np.tile(np.asarray(at, float), (A.size, 1))
    X[:, i], X[:, j] = A.ravel(), B.ravel()
    Z = fit.predict(X).reshape(A.shape)
    fi, fj = design.factors[i], design.factors[j]
    ai = fi.center + A * fi.half_range
    bj = fj.center + B * fj.half_range
    fig, ax = plt.subplots(figsize=(5.5, 4.5), dpi=110)
    cs = ax.contourf(ai, bj, Z, levels=15, cmap="viridis")
    ax.contour(ai, bj, Z, levels=15, colors="k", linewidths=0.4)
    fig.colorbar(cs, ax=ax, label=name)
    if target is not None and Z.min() <= target["value"] <= Z.max():
        ax.contour(ai, bj, Z, levels=[target["value"]], colors="r", linewidths=1.6)
        band = [v for v in (target["value"] - target["std"], target["value"] + target["std"])
                if Z.min() < v < Z.max()]
        if band:
            ax.contour(ai, bj, Z, levels=sorted(band), colors="r", linewidths=0.8, linestyles="--")
    if target is not None:
        ax.plot(fi.center + at[i] * fi.half_range, fj.center + at[j] * fj.half_range, "r*", ms=12)
    ax.set_xlabel(f"{LETTERS[i]}: {fi.name}")
    ax.set_ylabel(f"{LETTERS[j]}: {fj.name}")
    held = ", ".join(f"{LETTERS[m]} = {design.factors[m].center + at[m] * design.factors[m].half_range:.3g}"
                     for m in range(len(at)) if m not in (i, j))
    ax.set_title(f"{name}" + (f" ({held})" if held else ""), fontsize=9)
    return str(save_png(fig, out / f"{name}_contour_{LETTERS[i]}{LETTERS[j]}.png"))


def _plots(name: str, fit, design, out: Path, solution: dict | None = None,
           target: dict | None = None) -> list[tuple[str, str]]:
    """(file, caption) pairs: predicted vs actual and a contour plot per significant factor pair,
    the other factors held at the best solution (or at their centres without one)."""
    from core.figures import pyplot, save_png

    from surrogate_cal.design.doe import to_coded

    plt = pyplot()
    files = []
    if solution is not None:
        at = to_coded([solution[f.name] for f in design.factors], design.factors).ravel()
    else:
        at = np.zeros(len(design.factors))
    # predicted vs actual
    fig, ax = plt.subplots(figsize=(4.5, 4.5), dpi=110)
    yhat = fit.predict(fit.X)
    ax.plot(fit.y, yhat, "o")
    lo, hi = min(fit.y.min(), yhat.min()), max(fit.y.max(), yhat.max())
    ax.plot([lo, hi], [lo, hi], "k--", lw=1)
    ax.set_xlabel("DEM (actual)")
    ax.set_ylabel("response surface (predicted)")
    ax.set_title(f"{name}: predicted vs actual")
    files.append((str(save_png(fig, out / f"{name}_pred_vs_actual.png")), "predicted vs actual"))
    for i, j, reason in fit.significant_pairs():
        files.append((_contour(plt, save_png, name, fit, design, i, j, at, target if solution else None, out),
                      reason))
    return files


def _search_section(name: str, s: dict | None, vrows: list | None, out: Path, surrogate) -> list[str]:
    """Solutions (Table 8), identifiability and verification (Table 9) of one search result."""
    parts = []
    if s is not None:
        on = f" on the {surrogate.kind} surrogate" if surrogate is not None else ""
        sol = pd.DataFrame([{**x["parameters"], **{f"predicted {k}": v for k, v in x["predictions"].items()},
                             "misfit_chi2": x["misfit_chi2"], "warnings": "; ".join(x["warnings"])}
                            for x in s["solutions"]])
        sol.index = pd.RangeIndex(1, len(sol) + 1, name="rank")
        sol.to_csv(out / f"solutions_{name}.csv")
        tg = ", ".join(f"{k} {t['value']:g} ± {t['std']:g}" for k, t in s["targets"].items())
        parts.append(f"<h3>Solutions{html.escape(on)} (targets: {html.escape(tg)})</h3>{_table(sol)}")
        ident = pd.DataFrame(s["identifiability"]).T
        ident.index.name = "parameter"
        parts.append(f"<h3>Can the data decide?</h3>{_table(ident)}")
    if vrows:
        v = pd.DataFrame([{"rank": r["rank"], "response": r["response"], "simulated_mean": r["simulated_mean"],
                           "simulated_sd": r["simulated_sd"],
                           "interval": _interval(r.get("interval")), "target": r["target"],
                           "band": _interval(r.get("band")), "decision": r.get("decision", ""),
                           "relative_error_%": 100 * r["relative_error"], "n_seeds": len(r["seeds"]),
                           "seeds": r["seeds"]} for r in vrows]).set_index("rank")
        v.to_csv(out / f"verification_{name}.csv")
        conf = next((r["confidence"] for r in vrows if r.get("confidence") is not None), None)
        words = [f"solution {r['rank']}: {r['verdict']}" + (" (at the cap of seeds: undecided)" if r.get("capped") else "")
                 for r in {r["rank"]: r for r in vrows}.values() if r.get("verdict")]
        note = (f"<p>Each target is met when the DEM mean lies in its band (target ± band_sd x its std); the "
                f"interval is the mean's one-sided {100 * conf:.2f} % bounds, seeds added until it decides "
                f"({html.escape('; '.join(words))}).</p>") if conf is not None else ""
        parts.append(f"<h3>Verification by full DEM</h3>{note}{_table(v)}")
    return parts


def _interval(pair) -> str:
    return "" if not pair else f"[{pair[0]:.4g}, {pair[1]:.4g}]"


def write_report(out: Path, fits: dict, search: dict, verify: dict, provenance: dict) -> Path:
    out = Path(out)
    parts = [page_head("surrogate-cal calibration"), "<h1>Calibration report</h1>"]
    targets = provenance.get("targets") or {}
    if targets:
        t = pd.DataFrame(targets).T.reindex(columns=["value", "std", "note"])
        t.index.name = "target"
        parts.append(f"<h2>Targets (preset {html.escape(str(provenance.get('preset')))})</h2>{_table(t)}")
    for name, f in fits.items():
        fit, design = f["fit"], f["design"]
        parts.append(f"<h2>{html.escape(name)}: design and responses</h2>")
        rows = pd.DataFrame([{**r["params"], "seed": r["seed"], "value": r["value"],
                             "dem_seconds": r.get("wall_seconds")} for r in f["rows"]])
        rows.index = pd.RangeIndex(1, len(rows) + 1, name="run")
        rows.to_csv(out / f"design_{name}.csv")
        parts.append(_table(rows))
        for w in f["warnings"]:
            parts.append(f"<p>warning: {html.escape(w)}</p>")
        parts.append(f"<h3>ANOVA (quadratic model, coded units)</h3>{_table(fit.anova)}")
        parts.append("<p>" + ", ".join(f"{k} = {v:.4g}" for k, v in fit.stats.items()) + "</p>")
        parts.append(f"<h3>Coefficients</h3>{_table(fit.coefficients)}")
        low = [x.low for x in design.factors]
        high = [x.high for x in design.factors]
        parts.append(f"<h3>Equations</h3><pre>{html.escape(fit.equation_coded(name))}\n"
                     f"{html.escape(fit.equation_actual(low, high, name))}</pre>")
        s = search.get(name)
        best = s["solutions"][0]["parameters"] if s and s["solutions"] else None
        for png, caption in _plots(name, fit, design, out, best, s["target"] if s else None):
            parts.append(f"<figure><img src='{Path(png).name}' alt='{html.escape(caption)}'>"
                         f"<figcaption>{html.escape(caption)}</figcaption></figure>")
        parts.append("<p>Contours: red = target, dashed = ± its uncertainty, star = best solution; "
                     "factors not plotted held at the best solution.</p>")
        parts += _search_section(name, search.get(name), verify.get(name), out, f.get("surrogate"))
    if "joint" in search:
        parts.append("<h2>Joint search: every target at once</h2>")
        parts += _search_section("joint", search["joint"], verify.get("joint"), out, None)
    parts.append(provenance_section(provenance))
    parts.append("</body></html>")
    path = out / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
