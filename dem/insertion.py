"""Insertion of particles: random non-overlapping positions and orientations in a region.

An `Insertion` places particles of a template mixture in a box or a vertical cylinder, either all
at once at ``start`` or in batches every ``interval`` seconds at ``rate`` particles per second,
until a target count or mass is reached. Each particle is placed by random sequential addition:
a centre drawn uniformly where the particle's bounding sphere fits inside the region, a uniformly
random orientation (Shoemake's method), accepted if none of its spheres overlaps a sphere already
in the simulation or placed before it; up to ``max_attempts`` tries per particle. A particle that
finds no room is carried over to the next batch (and reported once in the log). With a target
mass the last particle is the one that brings the inserted mass closest to the target.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from .errors import ConfigError
from .integrate_math import quat_matrix

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BoxRegion:
    """Axis-aligned box [lower, upper] (m)."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    def sample_centres(self, rng: np.random.Generator, margin: float, n: int) -> np.ndarray:
        lo = np.asarray(self.lower) + margin
        hi = np.asarray(self.upper) - margin
        if np.any(hi < lo):
            raise ConfigError(
                f"insertion region box {list(self.lower)}..{list(self.upper)} is smaller than a "
                f"particle (bounding radius {margin:.4g} m); enlarge the region"
            )
        return lo + (hi - lo) * rng.random((n, 3))

    @property
    def volume(self) -> float:
        return float(np.prod(np.asarray(self.upper) - np.asarray(self.lower)))


@dataclass(frozen=True)
class CylinderRegion:
    """Vertical cylinder: axis along z through (center[0], center[1]), from z = center[2] up by height (m)."""

    center: tuple[float, float, float]
    radius: float
    height: float

    def sample_centres(self, rng: np.random.Generator, margin: float, n: int) -> np.ndarray:
        r = self.radius - margin
        h = self.height - 2 * margin
        if r < 0 or h < 0:
            raise ConfigError(
                f"insertion region cylinder (radius {self.radius} m, height {self.height} m) is "
                f"smaller than a particle (bounding radius {margin:.4g} m); enlarge the region"
            )
        u = rng.random((n, 3))
        rho = r * np.sqrt(u[:, 0])
        phi = 2 * math.pi * u[:, 1]
        c = np.asarray(self.center, dtype=float)
        return np.column_stack(
            [c[0] + rho * np.cos(phi), c[1] + rho * np.sin(phi), c[2] + margin + h * u[:, 2]]
        )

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


def random_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Uniformly distributed unit quaternions (n, 4), scalar first (Shoemake 1992)."""
    u = rng.random((n, 3))
    a, b = np.sqrt(1 - u[:, 0]), np.sqrt(u[:, 0])
    t1, t2 = 2 * math.pi * u[:, 1], 2 * math.pi * u[:, 2]
    return np.column_stack([b * np.cos(t2), a * np.sin(t1), a * np.cos(t1), b * np.sin(t2)])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (scalar first); the kernels' own formula."""
    out = np.empty((3, 3))
    quat_matrix(float(q[0]), float(q[1]), float(q[2]), float(q[3]), out)
    return out


class SpatialHash:
    """Uniform hash grid of spheres for overlap checks during placement."""

    def __init__(self, cell: float):
        self.cell = cell
        self.cells: dict[tuple[int, int, int], list[int]] = {}
        self.x: list[np.ndarray] = []
        self.r: list[float] = []

    def _key(self, p) -> tuple[int, int, int]:
        return (int(math.floor(p[0] / self.cell)), int(math.floor(p[1] / self.cell)), int(math.floor(p[2] / self.cell)))

    def add(self, p: np.ndarray, r: float) -> None:
        self.cells.setdefault(self._key(p), []).append(len(self.x))
        self.x.append(np.asarray(p, dtype=float))
        self.r.append(float(r))

    def overlaps(self, p: np.ndarray, r: float) -> bool:
        kx, ky, kz = self._key(p)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for dz in (-1, 0, 1):
                    for k in self.cells.get((kx + dx, ky + dy, kz + dz), ()):
                        q = self.x[k]
                        s = r + self.r[k]
                        d0, d1, d2 = p[0] - q[0], p[1] - q[1], p[2] - q[2]
                        if d0 * d0 + d1 * d1 + d2 * d2 < s * s:
                            return True
        return False


class Inserter:
    """Runtime state of one `Insertion`: what is due when, and where it goes.

    Parameters
    ----------
    spec : Insertion
    template_ids : list of int, the simulation's template index per mixture entry
    masses : per mixture entry, the particle mass (kg)
    bounding : per mixture entry, the bounding radius about the COM (m)
    mixture : dem.templates.Mixture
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

    def batch(self, t: float, rng: np.random.Generator, grid: SpatialHash, template_spheres):
        """Place the particles due at time t.

        template_spheres[tid] = (body_offsets (n,3), radii (n,)). Returns a list of
        (template_id, centre (3,), quaternion (4,)) and updates ``grid``.
        """
        s = self.spec
        placed = []
        target = self.due_count(t)
        while self.inserted < target:
            k = self.mixture.next_index()
            if self._finished(self.masses[k]):
                self.done = True
                break
            tid = self.template_ids[k]
            offs, radii = template_spheres[tid]
            ok = False
            cands = s.region.sample_centres(rng, self.bounding[k], s.max_attempts)
            quats = random_quaternions(rng, s.max_attempts) if s.random_orientation else None
            for a in range(s.max_attempts):
                q = quats[a] if quats is not None else np.array([1.0, 0.0, 0.0, 0.0])
                pts = cands[a] + offs @ quat_to_matrix(q).T
                if not any(grid.overlaps(p, r) for p, r in zip(pts, radii)):
                    ok = True
                    break
            if not ok:
                if not self._warned:
                    log.warning(
                        "insertion %r: no room for a particle after %d attempts at t = %.4g s "
                        "(%d inserted so far); the rest waits for the next batch",
                        s.name, s.max_attempts, t, self.inserted,
                    )
                    self._warned = True
                break
            for p, r in zip(pts, radii):
                grid.add(p, r)
            self.mixture.record(k)
            self.inserted += 1
            self.inserted_mass += self.masses[k]
            placed.append((tid, cands[a].copy(), q.copy()))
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
        return placed
