"""Second-order response surface with a Design-Expert style ANOVA.

`fit_rsm(X_coded, y, names)` fits the full quadratic model in coded units by ordinary least
squares (statsmodels) and returns an `RSMFit` with:

- ``anova``: a pandas DataFrame in Design-Expert's layout: rows Model, one per term (A, B, ..., AB,
  ..., A^2, ...), Residual, Lack of Fit, Pure Error, Cor Total; columns ``sum_sq``, ``df``,
  ``mean_sq``, ``F``, ``p``, ``mark`` (``**`` p < 0.01, ``*`` p < 0.05). Term sums of squares are
  partial (Type III, what Design-Expert shows for response surfaces): the increase of the residual
  sum of squares when that one term is left out. Lack of fit is tested against pure error from
  replicated points (rows with identical coded settings, e.g. the centre points).
- ``stats``: std. dev. (root mean square error), mean, CV % (100 std. dev. / mean), R2, adjusted R2,
  predicted R2 (1 - PRESS / SS_total, PRESS from the leave-one-out residuals e_i / (1 - h_ii)),
  adequate precision ((max yhat - min yhat) / sqrt(p sigma^2 / n), Design-Expert's signal-to-noise
  ratio; > 4 is adequate) and PRESS.
- ``coefficients``: estimate, standard error, 95 % interval, t, p per term (coded units).
- ``equation_coded()`` / ``equation_actual(factors)``: the final equations as text and as
  coefficients; actual units substitute x = (v - centre) / half-range.

``backward=True`` (or `RSMFit.reduced`) removes, one at a time, the least significant term with
p above ``alpha_out`` that no remaining higher-order term contains (model hierarchy, as
Design-Expert keeps it).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats as sps

LETTERS = "ABCDEFGHJKLMNPQRSTUVWXYZ"  # Design-Expert skips I and O


@dataclass(frozen=True)
class Term:
    """A model term: the factor indices it multiplies (() = intercept, (0,) = A, (0, 1) = AB,
    (0, 0) = A^2)."""

    factors: tuple[int, ...]

    @property
    def label(self) -> str:
        if not self.factors:
            return "Intercept"
        if len(self.factors) == 2 and self.factors[0] == self.factors[1]:
            return f"{LETTERS[self.factors[0]]}^2"
        return "".join(LETTERS[i] for i in self.factors)

    def column(self, X: np.ndarray) -> np.ndarray:
        out = np.ones(X.shape[0])
        for i in self.factors:
            out = out * X[:, i]
        return out

    def contains(self, other: "Term") -> bool:
        """True when ``other`` is a lower-order part of this term (A is in AB and in A^2)."""
        if len(other.factors) >= len(self.factors) or not other.factors:
            return False
        return all(i in self.factors for i in other.factors)


def quadratic_terms(k: int) -> list[Term]:
    """Intercept, k linear, k(k-1)/2 two-factor interactions, k squares (Design-Expert order)."""
    terms = [Term(())] + [Term((i,)) for i in range(k)]
    terms += [Term((i, j)) for i, j in itertools.combinations(range(k), 2)]
    terms += [Term((i, i)) for i in range(k)]
    return terms


def _ols(X: np.ndarray, y: np.ndarray):
    import statsmodels.api as sm

    return sm.OLS(y, X).fit()


def _mark(p: float) -> str:
    return "**" if p < 0.01 else ("*" if p < 0.05 else "")


@dataclass
class RSMFit:
    names: tuple[str, ...]
    terms: list[Term]
    X: np.ndarray  # coded settings (n, k)
    y: np.ndarray
    result: object  # statsmodels results
    anova: pd.DataFrame
    stats: dict
    coefficients: pd.DataFrame
    removed: list[str] = field(default_factory=list)

    def predict(self, X_coded) -> np.ndarray:
        X = np.atleast_2d(np.asarray(X_coded, dtype=float))
        M = np.column_stack([t.column(X) for t in self.terms])
        return M @ np.asarray(self.result.params)

    def predict_se(self, X_coded) -> np.ndarray:
        """Standard error of the fitted mean at coded points (from the coefficient covariance)."""
        X = np.atleast_2d(np.asarray(X_coded, dtype=float))
        M = np.column_stack([t.column(X) for t in self.terms])
        cov = np.asarray(self.result.cov_params())
        return np.sqrt(np.einsum("ij,jk,ik->i", M, cov, M))

    def significant_pairs(self, alpha: float = 0.05) -> list[tuple[int, int, str]]:
        """Factor pairs worth a response-surface plot, most significant first, as (i, j, reason):
        pairs whose interaction term has p < ``alpha``; then pairs of factors that each have a
        significant linear or squared term; if neither exists, the two factors with the smallest
        linear p-value (reason says so). Terms removed by backward elimination count as not
        significant."""
        def p_of(t):
            return float(self.anova.loc[t.label, "p"]) if t.label in self.anova.index else 1.0

        k = len(self.names)
        out, seen = [], set()
        inter = sorted((p_of(t), t.factors) for t in self.terms
                       if len(t.factors) == 2 and t.factors[0] != t.factors[1])
        for p, (i, j) in inter:
            if p < alpha:
                out.append((i, j, f"interaction {LETTERS[i]}{LETTERS[j]} p = {p:.3g}"))
                seen.add((i, j))
        best = {i: min([p_of(t) for t in self.terms if t.factors and set(t.factors) == {i}] or [1.0])
                for i in range(k)}
        sig = sorted((p, i) for i, p in best.items() if p < alpha)
        for a in range(len(sig)):
            for b in range(a + 1, len(sig)):
                i, j = sorted((sig[a][1], sig[b][1]))
                if (i, j) not in seen:
                    out.append((i, j, f"{LETTERS[i]} and {LETTERS[j]} each significant "
                                      f"(p = {best[i]:.3g}, {best[j]:.3g}), no significant interaction"))
                    seen.add((i, j))
        if not out and k >= 2:
            lin = sorted((p_of(Term((i,))), i) for i in range(k))
            i, j = sorted((lin[0][1], lin[1][1]))
            out.append((i, j, f"no significant pair at p < {alpha:g}; the two smallest linear p-values "
                              f"({LETTERS[i]}, {LETTERS[j]})"))
        return out

    def equation_coded(self, response: str = "Y") -> str:
        parts = []
        for t, b in zip(self.terms, self.result.params):
            parts.append(f"{b:+.6g}" + ("" if not t.factors else f" {t.label}"))
        return f"{response} = " + " ".join(parts).lstrip("+")

    def actual_coefficients(self, low, high) -> dict[str, float]:
        """The same polynomial in actual units: {'1': c0, 'v0': c, 'v0*v1': c, 'v0^2': c, ...} keyed by
        factor names."""
        low = np.asarray(low, float)
        high = np.asarray(high, float)
        mid, half = 0.5 * (low + high), 0.5 * (high - low)
        # x_i = (v_i - mid_i) / half_i = a_i v_i + b_i
        a, b = 1.0 / half, -mid / half
        out: dict[str, float] = {}

        def add(key, c):
            out[key] = out.get(key, 0.0) + c

        for t, beta in zip(self.terms, self.result.params):
            f = t.factors
            if not f:
                add("1", beta)
            elif len(f) == 1:
                i = f[0]
                add(self.names[i], beta * a[i])
                add("1", beta * b[i])
            else:
                i, j = f
                # (a_i v_i + b_i)(a_j v_j + b_j)
                key = f"{self.names[i]}^2" if i == j else f"{self.names[i]}*{self.names[j]}"
                add(key, beta * a[i] * a[j])
                if i == j:
                    add(self.names[i], beta * 2 * a[i] * b[i])
                else:
                    add(self.names[i], beta * a[i] * b[j])
                    add(self.names[j], beta * a[j] * b[i])
                add("1", beta * b[i] * b[j])
        return out

    def equation_actual(self, low, high, response: str = "Y") -> str:
        parts = []
        for key, c in self.actual_coefficients(low, high).items():
            parts.append(f"{c:+.6g}" + ("" if key == "1" else f" * {key}"))
        return f"{response} = " + " ".join(parts).lstrip("+")


def fit_rsm(X_coded, y, names, terms: list[Term] | None = None, backward: bool = False,
            alpha_out: float = 0.1) -> RSMFit:
    """Fit the quadratic (or the given ``terms``) and compute the ANOVA; see the module docstring."""
    X = np.asarray(X_coded, dtype=float)
    y = np.asarray(y, dtype=float)
    if X.ndim != 2 or X.shape[0] != y.shape[0]:
        raise ValueError(f"X_coded must be (n, k) with n = len(y) = {y.shape[0]}; got {X.shape}")
    names = tuple(names)
    if len(names) != X.shape[1]:
        raise ValueError(f"names: {len(names)} names for {X.shape[1]} factors")
    terms = list(terms) if terms is not None else quadratic_terms(X.shape[1])
    if X.shape[0] <= len(terms):
        raise ValueError(f"{X.shape[0]} runs cannot fit {len(terms)} terms; allowed: more runs than terms "
                         "(a central composite design with centre points has enough)")
    fit = _fit(X, y, names, terms)
    removed = []
    while backward:
        # removable: non-intercept terms that no remaining higher-order term contains
        cand = [(fit.anova.loc[t.label, "p"], t) for t in fit.terms
                if t.factors and not any(o.contains(t) for o in fit.terms)]
        cand = [c for c in cand if c[0] > alpha_out]
        if not cand:
            break
        worst = max(cand, key=lambda c: c[0])[1]
        removed.append(worst.label)
        fit = _fit(X, y, names, [t for t in fit.terms if t != worst])
    fit.removed = removed
    return fit


def _fit(X, y, names, terms) -> RSMFit:
    n = len(y)
    M = np.column_stack([t.column(X) for t in terms])
    res = _ols(M, y)
    resid = np.asarray(res.resid)
    sse = float(resid @ resid)
    p = len(terms)
    df_res = n - p
    mse = sse / df_res
    sst = float(np.sum((y - y.mean()) ** 2))
    rows = []
    ss_model = sst - sse
    df_model = p - 1
    rows.append(("Model", ss_model, df_model))
    for k, t in enumerate(terms):
        if not t.factors:
            continue
        keep = [j for j in range(p) if j != k]
        r2 = _ols(M[:, keep], y)
        rows.append((t.label, float(np.sum(np.asarray(r2.resid) ** 2)) - sse, 1))
    rows.append(("Residual", sse, df_res))
    # pure error from replicated settings
    _, inverse = np.unique(np.round(X, 12), axis=0, return_inverse=True)
    inverse = np.asarray(inverse).ravel()
    groups = [y[inverse == g] for g in range(inverse.max() + 1)]
    ss_pe = float(sum(np.sum((g - g.mean()) ** 2) for g in groups))
    df_pe = int(sum(len(g) - 1 for g in groups))
    df_lof = df_res - df_pe
    table = []
    for name, ss, df in rows:
        ms = ss / df if df > 0 else np.nan
        if name == "Residual":
            F = pval = np.nan
        else:
            F = ms / mse if mse > 0 else np.inf
            pval = float(sps.f.sf(F, df, df_res)) if np.isfinite(F) else 0.0
        table.append((name, ss, df, ms, F, pval))
    if df_pe > 0 and df_lof > 0:
        ms_lof, ms_pe = (sse - ss_pe) / df_lof, ss_pe / df_pe
        F = ms_lof / ms_pe if ms_pe > 0 else np.inf
        table.append(("Lack of Fit", sse - ss_pe, df_lof, ms_lof, F, float(sps.f.sf(F, df_lof, df_pe)) if np.isfinite(F) else 0.0))
        table.append(("Pure Error", ss_pe, df_pe, ms_pe, np.nan, np.nan))
    table.append(("Cor Total", sst, n - 1, np.nan, np.nan, np.nan))
    anova = pd.DataFrame(table, columns=["source", "sum_sq", "df", "mean_sq", "F", "p"]).set_index("source")
    anova["mark"] = [_mark(v) if np.isfinite(v) else "" for v in anova["p"]]
    h = np.asarray(res.get_influence().hat_matrix_diag)
    press = float(np.sum((resid / (1.0 - h)) ** 2))
    yhat = np.asarray(res.fittedvalues)
    sd = float(np.sqrt(mse))
    st = {
        "std_dev": sd, "mean": float(y.mean()), "cv_percent": 100.0 * sd / float(y.mean()) if y.mean() else np.nan,
        "r2": 1.0 - sse / sst, "adj_r2": 1.0 - (sse / df_res) / (sst / (n - 1)), "pred_r2": 1.0 - press / sst,
        "adeq_precision": float((yhat.max() - yhat.min()) / np.sqrt(p * mse / n)) if mse > 0 else np.inf,
        "press": press, "n": n, "terms": p,
    }
    ci = np.asarray(res.conf_int(0.05))
    coef = pd.DataFrame({
        "term": [t.label for t in terms], "estimate": np.asarray(res.params), "std_err": np.asarray(res.bse),
        "ci_low": ci[:, 0], "ci_high": ci[:, 1], "t": np.asarray(res.tvalues), "p": np.asarray(res.pvalues),
    }).set_index("term")
    return RSMFit(names, list(terms), X, y, res, anova, st, coef)
