"""Sobol sensitivity indices of a response over the coded box [-1, 1]^k, by sampling.

For surrogates without closed-form indices (``Surrogate.sobol()`` returning None), or to check
those that have them. The factors are independent and uniform on [-1, 1].

Sampling (Saltelli et al. 2010, Comput. Phys. Commun. 181): one scrambled, seeded Sobol sequence
of dimension 2k gives the matrices A (first k columns) and B (last k); AB_i is A with column i
taken from B. With f evaluated on A, B and every AB_i (n (k + 2) evaluations):

- first order (Saltelli 2010): ``V_i = mean(f(B) (f(AB_i) - f(A)))``;
- total (Jansen 1999): ``VT_i = mean((f(A) - f(AB_i))^2) / 2``;

each divided by the variance of f over A and B together. Standard errors are the standard
deviations of the estimates over bootstrap resamples of the n rows (seeded).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.stats import qmc


def _estimates(fA, fB, fAB):
    var = np.var(np.concatenate([fA, fB]))
    if var <= 0:
        return np.zeros(fAB.shape[1]), np.zeros(fAB.shape[1])
    first = np.mean(fB[:, None] * (fAB - fA[:, None]), axis=0) / var
    total = 0.5 * np.mean((fA[:, None] - fAB) ** 2, axis=0) / var
    return first, total


def sobol_indices(predict: Callable[[np.ndarray], np.ndarray], k: int, n: int = 4096, seed: int = 0,
                  bootstrap: int = 100) -> dict[str, np.ndarray]:
    """First-order and total Sobol indices of ``predict`` (coded (m, k) -> (m,)) on [-1, 1]^k.

    ``n`` base samples, rounded up to a power of 2 (the balance of a Sobol sequence); the cost is
    n (k + 2) evaluations in one call of ``predict``. Returns ``first``, ``total``, ``first_se``
    and ``total_se`` (bootstrap standard errors), each an array of k.
    """
    if k < 1 or n < 2:
        raise ValueError(f"sobol_indices: need k >= 1 factors and n >= 2 samples, got k={k}, n={n}")
    m = int(np.ceil(np.log2(n)))
    U = qmc.Sobol(d=2 * k, scramble=True, seed=seed).random_base2(m)
    A, B = 2.0 * U[:, :k] - 1.0, 2.0 * U[:, k:] - 1.0
    N = A.shape[0]
    AB = np.repeat(A[None], k, axis=0)                       # (k, N, k)
    AB[np.arange(k), :, np.arange(k)] = B.T
    f = np.asarray(predict(np.vstack([A, B, AB.reshape(-1, k)])), dtype=float).ravel()
    if f.size != N * (k + 2):
        raise ValueError(f"sobol_indices: predict returned {f.size} values for {N * (k + 2)} points; "
                         "it must return one mean per row")
    fA, fB, fAB = f[:N], f[N:2 * N], f[2 * N:].reshape(k, N).T
    first, total = _estimates(fA, fB, fAB)
    rng = np.random.default_rng(seed)
    boot = [_estimates(fA[i], fB[i], fAB[i]) for i in rng.integers(0, N, size=(bootstrap, N))]
    bf, bt = np.array([b[0] for b in boot]), np.array([b[1] for b in boot])
    return {"first": first, "total": total,
            "first_se": bf.std(axis=0, ddof=1) if bootstrap > 1 else np.full(k, np.nan),
            "total_se": bt.std(axis=0, ddof=1) if bootstrap > 1 else np.full(k, np.nan)}
