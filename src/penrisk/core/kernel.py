"""The compiled impact kernel: fixed-step Bogacki-Shampine RK23 over a batch of impacts.

``run_batch`` integrates every row of a parameter table in parallel (``prange``); each
row is independent and uses only its own inputs, so results do not depend on the thread
count or on how a batch is split.  Nothing from Python enters the step loop.

This file is also the *template* of every model variant: :mod:`penrisk.effects.registry`
copies it with the hook block below replaced by the chosen effects, and compiles that copy
(cached on disk under its own name).  Keep the block markers intact.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange

from penrisk.core.jit import jit

from penrisk.core.forces import (
    bearing_stiffnesses,
    bearing_force,
    drag_force,
    friction_force,
    hermite_peak,
    limiter_force,
    series_stiffness,
)
from penrisk.core.layout import (
    CD, CMS, DIAM, DT, E_SOIL, F_LIM, G0, GRAV, GUARD, HAS_LL, K0, K_LL, K_STOP, L_BODY,
    M_PL, M_PRIM, MU, N_INPUTS, N_OUTPUTS, N_TRACE, NU, O_BOTTOMED, O_CRUSH, O_DEPTH,
    O_DIVERGED, O_ENERGY, O_EXPOSED, O_NOSE_G, O_NSTEPS, O_PAYLOAD_G, O_PULSE, O_STEP_ERR,
    O_T_STOP, O_TIMED_OUT, RHO, ROCK_BLUNT, ROCK_D, ROCK_M, STROKE, V0,
)

# >>> effect hooks
from penrisk.effects.neglect import (
    BEARING_VARIES,
    DRAG_VARIES,
    HAS_ADDED_MASS,
    HAS_EXTRA_FORCE,
    added_mass,
    bearing_factor,
    drag_factor,
    extra_force,
)
# <<< effect hooks

_PULSE_BINS = 64
# A state this far beyond anything physical is a numerical blow-up, not an impact.
_RUNAWAY_FACTOR = 100.0


@jit
def rock_collision(v0, rigid, m_prim, m_pl, radius, rock_d, rock_m, bluntness):
    """The nose meeting a rock at impact: ``(v_primary, m_primary, bearing_radius, face)``.

    The rock, at rest on the surface, is struck by the primary (or by the whole body when the
    payload is rigid) in a perfectly inelastic collision: momentum is kept, the relative
    kinetic energy goes into fracturing and displacing the rock.  A rock smaller than the
    body is then pushed aside (its mass leaves with it); a rock at least as wide as the body
    cannot be pushed aside and is driven into the soil ahead of the nose as an enlarged
    blunt nose carrying its own mass: the primary gains the rock's mass, and bearing and drag
    act on the rock's cross-section, times ``face = bluntness``: a rough, blunt rock face
    bears and displaces more soil than the same disc on the probe's nose (the factor is set
    from the paper's tests #13/#14, see ``penrisk.terrain.rocks``).  The payload keeps its
    speed, so the limiter takes the velocity jump.  This is penrisk's model of the paper's stone tests (#5, #6, #11: radius
    stones, little effect; #12-#14: diameter stones, much shallower, the limiter crushes).
    """
    if rock_d <= 0.0 or rock_m <= 0.0:
        return v0, m_prim, radius, 1.0
    m_struck = m_prim + m_pl if rigid else m_prim
    v_after = m_struck * v0 / (m_struck + rock_m)
    half = 0.5 * rock_d
    if half >= radius:
        return v_after, m_prim + rock_m, half, bluntness
    return v_after, m_prim, radius, 1.0


@jit
def _soil(z, v, z_max, row, theta, drag_b, f_ms0, k_s, k_ser0, fric_c, body_length):
    """Soil force components ``(F_ms, F_dd, F_fr, F_eff)`` [N] on the primary."""
    # Contact from the impact instant: at z = 0 while moving down, so drag starts at once.
    if z < 0.0 or (z == 0.0 and v <= 0.0):
        return 0.0, 0.0, 0.0, 0.0
    if BEARING_VARIES:
        k_load = series_stiffness(f_ms0 * bearing_factor(z, v, row, theta), k_s)
        k_env = series_stiffness(f_ms0 * bearing_factor(z_max, v, row, theta), k_s)
    else:
        k_load = k_ser0
        k_env = k_ser0
    f_ms = bearing_force(z, z_max, k_load, k_env, k_s)
    f_dd = drag_force(v, drag_b)
    if DRAG_VARIES:
        f_dd *= drag_factor(z, v, row, theta)
    f_fr = friction_force(z, v, fric_c, body_length)
    f_eff = extra_force(z, v, z_max, row, theta) if HAS_EXTRA_FORCE else 0.0
    return f_ms, f_dd, f_fr, f_eff


@jit
def _derivs(z, v, y, u, z_max_hist, c_max_hist, row, theta, rigid, m_prim, m_pl, m_tot, g,
            drag_b, f_ms0, k_s, k_ser0, fric_c, body_length, k_ll, f_lim, stroke, k_stop,
            guard):
    """Accelerations and forces at one stage; history enters as ``max(hist, stage)``."""
    z_max = z if z > z_max_hist else z_max_hist
    f_ms, f_dd, f_fr, f_eff = _soil(z, v, z_max, row, theta, drag_b, f_ms0, k_s, k_ser0,
                                    fric_c, body_length)
    f_soil = f_ms + f_dd + f_fr + f_eff
    if rigid:
        # One body: the payload rides with the primary; F_LL is the internal force that
        # carries it, so F_LL / m_pl is what a payload accelerometer reads.
        a = g - f_soil / m_tot
        f_ll = m_pl * f_soil / m_tot
        delta = 0.0
        bottomed = False
        return a, a, f_ms, f_dd, f_fr, f_eff, f_ll, delta, bottomed
    c = y - z
    f_ll, delta, bottomed = limiter_force(c, c_max_hist, k_ll, f_lim, stroke, k_stop, guard)
    a_prim = g + (f_ll - f_soil) / m_prim
    a_pl = g - f_ll / m_pl
    return a_prim, a_pl, f_ms, f_dd, f_fr, f_eff, f_ll, delta, bottomed


@jit
def _pulse_merge(hist):
    # Double the histogram's range: pairs of bins merge into the lower half.
    half = hist.shape[0] // 2
    for k in range(half):
        hist[k] = hist[2 * k] + hist[2 * k + 1]
    for k in range(half, hist.shape[0]):
        hist[k] = 0.0


@jit
def _pulse_width(hist, top, peak):
    """Time spent at or above ``peak / 2`` from the level histogram [s]."""
    if peak <= 0.0:
        return 0.0
    n = hist.shape[0]
    width = top / n
    thr = 0.5 * peak
    total = 0.0
    for k in range(n):
        lo = k * width
        hi = lo + width
        if lo >= thr:
            total += hist[k]
        elif hi > thr:
            total += hist[k] * (hi - thr) / width
    return total


@jit
def run_one(row, t_max, out, trace, trace_stride):
    """Integrate one impact; write its ``OUTPUTS`` row into ``out``.

    ``trace`` is a ``(n_records, N_TRACE)`` array filled every ``trace_stride`` steps (pass a
    ``(0, N_TRACE)`` array for none).  Returns the number of trace records written.
    """
    theta = row[N_INPUTS:]
    h = row[DT]
    v0 = row[V0]
    g = row[GRAV]
    rigid = row[HAS_LL] == 0.0
    m_prim = row[M_PRIM]
    m_pl = row[M_PL]
    radius = 0.5 * row[DIAM]
    v_prim0, m_prim, bearing_radius, face = rock_collision(
        v0, rigid, m_prim, m_pl, radius, row[ROCK_D], row[ROCK_M], row[ROCK_BLUNT])
    if HAS_ADDED_MASS:
        # Soil swept up by the nose at impact joins the primary: momentum is kept.
        m_soil = added_mass(row, theta)
        m_struck = m_prim + m_pl if rigid else m_prim
        v_prim0 = v_prim0 * m_struck / (m_struck + m_soil)
        m_prim += m_soil
    v_pl0 = v_prim0 if rigid else v0
    m_tot = m_prim + m_pl
    area = math.pi * bearing_radius * bearing_radius
    rho = row[RHO]
    drag_b = face * row[CD] * rho * area
    f_ms0, k_s, k_ser0 = bearing_stiffnesses(face * row[CMS], rho, g, area, row[E_SOIL],
                                             row[NU], bearing_radius)
    fric_c = row[MU] * row[K0] * rho * g * math.pi * row[DIAM]
    body_length = row[L_BODY]
    k_ll = row[K_LL]
    f_lim = row[F_LIM]
    stroke = row[STROKE]
    k_stop = row[K_STOP]
    guard = row[GUARD]
    inv_pl_g0 = 1.0 / (m_pl * G0)

    z = 0.0
    v = v_prim0
    y = 0.0
    u = v_pl0
    z_max = 0.0
    c_max = 0.0
    w_soil = 0.0  # int F_soil v dt, integrated with the same stages
    w_ll = 0.0    # int F_LL (u - v) dt
    n_max = int(math.ceil(t_max / h))
    runaway = _RUNAWAY_FACTOR * (v0 + 1.0)
    inv_prim_g0 = 1.0 / (m_prim * G0)  # the nose sensor rides on the primary (and its rock)

    a1, b1, fms, fdd, ffr, feff, fll, delta, bott = _derivs(
        z, v, y, u, z_max, c_max, row, theta, rigid, m_prim, m_pl, m_tot, g, drag_b, f_ms0,
        k_s, k_ser0, fric_c, body_length, k_ll, f_lim, stroke, k_stop, guard)
    fsoil = fms + fdd + ffr + feff
    p1 = fsoil * v
    q1 = fll * (u - v)

    depth = 0.0
    payload_peak = fll * inv_pl_g0
    nose_peak = (fsoil - fll) * inv_prim_g0
    bottomed = False
    diverged = False
    max_err = 0.0
    s_prev = payload_peak
    pulse = np.zeros(_PULSE_BINS)
    pulse_top = 1.0
    while payload_peak > pulse_top:
        pulse_top *= 2.0

    n_rec = 0
    n_trace = trace.shape[0]
    if n_trace > 0:
        _record(trace, 0, 0.0, z, v, y, u, fms, fdd, ffr, feff, fll, payload_peak, nose_peak)
        n_rec = 1

    n = 0
    stopped = False
    while n < n_max:
        # Bogacki-Shampine 3(2), FSAL: (a1, b1) are the derivatives at the step's start.
        z2 = z + 0.5 * h * v
        v2 = v + 0.5 * h * a1
        y2 = y + 0.5 * h * u
        u2 = u + 0.5 * h * b1
        a2, b2, fms, fdd, ffr, feff, fll, delta, bott = _derivs(
            z2, v2, y2, u2, z_max, c_max, row, theta, rigid, m_prim, m_pl, m_tot, g, drag_b,
            f_ms0, k_s, k_ser0, fric_c, body_length, k_ll, f_lim, stroke, k_stop, guard)
        p2 = (fms + fdd + ffr + feff) * v2
        q2 = fll * (u2 - v2)
        z3 = z + 0.75 * h * v2
        v3 = v + 0.75 * h * a2
        y3 = y + 0.75 * h * u2
        u3 = u + 0.75 * h * b2
        a3, b3, fms, fdd, ffr, feff, fll, delta, bott = _derivs(
            z3, v3, y3, u3, z_max, c_max, row, theta, rigid, m_prim, m_pl, m_tot, g, drag_b,
            f_ms0, k_s, k_ser0, fric_c, body_length, k_ll, f_lim, stroke, k_stop, guard)
        p3 = (fms + fdd + ffr + feff) * v3
        q3 = fll * (u3 - v3)
        zn = z + h * (2.0 / 9.0 * v + 1.0 / 3.0 * v2 + 4.0 / 9.0 * v3)
        vn = v + h * (2.0 / 9.0 * a1 + 1.0 / 3.0 * a2 + 4.0 / 9.0 * a3)
        yn = y + h * (2.0 / 9.0 * u + 1.0 / 3.0 * u2 + 4.0 / 9.0 * u3)
        un = u + h * (2.0 / 9.0 * b1 + 1.0 / 3.0 * b2 + 4.0 / 9.0 * b3)
        w_soil += h * (2.0 / 9.0 * p1 + 1.0 / 3.0 * p2 + 4.0 / 9.0 * p3)
        w_ll += h * (2.0 / 9.0 * q1 + 1.0 / 3.0 * q2 + 4.0 / 9.0 * q3)
        a4, b4, fms, fdd, ffr, feff, fll, delta, bott = _derivs(
            zn, vn, yn, un, z_max, c_max, row, theta, rigid, m_prim, m_pl, m_tot, g, drag_b,
            f_ms0, k_s, k_ser0, fric_c, body_length, k_ll, f_lim, stroke, k_stop, guard)
        # Embedded 2nd-order solution minus the 3rd-order one, depth component.
        err = abs(h * (-5.0 / 72.0 * v + 1.0 / 12.0 * v2 + 1.0 / 9.0 * v3 - 1.0 / 8.0 * vn))
        if err > max_err:
            max_err = err
        n += 1

        if not (abs(zn) < runaway and abs(vn) < runaway and abs(yn) < runaway
                and abs(un) < runaway):  # also catches NaN
            diverged = True
            break

        # Deepest point: Hermite peak in the step where v turns (MODEL.md).
        if v > 0.0 and vn <= 0.0:
            zp = hermite_peak(z, v, zn, vn, h)
            if zp > depth:
                depth = zp
        elif zn > depth:
            depth = zn

        # History after the accepted step; the FSAL stage above already used these values.
        if zn > z_max:
            z_max = zn
        cn = yn - zn
        if cn > c_max:
            c_max = cn
        z = zn
        v = vn
        y = yn
        u = un
        a1 = a4
        b1 = b4
        fsoil = fms + fdd + ffr + feff
        p1 = fsoil * v
        q1 = fll * (u - v)

        s_pl = fll * inv_pl_g0
        s_nose = (fsoil - fll) * inv_prim_g0
        if s_pl > payload_peak:
            payload_peak = s_pl
        if s_nose > nose_peak:
            nose_peak = s_nose
        if bott:
            bottomed = True
        # Pulse width: only levels above half the running peak can matter at the end.
        s_mid = 0.5 * (s_prev + s_pl)
        s_prev = s_pl
        if s_mid >= 0.5 * payload_peak and s_mid > 0.0:
            while s_mid >= pulse_top:
                _pulse_merge(pulse)
                pulse_top *= 2.0
            k = int(s_mid / pulse_top * _PULSE_BINS)
            if k >= _PULSE_BINS:
                k = _PULSE_BINS - 1
            pulse[k] += h

        if n_trace > 0 and n % trace_stride == 0 and n_rec < n_trace:
            _record(trace, n_rec, n * h, z, v, y, u, fms, fdd, ffr, feff, fll, s_pl, s_nose)
            n_rec += 1

        if v <= 0.0 and u <= 0.0:
            stopped = True
            break

    if n_trace > 0 and n_rec < n_trace and (n % trace_stride != 0):
        _record(trace, n_rec, n * h, z, v, y, u, fms, fdd, ffr, feff, fll,
                fll * inv_pl_g0, (fms + fdd + ffr + feff - fll) * inv_prim_g0)
        n_rec += 1

    if diverged:
        for k in range(N_OUTPUTS):
            out[k] = np.nan
        out[O_DIVERGED] = 1.0
        out[O_BOTTOMED] = 0.0
        out[O_TIMED_OUT] = 0.0
        out[O_T_STOP] = n * h
        out[O_NSTEPS] = n
        return n_rec

    # The balance starts after the rock collision, whose inelastic loss is not soil work.
    if rigid:
        ke0 = 0.5 * m_tot * v_prim0 * v_prim0
        ke = 0.5 * m_tot * v * v
        w_grav = m_tot * g * z
    else:
        ke0 = 0.5 * (m_prim * v_prim0 * v_prim0 + m_pl * v_pl0 * v_pl0)
        ke = 0.5 * (m_prim * v * v + m_pl * u * u)
        w_grav = g * (m_prim * z + m_pl * y)
    e_in = ke0 + w_grav
    out[O_DEPTH] = depth
    out[O_PAYLOAD_G] = payload_peak
    out[O_NOSE_G] = nose_peak
    out[O_CRUSH] = delta
    out[O_BOTTOMED] = 1.0 if bottomed else 0.0
    out[O_TIMED_OUT] = 0.0 if stopped else 1.0
    out[O_T_STOP] = n * h
    out[O_EXPOSED] = body_length - depth
    out[O_PULSE] = _pulse_width(pulse, pulse_top, payload_peak)
    out[O_DIVERGED] = 0.0
    out[O_ENERGY] = (e_in - w_soil - w_ll - ke) / e_in
    out[O_NSTEPS] = n
    out[O_STEP_ERR] = max_err
    return n_rec


@jit
def _record(trace, k, t, z, v, y, u, fms, fdd, ffr, feff, fll, s_pl, s_nose):
    trace[k, 0] = t
    trace[k, 1] = z
    trace[k, 2] = v
    trace[k, 3] = y
    trace[k, 4] = u
    trace[k, 5] = fms
    trace[k, 6] = fdd
    trace[k, 7] = ffr
    trace[k, 8] = feff
    trace[k, 9] = fll
    trace[k, 10] = s_pl
    trace[k, 11] = s_nose


@jit(parallel=True)
def run_batch(rows, t_max, trace_slot, traces, trace_stride, out, trace_len):
    """Integrate every row of ``rows`` (``(n, N_INPUTS + n_theta)``) in parallel.

    ``trace_slot[i]`` is the index into ``traces`` (``(n_slots, n_records, N_TRACE)``) for
    the rows whose time series are wanted and -1 for the others; ``trace_len[slot]``
    receives the number of records written.  ``out`` is ``(n, N_OUTPUTS)``.
    """
    empty = np.zeros((0, N_TRACE))
    for i in prange(rows.shape[0]):
        slot = trace_slot[i]
        if slot >= 0:
            trace_len[slot] = run_one(rows[i], t_max, out[i], traces[slot], trace_stride)
        else:
            run_one(rows[i], t_max, out[i], empty, trace_stride)


@jit
def run_serial(rows, t_max, out):
    """The same integration on one thread, without traces (for benchmarks and dask workers)."""
    empty = np.zeros((0, N_TRACE))
    for i in range(rows.shape[0]):
        run_one(rows[i], t_max, out[i], empty, 1)
