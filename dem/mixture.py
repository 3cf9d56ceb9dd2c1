"""Mixtures of particle templates.

`Mixture` chooses the template of the next inserted particle so that the inserted MASS fractions
follow target fractions (the paper mixes its three shapes; it does not give the fractions).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from core.errors import ConfigError
from dem.mass_properties import mass_properties
from dem.templates import ClumpTemplate, builtin_template


class Mixture:
    """Deterministic choice of template per inserted particle to follow target MASS fractions.

    Rule: the next template is the one with the largest mass deficit after its own insertion,
    measured in particles of that template,
    ``(f_k * (M + m_k) - M_k) / m_k`` with f_k the target mass fraction, m_k the particle mass,
    M_k the mass inserted so far of template k and M the total; ties go to the first in order;
    templates with f_k = 0 are never chosen. In randomised trials (2-6 templates, masses spread
    over a factor 400) the realised ``|M_k - f_k M|`` stayed below the largest particle mass after
    every insertion.

    Parameters
    ----------
    fractions : Mapping[str, float]
        ``{template_name: target mass fraction}``; each >= 0, summing to 1 within 1e-6. The order
        of the mapping is the template index order.
    masses : Mapping[str, float] or Sequence[float]
        Mass of one particle of each template (kg), positive; a mapping with the same names, or a
        sequence in the order of ``fractions``.

    Notes
    -----
    `next_index` does not change the state; call `record` once the insertion succeeded, so a
    failed insertion (no room) is simply not recorded and the same template is proposed again.
    """

    def __init__(
        self, fractions: Mapping[str, float], masses: Mapping[str, float] | Sequence[float]
    ) -> None:
        if not isinstance(fractions, Mapping) or len(fractions) == 0:
            raise ConfigError(
                f"mixture fractions = {fractions!r} is not allowed; give a mapping "
                f"{{template_name: mass_fraction}} with at least one entry"
            )
        self.names: tuple[str, ...] = tuple(str(k) for k in fractions)
        fr = []
        for k, v in fractions.items():
            try:
                f = float(v)
            except (TypeError, ValueError):
                f = float("nan")
            if not (math.isfinite(f) and f >= 0.0):
                raise ConfigError(
                    f"mixture fraction of {k!r} = {v!r} is not allowed; mass fractions must be "
                    f"finite and >= 0. Got fractions {dict(fractions)}"
                )
            fr.append(f)
        total = math.fsum(fr)
        if abs(total - 1.0) > 1e-6:
            raise ConfigError(
                f"mixture mass fractions {dict(fractions)} sum to {total!r}; they must sum to 1 "
                f"(within 1e-6). Rescale them, e.g. divide each by {total!r}"
            )
        if isinstance(masses, Mapping):
            missing = [n for n in self.names if n not in masses]
            extra = [n for n in masses if n not in fractions]
            if missing or extra:
                raise ConfigError(
                    f"mixture masses must name the same templates as the fractions "
                    f"{list(self.names)}; missing {missing}, unknown {extra}"
                )
            raw = [masses[n] for n in self.names]
        else:
            raw = list(masses)
            if len(raw) != len(self.names):
                raise ConfigError(
                    f"mixture: {len(raw)} particle masses for {len(self.names)} templates "
                    f"{list(self.names)}; give one mass (kg) per template"
                )
        ms = []
        for n, v in zip(self.names, raw):
            try:
                m = float(v)
            except (TypeError, ValueError):
                m = float("nan")
            if not (math.isfinite(m) and m > 0.0):
                raise ConfigError(
                    f"mixture: particle mass of {n!r} = {v!r} is not allowed; give a positive "
                    f"finite mass in kg"
                )
            ms.append(m)
        self._fractions = np.array(fr) / total
        self._masses = np.array(ms)
        self._counts = np.zeros(len(self.names), dtype=np.int64)

    @classmethod
    def from_templates(
        cls,
        fractions: Mapping[str, float],
        density: float,
        templates: Mapping[str, ClumpTemplate] | None = None,
    ) -> "Mixture":
        """A mixture whose particle masses come from `mass_properties` at ``density`` (kg/m3).

        Names not in ``templates`` are looked up with `builtin_template`.
        """
        templates = {} if templates is None else templates
        masses = {}
        for n in fractions:
            tpl = templates[n] if n in templates else builtin_template(n)
            masses[n] = mass_properties(tpl, density).mass
        return cls(fractions, masses)

    @property
    def fractions(self) -> np.ndarray:
        """Target mass fractions, shape (k,)."""
        return self._fractions.copy()

    @property
    def masses(self) -> np.ndarray:
        """Particle mass of each template, shape (k,) (kg)."""
        return self._masses.copy()

    @property
    def counts(self) -> np.ndarray:
        """Recorded insertions per template, shape (k,)."""
        return self._counts.copy()

    @property
    def inserted_mass(self) -> float:
        """Total recorded mass (kg)."""
        return float(self._counts @ self._masses)

    def next_index(self) -> int:
        """Index (into `names`) of the template the next particle should get; state unchanged."""
        per = self._counts * self._masses
        total = per.sum()
        deficit = (self._fractions * (total + self._masses) - per) / self._masses
        deficit = np.where(self._fractions > 0.0, deficit, -np.inf)
        return int(np.argmax(deficit))  # first maximum: ties go to the first in order

    def record(self, index: int) -> None:
        """Record one successful insertion of template ``index``."""
        if isinstance(index, bool) or not isinstance(index, (int, np.integer)) or not (
            0 <= index < len(self.names)
        ):
            raise ConfigError(
                f"mixture: template index {index!r} is not allowed; give an integer in "
                f"[0, {len(self.names) - 1}] (templates {list(self.names)})"
            )
        self._counts[int(index)] += 1

    def record_many(self, indices) -> None:
        """Record a successful insertion of each template in ``indices`` (n,) int."""
        idx = np.asarray(indices, dtype=np.int64).reshape(-1)
        if idx.size and (idx.min() < 0 or idx.max() >= len(self.names)):
            raise ConfigError(
                f"mixture: template indices {idx.min()}..{idx.max()} are not allowed; give integers in "
                f"[0, {len(self.names) - 1}] (templates {list(self.names)})"
            )
        self._counts += np.bincount(idx, minlength=len(self.names))

    def mass_fractions(self) -> np.ndarray:
        """Realised mass fractions of the recorded insertions, shape (k,) (zeros if none)."""
        per = self._counts * self._masses
        total = per.sum()
        return per / total if total > 0 else np.zeros_like(per)

    def number_fractions(self) -> np.ndarray:
        """Number fractions equivalent to the target mass fractions, shape (k,).

        ``n_k = (f_k / m_k) / sum_j (f_j / m_j)``.
        """
        w = self._fractions / self._masses
        return w / w.sum()

    def __repr__(self) -> str:
        parts = ", ".join(f"{n}: {f:.4g}" for n, f in zip(self.names, self._fractions))
        return f"Mixture({{{parts}}}, inserted {int(self._counts.sum())} particles)"
