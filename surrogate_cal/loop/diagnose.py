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
import warnings
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import nnls

from surrogate_cal.loop.model_fit import _points, conditions_text, fit_model
from surrogate_cal.loop.results import Diagnosis, ModelFit

if TYPE_CHECKING:
    from surrogate_cal.study import Study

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
    with warnings.catch_warnings():  # a set whose every probe run failed: NaN, reported by `signatures`
        warnings.simplefilter("ignore", RuntimeWarning)
        diff = np.nanmean(P - B, axis=1)
    return np.array([diff[j] / s for j, s in zip(row_set, total_sigma)])


def signatures(fit: ModelFit, candidates: list[str], workers=None, progress=None) -> dict:
    """Per candidate: its probe values and its columns (parameter name, standardised signature at
    every row); `rank` takes the calibrate rows of them.

    A signature is the probe's runs minus runs at the solution with the same seeds
    (``model.signature_seeds``), not minus the solution's verification runs: those define the
    residuals, and a signature that shared their noise would correlate with the residual and bias
    every z upward (with the verification runs as the baseline, z averaged +0.34 under the null in
    the simulated layout of tests/surrogate_cal/test_failure_signs.py, and P(z >= 2) was twice its nominal rate)."""
    from surrogate_cal.loop.effects import get_effect, with_ties

    from surrogate_cal.loop.censored import fill_censored
    from surrogate_cal.loop.model_fit import signature_seeds
    from surrogate_cal.chain.pipeline import run_grid_censored

    sec, sets, ms = fit.study.model, fit.condition_sets, fit.measurements
    seeds = signature_seeds(sec)
    shape = (len(sets), len(seeds))
    row_set = fit.row_set
    sig = [fit.rows[i]["total_sigma"] for i in range(len(ms))]

    scatter = [s.noise_std() for s in fit.surrogates]
    notes = []

    def runs(raw, values, label):
        pts = [_points(cs, values, s) for cs in sets for s in seeds]
        V, VB = run_grid_censored(fit.study, pts, shape, workers, progress, label, config=raw)
        V, only = fill_censored(V, VB, scatter)  # censored runs enter, not as NaN (surrogate_cal.loop.censored)
        notes.extend(f"{label}: every run of {sets[j][0]} {dict(sets[j][1])} is censored; its bound is used, "
                     "which understates the signature there" for j in only)
        return V

    base = runs(fit.config, fit.parameters, "signature baseline")

    def column(raw, values, label):
        return signature_column(runs(raw, values, f"signature {label}"), base, row_set, sig)

    out = {}
    for name in candidates:
        eff = get_effect(name)
        params = eff.parameters(fit.config)
        if not params:  # a model switch: its signature is the switched-on model at the solution
            raw_on = copy.deepcopy(fit.config)
            eff.switch_on(raw_on)
            out[name] = {"effect": eff, "probes": {}, "switch": True,
                         "columns": [("switch", column(raw_on, fit.parameters, name))]}
            continue
        cols, probes, highs = [], {}, {}
        raw_probe = with_ties(fit.config, [name])  # a tied parameter declared, so its runs can set it
        for pname, (_, hi, off) in params.items():
            if pname in sec.effect_ranges:
                hi = sec.effect_ranges[pname].high
            probes[pname] = off + sec.probe_fraction * (hi - off)
            highs[pname] = hi
            cols.append((pname, column(raw_probe, {**fit.parameters, pname: probes[pname]}, name)))
        out[name] = {"effect": eff, "probes": probes, "highs": highs, "columns": cols}
    for name, s in out.items():
        bad = sorted({row_set[i] for _, c in s["columns"] for i in range(len(ms)) if not np.isfinite(c[i])})
        if bad:  # no run of the probe could be read at these sets: no signature there
            where = "; ".join(f"{sets[j][0]} {dict(sets[j][1])}" for j in bad)
            at = ", ".join(f"{p} = {v:.3g}" for p, v in s["probes"].items()) or "switched on"
            s["failed"] = (f"{name} cannot be screened: every run of its probe ({at}) failed at {where} (see the "
                           "failed runs in the store for why, e.g. a heap that cannot be read); fix: a range in "
                           "which the tests still run (model.effect_ranges) or a smaller model.probe_fraction")
    for name in out:
        out[name]["notes"] = [n for n in notes if n.startswith(f"signature {name}") or n.startswith("signature baseline")]
    return out


def effect_warnings(effects: list[dict]) -> list[str]:
    """The ranked effects' warnings (a screened strength beyond its range), each named."""
    return [f"{e['name']}: {t}" for e in effects for t in e.get("beyond_range", []) + e.get("notes", [])]


def rank(fit: ModelFit, sigs: dict) -> list[dict]:
    """The candidates of ``sigs`` that could be screened (no ``failed``), best (lowest dAIC) first."""
    cal = fit.cal_rows
    r = -np.array([fit.rows[i]["z"] for i in cal])  # (measured - model) / sigma
    J = fit.jacobian[:, fit.free]  # a parameter on a bound cannot absorb more
    r_perp = _orth_complement(J, r)
    ranked = []
    for name, s in sigs.items():
        if s.get("failed"):
            continue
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
            "strength": strength, "beyond_range": beyond, "notes": list(s.get("notes", [])),
            "parameters": [] if s.get("switch") else [c[0] for c in s["columns"]], "signature_perp": g.tolist(),
            "carried_by": [int(cal[i]) for i in top if contrib[i] > 0],
            "description": s["effect"].description, "signature_text": s["effect"].signature,
        })
    ranked.sort(key=lambda e: e["delta_aic"])
    return ranked


def _row_label(fit, i):
    r = fit.rows[i]
    cond = conditions_text(r["conditions"].items())
    return f"line {r['line']} ({r['test']}{', ' + cond if cond else ''})"


def _aic(fit: ModelFit) -> float:
    return fit.chi2 + 2 * fit.n_parameters


def passes_screen(e: dict) -> bool:
    """The screen's part of "needed": z >= Z_NEEDED beyond what the parameters absorb and dAIC < -2."""
    return e["z"] >= Z_NEEDED and e["delta_aic"] < -2


def separation(fit: ModelFit, a: dict, b: dict) -> dict:
    """How far the measurements tell two ranked candidates apart, and which measured condition would
    tell them apart best. Each one's pattern is its signature at its screened strength beyond what the
    parameters absorb (in units of each row's total sigma); fitted by the other (at a non-negative
    strength) it leaves a difference d. |d| is the z by which the present rows tell them apart (the
    smaller of the two ways round); d at a row is the z expected from one more measurement at that
    row's condition with that row's uncertainty, and (Z_NEEDED / d)^2 such measurements would reach
    Z_NEEDED together."""
    ga, gb = np.asarray(a["signature_perp"], float), np.asarray(b["signature_perp"], float)
    na, nb = float(np.linalg.norm(ga)), float(np.linalg.norm(gb))
    cos = float(ga @ gb / (na * nb)) if na * nb > 0 else 0.0

    def left(u, v):  # u's pattern as v fits it best
        t = max(0.0, float(u @ v / (v @ v))) if v @ v > 0 else 0.0
        return u - t * v

    da, db = left(ga, gb), left(gb, ga)
    per_row = np.maximum(np.abs(da), np.abs(db))
    i = int(np.argmax(per_row)) if per_row.size else 0
    ez = float(per_row[i]) if per_row.size else 0.0
    return {"a": a["name"], "b": b["name"], "cosine": cos,
            "z_now": float(min(np.linalg.norm(da), np.linalg.norm(db))),
            "row": int(fit.cal_rows[i]) if per_row.size else None, "expected_z": ez,
            "measurements_for_z": int(np.ceil((Z_NEEDED / ez) ** 2)) if ez > 0 else None}


def parallel_group(fit: ModelFit, ranked: list[dict]) -> list[dict]:
    """The `separation` from the best candidate of every other one that removes chi-square with a
    nearly parallel pattern (cosine > PARALLEL): the candidates the data cannot tell from the best,
    in rank order (empty when none)."""
    if not ranked or ranked[0]["score"] <= 0:
        return []
    seps = [separation(fit, ranked[0], e) for e in ranked[1:] if e["score"] > 0]
    return [s for s in seps if s["cosine"] > PARALLEL]


def parallel_pair(fit: ModelFit, ranked: list[dict]) -> dict | None:
    """The `separation` of the two best candidates when the data cannot tell them apart, else None
    (the first of `parallel_group` when it is the second-ranked)."""
    group = parallel_group(fit, ranked)
    return group[0] if group and len(ranked) > 1 and group[0]["b"] == ranked[1]["name"] else None


def _strength_words(conf: dict | None) -> str:
    """" Its strength ..." from a confirmed refit's posterior: pinned down, or not by these data."""
    if not conf or not conf.get("posterior"):
        return ""
    out = []
    for p, v in conf["posterior"].items():
        span = f"95 %: {v['low95']:.3g} .. {v['high95']:.3g}"
        rng = v.get("range")
        if v.get("identified"):
            out.append(f"{p} = {v['median']:.3g} ({span})")
        else:
            out.append(f"{p} is not pinned down by these data ({span}" +
                       (f" of its range {rng[0]:.3g} .. {rng[1]:.3g})" if rng else ")"))
    return " Its strength in the refit: " + "; ".join(out) + "."


def explain(fit: ModelFit, ranked: list[dict], confirmed: list[dict]) -> dict:
    """The verdict in words, the winner, and whether the data can decide or tell the candidates apart.

    Needed: a candidate whose evidence beyond what the parameters absorb is z >= 3 with dAIC < -2
    (`passes_screen`) and whose confirmed refit has a lower AIC than the model; of several such
    refits (the two of a pair the data cannot tell apart), the lowest AIC. When the fit is
    consistent (p >= 0.01) and the best candidate lowers the AIC (screen and refit) but its z stays
    below 3, the data cannot decide: the verdict says so and where more measurements would decide,
    rather than "no effect needed". With no degrees of freedom left (rows <= parameters the fit can
    move) the data cannot test the model at all, and the verdict says that.
    """
    consistent = fit.fit_dof > 0 and fit.p_value >= 0.01
    best = ranked[0] if ranked else None
    by_name = {e["name"]: e for e in ranked}
    lines = []
    group = parallel_group(fit, ranked)
    aic = _aic(fit)
    if confirmed:
        ok = [c for c in confirmed if c["aic"] < aic and passes_screen(by_name[c["name"]])]
        chosen_conf = min(ok, key=lambda c: c["aic"]) if ok else None
        chosen = by_name[chosen_conf["name"]] if ok else None
    else:
        chosen_conf, chosen = None, (best if best is not None and passes_screen(best) else None)
    needed = chosen is not None
    conf = next((c for c in confirmed if best is not None and c["name"] == best["name"]), None)
    lower_aic = best is not None and best["delta_aic"] < -2 and (conf is None or conf["aic"] < aic)
    untestable = fit.fit_dof <= 0
    undecided = untestable or (consistent and not needed and lower_aic and best["score"] > 0)
    if untestable:
        lines.append(f"The data cannot test this model: {fit.n_calibrate} calibration rows and "
                     f"{fit.n_parameters} parameters leave no degrees of freedom, so any measurements fit and no "
                     "effect can be judged. Add conditions or tests.")
        winner, needed = None, False
    elif undecided:
        carried = "; ".join(_row_label(fit, i) for i in best["carried_by"])
        refit = (f" (refit with it: chi-square per dof {fit.chi2_per_dof:.2f} -> {conf['chi2_per_dof']:.2f}, "
                 f"AIC {aic:.1f} -> {conf['aic']:.1f})" if conf is not None else "")
        lines.append(f"The data cannot decide whether {best['name']} is missing. The model fits within the "
                     f"uncertainties (chi-square per dof {fit.chi2_per_dof:.2f}, p = {fit.p_value:.2g} >= 0.01), "
                     f"and adding {best['name']} improves the fit{refit}, but its evidence beyond what the current "
                     f"parameters absorb is z = {best['z']:.2f}, below the {Z_NEEDED:.0f} this verdict requires. "
                     f"The pattern is carried by {carried}: more replicates there, or conditions where its "
                     f"signature is larger ({best['signature_text']}), would decide.")
        winner = None
    elif consistent and not needed:
        lines.append("No candidate effect is needed: the model fits within the uncertainties "
                     f"(chi-square per dof {fit.chi2_per_dof:.2f}) and no candidate explains a significant share "
                     f"of what is left (best: {best['name']}, z = {best['z']:.2f})." if best else
                     "No candidate effect is needed: the model fits within the uncertainties.")
        winner = None
    elif not needed:
        lines.append("The model misses something that none of the candidate effects explains "
                     + (f"(best: {best['name']}, removing {100 * best['fraction']:.0f} % of the misfit, z = "
                        f"{best['z']:.2f})" if best else "") + ": look at the failure signs for the pattern.")
        winner = None
    else:
        winner = chosen["name"]
        carried = "; ".join(_row_label(fit, i) for i in chosen["carried_by"])
        over = (f" It is chosen over {best['name']} (z = {best['z']:.2f}) by its refit's lower AIC "
                f"({chosen_conf['aic']:.1f} against {conf['aic']:.1f})." if chosen is not best and conf else "")
        refit = (f" Refitted with it: chi-square per dof {fit.chi2_per_dof:.2f} -> {chosen_conf['chi2_per_dof']:.2f} "
                 f"(p = {chosen_conf['p_value']:.2g})." if chosen_conf and chosen_conf.get("p_value") is not None
                 else "")
        alike = [n for n in [ranked[0]["name"]] + [g["b"] for g in group] if n != chosen["name"]] if group else []
        also = (f", or an effect the data cannot tell from it ({', '.join(alike)}: see below)" if alike else "")
        lines.append(f"Missing effect: {chosen['name']}{also} ({chosen['description']}). Beyond what the current parameters "
                     f"absorb, it removes {chosen['score']:.1f} of the chi-square ({100 * chosen['fraction']:.0f} % of "
                     f"the misfit; z = {chosen['z']:.2f}, dAIC = {chosen['delta_aic']:.1f}). The pattern is carried by "
                     f"{carried}. Its signature: {chosen['signature_text']}.{over}{refit}{_strength_words(chosen_conf)}")
    apart = []
    if group:
        a = ranked[0]
        first = group[0]
        where = _row_label(fit, first["row"])
        more = (f"one more measurement there (with that row's uncertainty) is expected to tell them apart by "
                f"z = {first['expected_z']:.2f}, about {first['measurements_for_z']} such measurements by z = "
                f"{Z_NEEDED:.0f}" if first["measurements_for_z"] is not None else "no measured condition separates them")
        others = " or ".join(f"{g['b']} (cosine {g['cosine']:.2f}; the rows tell them apart by z = {g['z_now']:.2f})"
                             for g in group)
        apart.append(f"The data cannot tell {a['name']} from {others}: their signatures on these measurements are "
                     f"nearly parallel. Among the measured conditions {a['name']} and {first['b']} differ most at "
                     f"{where}: {more}; conditions outside those measured may separate them better. "
                     + " ".join(f"{n}: {by_name[n]['signature_text']}." for n in [a["name"]] + [g["b"] for g in group]))
    return {"winner": winner, "needed": bool(winner), "undecided": bool(undecided), "text": lines + apart,
            "indistinguishable": bool(apart), "separation": group[0] if group else None,
            "cannot_tell_apart": [ranked[0]["name"]] + [g["b"] for g in group] if group else []}


def applicable_candidates(raw: dict, sec, on: list[str], requested: list[str] | None = None) -> tuple[list, dict]:
    """(candidates, {effect: why it is not offered}). The candidates are ``requested`` (the command
    line), else ``model.candidates``, else every registered effect, less those that do not apply to
    this config (`not_applicable`)."""
    from surrogate_cal.loop.effects import effect_names

    keep, skipped = [], {}
    for name in list(requested or sec.candidates or effect_names()):
        why = not_applicable(raw, sec, name, on)  # an unknown name is refused there
        if why is None:
            keep.append(name)
        else:
            skipped[name] = why
    return keep, skipped


def not_applicable(raw: dict, sec, name: str, on: list[str]) -> str | None:
    """Why the effect ``name`` cannot be added to a model with the effects ``on``, None when it can:
    already on, no parameter here (e.g. no particle-wall pair for adhesion), a setting that is
    already a calibrated factor or set by an effect in the model (``cohesion`` beside
    ``cohesion_all``, whose one k sets the particle-particle cohesion too), or a switch that is
    already set."""
    from experiments.config import driven
    from surrogate_cal.loop.effects import get_effect, settings_of

    eff = get_effect(name, "model.candidates")
    if name in on:
        return "already in the model"
    try:
        params = eff.parameters(raw)
    except (KeyError, TypeError, AttributeError) as exc:  # the config lacks what it acts on
        return f"does not apply to this config ({exc})"
    if eff.switch_on is not None and not params:
        trial = copy.deepcopy(raw)
        eff.switch_on(trial)
        return "its switch is already set in the config" if trial == raw else None
    if not params:
        return "no parameter of it in this config"
    def settings(effect) -> set[str]:
        return {t for ts in settings_of(raw, effect).values() for t in ts}

    mine = settings(eff)
    factor_settings = {t for f in sec.factors for t in (driven(raw, f) or [f])}  # a tied factor: each it drives
    calibrated = sorted(mine & factor_settings)
    if calibrated:
        return f"its settings {', '.join(calibrated)} are calibrated factors"
    shared = []
    for other in on:
        try:
            theirs = settings(get_effect(other))
        except (KeyError, TypeError, AttributeError):
            continue
        if mine & theirs:
            shared.append(f"its settings {', '.join(sorted(mine & theirs))} are set by {other}, which is in the model")
    return "; ".join(shared) or None


def _confirmed(refit: ModelFit, e: dict) -> dict:
    return {"name": e["name"], "chi2": refit.chi2, "chi2_per_dof": refit.chi2_per_dof,
            "p_value": refit.p_value, "aic": _aic(refit),
            "intervals": {p: refit.intervals[p] for p in e["parameters"]},
            "posterior": {p: refit.posterior["parameters"][p] for p in e["parameters"]}, "fit": refit}


def diagnose(study: "Study", measurements, workers=None, progress=None, candidates: list[str] | None = None,
             fit: ModelFit | None = None) -> Diagnosis:
    """Fit (or take) the study's model, then build it up by forward selection
    (surrogate_cal.loop.forward): each step ranks the candidates at the current solution, refits the
    best and keeps one that is needed, until the model fits or nothing helps."""
    from surrogate_cal.loop.discrepancy import failure_signs
    from surrogate_cal.loop.forward import select_effects, verdict_text

    sec = study.model
    fit = fit or fit_model(study, measurements, workers=workers, progress=progress)
    pool, skipped = applicable_candidates(study.raw, sec, fit.effects, candidates)
    signs = failure_signs(fit)

    unscreened = {}

    def screen(current, names):
        sigs = signatures(current, names, workers, progress)
        unscreened.update({n: s["failed"] for n, s in sigs.items() if s.get("failed")})
        return rank(current, sigs)

    def refit(current, e):
        new = fit_model(study, measurements, effects=current.effects + [e["name"]], workers=workers,
                        progress=progress)
        e["confirmed_chi2_per_dof"] = new.chi2_per_dof
        return _confirmed(new, e)

    def addable(current: ModelFit, name: str) -> bool:  # e.g. not cohesion beside cohesion_all
        return not_applicable(study.raw, sec, name, current.effects) is None

    steps = select_effects(fit, pool, screen, refit, sec.confirm_top, sec.max_added, addable) if pool else []
    first = steps[0] if steps else {"ranked": [], "confirmed": [], "verdict": explain(fit, [], [])}
    words = dict(first["verdict"])
    words["text"] = (verdict_text(steps, fit.effects, sec.max_added) if steps else words["text"]) \
        + list(unscreened.values())
    words["added"] = [s["added"] for s in steps if s["added"]]
    return Diagnosis(fit=fit, failure_signs=signs,
                     effects=[{k: v for k, v in e.items() if k != "signature_perp"} for e in first["ranked"]],
                     verdict=words, confirmed=first["confirmed"], steps=steps, not_offered=skipped,
                     not_screened=unscreened)


def _public_step(s: dict) -> dict:
    m = s["model"]
    return {"model_effects": list(m.effects), "chi2_per_dof": m.chi2_per_dof, "p_value": m.p_value,
            "candidates": s["candidates"], "added": s["added"], "stop": s["stop"],
            "effects": [{k: v for k, v in e.items() if k != "signature_perp"} for e in s["ranked"]],
            "confirmed": [{k: v for k, v in c.items() if k != "fit"} for c in s["confirmed"]],
            "verdict": s["verdict"]["text"], "separation": s["verdict"].get("separation")}


def diagnose_public(res: Diagnosis) -> dict:
    """JSON view: chi2_per_dof, effects (best first), the verdict, failure signs, confirmed refits
    (all of the first step); ``added`` (the effects kept, in order), ``steps`` (each step of the
    model building), ``final_model`` (the model with every added effect), ``not_offered``."""
    from surrogate_cal.loop.forward import final_fit

    added = res.verdict.get("added", [])
    final = final_fit(res.steps)
    return {"chi2_per_dof": res.chi2_per_dof, "p_value": res.p_value, "effects": res.effects,
            "winner": res.verdict["winner"], "needed": res.verdict["needed"],
            "undecided": res.verdict["undecided"], "verdict": res.verdict["text"],
            "added": added, "separation": res.verdict.get("separation"),
            "cannot_tell_apart": res.verdict.get("cannot_tell_apart", []),
            "failure_signs": res.failure_signs, "model": res.fit.to_dict(),
            "confirmed": [{k: v for k, v in c.items() if k != "fit"} for c in res.confirmed],
            "steps": [_public_step(s) for s in res.steps],
            "final_model": final.to_dict() if final is not None else None,
            "not_offered": res.not_offered, "not_screened": res.not_screened}
