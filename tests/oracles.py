"""Closed-form solutions the kernel (and the scipy reference) are held against."""

import math

from scipy.optimize import brentq


def drag_only_velocity(t, v0, b, m):
    """v(t) under F = b v^2 alone: ``v0 / (1 + b v0 t / m)`` [m/s]."""
    return v0 / (1.0 + b * v0 * t / m)


def drag_only_depth(t, v0, b, m):
    """z(t) under F = b v^2 alone: ``(m / b) ln(1 + b v0 t / m)`` [m]."""
    return m / b * math.log1p(b * v0 * t / m)


def poncelet_linear_depth(v0, a1, b, m, g):
    """Depth [m] under ``m dv/dt = m g - a1 z - b v^2`` (Poncelet with linear hardening).

    With ``w = v^2``: ``dw/dz + (2b/m) w = 2g - (2 a1/m) z``, so
    ``w(z) = C exp(-2bz/m) + alpha + beta z`` with ``beta = -a1/b``,
    ``alpha = (2g - beta) m / (2b)``, ``C = v0^2 - alpha``; the depth is the root of w.
    """
    k = 2.0 * b / m
    beta = -a1 / b
    alpha = (2.0 * g - beta) / k
    c = v0 * v0 - alpha

    def w(z):
        return c * math.exp(-k * z) + alpha + beta * z

    hi = 1e-3
    while w(hi) > 0:
        hi *= 2.0
    return brentq(w, 0.0, hi, xtol=1e-15, rtol=1e-15)
