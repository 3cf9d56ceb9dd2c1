"""Adaptive calibration: fewer DEM runs than a fixed design (``surrogate-cal adaptive``).

All targets are calibrated jointly over the union of their designs' factors (the paper splits
six parameters into two 3-factor problems; here every test runs at every sampled point, with all
six parameters set). Procedure:

1. a small space-filling start design (``adaptive.initial``, e.g. a Latin hypercube);
   with a two-level guide (``adaptive.surrogate: multi_fidelity``) the start design runs at the
   cheap preset ``adaptive.low`` and a nested, space-filling ``high_initial`` of its points (the
   centre-most first, then greedy maximin, as `surrogate_cal.chain.multi_fidelity.nested_subset`)
   at the study's preset; every later run is at the study's preset;
2. each round: fit the guiding surrogate (``adaptive.surrogate``, a GP by default; the two-level
   co-kriging on the cheap runs and the full runs so far) per response;
   find the surrogate optimum x* (least predicted chi-square against the targets, SLSQP from
   many starts); the next batch is x* plus ``batch - 1`` points of largest expected improvement
   of the chi-square (Monte Carlo over the surrogates' latent uncertainty, with a distance
   penalty so the batch spreads out), run in parallel;
3. the DEM run at x* is the check: when every response lies within its verification band
   (surrogate_cal.chain.verification: band_sd x the target's std, at least ``tolerance`` x the
   target) plus twice the run scatter the surrogate has learnt, x* is verified noise-aware: seeds
   from ``verify_seeds`` on, added look by look until the mean's interval decides whether every
   target is met, up to ``calibration.verification.max_seeds``. "Met" ends the calibration
   (converged); "not met" or undecided at the cap, the verification runs join the data and the
   rounds go on until ``max_points``.

Every DEM run goes to the results store (a rerun resumes, reusing every run). The history of
rounds (runs used, optimum, checked errors) is what `docs/performance.md` compares against the
central composite designs' fixed budget.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.stats import qmc

from core.errors import ConfigError

from surrogate_cal.chain.calibration import surrogate_spec, target_for
from surrogate_cal.design.doe import make_design, make_factors, to_actual
from surrogate_cal.chain.pipeline import run_grid, verify_parameters
from surrogate_cal.chain.multi_fidelity import cheap_study, nested_subset
from surrogate_cal.chain.search import identifiability, slsqp_multistart
from surrogate_cal.chain.verification import band, decision_text
from surrogate_cal.surrogates import make_surrogate
from surrogate_cal.runs.sweep import Point
from surrogate_cal.study import Study


def _chi2_samples(means, sds, targets, rng, draws: int) -> np.ndarray:
    """(draws, n) chi-square samples at n candidates from independent normal responses."""
    total = 0.0
    for name, (value, std) in targets.items():
        z = rng.standard_normal((draws, means[name].size))
        total = total + ((means[name][None, :] + sds[name][None, :] * z - value) / std) ** 2
    return total


def expected_improvement(sur: dict, targets: dict, C: np.ndarray, best: float, rng, draws: int = 128) -> np.ndarray:
    means = {n: s.predict(C) for n, s in sur.items()}
    sds = {n: s.latent_std(C) for n, s in sur.items()}
    samples = _chi2_samples(means, sds, targets, rng, draws)
    return np.mean(np.maximum(best - samples, 0.0), axis=0)


def next_batch(sur: dict, targets: dict, X: np.ndarray, x_star: np.ndarray, size: int, n_cand: int, seed: int,
               spread: float = 0.15) -> np.ndarray:
    """x* and ``size - 1`` points of largest expected improvement, penalised near chosen and
    already-run points (Gaussian kernel of ``spread`` coded units)."""
    k = X.shape[1]
    rng = np.random.default_rng(seed)
    cand = 2 * qmc.Sobol(d=k, scramble=True, seed=seed).random(n_cand) - 1
    local = np.clip(x_star[None, :] + rng.normal(0, 0.1, (n_cand // 4, k)), -1, 1)
    cand = np.vstack([cand, local])
    pred = sum(((s.predict(X) - targets[n][0]) / targets[n][1]) ** 2 for n, s in sur.items())
    best = float(np.min(pred))
    ei = expected_improvement(sur, targets, cand, best, rng)
    chosen = [x_star]

    def penalty(points):
        d2 = ((cand[:, None, :] - np.asarray(points)[None, :, :]) ** 2).sum(-1)
        return np.prod(1 - np.exp(-d2 / (2 * spread ** 2)), axis=1)

    base = penalty(X)
    for _ in range(size - 1):
        score = ei * base * penalty(chosen)
        if not np.any(score > 0):  # nothing left to gain: fill with the most uncertain points
            score = sum(s.latent_std(cand) for s in sur.values()) * base * penalty(chosen)
        chosen.append(cand[int(np.argmax(score))])
    return np.array(chosen)


def adaptive_stage(study: Study, workers: int | None = None, progress=None,
                   max_points: int | None = None, tolerance: float | None = None) -> dict:
    """Run the adaptive calibration (module docstring); returns status (converged | budget), the
    parameters, DEM runs used (verification included), the verified errors, the identifiability of
    each factor at the end, and the rounds."""
    cal, raw = study.calibration, study.raw
    ad = cal.adaptive
    chosen_preset = study.chosen_preset
    designs = study.designs
    names = ad.designs or [n for n in designs if target_for(cal, chosen_preset, n) is not None]
    unknown = [n for n in names if n not in designs]
    if unknown:
        raise ConfigError(f"calibration.adaptive.designs: {unknown} are not designs; allowed: {', '.join(designs)}")
    targets = {n: target_for(cal, chosen_preset, n) for n in names}
    missing = [n for n, t in targets.items() if t is None]
    if missing or not names:
        raise ConfigError(f"calibration.targets.{chosen_preset}: no target for {missing or 'any design'}; "
                          "fix: give each adaptive design a target (by design or experiment name)")
    ranges = raw.get("parameters") or {}
    union = list(dict.fromkeys(f for n in names for f in designs[n].factors))
    factors = make_factors({f: (ranges[f]["low"], ranges[f]["high"]) for f in union})
    k = len(factors)
    tg = {n: (t.value, t.std) for n, t in targets.items()}
    tol = ad.tolerance if tolerance is None else tolerance
    vs = cal.verification if tol is None else cal.verification.model_copy(update={"tolerance": float(tol)})
    bands = {n: band(v, sd, vs) for n, (v, sd) in tg.items()}
    budget = ad.max_points if max_points is None else max_points
    batch = ad.batch or workers or cal.workers or 2
    sname, sspec = surrogate_spec(cal, ad.surrogate)
    two_level = make_surrogate(sspec, f"calibration.surrogates.{sname}").levels == 2
    low = (ad.low or cal.multi_fidelity.low) if two_level else None
    if not two_level and (ad.low is not None or ad.high_initial is not None):
        key = "low" if ad.low is not None else "high_initial"
        raise ConfigError(f"calibration.adaptive.{key}: set, but adaptive.surrogate {sname!r} is a single-level "
                          "surrogate, which runs nothing at a cheap preset; allowed: low and high_initial with a "
                          "surrogate of kind multi_fidelity; fix: set adaptive.surrogate: multi_fidelity, or remove "
                          f"adaptive.{key}")
    low_study = (cheap_study(study, low, "calibration.adaptive.low",
                             "name a cheaper preset, or guide with a single-level surrogate (surrogate: gp)")
                 if two_level else None)
    study.out.mkdir(parents=True, exist_ok=True)

    def run(X, seeds, label, at=study):
        """DEM values (n, responses) at coded X (row i with seeds[i]) for every response, all in
        one parallel sweep (at the study's preset, or ``at``'s); NaN where a run failed."""
        A = to_actual(np.atleast_2d(X), factors)
        pts = [Point.make(designs[n].experiment, dict(zip(union, map(float, a))), int(sd))
               for n in names for a, sd in zip(A, seeds)]
        return run_grid(at, pts, (len(names), len(A)), workers, progress, label).T

    t0 = time.perf_counter()
    X = np.asarray(make_design(ad.initial, factors).coded, float)
    low_runs, X_lo, Y_lo = 0, None, None
    if two_level:  # the start design at the cheap preset, a nested part of it at the study's
        X_lo = X
        Y_lo = run(X_lo, [ad.seed] * len(X_lo), f"adaptive start ({low})", at=low_study)
        low_runs = len(names) * len(X_lo)
        X = X_lo[nested_subset(X_lo, ad.high_initial or max(4, len(X_lo) // 2))]
    if len(X) > budget:
        raise ConfigError(f"calibration.adaptive.initial: {len(X)} points exceed max_points = {budget}; "
                          "fix: a smaller start design or a larger budget")
    Y = run(X, [ad.seed] * len(X), "adaptive start")
    runs = len(names) * len(X)
    sampled = len(X)  # design points (the budget counts these; verification runs at x* join X as data)
    rounds, status, verified = [], "budget", None

    def fit(j, ok):
        s = make_surrogate(sspec, f"calibration.surrogates.{sname}")
        if not two_level:
            return s.fit(X[ok], Y[ok, j], union)
        ok_lo = np.isfinite(Y_lo[:, j])
        return s.fit_levels(X_lo[ok_lo], Y_lo[ok_lo, j], X[ok], Y[ok, j], union)

    while True:
        ok = np.all(np.isfinite(Y), axis=1)
        sur = {n: fit(j, ok) for j, n in enumerate(names)}
        cands = slsqp_multistart({n: s.predict for n, s in sur.items()}, tg, k, starts=20, seed=len(rounds))
        x_star = min(cands, key=lambda c: c.misfit).coded
        ident = identifiability(cands, union)
        room = budget - sampled
        if room <= 0:
            break
        B = next_batch(sur, tg, X[ok], x_star, min(batch, room), ad.candidates, seed=len(rounds))
        VB = run(B, [ad.seed] * len(B), f"adaptive round {len(rounds) + 1}")
        X, Y = np.vstack([X, B]), np.vstack([Y, VB])
        runs += len(names) * len(B)
        check = {n: float((VB[0, j] - tg[n][0]) / tg[n][0]) for j, n in enumerate(names)}
        sampled += len(B)
        info = {"round": len(rounds) + 1, "points": int(sampled), "dem_runs": runs,
                "optimum": dict(zip(union, map(float, to_actual(x_star[None, :], factors)[0]))),
                "predicted": {n: float(s.predict(x_star)[0]) for n, s in sur.items()},
                "checked": {n: float(VB[0, j]) for j, n in enumerate(names)}, "checked_relative_error": check,
                "checked_bands": {n: float(abs(VB[0, j] - tg[n][0]) / bands[n]) for j, n in enumerate(names)}}
        near = all(np.isfinite(VB[0, j]) and abs(VB[0, j] - tg[n][0]) <= bands[n] + 2 * sur[n].noise_std()
                   for j, n in enumerate(names))
        if near:
            v = verify_parameters(study, info["optimum"], {n: designs[n].experiment for n in names}, tg,
                                  workers=workers, progress=progress, settings=vs)
            Vv = np.array([[np.nan if v["values"][n][i] is None else v["values"][n][i] for n in names]
                           for i in range(len(v["seeds"]))], float)
            runs += Vv.size
            X, Y = np.vstack([X, np.repeat(x_star[None, :], len(Vv), 0)]), np.vstack([Y, Vv])  # data too
            rel = {n: float((v["targets"][n]["mean"] - tg[n][0]) / tg[n][0]) for n in names}
            info["verified"] = {n: v["targets"][n]["mean"] for n in names}
            info["verified_relative_error"] = rel
            info["verification"] = {"decision": v["decision"], "seeds": v["seeds"], "looks": v["looks"],
                                    "capped": v["capped"], "confidence": v["confidence"], "targets": v["targets"]}
            info["dem_runs"] = runs
            if v["decision"] == "met":
                status = "converged"
                verified = {"parameters": info["optimum"], "seeds": list(v["seeds"]),
                            "values": {n: v["values"][n] for n in names},
                            "simulated_mean": info["verified"], "relative_error": rel,
                            "decision": v["decision"], "targets": v["targets"], "confidence": v["confidence"]}
                rounds.append(info)
                break
        rounds.append(info)
    best = rounds[-1]["optimum"] if rounds else dict(zip(union, map(float, to_actual(x_star[None, :], factors)[0])))
    return {"status": status, "tolerance": vs.tolerance, "bands": bands, "verification_settings": vs.model_dump(),
            "surrogate": sname, "designs": names, "factors": union, "low_preset": low, "low_runs": low_runs,
            "targets": {n: {"value": t.value, "std": t.std} for n, t in targets.items()},
            "points": int(sampled), "dem_runs": runs, "rounds": rounds, "parameters": best, "verified": verified,
            "identifiability": ident,
            "wall_seconds": time.perf_counter() - t0,
            "message": (f"converged: every target met within its band ({decision_text(verified)})"
                        if status == "converged" else
                        f"stopped at the budget of {budget} points without a solution verified to meet every target "
                        f"(bands: {', '.join(f'{n} +- {b:.3g}' for n, b in bands.items())}); see the rounds' "
                        "verifications: 'not met' says the optimum misses, undecided at the cap that the run scatter "
                        "needs more seeds (calibration.verification.max_seeds) or the band is narrower than the "
                        "target's own uncertainty allows")}


def write_adaptive_report(out, res: dict, provenance: dict) -> Path:
    """adaptive.html + adaptive.png (checked and verified relative error per round vs DEM runs)."""
    import json

    import pandas as pd

    from core.figures import pyplot, save_png

    from surrogate_cal.report.html_parts import esc, named_values, page_head, provenance_section, table

    out = Path(out)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.8), dpi=110)
    for n in res["designs"]:
        xs = [r["dem_runs"] for r in res["rounds"]]
        line = ax.plot(xs, [(r["checked"][n] - res["targets"][n]["value"]) / res["bands"][n] for r in res["rounds"]],
                       "o-", label=f"{n} (one run at x*)")[0]
        for r in res["rounds"]:
            t = (r.get("verification") or {}).get("targets", {}).get(n)
            if t and np.isfinite(t["low"]):  # the verified mean and its interval, in bands
                m = (t["mean"] - t["target"]) / t["band"]
                lo, hi = (t["low"] - t["target"]) / t["band"], (t["high"] - t["target"]) / t["band"]
                ax.errorbar([r["dem_runs"]], [m], yerr=[[m - lo], [hi - m]], fmt="*", ms=10, capsize=3,
                            color=line.get_color())
    for y in (-1.0, 1.0):
        ax.axhline(y, color="r", ls="--", lw=1, label="the band (met inside)" if y > 0 else None)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.set_ylabel("(DEM - target) / band at the optimum\n(stars: verified mean and interval)")
    ax.set_xlabel("DEM runs used")
    ax.legend(fontsize=7)
    png = save_png(fig, out / "adaptive.png")
    pct = lambda d: {k: 100 * v for k, v in (d or {}).items()}  # noqa: E731 - relative errors in %
    rounds = pd.DataFrame([{"round": r["round"], "DEM runs": r["dem_runs"], "optimum": named_values(r["optimum"]),
                            "checked error (%)": named_values(pct(r["checked_relative_error"]), "{:+.2f}"),
                            "verified error (%)": named_values(pct(r.get("verified_relative_error")), "{:+.2f}"),
                            "verification": decision_text(r["verification"]) if r.get("verification") else ""}
                           for r in res["rounds"]]).set_index("round")
    ident = pd.DataFrame(res["identifiability"]).T
    ident.index.name = "parameter"
    body = (f"<h1>Adaptive calibration: {esc(res['status'])}</h1><p>{esc(res['message'])}</p>"
            f"<p>{res['dem_runs']} DEM runs ({res['points']} points x {len(res['designs'])} tests + verification)"
            + (f" and {res['low_runs']} at the cheap preset {esc(res['low_preset'])} (the start design)"
               if res.get("low_runs") else "") + f"; surrogate {esc(res['surrogate'])}</p>"
            f"<img src='{Path(png).name}' alt='relative error at the optimum against the DEM runs used'>"
            f"<h2>Rounds</h2>{table(rounds)}"
            f"<h2>Can the data decide?</h2>{table(ident)}" + provenance_section(provenance))
    path = out / "adaptive.html"
    path.write_text(page_head("surrogate-cal: adaptive calibration") + body + "</body></html>", encoding="utf-8")
    (out / "adaptive.json").write_text(json.dumps({**res, "provenance": provenance}, indent=1, default=float),
                                       encoding="utf-8")
    return path
