"""Calibrate a model version against a measurements table (the model-vs-measurement loop).

The ``model`` section of a config says what is calibrated against the measurements::

    model:
      factors: [soil_soil.static_friction, soil_soil.rolling_friction, soil_steel.static_friction]
      effects: []                # switched-on effects (surrogate_cal.loop.effects); their parameters join the factors
      candidates: null           # effects `diagnose` may propose (null = every registered one not on)
      points: null               # design points (null = points_per_parameter x parameters); Latin hypercube
      points_per_parameter: 6
      design_seed: 5
      seed: 1                    # DEM seed of the design runs
      verify_seeds: [101, 102, 103]
      signature_seeds: null      # diagnose's signature runs (null = verify_seeds + 1000)
      surrogate: gp
      std_floor: 0.0             # floors of a measurement's uncertainty (surrogate_cal.loop.measurements)
      rel_std_floor: 0.0
      effect_ranges: {}          # parameter -> {low, high}, overriding an effect's default range
      reuse_base: false          # added effects: the base design's runs + a design for the new parameters only

A model version = the base factors + the effects switched on. Its fit (`fit_model`):

1. a Latin hypercube over its parameters (coded box of their ranges); the DEM runs every
   distinct condition set of the measurements (test + conditions) at every point, through the
   results store (a rerun of a version, or a run another stage made at the same settings and
   seed, is reused). With ``reuse_base`` a version with added effects takes the base version's
   design runs as its points at the effects' off values (the same runs: cache hits once the base
   is fitted) plus a Latin hypercube of ``points_per_parameter`` x its new parameters over its
   whole box (`design_blocks`);
2. a surrogate (GP by default) per condition set;
3. the parameters minimising chi-square = sum over the ``calibrate`` rows of ((model - value) /
   sigma)^2 on the surrogates (SLSQP, many starts);
4. full DEM at the solution with ``verify_seeds`` for every condition set: the model value of each
   row is that mean, its band the mean's standard error (the run-to-run scatter the surrogate
   learnt from all the set's design runs, over sqrt(seeds)) with the surrogate's uncertainty;
   while the DEM there disagrees with a surrogate (beyond ``refine_z`` bands) and at most
   ``refine`` times, those runs join the surrogates' data (replicates at the solution) and steps
   3-4 repeat: the surrogates are then right where it matters (``refine_rounds`` in the result);
5. parameter 95 % intervals from the surrogates' Jacobian at the solution (linearised, chi-square
   weights, clipped to the ranges; `linear_intervals`); a parameter the data cannot pin down is
   "not identified" and gets its whole range; and the posterior on the surrogates
   (`surrogate_cal.loop.posterior`: MCMC, 95 % credible intervals), which follows degenerate valleys
   that the linearisation hides;
6. chi-square over the calibration rows of z = (DEM mean - measured) / sqrt(sigma^2 + band^2),
   referred to its own distribution for a correct model (`goodness`: a parametric bootstrap of
   the linearised bounded fit): ``dof`` is its mean (the DEM means carry noise the fit never saw,
   the fit absorbed part of the surrogates' error, parameters may sit at a bound), ``fit_dof`` the
   rows minus the rank of the parameters (what the data can test; 0: "the data cannot test this
   model"), ``p_value`` Satterthwaite's on the bootstrap's moments.
"""

from __future__ import annotations

import copy
import hashlib
import json
from typing import TYPE_CHECKING, Optional

import numpy as np
from pydantic import Field

from core.errors import ConfigError
from core.validation import Int, Model, Real, validate_model

from surrogate_cal.loop.results import ModelFit

if TYPE_CHECKING:
    from surrogate_cal.study import Study

Z95 = 1.959963984540054


class RangeSpec(Model):
    low: Real = Field(description="lower end")
    high: Real = Field(description="upper end")


class ModelSection(Model):
    factors: list[str] = Field(min_length=1, description="parameters calibrated against the measurements")
    effects: list[str] = Field(default_factory=list, description="switched-on effects (surrogate_cal.loop.effects)")
    candidates: Optional[list[str]] = Field(None, description="effects diagnose may propose (null = all not on)")
    points: Optional[Int] = Field(None, ge=3, description="design points of every version (null = "
                                                         "points_per_parameter x its parameter count)")
    points_per_parameter: Int = Field(6, ge=2, description="design points per parameter when points is null")
    design_seed: Int = Field(5, ge=0, description="seed of the Latin hypercube")
    seed: Int = Field(1, ge=0, description="DEM seed of the design runs")
    verify_seeds: list[int] = Field([101, 102, 103], min_length=2, description="DEM seeds at the solution")
    signature_seeds: Optional[list[int]] = Field(
        None, min_length=2, description="diagnose: DEM seeds of the effect signatures, at the solution and at each "
        "probe (common random numbers between the two); they must differ from verify_seeds, whose runs define "
        "the residuals, so that a signature's noise is independent of theirs (null = verify_seeds + 1000)")
    surrogate: str = Field("gp", description="surrogate kind or a name under calibration.surrogates")
    std_floor: Real = Field(0.0, ge=0, description="absolute floor of a measurement's uncertainty")
    rel_std_floor: Real = Field(0.0, ge=0, description="relative floor of a measurement's uncertainty")
    effect_ranges: dict[str, RangeSpec] = Field(default_factory=dict,
                                                description="parameter -> range, overriding an effect's default")
    probe_fraction: Real = Field(0.5, gt=0, le=1, description="diagnose: an effect's probe strength, as a "
                                                                "fraction of its range above its off value")
    confirm_top: Int = Field(1, ge=0, description="diagnose: refit the model with the best candidates, this many")
    max_added: Int = Field(3, ge=1, description="diagnose: at most this many effects added one after another "
                                                "(forward selection) while the model still does not fit")
    starts: Int = Field(30, ge=1, description="SLSQP starts of the calibration")
    refine: Int = Field(3, ge=0, description="at most this many rounds that add the DEM runs at the solution to "
                                             "the surrogates and search again, until the DEM there agrees with "
                                             "the surrogates (corrects them near the optimum)")
    refine_z: Real = Field(2.0, gt=0, description="agreement of DEM and surrogate at the solution that ends the "
                                                  "refinement: |DEM mean - prediction| <= refine_z x its band, "
                                                  "every condition set")
    reuse_base: bool = Field(False, description="a version with added effects reuses the base version's design "
                                                "runs (they are its points with the effects off) and adds "
                                                "points_per_parameter x its new parameters, instead of a full "
                                                "design of its own")


SIGNATURE_SEED_OFFSET = 1000


def signature_seeds(sec: "ModelSection") -> list[int]:
    """The DEM seeds of diagnose's signatures (``model.signature_seeds``, default verify_seeds + 1000)."""
    return list(sec.signature_seeds) if sec.signature_seeds is not None else \
        [s + SIGNATURE_SEED_OFFSET for s in sec.verify_seeds]


def model_section(raw: dict) -> ModelSection:
    src = str(raw.get("_source", "config"))
    sec = raw.get("model")
    if sec is None:
        raise ConfigError(f"{src}: no model section; fix: add one with at least `factors` "
                          "(see surrogate_cal/loop/model_fit.py or configs/paper.yaml)")
    m = validate_model(ModelSection, sec, f"{src}: model")
    from surrogate_cal.loop.effects import get_effect

    for e in m.effects + (m.candidates or []):
        get_effect(e, "model.effects")
    if m.effect_ranges:
        import difflib

        from surrogate_cal.loop.effects import effect_names

        known = {}
        for e in effect_names():
            try:
                known.update({p: e for p in get_effect(e).parameters(raw)})
            except (KeyError, TypeError, AttributeError, ConfigError):  # an effect that does not apply here
                continue
        for key, rng in m.effect_ranges.items():
            if key not in known:
                close = difflib.get_close_matches(key, list(known), n=1)
                raise ConfigError(
                    f"{src}: model.effect_ranges.{key}: not a parameter of any effect of this config; allowed: "
                    f"{', '.join(sorted(known)) or 'none'}." + (f" Did you mean {close[0]!r}?" if close else "")
                    + " fix: correct the name (a typo would silently keep the effect's default range)")
            if not rng.high > rng.low:
                raise ConfigError(f"{src}: model.effect_ranges.{key}: low {rng.low:g} >= high {rng.high:g}; allowed: "
                                  f"low < high; fix: swap or widen them")
    sig_seeds = signature_seeds(m)
    for key, seeds in (("verify_seeds", m.verify_seeds), ("signature_seeds", sig_seeds)):
        if len(set(seeds)) != len(seeds):
            dup = sorted({x for x in seeds if seeds.count(x) > 1})
            raise ConfigError(f"{src}: model.{key}: {seeds} repeats {dup}; allowed: distinct seeds (a repeated "
                              f"seed is the same DEM run twice and makes the standard error look smaller); "
                              f"fix: give each seed once")
    shared = sorted(set(m.verify_seeds) & set(sig_seeds))
    if shared:
        raise ConfigError(f"{src}: model.signature_seeds: {sig_seeds} shares {shared} with verify_seeds "
                          f"{m.verify_seeds}; allowed: seeds not in verify_seeds (the signatures' runs must be "
                          f"independent of the runs that define the residuals); fix: drop {shared} or set "
                          f"signature_seeds: null (verify_seeds + {SIGNATURE_SEED_OFFSET})")
    return m


def parameter_space(raw: dict, section: ModelSection, effects: list[str]) -> tuple[list, dict[str, float]]:
    """(doe factors, off values) of a model version: the base factors with their ``parameters``
    ranges, then each effect's parameters (range from ``effect_ranges``, else ``parameters``,
    else the effect's default)."""
    from surrogate_cal.loop.effects import get_effect

    from surrogate_cal.design.doe import make_factors

    ranges = raw.get("parameters") or {}
    spec, off = {}, {}
    for f in section.factors:
        if f not in ranges:
            raise ConfigError(f"model.factors: {f!r} has no range under parameters; "
                              f"parameters with ranges: {', '.join(ranges)}")
        spec[f] = (ranges[f]["low"], ranges[f]["high"])
    for e in effects:
        for name, (lo, hi, o) in get_effect(e).parameters(raw).items():
            if name in section.effect_ranges:
                lo, hi = section.effect_ranges[name].low, section.effect_ranges[name].high
            elif name in ranges:
                lo, hi = ranges[name]["low"], ranges[name]["high"]
            spec[name] = (lo, hi)
            off[name] = o
    return list(make_factors(spec)), off


def with_parameters(raw: dict, factors, effects: list[str] = ()) -> dict:
    """A copy of ``raw`` with the switches of ``effects`` on (e.g. the rolling model), their tied
    parameters declared (`surrogate_cal.loop.effects.with_ties`) and whose ``parameters`` give every
    factor its range (effect parameters included), so runs resolve and reports label them."""
    from surrogate_cal.loop.effects import get_effect, with_ties

    out = with_ties(raw, effects)  # tied effect parameters declared, so runs can set them
    for e in effects:
        eff = get_effect(e)
        if eff.switch_on is not None:
            eff.switch_on(out)
    params = dict(out.get("parameters") or {})
    for f in factors:
        params.setdefault(f.name, {"low": f.low, "high": f.high})
    out["parameters"] = params
    return out


def _points(cset, values: dict, seed: int):
    from surrogate_cal.runs.sweep import Point

    test, conditions = cset
    return Point.make(test, {**values, **dict(conditions)}, seed)


def fit_model(study: "Study", measurements, effects: list[str] | None = None, workers: int | None = None,
              progress=None) -> ModelFit:
    """Fit one model version (module docstring): the study's base model with ``effects`` added.
    Returns its `ModelFit`: effects, parameters, intervals, per-row comparison and what the
    diagnosis computes from."""
    from dataclasses import replace

    from surrogate_cal.chain.calibration import surrogate_spec
    from surrogate_cal.design.doe import to_actual
    from surrogate_cal.loop.goodness import chi2_reference
    from surrogate_cal.loop.measurements import condition_sets
    from surrogate_cal.loop.censored import fit_censored
    from surrogate_cal.chain.pipeline import run_grid_censored
    from surrogate_cal.chain.search import slsqp_multistart
    from surrogate_cal.surrogates import make_surrogate

    raw, preset, sec, store = study.raw, study.preset, study.model, study.store
    effects = list(dict.fromkeys(sec.effects + list(effects or [])))
    factors, off = parameter_space(raw, sec, effects)
    raw_v = with_parameters(raw, factors, effects)
    names = [f.name for f in factors]
    d = len(factors)
    ms = list(measurements)
    sets = condition_sets(ms)
    cal_rows = [i for i, m in enumerate(ms) if m.role == "calibrate"]
    if not cal_rows:
        raise ConfigError("measurements: no row has role 'calibrate'; fix: mark the rows to fit as calibrate")
    blocks = design_blocks(raw, raw_v, sec, effects, factors, off)
    Xb, Yb, Bb, n_design_runs = [], [], [], 0
    for b_raw, b_coded, b_points in blocks:
        pts = [_points(cs, p, sec.seed) for cs in sets for p in b_points]
        y_b, bound_b = run_grid_censored(study, pts, (len(sets), len(b_points)), workers, progress,
                                         "model design", config=b_raw)
        Yb.append(y_b)
        Bb.append(bound_b)
        Xb.append(b_coded)
        n_design_runs += len(pts)
    X, Y, B = np.vstack(Xb), np.hstack(Yb), np.hstack(Bb)
    sname, sspec = surrogate_spec(study.calibration, sec.surrogate) if study.has_calibration else \
        (sec.surrogate, {"kind": sec.surrogate})
    set_of = {cs: j for j, cs in enumerate(sets)}
    row_set = [set_of[m.key] for m in ms]
    targets = {str(i): (ms[i].value, ms[i].sigma) for i in cal_rows}
    Xs, Ys, Bs = [X.copy() for _ in sets], [Y[j].copy() for j in range(len(sets))], [B[j].copy() for j in range(len(sets))]
    verify_runs, n_censored = 0, int(np.isfinite(B).sum())
    rounds = []
    for round_ in range(1 + sec.refine):
        surs = []
        for j, cs in enumerate(sets):
            ok = np.isfinite(Ys[j]) | np.isfinite(Bs[j])  # a censored run counts (surrogate_cal.loop.censored)
            if ok.sum() < d + 2:
                raise ConfigError(f"model: only {int(ok.sum())} of {len(X)} design runs of {cs[0]} {dict(cs[1])} "
                                  "succeeded; fix: check the failed runs in the store")
            surs.append(fit_censored(lambda: make_surrogate(sspec, "model.surrogate"), Xs[j], Ys[j], Bs[j],
                                     names)[0])
        preds = {str(i): (lambda Xc, _s=surs[row_set[i]]: _s.predict(Xc)) for i in cal_rows}
        cands = slsqp_multistart(preds, targets, d, sec.starts, sec.design_seed + round_)
        x_hat = min(cands, key=lambda c: c.misfit).coded
        params = dict(zip(names, map(float, to_actual(x_hat[None, :], factors)[0])))
        # full DEM at the solution; all but the last round feed it back into the surrogates
        vpts = [_points(cs, params, s) for cs in sets for s in sec.verify_seeds]
        V, VB = run_grid_censored(study, vpts, (len(sets), len(sec.verify_seeds)), workers, progress,
                                  "model verify", config=raw_v)
        verify_runs += len(vpts)
        n_censored += int(np.isfinite(VB).sum())
        dem = _dem_means(surs, x_hat, V, VB)
        agree = _agreement(surs, x_hat, dem)
        rounds.append({"round": round_, "parameters": params, "max_z": float(np.max(np.abs(agree)))})
        if round_ < sec.refine and np.max(np.abs(agree)) > sec.refine_z:
            for j in range(len(sets)):
                Xs[j] = np.vstack([Xs[j], np.repeat(x_hat[None, :], V.shape[1], 0)])
                Ys[j] = np.concatenate([Ys[j], V[j]])
                Bs[j] = np.concatenate([Bs[j], VB[j]])
        else:
            break
    warnings = []
    if rounds[-1]["max_z"] > sec.refine_z:
        warnings.append(f"the surrogates still disagree with the DEM at the solution after {len(rounds) - 1} "
                        f"refinement round(s): max |DEM mean - prediction| = {rounds[-1]['max_z']:.2f} bands, above "
                        f"model.refine_z = {sec.refine_z:g}; the solution may not be the surrogates' optimum of the "
                        f"DEM (raise model.refine, now {sec.refine}, or add design points)")
    dem_mean = np.array([m["mean"] for m in dem])
    dem_se, latent = _band_parts(surs, x_hat, dem)
    band = np.hypot(dem_se, latent)
    for j, (cs, m) in enumerate(zip(sets, dem)):
        if m["censored"]:
            bound = float(np.nanmin(VB[j]))
            warnings.append(
                f"{cs[0]} {conditions_text(cs[1]) or '(one condition set)'}: {m['censored']} of {m['n']} runs at the solution gave no value, only that "
                f"it lies above {bound:.3g} (censored); the model value {m['mean']:.3g} is the censored-normal "
                "estimate" + (" from the surrogate's prediction there, as every run is censored: the DEM only says "
                              "'above'" if m["all_censored"] else ""))
    rows = []
    for i, m in enumerate(ms):
        j = row_set[i]
        total = float(np.sqrt(m.sigma ** 2 + band[j] ** 2))
        res = float(dem_mean[j] - m.value)
        rows.append({"line": m.line, "test": m.test, "quantity": m.quantity, "conditions": dict(m.conditions),
                     "settings": dict(m.settings),
                     "role": m.role, "measured": m.value, "sigma": m.sigma, "model": float(dem_mean[j]),
                     "model_band": float(band[j]), "surrogate": float(surs[j].predict(x_hat)[0]),
                     "censored_runs": dem[j]["censored"],
                     "residual": res, "z": res / total, "total_sigma": total, "set": j})
    z_cal = np.array([rows[i]["z"] for i in cal_rows])
    chi2 = float(np.sum(z_cal ** 2))
    J_raw = _jacobian(surs, row_set, cal_rows, x_hat)
    # the chi-square's own reference (surrogate_cal.loop.goodness): the DEM means at the solution carry
    # noise the fit never saw, the fit absorbed part of the surrogates' error, and parameters may
    # sit at a bound (a parametric bootstrap of the linearised bounded fit)
    cal_sets = [row_set[i] for i in cal_rows]
    ref = chi2_reference([rows[i]["sigma"] for i in cal_rows], dem_se[cal_sets], cal_sets, J_raw,
                         latent[cal_sets], x_hat)
    dof = ref.dof
    # linearised parameter intervals (coded -> actual)
    J = J_raw / np.array([rows[i]["total_sigma"] for i in cal_rows])[:, None]
    rank, intervals = linear_intervals(J, factors, params)
    meas_sha = measurements_sha(ms)
    per_test = {}
    for t in sorted({m.test for m in ms}):
        zs = [rows[i]["z"] for i in cal_rows if ms[i].test == t]
        zv = [r["z"] for r in rows if r["test"] == t and r["role"] == "validate"]
        per_test[t] = {"rms_z": float(np.sqrt(np.mean(np.square(zs)))) if zs else None,
                       "rms_z_validate": float(np.sqrt(np.mean(np.square(zv)))) if zv else None}
    vkey = hashlib.sha256(json.dumps([meas_sha, sorted(effects), preset, names, sec.model_dump()],
                                     sort_keys=True, default=str).encode()).hexdigest()
    store.record_version(vkey, meas_sha, effects, {
        "chi2": chi2, "dof": dof, "fit_dof": ref.fit_dof, "chi2_per_dof": chi2 / dof if dof > 0 else None,
        "parameters": params,
        "intervals": intervals, "per_test": per_test, "preset": preset})
    fit = ModelFit(
        version=vkey, measurements_sha256=meas_sha, per_test=per_test,
        effects=effects, parameters=params, intervals=intervals, rows=rows,
        chi2=chi2, dof=dof, fit_dof=ref.fit_dof, chi2_per_dof=chi2 / dof if dof > 0 else float("nan"),
        p_value=ref.p_value(chi2),
        n_calibrate=len(cal_rows), n_parameters=d, effective_parameters=rank, points=int(len(X)),
        sets=[{"test": t, "conditions": dict(c)} for t, c in sets],
        dem_runs=int(n_design_runs + verify_runs), censored_runs=n_censored, surrogate=sname,
        refine_rounds=rounds, warnings=warnings,
        study=study, config=raw_v, factors=factors, off=off, surrogates=surs, x_hat=x_hat, condition_sets=sets,
        row_set=row_set, cal_rows=cal_rows, measurements=ms, verify_values=V, jacobian=J,
        free=np.abs(x_hat) < 1 - 1e-6,
    )
    # the posterior on the surrogates (surrogate_cal.loop.posterior)
    from surrogate_cal.loop.posterior import sample

    post = sample(fit)
    warnings = warnings + post["warnings"]
    if fit.fit_dof > 0 and fit.p_value < 0.01:
        warnings.append(f"this model does not fit the measurements (p = {fit.p_value:.2g}): its posterior is that "
                        "of a wrong model, and its mass goes where the surrogates are least certain (often "
                        "a bound), not to the truth; read the posterior of a model that fits")
    return replace(fit, posterior={k: v for k, v in post.items() if k != "samples"},
                   posterior_samples=post["samples"], warnings=warnings)


def seen_directions(J: np.ndarray, rel_tol: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """The parameter directions the rows of ``J`` (rows x parameters) tell apart: the singular
    values above ``rel_tol`` of the largest and their right singular vectors as columns,
    (rank,), (parameters, rank); rank 0 for an empty or non-finite J."""
    k = J.shape[1]
    if not (J.size and np.all(np.isfinite(J))):
        return np.zeros(0), np.zeros((k, 0))
    _, sv, Vt = np.linalg.svd(J, full_matrices=False)
    keep = sv > rel_tol * sv.max() if sv.max() > 0 else np.zeros(sv.shape, bool)
    return sv[keep], Vt[keep].T


def linear_intervals(J: np.ndarray, factors, params: dict) -> tuple[int, dict]:
    """Linearised 95 % intervals of the parameters from the standardised Jacobian ``J`` (rows x
    parameters, coded units), and the number of parameter directions the data tell apart.

    A parameter is *identified* only if its own direction lies in the row space of J (the data
    constrain it whatever the other parameters do) and its coded sd is below 0.5 (a 95 % interval
    narrower than about its range). A parameter outside the row space (fewer rows than
    parameters, a derivative of zero, two parameters the data see only together) has no finite
    sd: ``sd`` is None and its interval is its whole range. Intervals are clipped to the range
    (the fit never leaves it); ``clipped`` says where.
    """
    sv, V = seen_directions(J)
    rank = len(sv)
    inside = np.sum(V ** 2, axis=1)  # |projection of e_k on the directions the data see|^2
    cov = (V / sv ** 2) @ V.T
    intervals = {}
    for j, f in enumerate(factors):
        half = 0.5 * (f.high - f.low)
        value = params[f.name]
        seen = inside[j] > 1.0 - 1e-6
        if seen:
            sd = float(np.sqrt(max(cov[j, j], 0.0)) * half)
            lo, hi = value - Z95 * sd, value + Z95 * sd
        else:
            sd, lo, hi = None, f.low, f.high
        intervals[f.name] = {
            "value": value, "sd": sd, "low95": float(max(lo, f.low)), "high95": float(min(hi, f.high)),
            "identified": bool(seen and sd < 0.5 * half),
            "clipped": [name for name, c in (("low", lo < f.low), ("high", hi > f.high)) if c],
            "range": [f.low, f.high],
        }
    return rank, intervals


def design_blocks(raw: dict, raw_v: dict, sec: ModelSection, effects: list[str], factors, off: dict) -> list[tuple]:
    """The design of a model version as blocks (config to run with, coded points in the version's
    space, parameter values per point); ``raw_v`` is the version's config (`with_parameters`). One block, a Latin hypercube of ``points`` (or
    ``points_per_parameter`` x parameters) over the whole box; with ``reuse_base`` and effects
    added to the base version (none that switches a model setting, whose runs differ from the
    base's), two: the base version's own design (its config and values, so its stored runs are
    cache hits; coded here with the added parameters at their off values) and a Latin hypercube of
    ``points_per_parameter`` x the added parameters over the whole box."""
    from surrogate_cal.loop.effects import get_effect

    from surrogate_cal.design.doe import make_design, to_actual

    def lhs(fs, n):
        X = np.asarray(make_design({"kind": "latin_hypercube", "n": n, "seed": sec.design_seed}, fs).coded)
        return X, [dict(zip([f.name for f in fs], map(float, a))) for a in to_actual(X, fs)]

    added = [e for e in effects if e not in sec.effects]
    base_ok = sec.reuse_base and added and all(get_effect(e).switch_on is None for e in added)
    if not base_ok:
        X, values = lhs(factors, sec.points or sec.points_per_parameter * len(factors))
        return [(raw_v, X, values)]
    base_factors, _ = parameter_space(raw, sec, sec.effects)
    base_names = [f.name for f in base_factors]
    Xb, vb = lhs(base_factors, sec.points or sec.points_per_parameter * len(base_factors))
    coded = np.zeros((len(Xb), len(factors)))
    for k, f in enumerate(factors):
        if f.name in base_names:
            coded[:, k] = Xb[:, base_names.index(f.name)]
            continue
        c = 2.0 * (off[f.name] - f.low) / (f.high - f.low) - 1.0
        if not -1.0 - 1e-9 <= c <= 1.0 + 1e-9:
            raise ConfigError(f"model.reuse_base: {f.name} is off at {off[f.name]:g}, outside its range "
                              f"[{f.low:g}, {f.high:g}], so the base version's runs are not points of this "
                              "version; fix: widen the range to include the off value or set reuse_base: false")
        coded[:, k] = c
    Xn, vn = lhs(factors, sec.points_per_parameter * (len(factors) - len(base_factors)))
    return [(with_parameters(raw, base_factors, sec.effects), coded, vb), (raw_v, Xn, vn)]


def conditions_text(conditions) -> str:
    """Conditions (key, value) as 'mass 0.2, ...' (the last part of each key); '' when none."""
    return ", ".join(f"{k.split('.')[-1]} {v:g}" if isinstance(v, float) else f"{k.split('.')[-1]} {v}"
                     for k, v in conditions)


def _dem_means(surs, x, V, VB) -> list[dict]:
    """Per condition set, the mean of the DEM runs at x and its standard error, censored runs
    included (`censored.mean_and_se`, the run scatter the surrogate learnt from all the set's runs:
    the sd of a few seeds alone is itself very uncertain); a set whose runs are all censored takes
    the surrogate's prediction there as its prior."""
    from surrogate_cal.loop.censored import mean_and_se

    out = []
    for j, s in enumerate(surs):
        prior = (float(s.predict(x)[0]), max(float(s.latent_std(x)[0]), s.noise_std() * 1e-3))
        out.append(mean_and_se(V[j], VB[j], s.noise_std(), prior))
    return out


def _band_parts(surs, x, dem) -> tuple[np.ndarray, np.ndarray]:
    """Per condition set, the two parts of the band of the DEM mean at x: the mean's standard
    error (`_dem_means`) and the surrogate's latent std (its own uncertainty there)."""
    dem_se = np.array([m["se"] for m in dem])
    latent = np.array([float(s.latent_std(x)[0]) for s in surs])
    return dem_se, latent


def _agreement(surs, x, dem) -> np.ndarray:
    """Per condition set: (DEM mean at x - surrogate prediction) / its band (`_band_parts`)."""
    pred = np.array([float(s.predict(x)[0]) for s in surs])
    return (np.array([m["mean"] for m in dem]) - pred) / np.maximum(np.hypot(*_band_parts(surs, x, dem)), 1e-12)


def measurements_sha(ms) -> str:
    """SHA-256 of a measurements table's content (test, conditions, value, sigma, role per row)."""
    text = json.dumps([[m.test, m.quantity, [list(c) for c in m.conditions], m.value, m.sigma, m.role]
                       + ([[list(c) for c in m.settings]] if m.settings else []) for m in ms], default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _jacobian(surs, row_set, rows, x, h: float = 0.02) -> np.ndarray:
    """d(surrogate of each row's set)/d(coded x) by central differences (one-sided at a bound)."""
    d = x.size
    J = np.zeros((len(rows), d))
    for k in range(d):
        lo, hi = x.copy(), x.copy()
        lo[k] = max(-1.0, x[k] - h)
        hi[k] = min(1.0, x[k] + h)
        for r, i in enumerate(rows):
            s = surs[row_set[i]]
            J[r, k] = (s.predict(hi)[0] - s.predict(lo)[0]) / (hi[k] - lo[k])
    return J
