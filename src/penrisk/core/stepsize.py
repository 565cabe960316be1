"""A step per impact, from the model's stiffness and a stated depth accuracy.

:func:`choose_dt` picks, for every impact row, the largest step of the form
``1e-5 s * 2**k`` (``k`` any integer) that is both

1. **stable with margin**: ``dt <= SAFETY * max_stable_dt`` (:mod:`penrisk.core.stability`:
   every stiff term of the model against its RK23 bound, with the same safety factor the
   step check suggests), and the hard stop / guard spring of the limiter resolved with at
   least ``2 pi / OSC_RESOLUTION`` (about 21) steps per period; and
2. **accurate**: its estimated depth error ``err(dt)`` is at most ``depth_tol_m``.

How the error is estimated (a documented a-priori bound, not a pilot run)
-------------------------------------------------------------------------
The RK23 kernel is third order on smooth stretches, and its error there is tiny (for the lab
probe in WF 34 sand without friction, ``err ~ 5e4 s^-3 dt^3``, i.e. 5e-11 m at 1e-5 s).
What dominates is the model's non-smooth events: the shaft-friction sign crossing its
``|v| < 1e-3 m/s`` band at the deepest point (usually within one step: the friction force
flips in microseconds), and the limiter's contact, crush and lift-off switches.  An event
that changes the acceleration by ``Delta a`` inside a step shifts the position by
``~ Delta a dt^2`` in that step, so near such events the error behaves like
``dt^2`` rather than ``dt^3``.  Measured on the shipped presets (``tests/test_bench.py``
and the table below), the depth error at every step from 1e-6 s to the stability limit
stays below ``0.5 a_ev dt^2``, with

    a_ev = 2 F_fr,max / m_body  +  F_lim / m_prim      [m/s^2]

``F_fr,max`` the shaft friction at the energy bound on the depth (the same bound the step
check uses; ``F_fr,max / m_body = rate x 1e-3 m/s`` of the friction-band term of
:func:`~penrisk.core.stability.stiffness_rates`), doubled because the sign flips, and
``F_lim`` the limiter's crush force, the largest force a limiter switch can move (rigid
payload: no term).  The estimate used is ``err(dt) = K_EVENT a_ev dt^2`` with
``K_EVENT = 2``: at least four times the largest error measured.  It is a bound in
``dt^2``, so it stays conservative where the error is still third order (it then
overestimates: for tight tolerances the lab probe gets a smaller step than it needs).

Measured ``max err / (a_ev dt^2)`` over ``v0`` and ``dt`` from 1e-6 s to the safe stable
step (kernel against itself at 5e-7 s): lab/WF 34 0.016, lab/Syar 0.013, lab with the
3.31 kN limiter 0.030, lab rigid 0.032, MML/Mars DEM 0.45, MML rigid 0.017.

Not covered: a limiter that bottoms out slams into its hard stop (``k_stop = 50 k_LL``),
a kink hit at speed; there the depth error is of order 1e-4 m even at 1e-5 s.  Such a
landing fails (``bottomed``) whatever its exact depth, so the bound leaves it out.

Why not a pilot run (Richardson on two coarse steps per row)?  For the Micro Mars Lander
the step is limited by stability, not by accuracy (the friction band of 1.4e-5 s to
2.4e-5 s with the safety factor): two pilot runs at the largest admissible step and its half
cost 1.5 to 3 runs at 1e-5 s, more than any step they could allow saves; and the
event-dominated error is erratic in ``dt`` (it depends on where in a step the event falls),
so a two-point fit of ``C dt^3`` can underestimate it.  The a-priori bound costs nothing.
"""

from __future__ import annotations

import numpy as np

from penrisk.core.forces import FRICTION_BAND_MPS
from penrisk.core.layout import DT, F_LIM, HAS_LL, K_LL, K_STOP, M_PL, M_PRIM
from penrisk.core.stability import SAFETY, StepSizeError, max_stable_dt, stiffness_rates

BASE_DT_S = 1e-5
"""Every chosen step is ``BASE_DT_S * 2**k`` [s]: the default step and its binary multiples."""
K_EVENT = 2.0
"""Safety constant of the error estimate ``err = K_EVENT a_ev dt^2`` [-] (module docstring)."""
OSC_RESOLUTION = 0.3
"""Largest ``omega dt`` allowed for the limiter's hard-stop / guard spring [-]."""
_FRICTION_TERM = "shaft friction sign band (|v| < 1e-3 m/s)"
_K_MIN, _K_MAX = -30, 30


def event_acceleration(rows: np.ndarray) -> np.ndarray:
    """``a_ev`` per row [m/s^2]: the acceleration jump a non-smooth event can make."""
    rates = stiffness_rates(rows)
    a_fr = rates[_FRICTION_TERM][0] * FRICTION_BAND_MPS  # F_fr,max / m_body
    rigid = rows[:, HAS_LL] == 0.0
    a_ll = np.where(rigid, 0.0, rows[:, F_LIM] / rows[:, M_PRIM])
    return 2.0 * a_fr + a_ll


def estimated_depth_error(rows: np.ndarray, dt) -> np.ndarray:
    """The a-priori depth error estimate ``K_EVENT a_ev dt^2`` [m] per row at step ``dt`` [s]."""
    return K_EVENT * event_acceleration(rows) * np.asarray(dt, dtype=float) ** 2


def largest_stable_dt(rows: np.ndarray, extra: dict | None = None) -> np.ndarray:
    """The largest step admitted on stability grounds [s]: ``SAFETY`` times the limit, and
    the limiter's hard-stop spring resolved (``omega dt <= OSC_RESOLUTION``).  ``extra``:
    the switched-on effects' stiff terms (``Model.stability_terms``)."""
    limit = SAFETY * max_stable_dt(rows, extra)
    rigid = rows[:, HAS_LL] == 0.0
    m_red = rows[:, M_PRIM] * rows[:, M_PL] / (rows[:, M_PRIM] + rows[:, M_PL])
    with np.errstate(divide="ignore", invalid="ignore"):
        omega = np.where(rigid, 0.0, np.sqrt(np.maximum(rows[:, K_STOP], rows[:, K_LL]) / m_red))
        osc = np.where(omega > 0, OSC_RESOLUTION / omega, np.inf)
    return np.minimum(limit, osc)


def choose_dt(rows: np.ndarray, depth_tol_m: float = 1e-6, extra: dict | None = None) -> np.ndarray:
    """The step per impact row [s]: the largest ``1e-5 * 2**k`` that is stable with margin
    and whose estimated depth error is at most ``depth_tol_m``.

    Parameters
    ----------
    rows : kernel input rows ``(n, N_INPUTS + n_theta)`` (:func:`penrisk.simulate.rows_from_table`);
        their own ``dt_s`` column is ignored
    depth_tol_m : the depth accuracy wanted [m], > 0
    extra : the stiff terms of the switched-on effects (``Model.stability_terms(rows)``)

    Returns
    -------
    ``(n,)`` float64 steps [s]; put them in the rows with ``rows[:, DT] = choose_dt(rows)``.

    >>> rows[:, DT] = choose_dt(rows, depth_tol_m=1e-6)
    >>> outputs, _ = penrisk.run_rows(rows)
    """
    rows = np.asarray(rows, dtype=np.float64)
    if rows.ndim != 2:
        raise StepSizeError(f"rows must be a 2-D array of kernel input rows, got shape "
                            f"{rows.shape}")
    if not (depth_tol_m > 0 and np.isfinite(depth_tol_m)):
        raise StepSizeError(f"depth_tol_m = {depth_tol_m!r} must be a positive number [m]")
    if len(rows) == 0:
        return np.empty(0)
    cap = largest_stable_dt(rows, extra)
    a_ev = event_acceleration(rows)
    with np.errstate(divide="ignore"):
        acc = np.where(a_ev > 0, np.sqrt(depth_tol_m / (K_EVENT * a_ev)), np.inf)
    want = np.minimum(cap, acc)
    # The largest 1e-5 * 2**k not above `want` (a small tolerance keeps exact powers).
    with np.errstate(divide="ignore"):
        k = np.floor(np.log2(want / BASE_DT_S) + 1e-12)
    k = np.clip(np.where(np.isfinite(k), k, _K_MAX), _K_MIN, _K_MAX)
    dt = BASE_DT_S * np.exp2(k)
    # Guard against rounding in log2: step down where the grid value overshoots.
    over = dt > want * (1 + 1e-12)
    dt[over] *= 0.5
    return dt


def with_chosen_dt(rows: np.ndarray, depth_tol_m: float = 1e-6) -> np.ndarray:
    """A copy of ``rows`` with the ``dt_s`` column set by :func:`choose_dt`."""
    out = np.array(rows, dtype=np.float64, copy=True)
    out[:, DT] = choose_dt(out, depth_tol_m)
    return out
