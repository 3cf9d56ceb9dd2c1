"""Bad input and unstable runs give clear errors (ConfigError / SimulationError)."""

import numpy as np
import pytest

from dem.contact.models import ContactModel
from core.errors import ConfigError, SimulationError
from dem.insertion import BoxRegion, Insertion
from dem.materials import Interaction, Material
from dem.simulation import Safety, Simulation, TimeStep
from dem.templates import ClumpTemplate
from dem.walls import primitives as P

SOIL = Material("soil", 1250.0, 1e7, 0.36)
STEEL = Material("steel", 7850.0, 7.9e10, 0.3)


def _sim(**kw):
    inter = [Interaction(("soil", "soil"), 0.5, 0.5, 0.1), Interaction(("soil", "steel"), 0.5, 0.5, 0.1)]
    sim = Simulation(((-0.02, -0.02, -0.01), (0.02, 0.02, 0.05)), [SOIL, STEEL], inter, **kw)
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    return sim


@pytest.mark.parametrize("e", [0.0, -0.1, 1.5, float("nan")])
def test_restitution_outside_range_is_refused(e):
    with pytest.raises(ConfigError, match=r"restitution.*0 < e <= 1"):
        Interaction(("soil", "soil"), e, 0.5, 0.1)


@pytest.mark.parametrize("key", ["static_friction", "rolling_friction"])
def test_negative_friction_is_refused(key):
    args = {"static_friction": 0.5, "rolling_friction": 0.1, key: -0.2}
    with pytest.raises(ConfigError, match=key):
        Interaction(("soil", "soil"), 0.5, **args)


@pytest.mark.parametrize(
    "kw, pattern",
    [({"density": -1.0}, "density"), ({"shear_modulus": 0.0}, "shear_modulus"), ({"poisson_ratio": 0.5}, "poisson_ratio")],
)
def test_bad_material_is_refused(kw, pattern):
    args = {"density": 1250.0, "shear_modulus": 1e7, "poisson_ratio": 0.3, **kw}
    with pytest.raises(ConfigError, match=pattern):
        Material("soil", **args)


def test_unknown_contact_model_suggests_the_right_name():
    with pytest.raises(ConfigError, match=r"contact.rolling.*Did you mean 'type_a'"):
        ContactModel(rolling="type-a")


def test_time_step_above_allowed_fraction_names_the_safe_step():
    sim = _sim(time_step=TimeStep(value=4e-5, max_rayleigh_fraction=0.4))
    sim.add_body("s", "soil", (0, 0, 0.01))
    with pytest.raises(ConfigError) as exc:
        sim.prepare()
    msg = str(exc.value)
    t_r = np.pi * 0.002 * np.sqrt(1250 / 1e7) / (0.1631 * 0.36 + 0.8766)
    assert "time_step.value" in msg and "Rayleigh" in msg
    assert f"{0.4 * t_r:.4g}" in msg  # the safe step is named


def test_missing_interaction_pair_is_named():
    sim = Simulation(((-0.02, -0.02, -0.01), (0.02, 0.02, 0.05)), [SOIL, STEEL],
                     [Interaction(("soil", "soil"), 0.5, 0.5, 0.1)])
    sim.add_template(ClumpTemplate.sphere("s", 0.002))
    sim.add_wall(P.plane("floor", "steel", (0, 0, 0), (0, 0, 1)))
    with pytest.raises(ConfigError, match=r"\(soil, steel\)"):
        sim.add_body("s", "soil", (0, 0, 0.01))


def test_blow_up_stops_with_simulation_error_naming_step_and_fix():
    # a step near the Rayleigh limit and a violent impact: the overlap check must trip
    sim = _sim(time_step=TimeStep(value=None, rayleigh_fraction=1.0, max_rayleigh_fraction=1.0),
               safety=Safety(max_overlap_fraction=0.05, max_speed=50.0))
    sim.add_body("s", "soil", (0, 0, 0.0025), velocity=(0, 0, -20.0))
    with pytest.raises(SimulationError) as exc:
        sim.run(0.01)
    err = exc.value
    assert err.step is not None and err.step > 0 and err.time == pytest.approx(err.step * sim.dt)
    assert "overlap" in str(err) and "Reduce the time step" in str(err)


def test_runaway_speed_stops_the_run():
    sim = _sim(gravity=(0, 0, -1e5), safety=Safety(max_overlap_fraction=0.9, max_speed=5.0))
    sim.add_body("s", "soil", (0, 0, 0.04))
    with pytest.raises(SimulationError, match=r"max_speed = 5.0 m/s"):
        sim.run(0.01)


def test_particles_leaving_the_domain_are_removed_and_counted():
    sim = _sim()
    sim.add_body("s", "soil", (0.015, 0, 0.01), velocity=(2.0, 0, 0))
    sim.add_body("s", "soil", (-0.01, 0, 0.01))
    sim.run(0.02)
    assert sim.stats.removed == 1
    assert sim.n_alive == 1 and not sim.balive[0] and sim.balive[1]


def test_insertion_needs_exactly_one_target_and_valid_rate():
    region = BoxRegion((-0.01, -0.01, 0.0), (0.01, 0.01, 0.02))
    with pytest.raises(ConfigError, match="exactly one of count and mass"):
        Insertion("fill", "soil", {"s": 1.0}, region)
    with pytest.raises(ConfigError, match="rate"):
        Insertion("fill", "soil", {"s": 1.0}, region, count=10, rate=-1.0)


def test_wall_errors_name_the_wall_and_key():
    with pytest.raises(ConfigError, match=r"walls.floor.normal"):
        P.plane("floor", "steel", (0, 0, 0), (0, 0, 0))
    with pytest.raises(ConfigError, match=r"walls.plate.u_axis"):
        P.rectangle("plate", "steel", (0, 0, 0), (0, 0, 1), (0, 0, 2), (0.1, 0.1))
    with pytest.raises(ConfigError, match=r"walls.b.faces"):
        P.box("b", "steel", (0, 0, 0), (1, 1, 1), faces=("top",))


def test_nan_state_stops_with_simulation_error():
    sim = _sim()
    sim.add_body("s", "soil", (0, 0, 0.01))
    sim.run(0.001)
    sim.vb[0, 0] = float("nan")
    with pytest.raises(SimulationError, match=r"NaN.*rayleigh_fraction"):
        sim.run(0.001)


def test_a_clump_spinning_up_stops_the_run():
    """The speed limit holds for a clump's spheres, not only its centre: a dual sphere set spinning
    at 2000 rad/s (ends at 4 m/s, centre at rest) under max_speed 3 m/s stops the run."""
    sim = _sim(gravity=(0, 0, 0), safety=Safety(max_overlap_fraction=0.9, max_speed=3.0))
    sim.add_template(ClumpTemplate("dual", np.array([[-0.002, 0, 0], [0.002, 0, 0]]), np.array([0.002, 0.002])))
    sim.add_body("dual", "soil", (0, 0, 0.03), angular_velocity=(0, 0, 2000.0))
    with pytest.raises(SimulationError, match=r"max_speed = 3.0 m/s"):
        sim.run(0.001)
