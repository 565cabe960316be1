"""The shipped effect library: each effect in its own module, registered here by name."""

from penrisk.effects import depth_hardening, nose_ogive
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
