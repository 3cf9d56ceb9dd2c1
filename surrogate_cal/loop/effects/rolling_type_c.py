"""``rolling_type_c``: rolling resistance type C (elastic-plastic spring-dashpot, EPSD) instead of
type A (law: dem/contact/rolling.py::type_c_torque). A model switch: no new parameter (it uses the
rolling friction mu_r and the pairs' rolling_damping)."""

from surrogate_cal.loop.effects.registry import Effect, register_effect


def _switch_on(raw: dict) -> None:
    raw.setdefault("contact", {})["rolling"] = "type_c"


register_effect(Effect(
    name="rolling_type_c",
    description="rolling resistance type C (elastic-plastic spring-dashpot) instead of type A",
    parameters=lambda raw: {},
    switch_on=_switch_on,
    signature=("a heap that holds its shape better after the pour (the spring stores and returns rolling "
               "moment, damping rocking); mostly a change in the repose angle, little in the sliding angle"),
    reference="Ai et al. 2011 (type C); EDEM Type C; LIGGGHTS rolling_friction epsd",
))
