"""``rate_strength``: bearing strength that grows with penetration velocity.

Granular and cohesive soils resist faster loading more strongly (strain-rate effects in
the bearing capacity of sands and clays; e.g. Omidvar, Iskander and Bless (2012),
"Stress-strain behavior of sand at high strain rates", Int. J. Impact Eng. 49:192, and the
rate term of penetrometer models, Randolph and Hope (2004)).  The simplest law that keeps
the baseline at rest is linear in the speed of advance:

    Cms(v) = Cms (1 + max(v, 0) / v_ref)

so the extra bearing grows like ``z v``.

Parameters
----------
v_ref : reference speed [m/s] at which the strength doubles; bounds [0.1, 1000].
"""

from penrisk.core.jit import jit, lane_inline
from penrisk.effects.effect import Effect


@jit(inline=lane_inline)
def cms_factor(z, v, row, theta):
    """``Cms(v) / Cms`` [-]."""
    return 1.0 + (v if v > 0.0 else 0.0) / theta[0]


EFFECT = Effect(name="rate_strength", hooks={"bearing_factor": cms_factor}, params={"v_ref": (10.0, 0.1, 1000.0)},
                reference=__doc__.strip().splitlines()[0])
