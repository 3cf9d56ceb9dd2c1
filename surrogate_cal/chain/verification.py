"""Noise-aware verification: is a solution's DEM mean within the target's uncertainty?

A DEM run at a solution is one draw of a noisy response; one fast repose run scatters ~3 deg, so a
relative tolerance of 1 % on the mean of three runs decides nothing. Here the verified value is
the mean of the runs with its confidence interval, judged against a band around each target:

    band_j = max(band_sd x std_j, tolerance x |target_j|)

(``std_j``: the target's own uncertainty, e.g. the measurement's standard deviation; the
relative ``tolerance`` a floor). A solution **meets** target j when its mean response mu_j lies
in [target_j - band_j, target_j + band_j]. From n runs (mean m, sd s, t quantiles with n - 1
degrees of freedom):

- "met" for j when m - t(a_met) s / sqrt(n) >= target - band and m + t(a_met) s / sqrt(n) <=
  target + band (both one-sided bounds inside the band); "met" overall when every target is met;
- "not met" for j when m - t(a_not) s / sqrt(n) > target + band or m + t(a_not) s / sqrt(n) <
  target - band (the interval wholly outside); "not met" overall when any target is not met;
- else "undecided": seeds are added and the question asked again, at the looks n_1 < n_2 < ...
  (``min_seeds``, then about x ``growth`` each time, up to ``max_seeds``); still undecided at the
  cap, the verdict says so.

Error rates, over all looks and targets (Bonferroni; L looks, m targets): a_met = alpha / L (a
wrong "met" needs the one target that is outside to look inside, an intersection-union test: no
division by m), a_not = alpha / (2 L m) (a wrong "not met" needs any of m targets to look outside
on either side). So P(met | some mu_j outside its band) <= alpha and P(not met | every mu_j inside)
<= alpha, for normal run-to-run scatter; checked by simulation in
tests/surrogate_cal/test_verification.py. Runs that failed or gave no value do not count (n is
the number of values).
"""

from __future__ import annotations

import math
from typing import Callable, Mapping, Optional

import numpy as np
from pydantic import Field, model_validator
from scipy.stats import t as student_t

from core.validation import Int, Model, Real, fail


class VerificationSettings(Model):
    """How a solution is verified by full DEM (``calibration.verification``)."""

    band_sd: Real = Field(2.0, gt=0, description="a target is met when the DEM mean lies within band_sd x the "
                                                  "target's std of it (2: the measurement's 95 % range)")
    tolerance: Real = Field(0.0, ge=0, description="relative floor of the band (band = max(band_sd x std, "
                                                   "tolerance x |target|))")
    alpha: Real = Field(0.05, gt=0, lt=0.5, description="error rate of the decision, each way (a wrong 'met', a "
                                                        "wrong 'not met'), over all looks and targets")
    min_seeds: Optional[Int] = Field(None, ge=2, description="runs at the first look; null = as many as verify_seeds")
    max_seeds: Int = Field(12, ge=2, description="the most runs per target at one solution")
    growth: Real = Field(1.5, gt=1, description="each look has about growth x the runs of the one before")

    @model_validator(mode="after")
    def _ordered(self) -> "VerificationSettings":
        if self.min_seeds is not None and self.min_seeds > self.max_seeds:
            fail("min_seeds must be <= max_seeds", got={"min_seeds": self.min_seeds, "max_seeds": self.max_seeds},
                 allowed="min_seeds <= max_seeds", fix="raise max_seeds or lower min_seeds", sub="max_seeds")
        return self


def looks(first: int, cap: int, growth: float) -> list[int]:
    """The run counts at which the decision is taken: first, then about x growth each, up to cap."""
    out = [min(first, cap)]
    while out[-1] < cap:
        out.append(min(cap, max(out[-1] + 1, math.ceil(out[-1] * growth))))
    return out


def seed_list(verify_seeds, n: int) -> list[int]:
    """``verify_seeds``, continued by the integers after the largest of them, to n seeds."""
    seeds = list(dict.fromkeys(int(s) for s in verify_seeds))[:n]
    nxt = max(seeds) + 1 if seeds else 1
    while len(seeds) < n:
        seeds.append(nxt)
        nxt += 1
    return seeds


def band(value: float, std: float, s: VerificationSettings) -> float:
    return max(s.band_sd * float(std), s.tolerance * abs(float(value)))


def judge(values: Mapping[str, list], targets: Mapping[str, tuple[float, float]], s: VerificationSettings,
          n_looks: int) -> dict:
    """The decision from the runs so far (module docstring): per target its n, mean, sd, the
    interval at the 'met' level, the band and its decision; overall "met" | "not met" | "undecided"."""
    m = len(targets)
    a_met, a_not = s.alpha / n_looks, s.alpha / (2 * n_looks * m)
    per = {}
    for name, (value, std) in targets.items():
        v = np.array([x for x in values.get(name, []) if x is not None and np.isfinite(x)], float)
        half = band(value, std, s)
        row = {"n": int(v.size), "target": float(value), "target_std": float(std), "band": half,
               "band_low": float(value) - half, "band_high": float(value) + half,
               "mean": float(v.mean()) if v.size else float("nan"),
               "sd": float(v.std(ddof=1)) if v.size > 1 else float("nan")}
        if v.size < 2:
            row.update(low=float("nan"), high=float("nan"), decision="undecided")
        else:
            se = row["sd"] / math.sqrt(v.size)
            t_met, t_not = student_t.isf(a_met, v.size - 1), student_t.isf(a_not, v.size - 1)
            low, high = row["mean"] - t_met * se, row["mean"] + t_met * se
            if low >= row["band_low"] and high <= row["band_high"]:
                decision = "met"
            elif row["mean"] - t_not * se > row["band_high"] or row["mean"] + t_not * se < row["band_low"]:
                decision = "not met"
            else:
                decision = "undecided"
            row.update(low=float(low), high=float(high), decision=decision)
        per[name] = row
    decisions = [r["decision"] for r in per.values()]
    overall = "not met" if "not met" in decisions else "met" if all(d == "met" for d in decisions) else "undecided"
    return {"decision": overall, "targets": per, "confidence": 1 - a_met}


def verify_sequential(run: Callable[[list[int]], dict[str, list]], targets: Mapping[str, tuple[float, float]],
                      s: VerificationSettings, verify_seeds, fixed: bool = False) -> dict:
    """Verify one solution: ``run(seeds)`` -> {target name: values at those seeds (None: no value)};
    runs are added look by look until the decision is taken or the cap is reached (``fixed``: the
    given seeds only, one look). Returns the last `judge` with the seeds used, the looks and each
    look's decision."""
    first = len(list(verify_seeds)) if fixed else (s.min_seeds or len(list(verify_seeds)))
    plan = [len(list(verify_seeds))] if fixed else looks(max(first, 2), max(s.max_seeds, first), s.growth)
    seeds = list(verify_seeds) if fixed else seed_list(verify_seeds, plan[-1])
    values: dict[str, list] = {n: [] for n in targets}
    history, done = [], 0
    for n in plan:
        got = run(seeds[done:n])
        for name in targets:
            values[name].extend(got.get(name, []))
        done = n
        verdict = judge(values, targets, s, len(plan))
        history.append({"seeds": n, "decision": verdict["decision"]})
        if verdict["decision"] != "undecided":
            break
    return {**verdict, "seeds": seeds[:done], "values": {k: list(v) for k, v in values.items()}, "looks": history,
            "planned_looks": plan, "capped": verdict["decision"] == "undecided"}


def decision_text(v: dict) -> str:
    """One line: the decision, the seeds, each target's mean and interval against its band."""
    parts = [f"{n}: {r['mean']:.4g} [{r['low']:.4g}, {r['high']:.4g}] vs {r['target']:g} +- {r['band']:.3g}"
             for n, r in v["targets"].items()]
    tail = " (the cap of seeds: more runs, or a wider band, would decide)" if v.get("capped") else ""
    return f"{v['decision']} after {len(v['seeds'])} seeds{tail}: " + "; ".join(parts)
