"""Insertion of particles: random non-overlapping positions and orientations in a region.

An `Insertion` places particles of a template mixture in a box or a vertical cylinder, either all
at once at ``start`` or in batches every ``interval`` seconds at ``rate`` particles per second,
until a target count or mass is reached. Each particle is placed by random sequential addition
(compiled: `dem.placement.place_batch`): a centre drawn uniformly where the particle's bounding
sphere fits inside the region, a uniformly random orientation (Shoemake's method), accepted if
none of its spheres overlaps a sphere already in the simulation or placed before it; up to
``max_attempts`` tries per particle. A particle that
finds no room is carried over to the next batch (and reported once in the log). With a target
mass the last particle is the one that brings the inserted mass closest to the target.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from core.errors import ConfigError
from .integrate_math import quat_matrix
from .placement import REGION_BOX, REGION_CYLINDER, morton_order, padded_spheres, place_batch

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BoxRegion:
    """Axis-aligned box [lower, upper] (m)."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    def check_fits(self, margin: float) -> None:
        """Refuse a box smaller than a particle of bounding radius ``margin`` (m)."""
        lo = np.asarray(self.lower) + margin
        hi = np.asarray(self.upper) - margin
        if np.any(hi < lo):
            raise ConfigError(
                f"insertion region box {list(self.lower)}..{list(self.upper)} is smaller than a "
                f"particle (bounding radius {margin:.4g} m); enlarge the region"
            )

    def kernel_spec(self) -> tuple[int, np.ndarray]:
        """(kind, parameters) as `dem.placement.place_batch` reads them."""
        return REGION_BOX, np.array([*self.lower, *self.upper], dtype=float)

    @property
    def volume(self) -> float:
        return float(np.prod(np.asarray(self.upper) - np.asarray(self.lower)))


@dataclass(frozen=True)
class CylinderRegion:
    """Vertical cylinder: axis along z through (center[0], center[1]), from z = center[2] up by height (m)."""

    center: tuple[float, float, float]
    radius: float
    height: float

    def check_fits(self, margin: float) -> None:
        """Refuse a cylinder smaller than a particle of bounding radius ``margin`` (m)."""
        if self.radius - margin < 0 or self.height - 2 * margin < 0:
            raise ConfigError(
                f"insertion region cylinder (radius {self.radius} m, height {self.height} m) is "
                f"smaller than a particle (bounding radius {margin:.4g} m); enlarge the region"
            )

    def kernel_spec(self) -> tuple[int, np.ndarray]:
        """(kind, parameters) as `dem.placement.place_batch` reads them."""
        return REGION_CYLINDER, np.array([*self.center, self.radius, self.height, 0.0], dtype=float)

    @property
    def volume(self) -> float:
        return math.pi * self.radius**2 * self.height


@dataclass(frozen=True)
class Insertion:
    """Where, what and how fast to insert.

    Exactly one of ``count`` and ``mass`` (kg) is given. ``rate`` (particles/s) None inserts
    everything at ``start`` (s); otherwise a batch every ``interval`` (s).
    """

    name: str
    material: str
    mixture: dict
    region: BoxRegion | CylinderRegion
    count: int | None = None
    mass: float | None = None
    rate: float | None = None
    start: float = 0.0
    interval: float = 0.01
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    random_orientation: bool = True
    max_attempts: int = 1000

    def __post_init__(self):
        key = f"insertions.{self.name}"
        if (self.count is None) == (self.mass is None):
            raise ConfigError(f"{key}: give exactly one of count and mass (got count={self.count}, mass={self.mass})")
        if self.count is not None and not (int(self.count) == self.count and self.count > 0):
            raise ConfigError(f"{key}.count: {self.count!r} is not allowed; allowed: an integer > 0")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0):
            raise ConfigError(f"{key}.mass: {self.mass!r} is not allowed; allowed: a mass > 0 kg")
        if self.rate is not None and not (math.isfinite(self.rate) and self.rate > 0):
            raise ConfigError(f"{key}.rate: {self.rate!r} is not allowed; allowed: particles per second > 0, or null for all at once")
        if not (self.interval > 0):
            raise ConfigError(f"{key}.interval: {self.interval!r} is not allowed; allowed: > 0 s")
        if not (self.start >= 0):
            raise ConfigError(f"{key}.start: {self.start!r} is not allowed; allowed: >= 0 s")
        if not (int(self.max_attempts) == self.max_attempts and self.max_attempts > 0):
            raise ConfigError(f"{key}.max_attempts: {self.max_attempts!r} is not allowed; allowed: an integer > 0")


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (scalar first); the kernels' own formula."""
    out = np.empty((3, 3))
    quat_matrix(float(q[0]), float(q[1]), float(q[2]), float(q[3]), out)
    return out


class Inserter:
    """Runtime state of one `Insertion`: what is due when, and where it goes.

    Parameters
    ----------
    spec : Insertion
    template_ids : list of int, the simulation's template index per mixture entry
    masses : per mixture entry, the particle mass (kg)
    bounding : per mixture entry, the bounding radius about the COM (m)
    mixture : dem.mixture.Mixture
    """

    def __init__(self, spec: Insertion, template_ids, masses, bounding, mixture):
        self.spec = spec
        self.template_ids = list(template_ids)
        self.masses = np.asarray(masses, dtype=float)
        self.bounding = np.asarray(bounding, dtype=float)
        self.mixture = mixture
        self.inserted = 0
        self.inserted_mass = 0.0
        self.batches = 0
        self.done = False
        self._warned = False

    def next_time(self) -> float:
        """Simulated time (s) of the next batch, inf when done."""
        if self.done:
            return math.inf
        return self.spec.start + self.batches * (self.spec.interval if self.spec.rate else 0.0)

    def due_count(self, t: float) -> int:
        """How many particles should exist by time t (s), by the rate (or all)."""
        s = self.spec
        if s.rate is None:
            return 10**12
        return int(math.floor(s.rate * (t - s.start + s.interval) + 1e-9))

    def _finished(self, next_mass: float) -> bool:
        s = self.spec
        if s.count is not None:
            return self.inserted >= s.count
        # stop when one more particle would take the total further from the target than now
        return self.inserted_mass + 0.5 * next_mass >= s.mass

    def batch(self, t: float, rng: np.random.Generator, xs: np.ndarray, rs: np.ndarray, alive: np.ndarray,
              cell: float, template_spheres):
        """Place the particles due at time t among the live spheres (xs, rs, alive) already there.

        template_spheres[tid] = (body_offsets (n,3), radii (n,)); ``cell`` (m) >= the largest
        sphere diameter. Returns (template ids (n,), centres (n, 3), quaternions (n, 4)), in
        Z-order of the centres (`dem.placement.morton_order`).
        """
        s = self.spec
        target = self.due_count(t)
        k_n = len(self.template_ids)
        offsets, radii, nsph = padded_spheres([template_spheres[tid] for tid in self.template_ids])
        for k in range(k_n):
            if self.mixture.fractions[k] > 0:
                s.region.check_fits(float(self.bounding[k]))
        n_max = max(0, min(target, 10**9) - self.inserted)
        if s.count is not None:
            n_max = min(n_max, s.count - self.inserted)
        if s.mass is not None:
            n_max = min(n_max, int(math.ceil(max(s.mass - self.inserted_mass, 0.0) / float(np.min(self.masses)))) + 1)
        tids = np.empty(0, dtype=np.int64)
        centres = np.empty((0, 3))
        quats = np.empty((0, 4))
        if n_max > 0:
            kind, params = s.region.kernel_spec()
            counts = self.mixture.counts.astype(np.int64)
            n, kinds, centres, quats, status = place_batch(
                int(rng.integers(0, 2**63 - 1)), xs, rs, alive, float(cell), kind, params, offsets, radii,
                nsph, self.bounding, self.masses, self.mixture.fractions, counts, self.inserted_mass,
                -1 if s.count is None else int(s.count), -1.0 if s.mass is None else float(s.mass),
                int(n_max), int(s.max_attempts), bool(s.random_orientation),
            )
            kinds, centres, quats = kinds[:n], centres[:n], quats[:n]
            self.mixture.record_many(kinds)
            self.inserted += n
            for k in kinds:  # in order, as the kernel summed it
                self.inserted_mass += self.masses[k]
            tids = np.asarray(self.template_ids, dtype=np.int64)[kinds]
            order = morton_order(centres, float(cell))  # neighbours in space near in memory
            tids, centres, quats = tids[order], centres[order], quats[order]
            if status == 1:
                self.done = True
            elif status == 2 and not self._warned:
                log.warning(
                    "insertion %r: no room for a particle after %d attempts at t = %.4g s "
                    "(%d inserted so far); the rest waits for the next batch",
                    s.name, s.max_attempts, t, self.inserted,
                )
                self._warned = True
        if not self.done and self._finished(self.masses[self.mixture.next_index()]):
            self.done = True
        self.batches += 1
        if s.rate is None and not self.done:
            # all-at-once insertion that could not place everything: give up, say so
            log.warning(
                "insertion %r: placed %d particles, the region has no room for the rest",
                s.name, self.inserted,
            )
            self.done = True
        return tids, centres, quats
