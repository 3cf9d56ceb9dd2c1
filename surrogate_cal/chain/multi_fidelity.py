"""Calibration at a full fidelity for about the price of a cheap one (``surrogate-cal multi-fidelity``).

The study's preset (e.g. ``paper``) is the high fidelity, ``calibration.multi_fidelity.low`` (e.g.
``fast``) the low one. Per design with a target at the high preset:

1. every design point at the low preset (the design the chain would run, at the cheap fidelity);
2. ``high_points`` runs at the high preset: a nested subset of those points chosen space-filling
   (the design point nearest the centre first, then each next point the one farthest from those
   chosen: greedy maximin in coded units), each with the design point's own seed, and (with
   ``high_at_low_optimum``, the default) in place of the subset's last point one run at the low
   level's own optimum for the high preset's targets: the calibration of the cheap model, the best
   guess before any full run of where the full model's solution lies. A subset of the design
   alone need not come near it (a central composite design's corners sit at coded +-1/alpha; the
   solution may lie at a bound), and the correction is then extrapolated where it matters most;
3. a two-level co-kriging surrogate (`surrogate_cal.surrogates.multi_fidelity`:
   y_hi = rho y_lo + delta) per response, and the low level alone;
4. the search (as `run`'s) on the multi-fidelity surrogate against the high preset's targets, and
   on the low level alone against the same targets: what a calibration of the cheap model to
   the same measurements would give. Their difference per parameter is the **correction** of the
   fidelity gap, reported with the fitted rho and delta's size at the optimum;
5. the multi-fidelity optimum verified by full DEM at the high preset, noise-aware
   (surrogate_cal.chain.verification);
6. ``refine`` rounds (adaptively chosen high points): while a design's verification is not "met",
   its verification runs (full-fidelity runs at the optimum, every seed) join its high level, the
   surrogate is fitted again, the search and the verification repeat. The few high points of
   step 2 set the correction's shape; the runs at the optimum pin it where it matters.

Every run goes to the study's store (one store for both presets: the preset is part of each run's
config hash), so a rerun resumes. The report is ``multi_fidelity.html`` + ``multi_fidelity.json``.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any, Optional

import numpy as np
from pydantic import Field

from core.errors import ConfigError
from core.validation import Bool, Int, Model

from surrogate_cal.study import Study


class MultiFidelitySettings(Model):
    """``calibration.multi_fidelity``: the cheap preset and how many full-fidelity runs per design."""

    low: str = Field("fast", description="the low-fidelity preset (every design point runs at it)")
    high_points: Optional[Int] = Field(None, ge=3, description="design points re-run at the study's (high) preset; "
                                                              "null = a quarter of the design's points, at least 4")
    surrogate: dict[str, Any] = Field(default_factory=lambda: {"kind": "multi_fidelity"},
                                      description="the two-level surrogate spec (kind multi_fidelity and its settings)")
    high_at_low_optimum: Bool = Field(True, description="one of the high_points at the low level's own "
                                      "optimum for the high preset's targets instead of the subset's last")
    refine: Int = Field(0, ge=0, description="rounds that add a design's verification runs to its high level and "
                                             "search and verify again while it is not 'met' (0: none)")


def cheap_study(study: Study, low: str, key: str, fix: str) -> Study:
    """The study at the cheap preset ``low``, runs into the same store (the preset is part of each
    run's config hash); refused by ``key`` unless ``low`` is another preset of the config."""
    presets = study.raw.get("presets") or {}
    if low not in presets:
        raise ConfigError(f"{key}: {low!r} is not a preset; allowed: {', '.join(presets) or '(none)'}; "
                          "fix: name the cheap preset")
    if low == study.chosen_preset:
        raise ConfigError(f"{key}: {low!r} is also the study's preset; allowed: a cheaper preset than "
                          f"{study.chosen_preset!r}; fix: {fix}")
    return replace(study, preset=low, store_at=study.store_path)


def nested_subset(X: np.ndarray, n: int) -> list[int]:
    """Indices of n rows of the coded design X chosen space-filling: nearest the centre first,
    then repeatedly the row farthest from those chosen (maximin); among rows equally far (in a
    central composite design every corner is as far from the centre as any other) the one least
    crowded by the chosen rows (the least sum of 1 / d^2), then the first. Duplicates
    (replicates) are skipped while distinct rows remain."""
    X = np.asarray(X, float)
    _, first = np.unique(np.round(X, 9), axis=0, return_index=True)
    distinct = sorted(first.tolist())
    n = min(n, len(distinct))
    chosen = [min(distinct, key=lambda i: float(np.sum(X[i] ** 2)))]
    while len(chosen) < n:
        rest = [i for i in distinct if i not in chosen]
        d2 = ((X[rest][:, None, :] - X[chosen][None, :, :]) ** 2).sum(-1)
        far = np.round(d2.min(axis=1), 9)
        crowd = np.round((1.0 / np.maximum(d2, 1e-300)).sum(axis=1), 9)
        best = min(range(len(rest)), key=lambda k: (-far[k], crowd[k], k))
        chosen.append(rest[best])
    return chosen


def multi_fidelity_stage(study: Study, workers: int | None = None, progress=None,
                         high_points: int | None = None) -> dict:
    """Run the multi-fidelity calibration (module docstring); returns per design its runs at each
    level, rho, the two optima, the correction and the verification."""
    from surrogate_cal.chain.calibration import design_points, target_for
    from surrogate_cal.chain.pipeline import run_values, verify_stage
    from surrogate_cal.design.doe import to_coded
    from surrogate_cal.runs.sweep import Point

    cal = study.calibration
    mf = cal.multi_fidelity
    high = study.chosen_preset
    low_study = cheap_study(study, mf.low, "calibration.multi_fidelity.low",
                            "run with --preset at the full fidelity (e.g. paper)")
    sspec = dict(mf.surrogate)
    if sspec.get("kind") != "multi_fidelity":
        raise ConfigError(f"calibration.multi_fidelity.surrogate.kind: {sspec.get('kind')!r}; allowed: "
                          "multi_fidelity; fix: set kind: multi_fidelity (and its settings)")
    cfg = cal.search.model_dump()
    t0 = time.perf_counter()
    data = {}  # per design: what the fits need, and the high level growing with the refinement
    for name, spec in study.designs.items():
        target = target_for(cal, high, name)
        if target is None:
            continue
        design, points = design_points(study.raw, spec)
        X = to_coded(np.array([[p.param_dict[f] for f in spec.factors] for p in points], float), design.factors)
        y_lo, s_lo = run_values(low_study, points, workers, progress, f"{name} low ({mf.low})")
        n_hi = high_points or mf.high_points or max(4, int(np.ceil(len(points) / 4)))
        lo_ok = [i for i, v in enumerate(y_lo) if v is not None]
        if len(lo_ok) < len(spec.factors) + 2:
            raise ConfigError(f"multi-fidelity {name}: {len(lo_ok)} low runs succeeded; too few to fit; fix: see "
                              "the failed runs in the store")
        X_lo, Y_lo = X[lo_ok], np.array([y_lo[i] for i in lo_ok])
        # the cheap model calibrated alone (its data never change: searched once, reported every round)
        low_only = _low_only_search(X_lo, Y_lo, sspec, cfg, study.out, name, high, design, target)
        anchor = None
        if mf.high_at_low_optimum and low_only["solutions"]:
            best = low_only["solutions"][0]
            anchor = {"x": np.array([best["coded"][f] for f in spec.factors]), "parameters": best["parameters"]}
        pick = nested_subset(X, n_hi - (anchor is not None))
        if anchor is not None and np.min(np.abs(X[pick] - anchor["x"]).max(axis=1)) < 1e-6:
            pick, anchor = nested_subset(X, n_hi), None  # a subset point already is the optimum
        hi_pts = [Point.make(spec.experiment, points[i].param_dict, points[i].seed) for i in pick]
        X_pts = X[pick]
        if anchor is not None:
            hi_pts.append(Point.make(spec.experiment, anchor["parameters"], spec.seed))
            X_pts = np.vstack([X_pts, anchor["x"]])
        y_hi, s_hi = run_values(study, hi_pts, workers, progress, f"{name} high ({high})")
        hi_ok = [k for k, v in enumerate(y_hi) if v is not None]
        if len(hi_ok) < 3:
            raise ConfigError(f"multi-fidelity {name}: {len(hi_ok)} high runs succeeded; too few to fit; fix: see "
                              "the failed runs in the store")
        data[name] = {"spec": spec, "design": design, "target": target, "points": points, "hi_pts": hi_pts,
                      "anchor": anchor["parameters"] if anchor is not None else None,
                      "s_lo": s_lo, "s_hi": s_hi, "n_hi": len(hi_pts), "X_lo": X_lo, "y_lo": Y_lo, "low_only": low_only,
                      "X_hi": X_pts[hi_ok], "y_hi": np.array([y_hi[k] for k in hi_ok])}
    if not data:
        raise ConfigError(f"calibration.targets.{high}: no design has a target at the high preset {high!r}; "
                          "fix: give the designs targets for it")
    todo, rounds, designs = list(data), [], {}
    for r in range(mf.refine + 1):
        search = {}
        for name in todo:
            designs[name], search[name] = _fit_and_search(data[name], sspec, cfg, study.out, name, high, mf.low)
        verify = verify_stage(study, search, workers=workers, progress=progress)
        for name, rows in verify.items():
            d = data[name]
            d["verified_runs"] = d.get("verified_runs", 0) + len(rows[0]["seeds"])
            designs[name]["verification"] = rows
            designs[name]["refine_round"] = r
            designs[name]["high_runs_total"] = d["n_hi"] + d["verified_runs"]
        rounds.append({"round": r, "designs": {n: {"optimum": designs[n]["multi_fidelity_optimum"],
                                                   "decision": designs[n]["verification"][0]["decision"],
                                                   "mean": designs[n]["verification"][0]["simulated_mean"],
                                                   "seeds": len(designs[n]["verification"][0]["seeds"])}
                                               for n in todo}})
        # refine what is not met and moved (an optimum where it was: its runs are in already)
        todo = [n for n in todo if designs[n]["verification"][0]["decision"] != "met"
                and designs[n]["multi_fidelity_coded"] != data[n].get("refined_at")]
        if not todo or r == mf.refine:
            break
        for name in todo:  # the verification runs at the optimum join the high level
            d, row = data[name], designs[name]["verification"][0]
            d["refined_at"] = designs[name]["multi_fidelity_coded"]
            x = np.array([[designs[name]["multi_fidelity_coded"][f] for f in d["spec"].factors]])
            vals = np.array(row["values"], float)
            d["X_hi"] = np.vstack([d["X_hi"], np.repeat(x, len(vals), axis=0)])
            d["y_hi"] = np.concatenate([d["y_hi"], vals])
    return {"high_preset": high, "low_preset": mf.low, "designs": designs, "rounds": rounds,
            "dem_runs": {"low": sum(d["low_runs"] for d in designs.values()),
                         "high": sum(d["high_runs_total"] for d in designs.values())},
            "wall_seconds": time.perf_counter() - t0}


def _low_only_search(X_lo, y_lo, sspec: dict, cfg: dict, out, name: str, high: str, design, target) -> dict:
    """The low level alone (its GP, as the two-level surrogate fits it) searched as `run` searches
    against the high preset's target: what calibrating the cheap model to the same measurements
    gives."""
    from surrogate_cal.chain.pipeline import search_problem
    from surrogate_cal.surrogates import make_surrogate
    from surrogate_cal.surrogates.gp import GP

    settings = make_surrogate(sspec, "calibration.multi_fidelity.surrogate").settings.low
    low = GP(settings).fit(X_lo, y_lo, [f.name for f in design.factors])
    return search_problem({name: low.predict}, {name: lambda Xc: low.predict(Xc, return_std=True)[1]},
                          {name: target}, list(design.factors), cfg, out, f"mf-{name}-{high}-low_only")


def _fit_and_search(d: dict, sspec: dict, cfg: dict, out, name: str, high: str, low_preset: str) -> tuple[dict, dict]:
    """One design's two-level fit on its data ``d`` (low level, high level so far), the search on
    it (the low level's own search, ``d["low_only"]``, made once); returns (the design's record, its
    search result)."""
    from surrogate_cal.chain.pipeline import search_problem
    from surrogate_cal.surrogates import make_surrogate

    spec, design, target = d["spec"], d["design"], d["target"]
    sur = make_surrogate(sspec, "calibration.multi_fidelity.surrogate").fit_levels(
        d["X_lo"], d["y_lo"], d["X_hi"], d["y_hi"], spec.factors)
    low = sur.low_model()
    both = {"multi_fidelity": search_problem({name: sur.predict},
                                             {name: lambda Xc: sur.predict(Xc, return_std=True)[1]}, {name: target},
                                             list(design.factors), cfg, out, f"mf-{name}-{high}-multi_fidelity"),
            "low_only": d["low_only"]}
    best, cheap = both["multi_fidelity"]["solutions"][0], both["low_only"]["solutions"][0]
    x_best = np.array([[best["coded"][f] for f in spec.factors]])
    correction = {p: best["parameters"][p] - cheap["parameters"][p] for p in spec.factors}
    res = dict(both["multi_fidelity"])
    res["responses"] = {name: spec.experiment}
    res["targets"] = {name: {"value": target.value, "std": target.std, "note": target.note}}
    for sol in res["solutions"]:
        sol["predicted"] = sol["predictions"][name]
    record = {
        "experiment": spec.experiment, "factors": list(spec.factors), "low_preset": low_preset, "high_preset": high,
        "low_runs": len(d["points"]), "low_failed": d["s_lo"].failed, "high_runs": d["n_hi"],
        "high_failed": d["s_hi"].failed, "high_points": [p.param_dict for p in d["hi_pts"]],
        "high_at_low_optimum": d["anchor"],
        "high_level_runs": int(len(d["y_hi"])),
        "rho": sur.describe().get("fitted_rho"), "surrogate": sur.describe(),
        "multi_fidelity_optimum": best["parameters"], "multi_fidelity_coded": best["coded"],
        "low_only_optimum": cheap["parameters"], "correction": correction,
        "correction_relative": {p: correction[p] / (f.high - f.low) for p, f in zip(spec.factors, design.factors)},
        "response_correction_at_optimum": float(sur.correction(x_best)[0]),
        "predicted_high_at_optimum": float(sur.predict(x_best)[0]),
        "predicted_low_at_optimum": float(low.predict(x_best)[0]),
        "identifiability": res["identifiability"], "low_only_identifiability": both["low_only"]["identifiability"],
    }
    return record, res


def _rho_text(rho) -> str:
    if isinstance(rho, dict):  # rho: linear
        return f"{rho['rho0']:.4g} + [{', '.join(f'{v:.3g}' for v in rho['rho1'])}] . x"
    return "n/a" if rho is None else f"{rho:.4g}"


def write_multi_fidelity_report(out, res: dict, provenance: dict):
    """multi_fidelity.html + .json + one PNG per design: the two optima per parameter, coded."""
    import json
    from pathlib import Path

    import pandas as pd

    from core.figures import pyplot, save_png
    from surrogate_cal.report.html_parts import esc, named_values, page_head, provenance_section, table

    out = Path(out)
    plt = pyplot()
    parts = [f"<h1>Multi-fidelity calibration: {esc(res['high_preset'])} from {esc(res['low_preset'])}</h1>",
             f"<p>DEM runs: {res['dem_runs']['low']} at {esc(res['low_preset'])}, {res['dem_runs']['high']} at "
             f"{esc(res['high_preset'])} (verification included).</p>"]
    for name, d in res["designs"].items():
        rows = pd.DataFrame({"low only (the cheap model calibrated)": d["low_only_optimum"],
                             "multi-fidelity": d["multi_fidelity_optimum"], "correction": d["correction"],
                             "correction / range": d["correction_relative"]})
        rows.index.name = "parameter"
        fig, ax = plt.subplots(figsize=(6.5, 3.2), dpi=110)
        ks = list(d["factors"])
        ax.barh(np.arange(len(ks)), [d["correction_relative"][k] for k in ks], color="tab:blue")
        ax.set_yticks(np.arange(len(ks)), ks, fontsize=8)
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel("multi-fidelity optimum - low-only optimum\n(fraction of the parameter's range)")
        ax.set_title(f"{name}: rho = {_rho_text(d['rho'])}", fontsize=9)
        png = save_png(fig, out / f"multi_fidelity_{name}.png")
        v = pd.DataFrame([{"response": r["response"], "mean": r["simulated_mean"], "interval": r["interval"],
                           "target": r["target"], "band": r["band"], "decision": r["decision"],
                           "seeds": len(r["seeds"])} for r in d["verification"]]).set_index("response")
        anchor = d.get("high_at_low_optimum")
        anchor_text = (f"{d['high_runs'] - 1} design points and one at the cheap model's own optimum, "
                       f"{esc(named_values(anchor))}" if anchor else "design points")
        parts.append(
            f"<h2>{esc(name)} ({esc(d['experiment'])})</h2>"
            f"<p>{d['low_runs']} runs at {esc(d['low_preset'])}, {d['high_runs']} at {esc(d['high_preset'])} "
            f"({anchor_text}; + verification). Fitted rho = {esc(_rho_text(d['rho']))}; at the optimum the model "
            f"predicts {d['predicted_high_at_optimum']:.4g} at {esc(d['high_preset'])} against "
            f"{d['predicted_low_at_optimum']:.4g} at {esc(d['low_preset'])} (correction "
            f"{d['response_correction_at_optimum']:+.4g}).</p>"
            f"<img src='{Path(png).name}' alt='the correction of each parameter'>{table(rows)}"
            f"<h3>Verified at {esc(d['high_preset'])}</h3>{table(v)}"
            f"<p>High-fidelity points: {esc('; '.join(named_values(p) for p in d['high_points']))}</p>")
    if len(res.get("rounds") or []) > 1:
        rr = pd.DataFrame([{"round": r["round"], "design": n, "optimum": named_values(v["optimum"]),
                            "verified mean": v["mean"], "seeds": v["seeds"], "decision": v["decision"]}
                           for r in res["rounds"] for n, v in r["designs"].items()]).set_index("round")
        parts.append("<h2>Refinement rounds</h2><p>A design not met gets its verification runs (full-fidelity runs "
                     "at the optimum) in its high level; the surrogate is fitted again, searched and verified.</p>"
                     + table(rr))
    path = out / "multi_fidelity.html"
    path.write_text(page_head("surrogate-cal: multi-fidelity calibration") + "".join(parts)
                    + provenance_section(provenance) + "</body></html>", encoding="utf-8")
    (out / "multi_fidelity.json").write_text(json.dumps({**res, "provenance": provenance}, indent=1, default=float),
                                             encoding="utf-8")
    return path
