"""Walls: contact geometry per element type, mesh edge de-duplication, prescribed motion, recorded forces."""

import math

import numpy as np
import pytest

from dem.materials import Interaction, Material
from dem.simulation import Simulation
from dem.templates import ClumpTemplate
from dem.walls import primitives as P
from dem.walls.elements import FRUSTUM, RECT, TRIANGLE
from dem.walls.geometry import closest_point_py
from dem.walls.motion import MotionSegment

SOIL = Material("soil", 1250.0, 1e7, 0.36)
STEEL = Material("steel", 7850.0, 7.9e10, 0.3)
R = 0.002
MASS = 1250.0 * 4 / 3 * math.pi * R**3


def _sim(*walls, gravity=(0, 0, -9.81)):
    inter = [Interaction(("soil", "soil"), 0.3, 0.5, 0.0), Interaction(("soil", "steel"), 0.3, 0.5, 0.0)]
    sim = Simulation(((-0.05, -0.05, -0.05), (0.05, 0.05, 0.05)), [SOIL, STEEL], inter, gravity=gravity)
    sim.add_template(ClumpTemplate.sphere("s", R))
    for w in walls:
        sim.add_wall(w)
    return sim


def test_closest_points_of_each_element_type():
    rect = P.rectangle("r", "steel", (0, 0, 0), (0, 0, 1), (1, 0, 0), (0.02, 0.01))
    c = closest_point_py(RECT, rect.geo[0], (0.015, 0.0, 0.003))
    assert c[0:3] == pytest.approx((0.01, 0.0, 0.0)) and c[6] == pytest.approx(math.hypot(0.005, 0.003))
    cone = P.cone("c", "steel", (0, 0, 0.1), (0, 0, 1), 0.06, 0.015, 0.04)
    # a point on the outward normal of the cone surface at mid height
    rm, zm = 0.0275, 0.13
    slope = math.atan2(0.025, 0.06)
    n = np.array([math.cos(slope), 0.0, -math.sin(slope)])
    p = np.array([rm, 0.0, zm]) + 0.004 * n
    c = closest_point_py(FRUSTUM, cone.geo[0], p)
    assert c[6] == pytest.approx(0.004, rel=1e-12)
    assert c[3:6] == pytest.approx(tuple(n), abs=1e-12)
    tri = np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]], float)
    mesh = P.mesh("m", "steel", tri[None])
    c = closest_point_py(TRIANGLE, mesh.geo[0], (0.002, 0.002, 0.001))
    assert c[6] == pytest.approx(0.001) and c[7] == 0  # face
    c = closest_point_py(TRIANGLE, mesh.geo[0], (0.02, -0.01, 0.0))
    assert c[0:3] == pytest.approx((0.01, 0, 0)) and c[7] == 1  # vertex


def _rest_force(wall, x0, t=0.3):
    sim = _sim(wall)
    sim.add_body("s", "soil", x0)
    samples = []
    sim.run(t, wall_every=0.01, on_wall_sample=samples.append)
    return sim, samples[-1]


@pytest.mark.parametrize(
    "wall",
    [
        P.plane("w", "steel", (0, 0, 0), (0, 0, 1)),
        P.rectangle("w", "steel", (0, 0, 0), (0, 0, 1), (1, 0, 0), (0.03, 0.03)),
        P.disc("w", "steel", (0, 0, 0), (0, 0, 1), 0.02),
        P.box("w", "steel", (-0.02, -0.02, 0.0), (0.02, 0.02, 0.03)),
    ],
    ids=["plane", "rectangle", "disc", "box"],
)
def test_resting_sphere_loads_the_wall_with_its_weight(wall):
    sim, s = _rest_force(wall, (0.001, 0.0, 0.0025))
    assert s.mean_force[0] == pytest.approx((0, 0, -MASS * 9.81), abs=MASS * 9.81 * 1e-4)


def test_sphere_on_a_mesh_edge_is_counted_once():
    """A sphere resting on the shared edge of two coplanar triangles feels one contact, not two."""
    tris = np.array([[[-0.02, -0.02, 0], [0.02, -0.02, 0], [0.02, 0.02, 0]], [[-0.02, -0.02, 0], [0.02, 0.02, 0], [-0.02, 0.02, 0]]])
    sim, s = _rest_force(P.mesh("m", "steel", tris), (0.005, 0.005, 0.0025))  # on the diagonal
    assert s.mean_force[0] == pytest.approx((0, 0, -MASS * 9.81), abs=MASS * 9.81 * 1e-4)
    assert sim.xb[0, 2] == pytest.approx(_rest_force(P.plane("p", "steel", (0, 0, 0), (0, 0, 1)), (0.005, 0.005, 0.0025))[0].xb[0, 2], abs=1e-9)


def test_sphere_near_a_mesh_edge_on_one_face_is_not_pushed_by_the_neighbour_edge():
    tris = np.array([[[-0.02, -0.02, 0], [0.02, -0.02, 0], [0.02, 0.02, 0]], [[-0.02, -0.02, 0], [0.02, 0.02, 0], [-0.02, 0.02, 0]]])
    sim, s = _rest_force(P.mesh("m", "steel", tris), (0.0055, 0.0045, 0.0025))  # 0.7 mm from the diagonal
    assert s.mean_force[0] == pytest.approx((0, 0, -MASS * 9.81), abs=MASS * 9.81 * 1e-4)
    assert abs(sim.xb[0, 0] - 0.0055) < 1e-6 and abs(sim.xb[0, 1] - 0.0045) < 1e-6  # no sideways push


@pytest.mark.parametrize("order", ["as built", "reversed"])
def test_a_sphere_at_a_wedge_nose_feels_its_deepest_edge_contact(order):
    """The 1.3x draft stop: a sphere 30 % into the leading edge of the opener's wedge point, 2 mm
    above the tip, is also grazed (9 %) by the diagonal edge of the face's other triangle. Whatever
    the order of the wall list, it feels the leading edge alone: the force of a plane at the same
    distance along the same normal (the graze taken first used to hide the deep contact, which
    then grew to 70 % unresisted and jumped into view)."""
    from dataclasses import replace

    from experiments.opener import OpenerGeometry, opener_mesh

    tool = opener_mesh(OpenerGeometry(0.03, 0.06, 0.1, 70, "wedge", 30, 0.0, 0.004, 0.08))
    if order == "reversed":
        tool = tool[::-1].copy()
    rake = math.tan(math.radians(20.0))  # the leading edge leans back 20 deg from vertical
    z = 0.002
    edge = np.array([-rake * z, 0.0, z])
    n = np.array([1.0, 0.0, rake]) / math.hypot(1.0, rake)  # normal of the edge, in the bisector
    x0 = edge + 0.7 * R * n
    overlaps = sorted(1 - closest_point_py(TRIANGLE, g, x0)[6] / R for g in P.mesh("t", "steel", tool).geo)
    assert overlaps[-1] == pytest.approx(0.3) and overlaps[-3] > 0.05  # two triangles share the edge; the graze

    def force(wall):
        sim = _sim(wall, gravity=(0, 0, 0))
        sim.safety = replace(sim.safety, max_overlap_fraction=0.5)
        sim.add_body("s", "soil", x0)
        sim.prepare()
        samples = []
        sim.run(sim.dt, wall_every=sim.dt, on_wall_sample=samples.append)
        return samples[-1].mean_force[0]

    f_mesh = force(P.mesh("tool", "steel", tool))
    f_plane = force(P.plane("p", "steel", tuple(edge), tuple(n)))
    assert np.linalg.norm(f_plane) > 0
    assert f_mesh == pytest.approx(f_plane, rel=1e-9)


def test_translating_wall_pushes_a_sphere_at_its_speed():
    """A vertical plate moving at 0.05 m/s (no gravity) carries a sphere ahead of it."""
    plate = P.plane("pusher", "steel", (-0.01, 0, 0), (1, 0, 0), motion=[MotionSegment(0.0, 0.2, (0.05, 0, 0))])
    sim = _sim(plate, gravity=(0, 0, 0))
    sim.add_body("s", "soil", (-0.01 + R + 1e-4, 0, 0))
    sim.run(0.1)
    assert sim.wt[0] == pytest.approx((0.05 * sim.time, 0, 0), abs=1e-9)
    assert sim.geo[0, 0] == pytest.approx(-0.01 + 0.05 * sim.time, abs=1e-9)
    assert sim.vb[0, 0] >= 0.05 * 0.99
    sim.run(0.2)  # the segment ends at 0.2 s: the wall stops at -0.01 + 0.05 * 0.2
    assert sim.geo[0, 0] == pytest.approx(0.0, abs=0.05 * sim.dt)  # boundary honoured within half a step


def test_rotating_wall_turns_about_its_axis_and_reports_torque():
    """A plate rotating at 1 rad/s about the -y axis through its edge is at angle t after t seconds."""
    plate = P.rectangle(
        "tilt", "steel", (0.02, 0, 0), (0, 0, 1), (1, 0, 0), (0.04, 0.04),
        motion=[MotionSegment(0.0, 1.0, angular_velocity=(0, -1.0, 0), center=(0, 0, 0))],
        reference_point=(0, 0, 0),
    )
    sim = _sim(plate, gravity=(0, 0, 0))
    sim.add_body("s", "soil", (0.04, 0.0, 0.04))  # far from the plate
    sim.prepare()
    sim.run(0.3)
    ang = sim.step * sim.dt * 1.0
    n = sim.geo[0, 3:6]
    # right-hand rule about -y: the far edge (+x) rises
    assert n == pytest.approx((-math.sin(ang), 0, math.cos(ang)), abs=1e-9)
    assert sim.geo[0, 0:3] == pytest.approx((0.02 * math.cos(ang), 0, 0.02 * math.sin(ang)), abs=1e-9)


def test_torque_about_reference_point_of_a_loaded_plate():
    """Weight m g at lever 0.01 m from the reference point gives torque m g 0.01 about y."""
    plate = P.rectangle("p", "steel", (0, 0, 0), (0, 0, 1), (1, 0, 0), (0.04, 0.04), reference_point=(-0.01, 0, 0))
    sim, s = _rest_force(plate, (0.0, 0.0, 0.0025))
    w = MASS * 9.81
    assert s.mean_torque[0] == pytest.approx((0, w * 0.01, 0), abs=w * 0.01 * 1e-3)


def test_motion_set_after_the_run_started_applies_from_then_on():
    """A plate at rest for 0.1 s, then given a rotation by set_wall_motion, turns only from then on;
    wall_pose gives the rotation and translation that map its t = 0 geometry to the current one."""
    plate = P.rectangle("tilt", "steel", (0.02, 0, 0), (0, 0, 1), (1, 0, 0), (0.04, 0.04))
    sim = _sim(plate, gravity=(0, 0, 0))
    sim.add_body("s", "soil", (0.04, 0.0, 0.04))
    sim.run(0.1)
    assert sim.geo[0, 3:6] == pytest.approx((0, 0, 1), abs=1e-15)
    t0 = sim.time
    sim.set_wall_motion("tilt", [MotionSegment(t0, t0 + 1.0, angular_velocity=(0, -1.0, 0), center=(0, 0, 0))])
    sim.run(0.2)
    ang = sim.time - t0
    assert sim.geo[0, 3:6] == pytest.approx((-math.sin(ang), 0, math.cos(ang)), abs=1e-9)
    rot, trans = sim.wall_pose("tilt")
    assert rot @ np.array([0.02, 0, 0]) + trans == pytest.approx(sim.geo[0, 0:3], abs=1e-12)
    with pytest.raises(Exception, match="before the current time"):
        sim.set_wall_motion("tilt", [MotionSegment(0.0, 0.05, angular_velocity=(0, 1.0, 0))])
    with pytest.raises(Exception, match="no wall named 'nope'"):
        sim.set_wall_motion("nope", [])
