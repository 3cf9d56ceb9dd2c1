"""Report of the model-vs-measurement loop (``diagnose``, ``run --measurements``): model.html.

Sections: the verdict in words; failure signs; measured vs model per row (bands, z, role) with a
plot of z against each condition; the candidate effects ranked; parameters with 95 % intervals
(an added effect's strength among them); the error per model version (chi2 per dof and per-test
rms z) as a plot; provenance.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from surrogate_cal.report.html_parts import page_head, provenance_section
from surrogate_cal.report.calibration_report import _table

if TYPE_CHECKING:
    from surrogate_cal.loop.results import Diagnosis, ModelFit


def _esc(x) -> str:
    return html.escape(str(x))


def _corner(fit: "ModelFit", out: Path) -> Path | None:
    """Corner plot of the posterior samples: histograms on the diagonal, pair scatter below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    A = fit.posterior_samples
    if A is None or not len(A):
        return None
    names = list(fit.posterior["parameters"])
    k = len(names)
    best = [fit.parameters[n] for n in names]
    fig, axes = plt.subplots(k, k, figsize=(2.3 * k + 0.5, 2.3 * k + 0.5), squeeze=False)
    for i in range(k):
        for j in range(k):
            ax = axes[i, j]
            if j > i:
                ax.axis("off")
                continue
            if i == j:
                ax.hist(A[:, i], bins=40, color="#4c72b0")
                ax.axvline(best[i], color="k", lw=1)
            else:
                ax.plot(A[:, j], A[:, i], ",", alpha=0.3, color="#4c72b0")
                ax.plot(best[j], best[i], "ko", ms=4)
            if i == k - 1:
                ax.set_xlabel(names[j], fontsize=8)
            if j == 0 and i > 0:
                ax.set_ylabel(names[i], fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    path = out / "model_posterior.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _strength_text(strength: dict) -> str:
    """An effect's screened strength in words: 'switched on', or 'name = value' per parameter."""
    if "switch" in strength:
        return "switched on"
    from experiments.config import parameter_unit

    return "; ".join(f"{k} = {v:.3g} {parameter_unit(k)}".rstrip() for k, v in strength.items())


def _rows_frame(fit: "ModelFit") -> pd.DataFrame:
    recs = []
    for r in fit.rows:
        cond = "; ".join(f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else f"{k.split('.')[-1]}={v}"
                         for k, v in r["conditions"].items())
        recs.append({"line": r["line"], "test": r["test"], "conditions": cond, "role": r["role"],
                     "measured": r["measured"], "sigma": r["sigma"], "model": r["model"], "model_band": r["model_band"],
                     "residual": r["residual"], "z": r["z"]})
        if any(x.get("censored_runs") for x in fit.rows):  # runs at the solution that gave only a bound
            recs[-1]["censored runs"] = r.get("censored_runs", 0)
    return pd.DataFrame(recs).set_index("line")


def _plots(fit: "ModelFit", versions: list[dict], effects: list[dict] | None, out: Path) -> list[tuple[str, str]]:
    from core.figures import pyplot, save_png

    plt = pyplot()
    files = []
    rows = fit.rows
    tests = sorted({r["test"] for r in rows})
    keys = {t: sorted({k for r in rows if r["test"] == t for k, v in r["conditions"].items()
                       if isinstance(v, (int, float))}) for t in tests}
    panels = [(t, k) for t in tests for k in keys[t]] or [(t, None) for t in tests]
    fig, axes = plt.subplots(1, len(panels), figsize=(4 * len(panels), 3.4), dpi=110, squeeze=False)
    for ax, (t, k) in zip(axes[0], panels):
        sub = [r for r in rows if r["test"] == t]
        for role, mk in (("calibrate", "o"), ("validate", "^")):
            pts = [r for r in sub if r["role"] == role]
            if not pts:
                continue
            x = [r["conditions"].get(k, np.nan) if k else i for i, r in enumerate(pts)]
            ax.plot(x, [r["z"] for r in pts], mk, label=role)
        ax.axhspan(-2, 2, color="0.9")
        ax.axhline(0, color="k", lw=0.8)
        ax.set_xlabel(k.split(".")[-1] if k else "row")
        ax.set_ylabel("z = (model - measured) / sigma")
        ax.set_title(t, fontsize=10)
        ax.legend(fontsize=7)
    fig.tight_layout()
    files.append((str(save_png(fig, out / "model_residuals.png")), "standardised residuals against each condition"))
    if len(versions) >= 1:
        fig, ax = plt.subplots(figsize=(1.6 + 1.3 * len(versions), 3.4), dpi=110)
        labels = ["+".join(v["effects"]) or "friction only" for v in versions]
        vals = [v.get("chi2_per_dof") or np.nan for v in versions]
        ax.bar(range(len(versions)), vals, color="tab:blue")
        ax.axhline(1, color="k", ls="--", lw=0.8)
        ax.set_xticks(range(len(versions)))
        ax.set_xticklabels(labels, fontsize=8, rotation=15)
        ax.set_ylabel("chi-square per dof")
        ax.set_yscale("log")
        ax.set_title("error per model version", fontsize=10)
        fig.tight_layout()
        files.append((str(save_png(fig, out / "model_versions.png")), "the error per model version"))
    if effects:
        fig, ax = plt.subplots(figsize=(1.5 + 1.2 * len(effects), 3.2), dpi=110)
        ax.bar([e["name"] for e in effects], [max(e["score"], 0) for e in effects], color="tab:orange")
        ax.set_ylabel("chi-square it can remove")
        ax.set_title("candidate effects", fontsize=10)
        fig.tight_layout()
        files.append((str(save_png(fig, out / "model_effects.png")), "candidate effects ranked"))
    return files


def _steps_frame(steps) -> pd.DataFrame:
    rows = []
    for k, s in enumerate(steps, 1):
        best = s["ranked"][0] if s["ranked"] else None
        conf = {c["name"]: c for c in s["confirmed"]}
        rows.append({"step": k, "model": "+".join(s["model"].effects) or "friction only",
                     "chi2/dof": s["model"].chi2_per_dof, "p": s["model"].p_value,
                     "best candidate": best["name"] if best else "", "z": best["z"] if best else np.nan,
                     "dAIC": best["delta_aic"] if best else np.nan,
                     "refits (chi2/dof)": "; ".join(f"{n} {c['chi2_per_dof']:.2f}" for n, c in conf.items()),
                     "added": s["added"] or "", "then": s["stop"] or "next step"})
    return pd.DataFrame(rows).set_index("step")


def write_loop_report(out, fit: "ModelFit", versions: list[dict], provenance: dict,
                      diagnosis: "Diagnosis | None" = None) -> Path:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = _rows_frame(fit)
    rows.to_csv(out / "model_rows.csv")
    parts = [page_head("surrogate-cal: model vs measurement"),
             "<h1>Model vs measurement</h1>",
             f"<p>Model version: {_esc('+'.join(fit.effects) or 'friction only')}; "
             f"{fit.n_calibrate} calibration rows, {fit.n_parameters} parameters "
             f"({fit.effective_parameters} the data can tell apart); {fit.dem_runs} DEM runs.</p>"]
    if diagnosis is not None:
        parts.append("<h2>Verdict</h2>" + "".join(f"<p><b>{_esc(t)}</b></p>" for t in diagnosis.verdict["text"]))
    notes = list(fit.warnings)
    if diagnosis is not None:
        from surrogate_cal.loop.diagnose import effect_warnings

        notes += effect_warnings(diagnosis.effects)
    if notes:
        parts.append("<h2>Warnings</h2><ul>" + "".join(f"<li>{_esc(t)}</li>" for t in notes) + "</ul>")
    signs = diagnosis.failure_signs if diagnosis is not None else None
    if signs is None:
        from surrogate_cal.loop.discrepancy import failure_signs

        signs = failure_signs(fit)
    items = [signs["overall"]] + signs["outliers"] + [t["text"] for t in signs["trends"]] + signs["unreachable"] \
        + signs.get("at_bound", []) + signs["incompatible"]
    parts.append("<h2>Where the model fails</h2><ul>" + "".join(f"<li>{_esc(t)}</li>" for t in items) + "</ul>")
    parts.append("<h2>Measured vs model</h2>" + _table(rows))
    parts.append("<p>model = mean of the DEM runs at the solution (verification seeds); model_band = their "
                 "standard error with the surrogate's uncertainty; z uses sigma and the band together.</p>")
    effects = diagnosis.effects if diagnosis is not None else None
    for png, cap in _plots(fit, versions, effects, out):
        parts.append(f"<figure><img src='{Path(png).name}'>"
                     f"<figcaption>{_esc(cap)}</figcaption></figure>")
    if effects:
        tidy = lambda x: 0.0 if abs(x) < 1e-9 else x  # noqa: E731 - NNLS round-off, shown as what it is: nothing
        ef = pd.DataFrame([{"effect": e["name"], "chi2_removed": tidy(e["score"]), "share_%": tidy(100 * e["fraction"]),
                            "z": tidy(e["z"]), "dAIC": tidy(e["delta_aic"]), "strength": _strength_text(e["strength"]),
                            "refit chi2/dof": e.get("confirmed_chi2_per_dof", np.nan),
                            "signature": e["signature_text"]} for e in effects]).set_index("effect")
        ef.to_csv(out / "model_effects.csv")
        parts.append("<h2>Candidate effects</h2>" + _table(ef))
    iv = pd.DataFrame(fit.intervals).T[["value", "low95", "high95", "identified"]]
    iv.index.name = "parameter"
    if fit.posterior:
        post = pd.DataFrame(fit.posterior["parameters"]).T[["mean", "median", "low95", "high95", "identified"]]
        post.columns = [f"posterior {c}" for c in post.columns]
        iv = iv.rename(columns={c: f"linearised {c}" for c in ("low95", "high95", "identified")}).join(post)
        corner = _corner(fit, out)
        parts.append("<h2>Parameters: the posterior on the surrogates (95 % credible intervals) and the "
                     "linearised intervals</h2>" + _table(iv)
                     + (f"<figure><img src='{corner.name}'><figcaption>Posterior of the parameters (MCMC on the "
                        "surrogates, flat prior on the ranges): marginals and pairs; the dot is the fit's "
                        "solution.</figcaption></figure>" if corner else ""))
    else:
        parts.append("<h2>Parameters (95 % intervals, linearised)</h2>" + _table(iv))
    if diagnosis is not None and any(s["added"] for s in diagnosis.steps):
        parts.append("<h2>Model building (forward selection)</h2>" + _table(_steps_frame(diagnosis.steps))
                     + "<p>Each step ranks the candidates not yet in the model at its solution and refits the "
                       "best; an effect is kept when its evidence is z >= 3 and its refit lowers the AIC, and the "
                       "next step starts from that refit until the model fits.</p>")
    if diagnosis is not None:
        for c in [c for s in diagnosis.steps[1:] for c in s["confirmed"]] + list(diagnosis.confirmed):
            ci = pd.DataFrame(c["intervals"]).T[["value", "low95", "high95"]]
            ci.columns = ["value", "linearised low95", "linearised high95"]
            if c.get("posterior"):
                ci = ci.join(pd.DataFrame(c["posterior"]).T[["median", "low95", "high95"]].add_prefix("posterior "))
            ci.index.name = "parameter"
            parts.append(f"<h3>With {_esc(c['name'])} added: chi-square per dof {c['chi2_per_dof']:.2f}</h3>" + _table(ci))
    if versions:
        vf = pd.DataFrame([{"version": "+".join(v["effects"]) or "friction only", "chi2_per_dof": v.get("chi2_per_dof"),
                            **{f"rms z {t}": d.get("rms_z") for t, d in v.get("per_test", {}).items()},
                            "created": v["created"]} for v in versions]).set_index("version")
        parts.append("<h2>Model versions against these measurements</h2>" + _table(vf))
    parts.append(provenance_section(provenance) + "</body></html>")
    path = out / "model.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
