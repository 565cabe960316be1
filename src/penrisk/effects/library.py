"""The shipped effect library: each effect in its own module, registered here by name.

Every effect is off by default; ``Model(["name"])`` (or ``--effect name``) switches it
on.  The parameter bounds are what calibration may explore.
"""

from penrisk.effects import added_mass, cohesion, depth_hardening, nose_ogive, rate_strength, tilt_loss
from penrisk.effects.registry import Effect, register


def _summary(module):
    return module.__doc__.strip().splitlines()[0]


register(Effect(
    name="nose_ogive",
    hooks={"bearing_factor": nose_ogive.area_factor, "drag_factor": nose_ogive.area_factor},
    params={}, reference=_summary(nose_ogive)))
register(Effect(
    name="depth_hardening", hooks={"bearing_factor": depth_hardening.cms_factor},
    params={"h": (1.0, 0.02, 50.0)}, reference=_summary(depth_hardening)))
register(Effect(
    name="tilt_loss", hooks={"extra_force": tilt_loss.force},
    params={"C_t": (0.5, 0.0, 20.0)}, reference=_summary(tilt_loss)))
register(Effect(
    name="rate_strength", hooks={"bearing_factor": rate_strength.cms_factor},
    params={"v_ref": (10.0, 0.1, 1000.0)}, reference=_summary(rate_strength)))
register(Effect(
    name="cohesion", hooks={"extra_force": cohesion.force},
    params={"c": (1000.0, 0.0, 1e5)}, reference=_summary(cohesion)))
register(Effect(
    name="added_mass", hooks={"added_mass": added_mass.mass},
    params={"C_a": (1.0, 0.0, 20.0)}, reference=_summary(added_mass)))
