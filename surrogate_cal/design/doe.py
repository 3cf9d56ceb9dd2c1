"""Designs of experiments for calibrating DEM parameters against surrogates.

Designs
-------
=====================  =====================================================  ===================
generator              runs                                                   point types
=====================  =====================================================  ===================
full_factorial         2^k (levels -1, 1) or 3^k (levels -1, 0, 1)            factorial
fractional_factorial   2^(k-p), p generated factors                           factorial
central_composite      factorial part + 2k axial + centre points              factorial, axial,
                                                                              center
box_behnken            4 per pair of factors + centre points (k >= 3)         edge, center
plackett_burman        N = smallest multiple of 4 above k (k <= 23)           factorial
latin_hypercube        n, one point per stratum and factor (seeded)           lhs
sobol                  n (a power of 2 preferred), scrambled Sobol' (seeded)  sobol
=====================  =====================================================  ===================

`make_design` builds any of them from a configuration mapping such as
``{"kind": "central_composite", "alpha": "rotatable", "center": 6}``.

Coded units
-----------
Every design is stored in coded units: -1 at a factor's ``low``, +1 at its ``high``, 0 at the
centre, ``actual = centre + coded * (high - low) / 2`` (`to_actual`, `to_coded`). As in
Design-Expert, ±1 is the *factorial* range: the axial points of a central composite design with
alpha > 1 lie at ±alpha, i.e. OUTSIDE [low, high] in actual units (a rotatable 3-factor CCD on
static friction 0.3-0.7 asks for 0.1636 and 0.8364). Pass ``axial_within_range=True`` for the
"inscribed" design instead: the whole design is scaled by 1/alpha, the axial points land on
low/high and the factorial points at ±1/alpha.

Run order
---------
Designs come in standard order (randomise the execution order yourself if it matters; DEM runs
are deterministic, so it usually does not): factorial parts in Yates order (the first factor
changes fastest), then axial points (factor 1 at -alpha, +alpha, then factor 2, ...), then centre
points. Each generator's docstring gives its order.

Every bad input raises ValueError naming the function, the argument, the value, what is allowed
and how to fix it.
"""

from __future__ import annotations

import difflib
import itertools
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from typing import Any

import numpy as np
import pandas as pd

from core.errors import ConfigError

__all__ = [
    "Factor", "Design", "make_factors", "to_actual", "to_coded",
    "full_factorial", "fractional_factorial", "central_composite", "box_behnken",
    "plackett_burman", "latin_hypercube", "sobol", "make_design", "DESIGN_KINDS",
]

_ALPHA_RULES = ("rotatable", "orthogonal", "face")
_MAX_RUNS = 2 ** 20

# Plackett & Burman (1946) first rows; the design is the N - 1 cyclic right shifts of the row,
# then a row of all -1. Orthogonality of each is checked in the tests.
_PB_ROWS = {
    4: "++-",
    8: "+++-+--",
    12: "++-+++---+-",
    16: "++++-+-++--+---",
    20: "++--++++-+-+----++-",
    24: "+++++-+-++--++--+-+----",
}


def _bad(func: str, arg: str, value: Any, allowed: str, fix: str) -> ValueError:
    """The error for a bad argument: a ConfigError (a ValueError; the CLI reports it, exit code 2)."""
    return ConfigError(f"{func}: {arg} = {value!r} is not allowed; allowed: {allowed}; fix: {fix}")


def _factors_at_least(func: str, factors, k_min: int, fix: str):
    fs = make_factors(factors, func)
    if len(fs) < k_min:
        raise _bad(func, "number of factors", len(fs), f"k >= {k_min}", fix)
    return fs


def _is_int(x: Any) -> bool:
    return isinstance(x, Integral) and not isinstance(x, bool)


def _is_real(x: Any) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def _check_count(func: str, arg: str, value: Any, minimum: int, what: str) -> int:
    if not _is_int(value) or value < minimum:
        raise _bad(func, arg, value, f"an integer >= {minimum} ({what})",
                   f"pass {arg} as a whole number >= {minimum}")
    return int(value)


def _check_seed(func: str, seed: Any) -> int:
    if not _is_int(seed) or seed < 0:
        raise _bad(func, "seed", seed, "an integer >= 0 (the same seed gives the same design)",
                   "pass seed=0, or any other non-negative integer")
    return int(seed)


# --------------------------------------------------------------------------- factors, coding


@dataclass(frozen=True)
class Factor:
    """One design factor: a dotted parameter name and its range in actual units.

    Parameters
    ----------
    name : str
        Parameter name, e.g. ``"soil_soil.static_friction"``.
    low, high : float
        Range in actual units, ``low < high``; coded -1 at ``low``, +1 at ``high``.
    """

    name: str
    low: float
    high: float

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise _bad("Factor", "name", self.name, "a non-empty string such as "
                       "'soil_soil.static_friction'", "give the factor its parameter name")
        for arg in ("low", "high"):
            v = getattr(self, arg)
            if not _is_real(v) or not math.isfinite(v):
                raise _bad(f"Factor({self.name!r})", arg, v, "a finite number",
                           f"give {arg} as a number in the parameter's units")
            object.__setattr__(self, arg, float(v))
        if not self.low < self.high:
            raise _bad(f"Factor({self.name!r})", "(low, high)", (self.low, self.high),
                       "low < high", "swap them or widen the range")

    @property
    def center(self) -> float:
        """Actual value at coded 0."""
        return 0.5 * (self.low + self.high)

    @property
    def half_range(self) -> float:
        """Actual units per coded unit, ``(high - low) / 2``."""
        return 0.5 * (self.high - self.low)


def make_factors(ranges: Any, func: str = "make_factors") -> tuple[Factor, ...]:
    """Normalise factors to a tuple of `Factor`.

    Parameters
    ----------
    ranges : sequence or mapping
        A sequence of `Factor` or ``(name, low, high)`` tuples, or a mapping ``name -> (low, high)``,
        ``name -> {"low": .., "high": ..}`` or ``name -> object with .low/.high`` (such as the
        ``parameters`` table of an experiment configuration). Order is kept.
    """
    items: list[Factor] = []
    if isinstance(ranges, Mapping):
        for name, r in ranges.items():
            if isinstance(r, Mapping) and "low" in r and "high" in r:
                lo, hi = r["low"], r["high"]
            elif hasattr(r, "low") and hasattr(r, "high"):
                lo, hi = r.low, r.high
            elif isinstance(r, Sequence) and not isinstance(r, str) and len(r) == 2:
                lo, hi = r
            else:
                raise _bad(func, f"factors[{name!r}]", r, "(low, high) or {'low': .., 'high': ..}",
                           f"write {name}: {{low: 0.3, high: 0.7}}")
            items.append(Factor(name, lo, hi))
    elif isinstance(ranges, Sequence) and not isinstance(ranges, str):
        for i, r in enumerate(ranges):
            if isinstance(r, Factor):
                items.append(r)
            elif isinstance(r, Sequence) and not isinstance(r, str) and len(r) == 3:
                items.append(Factor(*r))
            else:
                raise _bad(func, f"factors[{i}]", r, "a Factor or a (name, low, high) tuple",
                           "build it with Factor(name, low, high)")
    else:
        raise _bad(func, "factors", ranges, "a sequence of Factor or a mapping name -> (low, high)",
                   "pass e.g. [Factor('soil_soil.static_friction', 0.3, 0.7)]")
    if not items:
        raise _bad(func, "factors", ranges, "at least one factor", "add the factors to vary")
    names = [f.name for f in items]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise _bad(func, "factors", names, "distinct names", f"remove the repeated {', '.join(dup)}")
    return tuple(items)


def _coding_arrays(arr: Any, factors: Any, func: str, arg: str):
    fs = make_factors(factors, func)
    a = np.asarray(arr, dtype=float)
    if a.ndim not in (1, 2) or a.shape[-1] != len(fs):
        raise _bad(func, f"{arg}.shape", a.shape, f"(n, {len(fs)}) or ({len(fs)},): one column per "
                   "factor", "pass one column per factor, in factor order")
    centre = np.array([f.center for f in fs])
    half = np.array([f.half_range for f in fs])
    return a, centre, half


def to_actual(coded: Any, factors: Any) -> np.ndarray:
    """Coded (n, k) -> actual units: ``centre + coded * (high - low) / 2``, column by column."""
    c, centre, half = _coding_arrays(coded, factors, "to_actual", "coded")
    return centre + c * half


def to_coded(actual: Any, factors: Any) -> np.ndarray:
    """Actual (n, k) -> coded units: ``(actual - centre) / ((high - low) / 2)``; inverse of `to_actual`."""
    a, centre, half = _coding_arrays(actual, factors, "to_coded", "actual")
    return (a - centre) / half


# --------------------------------------------------------------------------- design


@dataclass(frozen=True, eq=False)
class Design:
    """A design: factors, the (n, k) coded matrix in run order and a label per run.

    Attributes
    ----------
    factors : tuple of Factor
    coded : ndarray, shape (n, k), read-only
    kind : str
        The generator's name, e.g. ``"central_composite"``.
    point_type : tuple of str
        Per run: "factorial", "axial", "center", "edge", "lhs", "sobol".
    alpha : float or None
        Central composite designs: the axial distance relative to the factorial half-range (also
        for the inscribed design, where the coded axial points are at ±1 and the factorial ones at
        ±1/alpha). None for other designs.
    meta : dict
        Construction details (alpha rule, generators, defining relation, resolution, seed, ...).
    """

    factors: tuple[Factor, ...]
    coded: np.ndarray
    kind: str
    point_type: tuple[str, ...]
    alpha: float | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        fs = make_factors(self.factors, "Design")
        c = np.array(self.coded, dtype=float)
        if c.ndim != 2 or c.shape[1] != len(fs):
            raise _bad("Design", "coded.shape", c.shape, f"(n, {len(fs)})",
                       "give one column per factor")
        pt = tuple(str(p) for p in self.point_type)
        if len(pt) != c.shape[0]:
            raise _bad("Design", "len(point_type)", len(pt), f"{c.shape[0]} (one per run)",
                       "give one label per row of coded")
        c.setflags(write=False)
        object.__setattr__(self, "factors", fs)
        object.__setattr__(self, "coded", c)
        object.__setattr__(self, "point_type", pt)
        if self.alpha is not None:
            object.__setattr__(self, "alpha", float(self.alpha))

    @property
    def n_runs(self) -> int:
        return self.coded.shape[0]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.factors)

    @property
    def actual(self) -> np.ndarray:
        """The design in actual units, (n, k)."""
        return to_actual(self.coded, self.factors)

    def to_frame(self) -> pd.DataFrame:
        """Columns: ``run`` (1-based), ``point_type``, ``<name> (coded)`` per factor, ``<name>`` per factor."""
        data: dict[str, Any] = {"run": np.arange(1, self.n_runs + 1), "point_type": list(self.point_type)}
        for j, f in enumerate(self.factors):
            data[f"{f.name} (coded)"] = self.coded[:, j]
        act = self.actual
        for j, f in enumerate(self.factors):
            data[f.name] = act[:, j]
        return pd.DataFrame(data)


# --------------------------------------------------------------------------- factorials


def _yates(k: int, levels: Sequence[float]) -> np.ndarray:
    """All level combinations for k factors, first column changing fastest."""
    rows = itertools.product(levels, repeat=k)  # last position changes fastest
    return np.array([r[::-1] for r in rows], dtype=float).reshape(-1, k)


def full_factorial(factors: Any, levels: int = 2) -> Design:
    """Full factorial design.

    Parameters
    ----------
    factors : sequence of Factor (see `make_factors`)
    levels : {2, 3}
        2: coded -1, +1 (2^k runs); 3: coded -1, 0, +1 (3^k runs).

    Run order: standard (Yates) order, the first factor changes fastest; for k = 3, two levels:
    (-,-,-), (+,-,-), (-,+,-), (+,+,-), (-,-,+), ...
    """
    fs = make_factors(factors, "full_factorial")
    if not _is_int(levels) or levels not in (2, 3):
        raise _bad("full_factorial", "levels", levels, "2 or 3",
                   "pass levels=2 (screening) or levels=3 (quadratic effects)")
    k = len(fs)
    if levels ** k > _MAX_RUNS:
        raise _bad("full_factorial", "number of factors", k, f"{levels}^k <= {_MAX_RUNS} runs",
                   "use fractional_factorial, plackett_burman or latin_hypercube")
    vals = (-1.0, 1.0) if levels == 2 else (-1.0, 0.0, 1.0)
    X = _yates(k, vals)
    return Design(fs, X, "full_factorial", ("factorial",) * len(X), None, {"levels": levels})


def _letter(i: int) -> str:
    return chr(ord("A") + i)


def _resolve_generated(key: Any, fs: tuple[Factor, ...], func: str) -> int:
    k = len(fs)
    names = [f.name for f in fs]
    allowed = (f"a factor index 0..{k - 1}, a factor name ({', '.join(names)}) or a letter "
               f"{_letter(0)}..{_letter(k - 1)}")
    if _is_int(key):
        if 0 <= key < k:
            return int(key)
    elif isinstance(key, str):
        by_name = names.index(key) if key in names else None
        by_letter = (ord(key) - ord("A")) if len(key) == 1 and "A" <= key <= _letter(k - 1) else None
        if by_name is not None and by_letter is not None and by_name != by_letter:
            raise _bad(func, "generator key", key, allowed,
                       f"{key!r} is both the name of factor {by_name} and the letter of factor "
                       f"{by_letter}; use the integer index instead")
        if by_name is not None:
            return by_name
        if by_letter is not None:
            return by_letter
    raise _bad(func, "generator key", key, allowed, "name the generated factor by index, name or letter")


def _parse_word(word: Any, target: str, base: list[int], k: int, func: str) -> tuple[int, list[int]]:
    base_letters = "".join(_letter(i) for i in base)
    allowed = (f"a word of 2 or more distinct base-factor letters ({base_letters}), optionally "
               "starting with '-' or '+', e.g. 'ABC'")
    arg = f"generators[{target}]"
    if not isinstance(word, str):
        raise _bad(func, arg, word, allowed, f"write {target} = {base_letters[:3]!r}")
    w = word.strip().replace(" ", "").upper()
    sign = 1
    if w and w[0] in "+-":
        sign = -1 if w[0] == "-" else 1
        w = w[1:]
    idx: list[int] = []
    for ch in w:
        i = ord(ch) - ord("A")
        if not ("A" <= ch <= "Z") or i >= k:
            raise _bad(func, arg, word, allowed, f"{ch!r} is not a factor letter; use only {base_letters}")
        if i not in base:
            raise _bad(func, arg, word, allowed,
                       f"{ch} is itself a generated factor; build words from base factors only")
        if i in idx:
            raise _bad(func, arg, word, allowed, f"{ch} appears twice (AA = I); write each letter once")
        idx.append(i)
    if len(idx) < 2:
        raise _bad(func, arg, word, allowed,
                   f"a word of {len(idx)} letter(s) makes {target} a copy of a main effect (or a "
                   "constant); use an interaction of 2 or more base factors")
    return sign, idx


def fractional_factorial(factors: Any, generators: Mapping) -> Design:
    """Two-level fractional factorial 2^(k-p).

    Parameters
    ----------
    factors : sequence of Factor
        Factor i has the letter A, B, C, ... in order (at most 26 factors).
    generators : mapping
        Generated factor (index, name or letter) -> word over the *base* factors' letters, e.g.
        ``{"D": "ABC"}`` (2^(4-1), I = ABCD, resolution IV) or ``{"D": "AB", "E": "AC"}``;
        a leading ``-`` negates the column. The base factors are those not generated.

    Run order: the base factors in Yates order (first base factor fastest); each generated
    column is the product of its word's columns. ``meta`` holds the defining relation and the
    resolution (length of its shortest word).
    """
    func = "fractional_factorial"
    fs = make_factors(factors, func)
    k = len(fs)
    if k > 26:
        raise _bad(func, "number of factors", k, "at most 26 (letters A..Z)",
                   "use plackett_burman or latin_hypercube for more factors")
    if not isinstance(generators, Mapping) or not generators:
        raise _bad(func, "generators", generators, "a non-empty mapping such as {'D': 'ABC'}",
                   "name each generated factor and its word; for no generators use full_factorial")
    gen_idx: dict[int, Any] = {}
    for key, word in generators.items():
        i = _resolve_generated(key, fs, func)
        if i in gen_idx:
            raise _bad(func, "generators", dict(generators), "each factor generated once",
                       f"factor {_letter(i)} ({fs[i].name}) is named twice; keep one entry")
        gen_idx[i] = word
    base = [i for i in range(k) if i not in gen_idx]
    if len(base) < 2:
        raise _bad(func, "generators", dict(generators), "at most k - 2 generated factors",
                   "generate fewer factors (at least two must be base factors)")
    X = np.zeros((2 ** len(base), k))
    X[:, base] = _yates(len(base), (-1.0, 1.0))
    words: dict[str, str] = {}
    relation: list[frozenset[int]] = []
    for i in sorted(gen_idx):
        sign, idx = _parse_word(gen_idx[i], _letter(i), base, k, func)
        X[:, i] = sign * np.prod(X[:, idx], axis=1)
        words[_letter(i)] = ("-" if sign < 0 else "") + "".join(_letter(j) for j in idx)
        relation.append(frozenset(idx + [i]))
    # distinct columns (a generator equal to another, up to sign, aliases two main effects)
    n = X.shape[0]
    for a, b in itertools.combinations(range(k), 2):
        if abs(X[:, a] @ X[:, b]) == n:
            raise _bad(func, "generators", words, "generators that give distinct columns",
                       f"factors {_letter(a)} and {_letter(b)} get the same column; change one word")
    # defining relation: all products of the generator words
    defining: set[frozenset[int]] = set()
    for r in range(1, len(relation) + 1):
        for combo in itertools.combinations(relation, r):
            w: frozenset[int] = frozenset()
            for g in combo:
                w = w ^ g
            defining.add(w)
    def_words = sorted(("".join(_letter(j) for j in sorted(w)) for w in defining), key=lambda s: (len(s), s))
    meta = {"generators": words, "defining_relation": def_words,
            "resolution": min(len(w) for w in def_words)}
    return Design(fs, X, "fractional_factorial", ("factorial",) * n, None, meta)


# --------------------------------------------------------------------------- response surface


def _orthogonal_alpha(F: int, k: int, n0: int) -> float:
    """alpha making the CCD's centred quadratic columns orthogonal (Box & Hunter 1957)."""
    N = F + 2 * k + n0
    return ((math.sqrt(N) - math.sqrt(F)) ** 2 * F / 4.0) ** 0.25


def central_composite(factors: Any, alpha: str | float = "rotatable", center: int = 6,
                      fraction: Mapping | None = None, axial_within_range: bool = False) -> Design:
    """Central composite design (circumscribed by default, as Design-Expert's "±1 = factorial range").

    Parameters
    ----------
    factors : sequence of Factor, k >= 2
    alpha : "rotatable", "orthogonal", "face" or float > 0
        Axial distance in coded units: rotatable ``F ** (1/4)`` (1.414 for k = 2, 1.682 for
        k = 3, 2.0 for k = 4, F = factorial runs), orthogonal
        ``((sqrt(F + 2k + n0) - sqrt(F))**2 * F / 4) ** (1/4)`` (n0 = centre points), face 1.
    center : int >= 0
        Centre points (Design-Expert's default for 3 factors is 6: 8 + 6 + 6 = 20 runs).
    fraction : mapping or None
        Generators for a fractional factorial part (see `fractional_factorial`), e.g.
        ``{"E": "ABCD"}`` for 5 factors (use a resolution V fraction, or the quadratic model is
        aliased and the design not rotatable); None for the full 2^k.
    axial_within_range : bool
        False (default): factorial points at ±1, axial at ±alpha, so for alpha > 1 the axial points
        lie outside [low, high] in actual units. True ("inscribed"): the design is divided by
        alpha, axial points at ±1 (low/high), factorial at ±1/alpha; needs alpha >= 1.

    Run order: factorial part (Yates order), then axial points (factor 1 at -alpha, +alpha, factor
    2 at -alpha, +alpha, ...), then the centre points.
    """
    func = "central_composite"
    fs = _factors_at_least(func, factors, 2, "for one factor use full_factorial(factors, levels=3)")
    k = len(fs)
    n0 = _check_count(func, "center", center, 0, "the number of centre points")
    if not isinstance(axial_within_range, bool):
        raise _bad(func, "axial_within_range", axial_within_range, "True or False",
                   "pass True for the inscribed design, False for the circumscribed one")
    if fraction is None:
        fact = full_factorial(fs, 2)
    else:
        fact = fractional_factorial(fs, fraction)
    F = fact.n_runs
    if isinstance(alpha, str):
        if alpha not in _ALPHA_RULES:
            raise _bad(func, "alpha", alpha, f"{', '.join(map(repr, _ALPHA_RULES))} or a number > 0",
                       "pass alpha='rotatable' (the paper's 1.682 for 3 factors)")
        rule = alpha
        a = {"rotatable": F ** 0.25, "orthogonal": _orthogonal_alpha(F, k, n0), "face": 1.0}[rule]
    elif _is_real(alpha) and math.isfinite(alpha) and alpha > 0:
        rule, a = "value", float(alpha)
    else:
        raise _bad(func, "alpha", alpha, f"{', '.join(map(repr, _ALPHA_RULES))} or a number > 0",
                   "pass a positive axial distance in coded units, e.g. alpha=1.682")
    if axial_within_range and a < 1:
        raise _bad(func, "alpha", a, "alpha >= 1 with axial_within_range=True",
                   "with alpha < 1 the scaled factorial points would leave the range; use "
                   "axial_within_range=False")
    axial = np.zeros((2 * k, k))
    for i in range(k):
        axial[2 * i, i], axial[2 * i + 1, i] = -a, a
    X = np.vstack([fact.coded, axial, np.zeros((n0, k))])
    if axial_within_range:
        X = X / a
    pt = ("factorial",) * F + ("axial",) * (2 * k) + ("center",) * n0
    meta = {"alpha_rule": rule, "center": n0, "axial_within_range": axial_within_range}
    if fraction is not None:
        meta.update({key: fact.meta[key] for key in ("generators", "defining_relation", "resolution")})
    return Design(fs, X, func, pt, a, meta)


def box_behnken(factors: Any, center: int = 3) -> Design:
    """Box-Behnken design: every pair of factors at (±1, ±1), the others at 0, plus centre points.

    For k = 3, 4, 5 this is the published design (12, 24, 40 edge runs). For k >= 6 the published
    designs use balanced incomplete blocks of 3 or more factors (k = 6: 48 edge runs, k = 7: 56);
    this function still uses the pairwise rule (k = 6: 60, k = 7: 84), a valid but larger
    3-level design.

    Run order: pairs (1,2), (1,3), ..., (1,k), (2,3), ...; within a pair (-,-), (+,-), (-,+), (+,+);
    then the centre points.
    """
    func = "box_behnken"
    fs = _factors_at_least(func, factors, 3, "for 2 factors use central_composite or full_factorial(levels=3)")
    k = len(fs)
    n0 = _check_count(func, "center", center, 0, "the number of centre points")
    square = _yates(2, (-1.0, 1.0))
    blocks = []
    for i, j in itertools.combinations(range(k), 2):
        b = np.zeros((4, k))
        b[:, [i, j]] = square
        blocks.append(b)
    edges = np.vstack(blocks)
    X = np.vstack([edges, np.zeros((n0, k))])
    pt = ("edge",) * len(edges) + ("center",) * n0
    return Design(fs, X, func, pt, None, {"center": n0, "construction": "pairwise"})


# --------------------------------------------------------------------------- screening


def plackett_burman(factors: Any) -> Design:
    """Plackett-Burman two-level screening design.

    N = the smallest multiple of 4 greater than k (4, 8, 12, 16, 20 or 24; so k <= 23). Rows:
    the Plackett & Burman (1946) generating row, its N - 2 successive cyclic right shifts, then a
    row of all -1; the first k columns are used. Columns are orthogonal: X^T X = N I.
    """
    func = "plackett_burman"
    fs = make_factors(factors, func)
    k = len(fs)
    N = 4 * (k // 4 + 1)
    if N not in _PB_ROWS:
        raise _bad(func, "number of factors", k, "1..23 (N = 4..24 runs)",
                   "screen in groups, or use latin_hypercube / sobol for many factors")
    g = np.array([1.0 if c == "+" else -1.0 for c in _PB_ROWS[N]])
    X = np.vstack([np.roll(g, s) for s in range(N - 1)] + [-np.ones(N - 1)])[:, :k]
    return Design(fs, X, func, ("factorial",) * N, None, {"N": N})


# --------------------------------------------------------------------------- space filling


def _qmc_kwargs(cls, seed: int) -> dict:
    import inspect

    params = inspect.signature(cls.__init__).parameters
    return {"rng": seed} if "rng" in params else {"seed": seed}


def latin_hypercube(factors: Any, n: int, seed: int, optimize: bool = True) -> Design:
    """Latin hypercube sample of n runs in coded [-1, 1] (`scipy.stats.qmc.LatinHypercube`).

    Each factor's n values fall one per stratum of width 2/n. ``optimize=True`` improves the
    space filling with scipy's "random-cd" optimisation (keeps the Latin hypercube property).
    Same seed, same design. Run order: as scipy draws them.
    """
    from scipy.stats import qmc

    func = "latin_hypercube"
    fs = make_factors(factors, func)
    n = _check_count(func, "n", n, 1, "the number of runs")
    seed = _check_seed(func, seed)
    if not isinstance(optimize, bool):
        raise _bad(func, "optimize", optimize, "True or False", "pass optimize=True")
    opt = "random-cd" if optimize and len(fs) >= 2 else None
    eng = qmc.LatinHypercube(d=len(fs), optimization=opt, **_qmc_kwargs(qmc.LatinHypercube, seed))
    X = 2.0 * eng.random(n) - 1.0
    return Design(fs, X, func, ("lhs",) * n, None, {"seed": seed, "optimize": optimize})


def sobol(factors: Any, n: int, seed: int, scramble: bool = True) -> Design:
    """Sobol' sequence of n runs in coded [-1, 1] (`scipy.stats.qmc.Sobol`).

    n should be a power of 2 (the sequence's balance holds only then); other n work but warn.
    ``scramble=True`` (Owen scrambling, seeded) is recommended; unscrambled, the seed is unused
    and the first point is the corner (-1, ..., -1). Run order: the sequence order.
    """
    from scipy.stats import qmc

    func = "sobol"
    fs = make_factors(factors, func)
    n = _check_count(func, "n", n, 1, "the number of runs, a power of 2 preferred")
    seed = _check_seed(func, seed)
    if not isinstance(scramble, bool):
        raise _bad(func, "scramble", scramble, "True or False", "pass scramble=True")
    if n & (n - 1):
        lo = 1 << (n.bit_length() - 1)
        warnings.warn(f"sobol: n = {n} is not a power of 2, so the Sobol' balance properties are "
                      f"lost; use n = {lo} or {2 * lo}", UserWarning, stacklevel=2)
    eng = qmc.Sobol(d=len(fs), scramble=scramble, **_qmc_kwargs(qmc.Sobol, seed))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # scipy's own power-of-2 warning: ours is above
        X = 2.0 * eng.random(n) - 1.0
    return Design(fs, X, func, ("sobol",) * n, None, {"seed": seed, "scramble": scramble})


# --------------------------------------------------------------------------- from a config


# kind -> (generator, required keys, optional keys)
DESIGN_KINDS: dict[str, tuple[Callable[..., Design], tuple[str, ...], tuple[str, ...]]] = {
    "full_factorial": (full_factorial, (), ("levels",)),
    "fractional_factorial": (fractional_factorial, ("generators",), ()),
    "central_composite": (central_composite, (), ("alpha", "center", "fraction", "axial_within_range")),
    "box_behnken": (box_behnken, (), ("center",)),
    "plackett_burman": (plackett_burman, (), ()),
    "latin_hypercube": (latin_hypercube, ("n", "seed"), ("optimize",)),
    "sobol": (sobol, ("n", "seed"), ("scramble",)),
}


def make_design(spec: Mapping, factors: Any) -> Design:
    """Build a design from a configuration mapping.

    Parameters
    ----------
    spec : mapping
        ``kind`` (one of `DESIGN_KINDS`) plus that generator's keyword arguments, e.g.
        ``{"kind": "central_composite", "alpha": "rotatable", "center": 6}`` or
        ``{"kind": "latin_hypercube", "n": 20, "seed": 1}``.
    factors : sequence of Factor or mapping name -> range (see `make_factors`)
    """
    func = "make_design"
    kinds = ", ".join(DESIGN_KINDS)
    if not isinstance(spec, Mapping):
        raise _bad(func, "spec", spec, "a mapping with a 'kind' key",
                   "pass e.g. {'kind': 'central_composite', 'alpha': 'rotatable', 'center': 6}")
    if "kind" not in spec:
        raise _bad(func, "spec", dict(spec), f"a 'kind' key; kinds: {kinds}",
                   "add kind: central_composite (or another kind)")
    kind = spec["kind"]
    if not isinstance(kind, str) or kind not in DESIGN_KINDS:
        close = difflib.get_close_matches(str(kind), DESIGN_KINDS, n=1)
        hint = f"did you mean {close[0]!r}?" if close else "pick one of the allowed kinds"
        raise _bad(func, "kind", kind, kinds, hint)
    gen, required, optional = DESIGN_KINDS[kind]
    allowed = required + optional
    for key, value in spec.items():
        if key == "kind":
            continue
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f"did you mean {close[0]!r}? rename the key" if close else "remove the key"
            raise _bad(func, f"{kind}.{key}", value,
                       f"keys {', '.join(allowed) or '(none)'} for kind {kind!r}", hint)
    missing = [key for key in required if key not in spec]
    if missing:
        raise _bad(func, "spec", dict(spec), f"keys {', '.join(required)} are required for kind {kind!r}",
                   f"add {', '.join(missing)}")
    kwargs = {key: spec[key] for key in allowed if key in spec}
    return gen(factors, **kwargs)
