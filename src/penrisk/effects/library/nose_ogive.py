"""``nose_ogive``: projected area growing along the tangent-ogive nose.

The baseline idealises the penetrator as a cylinder of full area ``pi r^2`` from the first
contact (Feldmann et al., section 2.1).  The real nose is a tangent ogive (paper Table 1,
Fig. 2: ``L_n = 280 mm``, ``R_n = 442 mm``), whose cross-section at a distance ``x`` behind
the tip has radius ``rho(x) = sqrt(R_n^2 - (L_n - x)^2) - (R_n - r)``.  With this effect the
drag and the bearing act on ``A(z) = pi rho(min(z, L_n))^2`` (docs/model/baseline.md §6, "Where effects plug
in"): the bearing keeps its algebraic form with ``f_ms = Cms rho g A(z)``.

No parameters: the geometry comes from the probe (``nose_length_m``, ``ogive_radius_m``).
Reference: tangent-ogive geometry, e.g. Crowell, "The descriptive geometry of nose cones"
(1996); the area law as in Young's nose-shape factor (SAND97-2426).
"""

import math

from penrisk.core.jit import jit, lane_inline
from penrisk.effects.effect import Effect

from penrisk.core.layout import DIAM, L_NOSE, R_OGIVE


@jit(inline=lane_inline)
def area_factor(z, v, row, theta):
    """``A(z) / (pi r^2)`` [-] for a tangent-ogive nose; 1 once the nose is embedded."""
    r = 0.5 * row[DIAM]
    ln = row[L_NOSE]
    if z >= ln or ln <= 0.0:
        return 1.0
    if z <= 0.0:
        return 0.0
    rn = row[R_OGIVE]
    s = rn * rn - (ln - z) * (ln - z)
    rho = (math.sqrt(s) if s > 0.0 else 0.0) - (rn - r)
    if rho < 0.0:
        rho = 0.0
    q = rho / r
    return q * q


EFFECT = Effect(name="nose_ogive", hooks={"bearing_factor": area_factor, "drag_factor": area_factor}, params={},
                reference=__doc__.strip().splitlines()[0])
