"""Turn a validated `dem.scene.Scene` into a ready `dem.simulation.Simulation`."""

from __future__ import annotations

import numpy as np

from .coefficients import NAMES
from .contact.models import ContactModel
from .insertion import BoxRegion, CylinderRegion, Insertion
from .materials import Interaction, Material
from .scene import Scene
from .scene.walls import euler_xyz
from .simulation import Safety, Simulation, TimeStep
from .templates import ClumpTemplate, builtin_template
from .walls import primitives as P
from .walls.motion import MotionSegment
from .walls.stl import read_stl


def engine_interactions(specs) -> list[Interaction]:
    """The engine's `Interaction` records of schema interactions (`dem.scene.InteractionSpec`):
    every declared coefficient (dem.coefficients) carried over by name."""
    return [Interaction(tuple(i.materials), **{name: getattr(i, name) for name in NAMES}) for i in specs]


def template_from_spec(name: str, spec) -> ClumpTemplate:
    """A `ClumpTemplate` from a scene template entry (explicit spheres or a scaled builtin)."""
    if spec.builtin is not None:
        base = builtin_template(spec.builtin)
        offsets, radii = np.asarray(base.offsets), np.asarray(base.radii)
    else:
        arr = np.asarray(spec.spheres, dtype=float)
        offsets, radii = arr[:, :3], arr[:, 3]
    return ClumpTemplate(name, offsets * spec.scale, radii * spec.scale)


def wall_from_spec(w) -> P.Wall:
    """A `Wall` from a scene wall entry."""
    motion = [
        MotionSegment(m.start, m.end, tuple(m.velocity), tuple(m.angular_velocity), tuple(m.center))
        for m in w.motion
    ]
    kw = {"motion": motion, "reference_point": tuple(w.reference_point)}
    if w.kind == "plane":
        return P.plane(w.name, w.material, w.point, w.normal, **kw)
    if w.kind == "rectangle":
        return P.rectangle(w.name, w.material, w.center, w.normal, w.u_axis, w.size, **kw)
    if w.kind == "disc":
        return P.disc(w.name, w.material, w.center, w.normal, w.radius, **kw)
    if w.kind == "box":
        return P.box(w.name, w.material, w.lower, w.upper, tuple(w.faces), **kw)
    if w.kind == "cylinder":
        return P.cylinder(w.name, w.material, w.base_center, w.axis, w.radius, w.height, w.bottom, **kw)
    if w.kind == "cone":
        return P.cone(w.name, w.material, w.base_center, w.axis, w.height, w.radius_bottom, w.radius_top, **kw)
    if w.kind == "mesh":
        return P.mesh(w.name, w.material, placed_triangles(w.file, w.scale, w.rotate_deg, w.translate), **kw)
    raise AssertionError(f"unhandled wall kind {w.kind}")  # the schema admits no other kind


def placed_triangles(file, scale: float = 1.0, rotate_deg=(0.0, 0.0, 0.0), translate=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The triangles (n, 3, 3) of an STL file placed by x_world = R(rotate_deg) (scale x_file) +
    translate, in m (R: intrinsic x-y-z Euler angles, `dem.scene.walls.euler_xyz`)."""
    tri = read_stl(file, scale=scale)
    return tri @ euler_xyz(rotate_deg).T + np.asarray(translate)


def region_from_spec(r):
    if r.kind == "box":
        return BoxRegion(tuple(r.lower), tuple(r.upper))
    return CylinderRegion(tuple(r.center), r.radius, r.height)


def build_simulation(scene: Scene, threads: int | None = None) -> Simulation:
    """The simulation a scene describes (walls, templates and insertions added, not yet run)."""
    materials = [Material(n, m.density, m.shear_modulus, m.poisson_ratio) for n, m in scene.materials.items()]
    interactions = engine_interactions(scene.interactions)
    sim = Simulation(
        domain=(scene.domain.lower, scene.domain.upper),
        materials=materials,
        interactions=interactions,
        contact=ContactModel(scene.contact.normal, scene.contact.tangential, scene.contact.rolling),
        gravity=scene.gravity,
        time_step=TimeStep(scene.time_step.value, scene.time_step.rayleigh_fraction, scene.time_step.max_rayleigh_fraction),
        skin=scene.neighbor.skin,
        safety=Safety(scene.safety.max_overlap_fraction, scene.safety.max_speed),
        seed=scene.seed,
        threads=threads if threads is not None else scene.threads,
    )
    for w in scene.walls:
        sim.add_wall(wall_from_spec(w))
    for ins in scene.insertions:
        for name in ins.mixture:
            sim.add_template(template_from_spec(name, scene.template(name)))
        sim.add_insertion(
            Insertion(
                name=ins.name, material=ins.material, mixture=dict(ins.mixture), region=region_from_spec(ins.region),
                count=ins.count, mass=ins.mass, rate=ins.rate, start=ins.start, interval=ins.interval,
                velocity=tuple(ins.velocity), random_orientation=ins.random_orientation, max_attempts=ins.max_attempts,
            )
        )
    return sim
