"""Rocks on the landing site: the Golombek-Rapp size-frequency model and nose hits.

Golombek, M. P. and Rapp, D. (1997), "Size-frequency distributions of rocks on Mars and
Earth analog sites: Implications for future landed missions", J. Geophys. Res. 102(E2),
4117-4129, doi:10.1029/96JE03319.  With rock abundance ``k`` (the fraction of the surface
covered by rocks), the cumulative fractional area of rocks of diameter at least ``D`` is

    F_k(D) = k exp(-q D),   q = 1.79 + 0.152 / k        (D in m)

Counting rocks as discs of area ``pi x^2 / 4``, the number density per square metre of
rocks of diameter ``x`` is ``n(x) = -F_k'(x) / (pi x^2 / 4) = 4 k q exp(-q x) / (pi x^2)``.
A nose footprint of diameter ``d`` meets a rock of diameter ``x`` when the rock's centre
lies within ``(d + x) / 2`` of the nose's, so the expected number of rocks of diameter at
least ``D_h`` met is

    lambda(D_h) = integral_{D_h}^inf n(x) pi (d + x)^2 / 4 dx

which is, with ``E_n`` the exponential integrals (substituting ``x = D_h t``),

    lambda(D_h) = k q [d^2 E_2(q D_h) / D_h + 2 d E_1(q D_h) + exp(-q D_h) / q]

and the chance of meeting at least one is ``1 - exp(-lambda)`` (Poisson).  The largest rock
met, ``X``, has ``P(X >= x) = 1 - exp(-lambda(x))``, which is how a sample draws its size
from one uniform number (:meth:`RockField.sample_diameter`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import special

ROCK_MIN_DIAMETER_M = 0.05
"""Smallest rock that counts as a hit [m] (a quarter of the probe's diameter): smaller
stones are part of the soil.  ``n(x)`` grows like ``1/x^2``, so a cutoff is needed."""


def golombek_rapp_q(k: float) -> float:
    """Exponent ``q = 1.79 + 0.152 / k`` [1/m] of the Golombek-Rapp model."""
    return 1.79 + 0.152 / k


def cumulative_fractional_area(diameter_m, k: float):
    """``F_k(D) = k exp(-q D)``: fraction of area covered by rocks of diameter >= D [-]."""
    return k * np.exp(-golombek_rapp_q(k) * np.asarray(diameter_m, dtype=float))


def number_density(x_m, k: float):
    """Rocks per square metre per metre of diameter, ``4 k q exp(-q x) / (pi x^2)`` [1/m^3]."""
    q = golombek_rapp_q(k)
    x = np.asarray(x_m, dtype=float)
    return 4.0 * k * q * np.exp(-q * x) / (math.pi * x * x)


def expected_hits(min_diameter_m: float, footprint_m: float, k: float) -> float:
    """``lambda``: expected number of rocks of diameter >= ``min_diameter_m`` met [-]."""
    if k <= 0.0:
        return 0.0
    q = golombek_rapp_q(k)
    # The closed form of the module doc, term by term: the integrand n(x) pi (d + x)^2 / 4
    # is k q exp(-q x) (d^2 / x^2 + 2 d / x + 1).  (E_2 itself, rather than exp(-z) / D -
    # q E_1(z), which cancels for large z.)  Not scipy.integrate.quad: importing
    # scipy.integrate cost every command that loads a campaign 0.3 s.
    z = q * min_diameter_m
    d = footprint_m
    return float(k * q * (d * d * special.expn(2, z) / min_diameter_m + 2.0 * d * special.exp1(z)
                          + math.exp(-z) / q))


def hit_probability(min_diameter_m: float, footprint_m: float, k: float) -> float:
    """Chance that the footprint meets at least one rock of diameter >= ``min_diameter_m``."""
    return -math.expm1(-expected_hits(min_diameter_m, footprint_m, k))


@dataclass
class RockField:
    """A terrain's rocks as seen by a nose footprint: turns a uniform number into a hit.

    Parameters
    ----------
    k : rock abundance (fraction of area covered) [-]; 0 means no rocks
    footprint_m : nose footprint diameter ``d`` [m] (the probe's diameter)
    min_diameter_m : smallest rock counted [m]
    """

    k: float
    footprint_m: float
    min_diameter_m: float = ROCK_MIN_DIAMETER_M

    def __post_init__(self):
        self.p_hit = hit_probability(self.min_diameter_m, self.footprint_m, self.k) if self.k > 0 else 0.0
        if self.p_hit > 0:
            # lambda(x) decreases from lambda(min) to 0; tabulate it on a log grid once.
            x = self.min_diameter_m * np.geomspace(1.0, 200.0, 400)
            lam = np.array([expected_hits(xi, self.footprint_m, self.k) for xi in x])
            keep = lam > 1e-300
            self._x, self._loglam = x[keep], np.log(lam[keep])

    def sample_diameter(self, u) -> np.ndarray:
        """Diameter of the largest rock met for uniform numbers ``u`` [m]; 0 where none.

        ``P(X >= x) = 1 - exp(-lambda(x))``: a sample hits when ``u < p_hit`` and then
        ``lambda(X) = -log(1 - u)``, inverted on the tabulated (monotone) ``lambda``.
        """
        # u = 0 exactly would ask for an infinitely large rock: keep it inside (0, 1).
        u = np.clip(np.asarray(u, dtype=float), 1e-300, 1.0)
        out = np.zeros_like(u)
        if self.p_hit <= 0:
            return out
        hit = u < self.p_hit
        target = np.log(-np.log1p(-u[hit]))
        # log lambda decreases with x: interpolate x against reversed arrays.
        out[hit] = np.interp(target, self._loglam[::-1], self._x[::-1])
        return out
