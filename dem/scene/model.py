"""The `Scene` model: a whole DEM simulation, with its cross-checks run on validation."""

from __future__ import annotations

from typing import Any, Optional

from pydantic import Field, model_validator
from pydantic_core import PydanticCustomError

from core.errors import ConfigError
from core.validation import CONSISTENCY, Int, Model, Real, Vec3

from .settings import ContactSpec, Domain, NeighborSettings, OutputSpec, SafetySettings, TimeStepSettings
from .materials import InteractionSpec, MaterialSpec, TemplateSpec, template_named
from .insertion import InsertionSpec
from .walls import Wall
from .checks import SceneView, cross_check, placement_check, required_pairs


class Scene(Model):
    """A whole DEM simulation. See the module docstring and ``scenes/demo_pile.yaml``."""

    name: str = Field("scene", description="scene name, used for output folders")
    seed: Int = Field(0, ge=0, description="random seed")
    threads: Optional[Int] = Field(None, ge=1, description="worker threads; null = all cores")
    duration: Real = Field(gt=0, description="simulated time (s)")
    gravity: Vec3 = Field((0.0, 0.0, -9.81), description="gravitational acceleration (m/s2)")
    domain: Domain = Field(description="simulation box (m)")
    contact: ContactSpec = Field(default_factory=ContactSpec, description="contact sub-models")
    time_step: TimeStepSettings = Field(default_factory=TimeStepSettings, description="time step")
    neighbor: NeighborSettings = Field(default_factory=NeighborSettings, description="neighbour list")
    safety: SafetySettings = Field(default_factory=SafetySettings, description="stability limits")
    materials: dict[str, MaterialSpec] = Field(min_length=1, description="material name -> properties")
    interactions: list[InteractionSpec] = Field(
        default_factory=list, description="one entry per unordered material pair that can touch"
    )
    templates: dict[str, TemplateSpec] = Field(default_factory=dict, description="template name -> shape")
    insertions: list[InsertionSpec] = Field(default_factory=list, description="particle insertions")
    walls: list[Wall] = Field(default_factory=list, description="walls")
    outputs: OutputSpec = Field(default_factory=OutputSpec, description="what to write")
    allow_implausible: list[str] = Field(
        default_factory=list, description="dotted keys whose values may lie outside their plausible range "
                                          "(dem.plausible); 'section.*' for a whole section")

    @model_validator(mode="after")
    def _consistent(self) -> Scene:
        problems = cross_check(SceneView.from_scene(self)) + placement_check(self)
        if problems:
            raise PydanticCustomError(
                CONSISTENCY,
                "{summary}",
                {"summary": "; ".join(problems), "problems": problems},
            )
        return self

    # ---- convenience -----------------------------------------------------------------------

    def particle_materials(self) -> tuple[str, ...]:
        """Materials of inserted particles, in order of first use."""
        return tuple(dict.fromkeys(ins.material for ins in self.insertions))

    def wall_materials(self) -> tuple[str, ...]:
        """Materials of walls, in order of first use."""
        return tuple(dict.fromkeys(w.material for w in self.walls))

    def materials_used(self) -> tuple[str, ...]:
        """Materials used by insertions or walls, in order of first use (insertions first)."""
        return tuple(dict.fromkeys(self.particle_materials() + self.wall_materials()))

    def required_pairs(self) -> tuple[tuple[str, str], ...]:
        """Unordered material pairs that can touch: particle-particle and particle-wall."""
        return required_pairs(self.particle_materials(), self.wall_materials())

    def interaction(self, a: str, b: str) -> InteractionSpec:
        """The interaction of materials `a` and `b`, in either order."""
        key = frozenset((a, b))
        for it in self.interactions:
            if it.key() == key:
                return it
        raise ConfigError(
            f"interactions: no entry for the material pair ({a}, {b}); "
            f"fix: add {{materials: [{a}, {b}], restitution: ..., static_friction: ..., rolling_friction: ...}}"
        )

    def template(self, name: str) -> TemplateSpec:
        """The template called `name`; a builtin that is not listed under templates has scale 1."""
        return template_named(self.templates, name)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of lists, str, float, int, bool and None that parse_scene reads back."""
        return yaml_safe(self.model_dump(mode="python"))


def yaml_safe(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): yaml_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [yaml_safe(v) for v in obj]
    return obj
