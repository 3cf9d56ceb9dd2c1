"""Rigid multi-sphere particle templates ("clumps") and the paper's three shapes.

A template is a set of spheres (centres ``offsets`` (n, 3) m and ``radii`` (n,) m) rigidly joined.
Its solid is the UNION of the spheres: where spheres overlap, the overlap is counted once.
`dem.mass_properties` gives its volume, mass, centre of mass, inertia tensor and the body frame
the engine stores; `dem.mixture` chooses the template of each inserted particle.

Paper templates (Song et al. 2021; EDEM library shapes "dual sphere", "square four", "straight
four"; see `PAPER_TEMPLATE_LAYOUTS`): the paper gives the sphere radii and the arrangement but not
the centre spacings. We ASSUME neighbouring centres are one sphere radius apart (spheres overlap by
half a diameter). Reasons: it is a common choice for EDEM soil clumps (not checked against
the geometry of EDEM's own library templates, which we do not have); it keeps the neck between
spheres at 0.87 r (a groove only 0.13 r deep, so grooves do not interlock artificially) while
still giving clearly non-spherical shapes (aspect ratios 1.5 for the dual sphere, 2.5 for the
straight four); and next-but-one spheres in a line then just touch, so the mass properties of two
of the three shapes are exact (`dem.mass_properties`). The spacing is a parameter of
`builtin_template` (``spacing_ratio``) so its effect can be tested.
"""

from __future__ import annotations

import difflib
import logging
import math
from dataclasses import dataclass

import numpy as np

from core.errors import ConfigError

logger = logging.getLogger(__name__)


def readonly_copy(a: np.ndarray) -> np.ndarray:
    """A read-only C-ordered float64 copy (the arrays of a template and its mass properties)."""
    a = np.array(a, dtype=np.float64, copy=True, order="C")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ClumpTemplate:
    """A rigid multi-sphere particle shape.

    Parameters
    ----------
    name : str
        Template name (used in messages, configs and reports).
    offsets : np.ndarray, shape (n, 3)
        Sphere centres (m), in any frame; `mass_properties` finds the body frame.
    radii : np.ndarray, shape (n,)
        Sphere radii (m), positive and finite.

    Notes
    -----
    The arrays are copied and made read-only, so a template is immutable and hashable (by name
    and contents). A sphere lying entirely inside another is allowed (it changes nothing in the
    solid) but logged as a warning, since it is usually a mistake.
    """

    name: str
    offsets: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(
                f"clump template name {self.name!r} is not allowed: give a non-empty string"
            )
        where = f"clump template {self.name!r}"
        try:
            offsets = np.asarray(self.offsets, dtype=np.float64)
            radii = np.asarray(self.radii, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ConfigError(
                f"{where}: offsets and radii must be numeric arrays (m); got offsets="
                f"{self.offsets!r}, radii={self.radii!r} ({exc})"
            ) from None
        if radii.ndim == 0:
            radii = radii.reshape(1)
        if offsets.ndim == 1 and offsets.shape[0] == 3:
            offsets = offsets.reshape(1, 3)
        if offsets.ndim != 2 or offsets.shape[1] != 3:
            raise ConfigError(
                f"{where}: offsets must have shape (n, 3) (sphere centres in m); got shape "
                f"{offsets.shape}. Give one [x, y, z] row per sphere."
            )
        if radii.ndim != 1:
            raise ConfigError(
                f"{where}: radii must have shape (n,) (m); got shape {radii.shape}"
            )
        n = offsets.shape[0]
        if n < 1:
            raise ConfigError(f"{where}: a template needs at least one sphere; got none")
        if radii.shape[0] != n:
            raise ConfigError(
                f"{where}: {n} sphere offsets but {radii.shape[0]} radii; give one radius per "
                f"sphere"
            )
        for i in range(n):
            if not np.all(np.isfinite(offsets[i])):
                raise ConfigError(
                    f"{where}: offsets[{i}] = {offsets[i].tolist()} is not finite; give finite "
                    f"coordinates in m"
                )
            if not (math.isfinite(radii[i]) and radii[i] > 0.0):
                raise ConfigError(
                    f"{where}: radii[{i}] = {radii[i]!r} is not allowed; radii must be positive "
                    f"and finite (m)"
                )
        object.__setattr__(self, "offsets", readonly_copy(offsets))
        object.__setattr__(self, "radii", readonly_copy(radii))
        for i, j in _contained_pairs(self.offsets, self.radii):
            logger.warning(
                "clump template %r: sphere %d (r=%.4g m) lies entirely inside sphere %d "
                "(r=%.4g m); it adds nothing to the solid or to contacts",
                self.name, i, float(self.radii[i]), j, float(self.radii[j]),
            )

    # -- construction helpers ---------------------------------------------------------------

    @classmethod
    def sphere(cls, name: str, radius: float) -> "ClumpTemplate":
        """A one-sphere template of ``radius`` (m) centred at the origin."""
        return cls(name, np.zeros((1, 3)), np.array([radius], dtype=np.float64))

    def transformed(
        self,
        rotation: np.ndarray | None = None,
        translation: np.ndarray | None = None,
        name: str | None = None,
    ) -> "ClumpTemplate":
        """The same shape moved rigidly: ``offsets' = offsets @ rotation.T + translation``.

        Parameters
        ----------
        rotation : np.ndarray, shape (3, 3), optional
            Proper rotation matrix (orthonormal, det +1). Default identity.
        translation : np.ndarray, shape (3,), optional
            Shift (m). Default zero.
        name : str, optional
            Name of the new template (default: this one's).
        """
        rot = np.eye(3) if rotation is None else np.asarray(rotation, dtype=np.float64)
        shift = np.zeros(3) if translation is None else np.asarray(translation, dtype=np.float64)
        if rot.shape != (3, 3) or not np.allclose(rot @ rot.T, np.eye(3), atol=1e-10) or (
            np.linalg.det(rot) < 0.0
        ):
            raise ConfigError(
                f"clump template {self.name!r}: rotation must be a proper 3x3 rotation matrix "
                f"(orthonormal, det +1); got {rot.tolist()}"
            )
        if shift.shape != (3,) or not np.all(np.isfinite(shift)):
            raise ConfigError(
                f"clump template {self.name!r}: translation must be 3 finite numbers (m); got "
                f"{shift.tolist()}"
            )
        return ClumpTemplate(
            self.name if name is None else name, self.offsets @ rot.T + shift, self.radii
        )

    # -- identity ---------------------------------------------------------------------------

    @property
    def n_spheres(self) -> int:
        """Number of spheres."""
        return int(self.radii.shape[0])

    def _key(self) -> tuple[str, bytes, bytes]:
        return (self.name, self.offsets.tobytes(), self.radii.tobytes())

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, ClumpTemplate):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return (
            f"ClumpTemplate(name={self.name!r}, offsets={self.offsets.tolist()}, "
            f"radii={self.radii.tolist()})"
        )


def _contained_pairs(offsets: np.ndarray, radii: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (i, j) with sphere i entirely inside sphere j (identical spheres: the later one)."""
    out = []
    n = radii.shape[0]
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            d = float(np.linalg.norm(offsets[i] - offsets[j]))
            if d + radii[i] <= radii[j] and (radii[i] < radii[j] or i > j):
                out.append((i, j))
                break
    return out


# --------------------------------------------------------------------------------------------
# The paper's templates
# --------------------------------------------------------------------------------------------

#: Layout of the paper's templates: sphere radius (m), centres in units of (spacing_ratio * r).
#: The paper (Song et al. 2021) gives the radii and arrangement only; the spacing
#: (neighbouring centres 1 r apart by default) is our assumption, see the module docstring.
PAPER_TEMPLATE_LAYOUTS: dict[str, dict[str, object]] = {
    "dual_sphere": {
        "radius": 3.0e-3,
        "centres": ((-0.5, 0.0, 0.0), (0.5, 0.0, 0.0)),
        "description": "2 spheres r = 3 mm in a line along x",
    },
    "square_four": {
        "radius": 3.0e-3,
        "centres": ((-0.5, -0.5, 0.0), (0.5, -0.5, 0.0), (0.5, 0.5, 0.0), (-0.5, 0.5, 0.0)),
        "description": "4 spheres r = 3 mm at the corners of a square in the x-y plane",
    },
    "straight_four": {
        "radius": 2.0e-3,
        "centres": ((-1.5, 0.0, 0.0), (-0.5, 0.0, 0.0), (0.5, 0.0, 0.0), (1.5, 0.0, 0.0)),
        "description": "4 spheres r = 2 mm in a straight line along x",
    },
}

#: Names accepted by `builtin_template`.
BUILTIN_TEMPLATES: tuple[str, ...] = tuple(PAPER_TEMPLATE_LAYOUTS)

#: Default neighbouring-centre spacing of the paper templates, in sphere radii (assumed).
DEFAULT_SPACING_RATIO = 1.0


def builtin_template(name: str, spacing_ratio: float = DEFAULT_SPACING_RATIO) -> ClumpTemplate:
    """One of the paper's particle templates.

    Parameters
    ----------
    name : str
        One of `BUILTIN_TEMPLATES`: ``"dual_sphere"`` (2 spheres r = 3 mm in a line),
        ``"square_four"`` (4 spheres r = 3 mm at the corners of a square), ``"straight_four"``
        (4 spheres r = 2 mm in a line). The centre of the sphere centres is the origin.
    spacing_ratio : float, optional
        Distance between neighbouring sphere centres divided by the radius, in (0, 2]. Default 1.0
        (assumed; the paper does not give it): spheres overlap by half a diameter.

    Raises
    ------
    ConfigError
        Unknown name (the message lists the valid ones and suggests the closest), or a bad
        ``spacing_ratio``.
    """
    if name not in PAPER_TEMPLATE_LAYOUTS:
        close = difflib.get_close_matches(str(name), BUILTIN_TEMPLATES, n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        raise ConfigError(
            f"particle template {name!r} is unknown; the built-in templates are "
            f"{', '.join(BUILTIN_TEMPLATES)}.{hint}"
        )
    try:
        ratio = float(spacing_ratio)
    except (TypeError, ValueError):
        ratio = float("nan")
    if not (math.isfinite(ratio) and 0.0 < ratio <= 2.0):
        raise ConfigError(
            f"particle template {name!r}: spacing_ratio = {spacing_ratio!r} is not allowed; give "
            f"a number in (0, 2] (centre spacing / radius; 2 = touching spheres; default "
            f"{DEFAULT_SPACING_RATIO})"
        )
    layout = PAPER_TEMPLATE_LAYOUTS[name]
    radius = float(layout["radius"])  # type: ignore[arg-type]
    centres = np.array(layout["centres"], dtype=np.float64) * (ratio * radius)
    return ClumpTemplate(name, centres, np.full(centres.shape[0], radius))
