"""Which physical effect is missing? (``surrogate-cal diagnose``)

Starting from a calibrated model version (`model_fit.fit_model`):

1. **Signature** of each candidate effect: full DEM at the solution with the effect switched on
   at a probe strength (``model.probe_fraction`` of its range above its off value), every
   condition set, minus runs at the solution with the same seeds (common random numbers: the
   seed noise largely cancels in the difference). Those seeds (``model.signature_seeds``) are not
   the verification seeds whose runs define the residuals: a shared baseline would put the same
   noise into the signature and the residual and bias z upward. Standardised per measurement:
   g = (probe - baseline) / sigma_total.
2. **What the current parameters can absorb**: the Jacobian of the standardised model with respect
   to the current parameters, J (from the surrogates). Residuals r = (measured - model) / sigma
   and signatures are projected onto the complement of J's column space: r_perp, g_perp.
3. **Score**: the chi-square the effect can remove beyond what the parameters absorb, at a
   non-negative strength t (an effect is switched on, never below off): t = max(0, g.r / g.g),
   dchi2 = 2 t g.r - t^2 g.g (NNLS for an effect with several parameters); with an Akaike-type
   criterion dAIC = -dchi2 + 2 q (q = its parameter count). z = g.r / |g| is the projection's
   significance (N(0, 1) when nothing is missing, the signature's noise being independent of the
   residual's).
4. **Confirm**: the best ``model.confirm_top`` candidates with dAIC < -2 are added and the model refitted (full
   design and DEM verification); the version with the lower AIC (chi2 + 2 parameters) wins.
5. **Words**: the winner, the share of the misfit it explains, the tests and conditions that carry
   the pattern; "no candidate effect is needed" when the fit is already consistent (p >= 0.01)
   and no candidate removes a significant share (z < 3); "the data cannot decide" when the fit is
   consistent and a candidate lowers the AIC, screened and refitted, but its z stays below 3; when two candidates' signatures are
   nearly parallel (cosine > 0.9) the data cannot tell them apart, and the report says which
   measured conditions separate them best and what each effect's signature predicts elsewhere.
"""

from __future__ import annotations

import copy

import numpy as np
from scipy.optimize import nnls

from .model_fit import _points, fit_model, public

Z_NEEDED = 3.0
PARALLEL = 0.9


def _orth_complement(J: np.ndarray, v: np.ndarray, rel_tol: float = 1e-6) -> np.ndarray:
    if J.size == 0:
        return v
    U, s, _ = np.linalg.svd(J, full_matrices=False)
    U = U[:, s > rel_tol * (s.max() if s.size else 1.0)]
    return v - U @ (U.T @ v)


def signature_column(P: np.ndarray, B: np.ndarray, row_set, total_sigma) -> np.ndarray:
    """One standardised signature from runs at the probe ``P`` and at the solution ``B`` (condition
    sets x seeds, the same seeds in both: common random numbers): per row, the mean difference of
    its set over the row's total sigma."""
    diff = np.nanmean(P - B, axis=1)
    return np.array([diff[j] / s for j, s in zip(row_set, total_sigma)])


def signatures(fit: dict, candidates: list[str], workers=None, progress=None) -> dict:
    """Per candidate: its probe values and its columns (parameter name, standardised signature at
    every row); `rank` takes the calibrate rows of them.

    A signature is the probe's runs minus runs at the solution with the same seeds
    (``model.signature_seeds``), not minus the solution's verification runs: those define the
    residuals, and a signature that shared their noise would correlate with the residual and bias
    every z upward (with the verification runs as the baseline, z averaged +0.34 under the null in
    the simulated layout of tests/test_failure_signs.py, and P(z >= 2) was twice its nominal rate)."""
    from dem.effects import get_effect

    from .model_fit import signature_seeds
    from .pipeline import run_grid

    st = fit["_state"]
    sec, sets, ms = st["section"], st["sets"], st["measurements"]
    seeds = signature_seeds(sec)
    shape = (len(sets), len(seeds))
    row_set = st["row_set"]
    sig = [fit["rows"][i]["total_sigma"] for i in range(len(ms))]

    def runs(raw, values, label):
        pts = [_points(cs, values, s) for cs in sets for s in seeds]
        return run_grid(raw, st["preset"], st["store"], pts, shape, workers, progress, label)

    base = runs(st["raw"], fit["parameters"], "signature baseline")

    def column(raw, values, label):
        return signature_column(runs(raw, values, f"signature {label}"), base, row_set, sig)

    out = {}
    for name in candidates:
        eff = get_effect(name)
        params = eff.parameters(st["raw"])
        if not params:  # a model switch: its signature is the switched-on model at the solution
            raw_on = copy.deepcopy(st["raw"])
            eff.switch_on(raw_on)
            out[name] = {"effect": eff, "probes": {}, "switch": True,
                         "columns": [("switch", column(raw_on, fit["parameters"], name))]}
            continue
        cols, probes, highs = [], {}, {}
        for pname, (_, hi, off) in params.items():
            if pname in sec.effect_ranges:
                hi = sec.effect_ranges[pname].high
            probes[pname] = off + sec.probe_fraction * (hi - off)
            highs[pname] = hi
            cols.append((pname, column(st["raw"], {**fit["parameters"], pname: probes[pname]}, name)))
        out[name] = {"effect": eff, "probes": probes, "highs": highs, "columns": cols}
    return out


def effect_warnings(effects: list[dict]) -> list[str]:
    """The ranked effects' warnings (a screened strength beyond its range), each named."""
    return [f"{e['name']}: {t}" for e in effects for t in e.get("beyond_range", [])]


def rank(fit: dict, sigs: dict) -> list[dict]:
    st = fit["_state"]
    cal = st["cal_rows"]
    r = -np.array([fit["rows"][i]["z"] for i in cal])  # (measured - model) / sigma
    J = st["J"][:, st["free"]]  # a parameter on a bound cannot absorb more
    r_perp = _orth_complement(J, r)
    ranked = []
    for name, s in sigs.items():
        G = np.column_stack([c[1][cal] for c in s["columns"]])
        G_perp = np.column_stack([_orth_complement(J, G[:, k]) for k in range(G.shape[1])])
        if s.get("switch"):  # on or off: strength 1, no parameter added
            t = np.ones(1)
            dchi2 = float(r_perp @ r_perp - np.sum((r_perp - G_perp[:, 0]) ** 2))
        else:
            t, resid = nnls(G_perp, r_perp)
            dchi2 = float(r_perp @ r_perp - resid ** 2)
        q = 0 if s.get("switch") else G.shape[1]
        g = G_perp @ t if np.any(t > 0) else G_perp[:, 0]
        gn = float(np.linalg.norm(g))
        z = float(g @ r_perp / gn) if gn > 0 else 0.0
        contrib = (g * r_perp)
        top = np.argsort(-contrib)[:3]
        strength = ({"switch": "on"} if s.get("switch") else
                    {c[0]: float(s["probes"][c[0]] * tk) for c, tk in zip(s["columns"], t)})
        beyond = [f"{p} = {v:.3g} is above the top of its range ({s['highs'][p]:.3g}): the linear screen "
                  f"extrapolates; the refit, inside the range, decides"
                  for p, v in strength.items() if p in s.get("highs", {}) and v > s["highs"][p]]
        ranked.append({
            "name": name, "score": dchi2, "fraction": dchi2 / float(r @ r) if r @ r > 0 else 0.0,
            "z": z, "delta_aic": -dchi2 + 2 * q,
            "strength": strength, "beyond_range": beyond,
            "parameters": [] if s.get("switch") else [c[0] for c in s["columns"]], "signature_perp": g.tolist(),
            "carried_by": [int(cal[i]) for i in top if contrib[i] > 0],
            "description": s["effect"].description, "signature_text": s["effect"].signature,
        })
    ranked.sort(key=lambda e: e["delta_aic"])
    return ranked


def _row_label(fit, i):
    r = fit["rows"][i]
    cond = ", ".join(f"{k.split('.')[-1]} {v:g}" if isinstance(v, float) else f"{k.split('.')[-1]} {v}"
                     for k, v in r["conditions"].items())
    return f"line {r['line']} ({r['test']}{', ' + cond if cond else ''})"


def explain(fit: dict, ranked: list[dict], confirmed: list[dict]) -> dict:
    """The verdict in words, the winner, and whether the data can decide or tell the candidates apart.

    Needed: the best candidate's evidence beyond what the parameters absorb is z >= 3, its
    dAIC < -2, and its confirmed refit has the lower AIC. When the fit is consistent (p >= 0.01) and
    the candidate lowers the AIC (screen and refit) but its z stays below 3, the data cannot decide:
    the verdict says so and where more measurements would decide, rather than "no effect needed".
    With no degrees of freedom left (rows <= parameters the fit can move) the data cannot test the
    model at all, and the verdict says that.
    """
    consistent = fit["fit_dof"] > 0 and fit["p_value"] >= 0.01
    best = ranked[0] if ranked else None
    lines = []
    aic = fit["chi2"] + 2 * fit["n_parameters"]
    conf = next((c for c in confirmed if best is not None and c["name"] == best["name"]), None)
    lower_aic = best is not None and best["delta_aic"] < -2 and (conf is None or conf["aic"] < aic)
    needed = best is not None and best["z"] >= Z_NEEDED and best["delta_aic"] < -2
    if confirmed:
        c = min(confirmed, key=lambda v: v["aic"])
        needed = needed and c["aic"] < aic
    untestable = fit["fit_dof"] <= 0
    undecided = untestable or (consistent and not needed and lower_aic and best["score"] > 0)
    if untestable:
        lines.append(f"The data cannot test this model: {fit.get('n_calibrate', 'its')} calibration rows and "
                     f"{fit['n_parameters']} parameters leave no degrees of freedom, so any measurements fit and no "
                     "effect can be judged. Add conditions or tests.")
        winner, needed = None, False
    elif undecided:
        carried = "; ".join(_row_label(fit, i) for i in best["carried_by"])
        refit = (f" (refit with it: chi-square per dof {fit['chi2_per_dof']:.2f} -> {conf['chi2_per_dof']:.2f}, "
                 f"AIC {aic:.1f} -> {conf['aic']:.1f})" if conf is not None else "")
        lines.append(f"The data cannot decide whether {best['name']} is missing. The model fits within the "
                     f"uncertainties (chi-square per dof {fit['chi2_per_dof']:.2f}, p = {fit['p_value']:.2g} >= 0.01), "
                     f"and adding {best['name']} improves the fit{refit}, but its evidence beyond what the current "
                     f"parameters absorb is z = {best['z']:.2f}, below the {Z_NEEDED:.0f} this verdict requires. "
                     f"The pattern is carried by {carried}: more replicates there, or conditions where its "
                     f"signature is larger ({best['signature_text']}), would decide.")
        winner = None
    elif consistent and not needed:
        lines.append("No candidate effect is needed: the model fits within the uncertainties "
                     f"(chi-square per dof {fit['chi2_per_dof']:.2f}) and no candidate explains a significant share "
                     f"of what is left (best: {best['name']}, z = {best['z']:.2f})." if best else
                     "No candidate effect is needed: the model fits within the uncertainties.")
        winner = None
    elif not needed:
        lines.append("The model misses something that none of the candidate effects explains "
                     + (f"(best: {best['name']}, removing {100 * best['fraction']:.0f} % of the misfit, z = "
                        f"{best['z']:.2f})" if best else "") + ": look at the failure signs for the pattern.")
        winner = None
    else:
        winner = best["name"]
        carried = "; ".join(_row_label(fit, i) for i in best["carried_by"])
        lines.append(f"Missing effect: {best['name']} ({best['description']}). Beyond what the current parameters "
                     f"absorb, it removes {best['score']:.1f} of the chi-square ({100 * best['fraction']:.0f} % of the "
                     f"misfit; z = {best['z']:.2f}, dAIC = {best['delta_aic']:.1f}). The pattern is carried by "
                     f"{carried}. Its signature: {best['signature_text']}.")
    apart = []
    if len(ranked) >= 2 and ranked[0]["score"] > 0 and ranked[1]["score"] > 0:
        a, b = np.array(ranked[0]["signature_perp"]), np.array(ranked[1]["signature_perp"])
        cos = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) if np.linalg.norm(a) * np.linalg.norm(b) else 0
        if cos > PARALLEL:
            cal = fit["_state"]["cal_rows"]
            sep = int(np.argmax(np.abs(a / np.linalg.norm(a) - b / np.linalg.norm(b))))
            apart.append(f"The data cannot tell {ranked[0]['name']} from {ranked[1]['name']}: their signatures on these "
                         f"measurements are nearly parallel (cosine {cos:.2f}). They differ most at "
                         f"{_row_label(fit, cal[sep])}: measure more conditions like it. "
                         f"{ranked[0]['name']}: {ranked[0]['signature_text']}. "
                         f"{ranked[1]['name']}: {ranked[1]['signature_text']}.")
    return {"winner": winner, "needed": bool(winner), "undecided": bool(undecided), "text": lines + apart,
            "indistinguishable": bool(apart)}


def diagnose(raw: dict, preset: str | None, measurements, out, workers=None, progress=None,
             candidates: list[str] | None = None, fit: dict | None = None) -> dict:
    from dem.effects import effect_names

    from .discrepancy import failure_signs
    from .model_fit import model_section

    sec = model_section(raw)
    fit = fit or fit_model(raw, preset, measurements, out, workers=workers, progress=progress)
    on = set(fit["effects"])
    cands = [c for c in (candidates or sec.candidates or effect_names()) if c not in on]
    signs = failure_signs(fit)
    sigs = signatures(fit, cands, workers, progress)
    ranked = rank(fit, sigs)
    confirmed = []
    for e in ranked[: sec.confirm_top]:
        if e["score"] <= 0 or e["delta_aic"] >= -2:  # a refit cannot make it needed nor undecided (explain)
            continue
        refit = fit_model(raw, preset, measurements, out, effects=fit["effects"] + [e["name"]], workers=workers,
                          progress=progress)
        confirmed.append({"name": e["name"], "chi2": refit["chi2"], "chi2_per_dof": refit["chi2_per_dof"],
                          "p_value": refit["p_value"], "aic": refit["chi2"] + 2 * refit["n_parameters"],
                          "intervals": {p: refit["intervals"][p] for p in e["parameters"]},
                          "posterior": {p: refit["posterior"]["parameters"][p] for p in e["parameters"]},
                          "fit": refit})
        e["confirmed_chi2_per_dof"] = refit["chi2_per_dof"]
    words = explain(fit, ranked, confirmed)
    return {"chi2_per_dof": fit["chi2_per_dof"], "p_value": fit["p_value"], "failure_signs": signs,
            "effects": [{k: v for k, v in e.items() if k != "signature_perp"} for e in ranked],
            "verdict": words, "fit": fit, "confirmed": confirmed}


def diagnose_public(res: dict) -> dict:
    """JSON view: chi2_per_dof, effects (best first), the verdict, failure signs, confirmed refits."""
    return {"chi2_per_dof": res["chi2_per_dof"], "p_value": res["p_value"], "effects": res["effects"],
            "winner": res["verdict"]["winner"], "needed": res["verdict"]["needed"],
            "undecided": res["verdict"]["undecided"], "verdict": res["verdict"]["text"],
            "failure_signs": res["failure_signs"], "model": public(res["fit"]),
            "confirmed": [{k: v for k, v in c.items() if k != "fit"} for c in res["confirmed"]]}
