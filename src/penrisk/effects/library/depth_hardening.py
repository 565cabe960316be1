"""``depth_hardening``: bearing strength coefficient growing with depth.

The reference paper's main finding (Feldmann et al., section 4): "the model requires a
refinement to consider the pre-compaction of the soil with depth and therefore a nonlinear
increase of bearing capacity along probe penetration, meaning that the parameter Cms is a
function of the penetration depth instead of being a constant value."  The simplest such
law, used here, is linear: ``Cms(z) = Cms (1 + z / h)``, so the bearing force grows like
``z + z^2 / h``.

Parameters
----------
h : hardening depth [m], the depth over which Cms doubles; bounds [0.02, 50].
"""

from penrisk.core.jit import jit, lane_inline
from penrisk.effects.effect import Effect


@jit(inline=lane_inline)
def cms_factor(z, v, row, theta):
    """``Cms(z) / Cms`` [-]."""
    return 1.0 + (z if z > 0.0 else 0.0) / theta[0]


EFFECT = Effect(name="depth_hardening", hooks={"bearing_factor": cms_factor}, params={"h": (1.0, 0.02, 50.0)},
                reference=__doc__.strip().splitlines()[0])
