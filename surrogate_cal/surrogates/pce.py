"""Polynomial chaos expansion (PCE) on the coded box, with sparse selection by hybrid LARS.

The coded factors are taken as independent and uniform on [-1, 1], so the basis is products of
orthonormal Legendre polynomials ``sqrt(2n + 1) P_n``. The candidate terms are the multi-indices
``a`` with ``(sum a_i^q)^(1/q) <= degree`` (q = 1: total degree; q < 1 drops high interactions).

``selection: lars`` is the hybrid LARS of Blatman & Sudret (2011, J. Comput. Phys. 230): the
LARS path orders the non-constant terms; every active set along the path (constant always kept)
is refitted by least squares and scored by its analytic leave-one-out error (PRESS from the hat
matrix diagonal) times the small-sample correction ``n/(n-p) (1 + tr((A'A)^-1))``; the best set
is kept. ``selection: ols`` fits the full candidate basis. With ``max_degree`` the degrees
``degree .. max_degree`` are tried and the one with the smallest corrected LOO error kept.

Sobol indices follow from the coefficients in closed form (Sudret 2008).
"""

from __future__ import annotations

import warnings
from typing import Literal, Optional

import numpy as np
from pydantic import Field
from scipy.linalg import solve_triangular
from sklearn.linear_model import lars_path

from core.validation import Int, Model, Real

from surrogate_cal.surrogates.base import Surrogate, register_surrogate


def multi_indices(k: int, degree: int, q: float = 1.0) -> np.ndarray:
    """Multi-indices (p, k) with q-norm <= degree, the constant first, then by total degree."""
    def rec(k, p):
        if k == 0:
            yield ()
            return
        for a in range(p + 1):
            for rest in rec(k - 1, p - a):
                yield (a,) + rest

    idx = np.array(sorted(rec(k, degree), key=lambda a: (sum(a), tuple(-v for v in a))), dtype=int)
    keep = (idx.astype(float) ** q).sum(axis=1) ** (1.0 / q) <= degree + 1e-9
    return idx[keep].reshape(-1, k)


def legendre_table(X: np.ndarray, degree: int) -> np.ndarray:
    """Orthonormal Legendre values (n, k, degree + 1) by the three-term recurrence."""
    L = np.empty(X.shape + (degree + 1,))
    L[..., 0] = 1.0
    if degree >= 1:
        L[..., 1] = X
    for m in range(1, degree):
        L[..., m + 1] = ((2 * m + 1) * X * L[..., m] - m * L[..., m - 1]) / (m + 1)
    return L * np.sqrt(2 * np.arange(degree + 1) + 1.0)


def basis(X: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Basis matrix (n, p) of the multi-indices ``alpha`` (p, k) at coded X (n, k)."""
    L = legendre_table(X, int(alpha.max(initial=0)))
    return L[:, np.arange(X.shape[1])[None, :], alpha].prod(axis=2)


def _ols(A: np.ndarray, y: np.ndarray):
    """Least squares via QR: coefficients, R, residuals, hat diagonal, tr((A'A)^-1)."""
    Q, R = np.linalg.qr(A)
    d = np.abs(np.diag(R))
    if d.min() <= 1e-10 * d.max():
        raise ValueError(f"pce: the {A.shape[1]}-term basis matrix is rank deficient on these {A.shape[0]} runs; "
                         "fix: use more distinct design points, a lower degree or selection: lars")
    coef = solve_triangular(R, Q.T @ y)
    Rinv = solve_triangular(R, np.eye(R.shape[0]))
    return coef, R, y - A @ coef, (Q ** 2).sum(axis=1), float((Rinv ** 2).sum())


def _score(r, h, tr_inv, n, p):
    """(PRESS / n, corrected PRESS / n)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        press = float(np.mean((r / (1.0 - h)) ** 2)) if np.all(h < 1 - 1e-10) else np.inf
    return press, (press * n / (n - p) * (1.0 + tr_inv) if n > p else np.inf)


def _lars_select(Psi: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Columns of Psi (constant = column 0 always) chosen by hybrid LARS-LOO."""
    n, P = Psi.shape
    cap = min(P - 1, n - 2)
    order: list[int] = []
    if cap > 0 and np.ptp(y) > 0:
        Xc = Psi[:, 1:] - Psi[:, 1:].mean(axis=0)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _, active, _ = lars_path(Xc, y - y.mean(), method="lar", max_iter=cap, return_path=False)
        order = [int(a) + 1 for a in active][:cap]
    # incremental Gram-Schmidt along the path: hat diagonal, residual and tr((A'A)^-1) per step
    Qt = np.empty((len(order) + 1, n))           # orthonormal basis of the active columns, by row
    Rinv = np.zeros((len(order) + 1, len(order) + 1))
    Qt[0], Rinv[0, 0] = 1.0 / np.sqrt(n), 1.0 / np.sqrt(n)
    h, r, tr_inv = np.full(n, 1.0 / n), y - y.mean(), 1.0 / n
    kept = [0]
    best_cols, best = list(kept), _score(r, h, tr_inv, n, 1)[1]
    for col in order:
        a, j = Psi[:, col], len(kept)
        c = Qt[:j] @ a
        v = a - c @ Qt[:j]
        c2 = Qt[:j] @ v                          # re-orthogonalise
        v, c = v - c2 @ Qt[:j], c + c2
        d = np.linalg.norm(v)
        if d <= 1e-8 * np.linalg.norm(a):
            continue                             # (numerically) in the span already
        q = v / d
        Qt[j] = q
        Rinv[:j, j], Rinv[j, j] = -Rinv[:j, :j] @ c / d, 1.0 / d
        tr_inv += float(Rinv[:j + 1, j] @ Rinv[:j + 1, j])
        h, r = h + q ** 2, r - (q @ r) * q
        kept.append(col)
        score = _score(r, h, tr_inv, n, j + 1)[1]
        if score < best:
            best_cols, best = list(kept), score
    return np.array(sorted(best_cols))


@register_surrogate
class PCE(Surrogate):
    kind = "pce"

    class Settings(Model):
        degree: Int = Field(3, ge=1, description="maximum total polynomial degree of the basis terms")
        q_norm: Real = Field(1.0, gt=0, le=1, description="hyperbolic truncation: keep terms with "
                             "(sum a_i^q)^(1/q) <= degree; 1 = total degree, smaller drops interactions")
        selection: Literal["lars", "ols"] = Field("lars", description="lars: sparse hybrid LARS with "
                                                  "leave-one-out selection; ols: least squares on all terms")
        max_degree: Optional[Int] = Field(None, ge=1, description="if > degree: try degrees degree..max_degree "
                                          "and keep the smallest corrected LOO error; null = degree only")

    def _fit_degree(self, X, y, degree):
        n = len(y)
        alpha = multi_indices(X.shape[1], degree, self.settings.q_norm)
        Psi = basis(X, alpha)
        if self.settings.selection == "ols":
            if n <= len(alpha):
                raise ValueError(f"pce (selection: ols): {n} runs for {len(alpha)} basis terms (degree {degree}, "
                                 f"{X.shape[1]} factors); OLS needs more runs than terms; fix: add runs, "
                                 "lower degree or q_norm, or use selection: lars")
            cols = np.arange(len(alpha))
        else:
            cols = _lars_select(Psi, y)
        coef, R, r, h, tr_inv = _ols(Psi[:, cols], y)
        press, corrected = _score(r, h, tr_inv, n, len(cols))
        return dict(alpha=alpha[cols], coef=coef, R=R, rss=float(r @ r), press=press, score=corrected,
                    degree=degree)

    def _fit(self, X, y):
        s, n = self.settings, len(y)
        best, worse = None, 0
        for degree in range(s.degree, max(s.degree, s.max_degree or 0) + 1):
            if degree > s.degree and s.selection == "ols" and n <= len(multi_indices(X.shape[1], degree, s.q_norm)):
                break                                # higher degrees need more runs than there are
            fit = self._fit_degree(X, y, degree)
            if best is None or fit["score"] < best["score"]:
                best, worse = fit, 0
            else:
                worse += 1
                if worse == 2:
                    break                            # LOO error rose twice in a row: stop (Blatman & Sudret)
        p = len(best["coef"])
        self.coefficients, self.multi_indices, self.degree_used = best["coef"], best["alpha"], best["degree"]
        self._R = best["R"]
        var_y = float(np.var(y))
        self.loo_error = best["press"] / var_y if var_y > 0 else (0.0 if best["press"] == 0 else np.inf)
        self.sigma2 = best["rss"] / (n - p) if n > p else best["press"]

    def noise_std(self):
        return float(np.sqrt(self.sigma2))

    def _predict(self, X):
        M = basis(X, self.multi_indices)
        lev = (solve_triangular(self._R, M.T, trans="T") ** 2).sum(axis=0)
        return M @ self.coefficients, np.sqrt(self.sigma2 * (1.0 + lev))

    def sobol(self):
        c2, on = self.coefficients ** 2, self.multi_indices > 0
        nonconst = on.any(axis=1)
        V = float(c2[nonconst].sum())
        if V <= 0:
            return {"first": np.zeros(self.k), "total": np.zeros(self.k)}
        only = on & (on.sum(axis=1, keepdims=True) == 1)
        return {"first": (c2[:, None] * only).sum(axis=0) / V, "total": (c2[:, None] * on).sum(axis=0) / V}
