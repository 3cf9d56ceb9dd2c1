"""Model building by forward selection of effects (``surrogate-cal diagnose``).

One step screens the candidates not yet in the model at its solution (`diagnose.rank`), refits the
best ones (`to_confirm`) and judges them (`diagnose.explain`). When an effect is needed and the
model refitted with it still does not fit (p < 0.01), the next step starts from that refit: the
signatures are measured again at its solution, and its Jacobian now holds the added strength, so a
second effect is judged by what it explains beyond the first (the same evidence criterion, z >= 3
and a lower AIC). The two best of a step whose signatures are nearly parallel ("cannot tell
apart") are both refitted, and the lower AIC chooses between them; the other stays a candidate
of the next step, where it is judged on top of the chosen one. Building stops when the model fits,
when no candidate is needed, when none is left, or after ``model.max_added`` effects.

`select_effects` takes the screen and the refit as functions, so the same logic runs on the DEM
(`diagnose.diagnose`) and on the linear stand-in of tests/surrogate_cal/test_forward_selection.py.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from surrogate_cal.loop.diagnose import Z_NEEDED, _row_label, explain, parallel_pair

if TYPE_CHECKING:
    from surrogate_cal.loop.results import ModelFit

FIT_P = 0.01  # a model with p >= FIT_P fits within the uncertainties (the verdicts' threshold)


def fits(fit: "ModelFit") -> bool:
    return fit.fit_dof > 0 and fit.p_value >= FIT_P


def to_confirm(ranked: list[dict], confirm_top: int, pair: dict | None) -> list[dict]:
    """The candidates a refit can matter for: the best ``confirm_top`` that remove chi-square at a
    lower AIC (dAIC < -2; a refit of any other cannot change the verdict), and both of a parallel
    pair at the top, so that their refits choose between them."""
    picks = [e for e in ranked[:confirm_top] if e["score"] > 0 and e["delta_aic"] < -2]
    if pair is not None and confirm_top > 0:
        picks += [e for e in ranked[:2] if e not in picks and e["score"] > 0 and e["delta_aic"] < -2]
    return picks


def select_effects(base: "ModelFit", pool: list[str], screen: Callable, refit: Callable, confirm_top: int,
                   max_added: int, addable: Callable | None = None) -> list[dict]:
    """Forward selection from ``base`` over the effects of ``pool`` (module docstring).

    screen(fit, names) -> ranked candidates (as `diagnose.rank`); refit(fit, name) -> a confirmed
    refit: {"name", "chi2", "chi2_per_dof", "p_value", "aic", "fit", ...}; addable(fit, name) -> whether
    the effect can join that fit's model (None: any not in it yet). Returns the steps, each
    {"model": the fit screened, "candidates", "ranked", "confirmed", "verdict" (`explain`),
    "added": the effect kept or None, "stop": why building ended after it or None}."""
    steps, current = [], base
    while True:
        cands = [c for c in pool if c not in current.effects and (addable is None or addable(current, c))]
        if not cands:
            if steps:
                steps[-1]["stop"] = "no candidate left"
            break
        ranked = screen(current, cands)
        pair = parallel_pair(current, ranked)
        confirmed = [refit(current, e) for e in to_confirm(ranked, confirm_top, pair)]
        words = explain(current, ranked, confirmed)
        step = {"model": current, "candidates": cands, "ranked": ranked, "confirmed": confirmed,
                "verdict": words, "added": None, "stop": None}
        steps.append(step)
        nxt = next((c["fit"] for c in confirmed if c["name"] == words["winner"]), None)
        if not words["needed"] or nxt is None:
            step["stop"] = "no candidate needed" if not words["needed"] else "not refitted (model.confirm_top 0)"
            if words["needed"]:
                step["added"] = words["winner"]
            break
        step["added"] = words["winner"]
        if fits(nxt):
            step["stop"] = "fits"
            break
        if sum(s["added"] is not None for s in steps) >= max_added:
            step["stop"] = "max_added"
            break
        current = nxt
    return steps


def final_fit(steps: list[dict]) -> "ModelFit | None":
    """The model the building ended with when it added an effect (the refit of the last effect
    added, or the model of the last step when that step added none); None when nothing was added."""
    if not any(s["added"] for s in steps):
        return None
    last = steps[-1]
    if not last["added"]:
        return last["model"]
    return next((c["fit"] for c in last["confirmed"] if c["name"] == last["added"]), None)


def _label(effects) -> str:
    return "the friction-only model" if not effects else "the model with " + " + ".join(effects)


def verdict_text(steps: list[dict], base_effects, max_added: int) -> list[str]:
    """The verdict of every step (later ones prefixed with the model they start from) and, when an
    effect was added, what the building found: the model that fits, or what still fails, what was
    tried on top, and what to measure next."""
    if not steps:
        return []
    text = list(steps[0]["verdict"]["text"])
    for s in steps[1:]:
        on = " + ".join(e for e in s["model"].effects if e not in base_effects)
        text += [f"On top of {on}: {t}" for t in s["verdict"]["text"]]
    added = [s["added"] for s in steps if s["added"]]
    final = final_fit(steps)
    if final is None:
        return text
    last = steps[-1]
    name = _label([e for e in final.effects])
    stat = f"chi-square per dof {final.chi2_per_dof:.2f}, p = {final.p_value:.2g}"
    if fits(final):
        order = " then ".join(added)
        text.append(f"Model built: {name} fits the measurements ({stat}); effects added in this order: {order}.")
        return text
    worst = sorted((i for i in final.cal_rows), key=lambda i: -abs(final.rows[i]["z"]))[:3]
    misses = "; ".join(f"{_row_label(final, i)} z = {final.rows[i]['z']:+.2f}" for i in worst)
    if last["stop"] == "max_added":
        why = (f"building stopped at model.max_added = {max_added} effect(s); raise it to try the remaining "
               f"candidates ({', '.join(c for c in last['candidates'] if c not in final.effects)}) on top")
    elif last["stop"] == "no candidate left":
        why = "every candidate is in the model"
    else:
        tried = ", ".join(f"{e['name']} (z = {e['z']:.2f})" for e in last["ranked"])
        why = f"tried on top of it, none is needed: {tried}"
    text.append(f"{name[0].upper() + name[1:]} still does not fit ({stat}): {why}. It misses most {misses}. Next: measure "
                f"more conditions near those rows, or look for an effect outside the library; an effect whose "
                f"evidence reaches z = {Z_NEEDED:.0f} there would be found.")
    return text
