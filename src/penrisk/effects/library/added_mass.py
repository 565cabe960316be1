"""``added_mass``: soil carried along with the nose.

At impact the nose sets a cap of soil moving with it (the "plug" of penetration
mechanics; the added-mass term of Poncelet-type models, e.g. Allen, Mayfield and Morrison
(1957), "Dynamics of a projectile penetrating sand", J. Appl. Phys. 28:370).  Taking that
cap as a hemisphere of the body's diameter scaled by ``C_a``,

    m_a = C_a rho (2/3) pi r^3

which joins the primary at impact with momentum kept (an inelastic pick-up, like the rock
branch), and then rides with it: a velocity drop at contact and more inertia after.

Parameters
----------
C_a : added-mass coefficient [-]; bounds [0, 20].
"""

import math

from penrisk.core.jit import jit, lane_inline
from penrisk.effects.effect import Effect

from penrisk.core.layout import DIAM, RHO


@jit(inline=lane_inline)
def mass(row, theta):
    """``m_a`` [kg]."""
    r = 0.5 * row[DIAM]
    return theta[0] * row[RHO] * 2.0 / 3.0 * math.pi * r * r * r


EFFECT = Effect(name="added_mass", hooks={"added_mass": mass}, params={"C_a": (1.0, 0.0, 20.0)},
                reference=__doc__.strip().splitlines()[0])
