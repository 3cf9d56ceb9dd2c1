"""Scene files: the validated description of one whole DEM simulation, and its loader.

A scene is a YAML file that names everything a run needs: the simulated time, the domain, the
contact sub-models, the materials and their pairwise interactions, the particle templates, the
insertions and the walls with their motion, and what to write. It holds names and numbers only;
the engine builder turns a :class:`Scene` into arrays and compiled kernels.

All quantities are SI: m, s, kg, Pa, rad/s (angles given in degrees end in ``_deg``).

Public API
----------
load_scene(path) -> Scene
    Read and validate a YAML scene file; relative file paths inside it (STL meshes) are resolved
    against the folder of the scene file and stored absolute.
parse_scene(data, base_dir=None) -> Scene
    Validate an already-loaded mapping (not modified).
Scene.to_dict()
    A plain, YAML-safe dict that :func:`parse_scene` turns back into an equal scene.

Every problem found is reported at once in a single :class:`~core.errors.ConfigError`, one line per
problem in the form ``dotted.key.path: problem (got VALUE); allowed: ...; fix: ...``.

Stored forms the engine can rely on
-----------------------------------
- 3-vectors are tuples of 3 finite floats.
- Wall directions (``normal``, ``axis``) are unit vectors; a rectangle's ``u_axis`` is made
  orthogonal to its ``normal`` and unit (``RectangleWall.v_axis`` = normal x u_axis).
- A mesh wall's ``file`` is an absolute path of an existing file.
- Every material pair that can touch (particle-particle, particle-wall) has exactly one
  interaction; use :meth:`Scene.interaction` to look one up in either order.

Modules
-------
- `dem.scene.settings`: domain, contact sub-models, time step, neighbour list, safety, outputs;
- `dem.scene.materials`: materials, interactions (a field per `dem.coefficients` entry), templates;
- `dem.scene.insertion`: insertion regions and specs;
- `dem.scene.walls`: the wall kinds and their motion;
- `dem.scene.model`: the `Scene` itself; `dem.scene.checks`: its cross-reference checks;
- `dem.scene.loader`: `parse_scene`, `load_scene`; `dem.scene.common`: the engine's names.
"""

from __future__ import annotations

from .common import BUILTIN_TEMPLATES, BOX_FACES, WALL_KINDS, REGION_KINDS, NORMAL_MODELS, TANGENTIAL_MODELS, ROLLING_MODELS
from .settings import Domain, ContactSpec, TimeStepSettings, NeighborSettings, SafetySettings, OutputSpec
from .materials import MaterialSpec, InteractionSpec, TemplateSpec, template_named
from .insertion import BoxRegionSpec, CylinderRegionSpec, InsertionSpec
from .walls import MotionSpec, PlaneWall, RectangleWall, DiscWall, BoxWall, CylinderWall, ConeWall, MeshWall
from .model import Scene
from .loader import load_scene, parse_scene

__all__ = [
    "BUILTIN_TEMPLATES",
    "BOX_FACES",
    "WALL_KINDS",
    "REGION_KINDS",
    "NORMAL_MODELS",
    "TANGENTIAL_MODELS",
    "ROLLING_MODELS",
    "Domain",
    "ContactSpec",
    "TimeStepSettings",
    "NeighborSettings",
    "SafetySettings",
    "MaterialSpec",
    "InteractionSpec",
    "TemplateSpec",
    "template_named",
    "BoxRegionSpec",
    "CylinderRegionSpec",
    "InsertionSpec",
    "MotionSpec",
    "PlaneWall",
    "RectangleWall",
    "DiscWall",
    "BoxWall",
    "CylinderWall",
    "ConeWall",
    "MeshWall",
    "OutputSpec",
    "Scene",
    "load_scene",
    "parse_scene",
]
