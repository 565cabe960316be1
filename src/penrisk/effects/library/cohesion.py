"""``cohesion``: a bearing term from soil cohesion, present at zero depth.

The baseline bearing ``Cms rho g A z`` is purely frictional (overburden) and vanishes at
the surface.  A cohesive soil (Syar: 4.02 kPa, paper Table 4) resists from first contact
with Terzaghi's cohesion term ``N_c c A``; for a deep circular footing Skempton's
``N_c = 9`` (Skempton 1951, "The bearing capacity of clays", Building Research Congress).
It resists loading only: smoothed over the friction band so the force stays continuous,

    F_c = 9 c A clip(v / 1e-3, 0, 1)    for z > 0

Parameters
----------
c : effective cohesion [Pa]; bounds [0, 1e5].
"""

import math

from penrisk.core.jit import jit, lane_inline
from penrisk.effects.effect import Effect

from penrisk.core.forces import FRICTION_BAND_MPS
from penrisk.core.layout import DIAM

SKEMPTON_NC = 9.0


@jit(inline=lane_inline)
def force(z, v, z_max, row, theta):
    """``F_c`` [N], resisting downward motion."""
    if z <= 0.0 or v <= 0.0:
        return 0.0
    s = v / FRICTION_BAND_MPS
    if s > 1.0:
        s = 1.0
    r = 0.5 * row[DIAM]
    return SKEMPTON_NC * theta[0] * math.pi * r * r * s


EFFECT = Effect(name="cohesion", hooks={"extra_force": force}, params={"c": (1000.0, 0.0, 1e5)},
                reference=__doc__.strip().splitlines()[0])
