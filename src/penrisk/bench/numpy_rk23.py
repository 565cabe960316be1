"""The array-programming alternative: the baseline model in plain NumPy, vectorised over impacts.

This is what one would write without a compiler: the same fixed-step Bogacki-Shampine
RK23 as :mod:`penrisk.core.kernel` (FSAL, the third-order solution propagated, the history
``z_max``, ``c_max`` updated after each step, the depth from the cubic Hermite peak in the
step where ``v`` turns), with every force law of ``docs/model/baseline.md`` written as whole-array
expressions over the impacts still running.  Each impact stops on its own condition
(``v <= 0`` and ``u <= 0``, or ``t_max``): its outputs are written then and it is dropped
from the working arrays (the state and the per-impact constants are two 2-D arrays, so
dropping is one fancy-index copy each), so no step is spent on an impact that has stopped.

It is the same method on the same model as the kernel, so its depths agree with the
kernel's to rounding (``tests/test_bench.py`` holds them to 1e-9 m).  It computes every
output of the kernel except ``payload_pulse_s`` (the kernel's adaptive level histogram is a
sequential per-impact structure with no natural array form); leaving it out only makes the
NumPy version's job lighter, so the benchmark's kernel-vs-NumPy ratio is conservative.
"""

from __future__ import annotations

import math

import numpy as np

from penrisk.core import layout as L
from penrisk.core.forces import FRICTION_BAND_MPS

_RUNAWAY_FACTOR = 100.0  # the kernel's: a state this far beyond physical is a blow-up

# per-impact constants, rows of the parameter array P
(_H, _G, _MPRIM, _MPL, _MTOT, _RIGID, _DRAG, _KS, _KSER, _FRIC, _LBODY, _KLL, _FLIM, _STROKE,
 _KSTOP, _GUARD, _CEL, _INV_PL_G0, _INV_PRIM_G0, _RUNAWAY, _NMAX) = range(21)
_NP = 21
# state rows of S
(_Z, _V, _Y, _U, _ZMAX, _CMAX, _A1, _B1, _P1, _Q1, _DEPTH, _PPEAK, _NPEAK, _BOTT, _DELTA,
 _WSOIL, _WLL, _ERR, _N, _IDX) = range(20)
_NS = 20

OUTPUT_NAMES = tuple(n for n in L.OUTPUTS if n != "payload_pulse_s")


def _rock_collision(rows, v0, rigid, m_prim, m_pl, radius):
    """The kernel's ``rock_collision`` (when the layout has rock columns), vectorised."""
    if not hasattr(L, "ROCK_D"):
        return v0, m_prim, radius, np.ones_like(v0)
    rock_d, rock_m, blunt = rows[:, L.ROCK_D], rows[:, L.ROCK_M], rows[:, L.ROCK_BLUNT]
    hit = (rock_d > 0.0) & (rock_m > 0.0)
    m_struck = np.where(rigid, m_prim + m_pl, m_prim)
    v_after = np.where(hit, m_struck * v0 / (m_struck + np.where(hit, rock_m, 0.0)), v0)
    rides = hit & (0.5 * rock_d >= radius)
    return (v_after, np.where(rides, m_prim + rock_m, m_prim),
            np.where(rides, 0.5 * rock_d, radius), np.where(rides, blunt, 1.0))


def _derivs(z, v, y, u, zmh, cmh, P, any_rigid):
    """Accelerations and forces at one stage for every running impact (docs/model/baseline.md)."""
    # Soil: contact for z > 0, and at z = 0 while moving down.
    contact = (z > 0.0) | ((z == 0.0) & (v > 0.0))
    kser = P[_KSER]
    fresh = z >= zmh  # loading fresh soil along the envelope (z >= z_max)
    f_ms = np.where(fresh, kser * z,
                    np.maximum(kser * zmh - P[_KS] * (zmh - z), 0.0))
    f_dd = np.where(v > 0.0, P[_DRAG] * v * v, 0.0)
    lb = P[_LBODY]
    embedded = np.where(z <= lb, 0.5 * z * z, lb * (z - 0.5 * lb))
    f_fr = P[_FRIC] * embedded * np.clip(v * (1.0 / FRICTION_BAND_MPS), -1.0, 1.0)
    f_soil = np.where(contact, f_ms + f_dd + f_fr, 0.0)
    # Load limiter, with history max(c_max, c).
    c = y - z
    cm = np.maximum(c, cmh)
    stroke = P[_STROKE]
    delta = np.clip(cm - P[_CEL], 0.0, stroke)
    e = c - delta
    kll_e = P[_KLL] * e
    flim = P[_FLIM]
    over = kll_e > flim
    crushed = delta >= stroke
    f_ll = np.where(e <= 0.0, 0.0,
                    np.where(~over, kll_e,
                             np.where(crushed, flim + P[_KSTOP] * (e - P[_CEL]), flim)))
    bott = (e > 0.0) & over & crushed
    f_ll -= np.where(c < -P[_GUARD], P[_KSTOP] * (-P[_GUARD] - c), 0.0)
    g = P[_G]
    a_prim = g + (f_ll - f_soil) / P[_MPRIM]
    a_pl = g - f_ll / P[_MPL]
    if any_rigid:
        rigid = P[_RIGID] != 0.0
        a_rigid = g - f_soil / P[_MTOT]
        a_prim = np.where(rigid, a_rigid, a_prim)
        a_pl = np.where(rigid, a_rigid, a_pl)
        f_ll = np.where(rigid, P[_MPL] * f_soil / P[_MTOT], f_ll)
        delta = np.where(rigid, 0.0, delta)
        bott = bott & ~rigid
    return a_prim, a_pl, f_soil, f_ll, delta, bott


def _hermite_peak(z0, v0, z1, v1, h):
    """The kernel's :func:`~penrisk.core.forces.hermite_peak`, on arrays."""
    a = 6.0 * (z0 - z1) + 3.0 * h * (v0 + v1)
    b = 6.0 * (z1 - z0) - h * (4.0 * v0 + 2.0 * v1)
    c = h * v0
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
        q = np.where(b >= 0.0, -0.5 * (b + sq), -0.5 * (b - sq))
        r1 = q / a
        r2 = np.where(q != 0.0, c / q, r1)
        theta = np.where((r1 >= 0.0) & (r1 <= 1.0), r1, r2)
        theta = np.where(np.abs(a) < 1e-300, -c / b, theta)
    theta = np.clip(theta, 0.0, 1.0)
    t2 = theta * theta
    t3 = t2 * theta
    zp = ((2.0 * t3 - 3.0 * t2 + 1.0) * z0 + (t3 - 2.0 * t2 + theta) * h * v0
          + (-2.0 * t3 + 3.0 * t2) * z1 + (t3 - t2) * h * v1)
    return np.maximum(np.maximum(zp, z0), z1)


def run_numpy(rows: np.ndarray, t_max: float = 2.0) -> dict[str, np.ndarray]:
    """Integrate every row of ``rows`` (the kernel's input layout) with NumPy RK23.

    Parameters
    ----------
    rows : ``(n, N_INPUTS + n_theta)`` float64, as for :func:`penrisk.run_rows`; effect
        parameters are ignored (this is the baseline model)
    t_max : give-up time [s]

    Returns
    -------
    dict of 1-D arrays named as :data:`penrisk.core.layout.OUTPUTS` (without
    ``payload_pulse_s``): ``depth_m`` [m], ``n_steps`` (int), flags as bool, ...
    """
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n = rows.shape[0]
    out = np.full((n, L.N_OUTPUTS), np.nan)
    if n == 0:
        return _named(out)
    rigid = rows[:, L.HAS_LL] == 0.0
    any_rigid = bool(rigid.any())
    v0 = rows[:, L.V0]
    g = rows[:, L.GRAV]
    m_pl = rows[:, L.M_PL]
    radius = 0.5 * rows[:, L.DIAM]
    v_prim0, m_prim, b_radius, face = _rock_collision(rows, v0, rigid, rows[:, L.M_PRIM],
                                                      m_pl, radius)
    v_pl0 = np.where(rigid, v_prim0, v0)
    area = math.pi * b_radius * b_radius
    rho = rows[:, L.RHO]
    f_ms0 = face * rows[:, L.CMS] * rho * g * area
    k_s = 2.0 * rows[:, L.E_SOIL] * b_radius / (1.0 - rows[:, L.NU])
    with np.errstate(divide="ignore", invalid="ignore"):
        k_ser = np.where(f_ms0 > 0.0, f_ms0 * k_s / (f_ms0 + k_s), 0.0)
    h = rows[:, L.DT]

    P = np.empty((_NP, n))
    P[_H] = h
    P[_G] = g
    P[_MPRIM] = m_prim
    P[_MPL] = m_pl
    P[_MTOT] = m_prim + m_pl
    P[_RIGID] = rigid
    P[_DRAG] = face * rows[:, L.CD] * rho * area
    P[_KS] = k_s
    P[_KSER] = k_ser
    P[_FRIC] = rows[:, L.MU] * rows[:, L.K0] * rho * g * math.pi * rows[:, L.DIAM]
    P[_LBODY] = rows[:, L.L_BODY]
    P[_KLL] = rows[:, L.K_LL]
    P[_FLIM] = rows[:, L.F_LIM]
    P[_STROKE] = rows[:, L.STROKE]
    P[_KSTOP] = rows[:, L.K_STOP]
    P[_GUARD] = rows[:, L.GUARD]
    P[_CEL] = rows[:, L.F_LIM] / rows[:, L.K_LL]
    P[_INV_PL_G0] = 1.0 / (m_pl * L.G0)
    P[_INV_PRIM_G0] = 1.0 / (m_prim * L.G0)
    P[_RUNAWAY] = _RUNAWAY_FACTOR * (v0 + 1.0)
    P[_NMAX] = np.ceil(t_max / h)

    S = np.zeros((_NS, n))
    S[_V] = v_prim0
    S[_U] = v_pl0
    S[_IDX] = np.arange(n)
    a1, b1, fsoil, fll, delta, _ = _derivs(S[_Z], S[_V], S[_Y], S[_U], S[_ZMAX], S[_CMAX],
                                           P, any_rigid)
    S[_A1], S[_B1] = a1, b1
    S[_P1] = fsoil * S[_V]
    S[_Q1] = fll * (S[_U] - S[_V])
    S[_PPEAK] = fll * P[_INV_PL_G0]
    S[_NPEAK] = (fsoil - fll) * P[_INV_PRIM_G0]
    S[_DELTA] = delta

    # Kinetic energy after the (optional) rock collision, per original row.
    ke0 = np.where(rigid, 0.5 * (m_prim + m_pl) * v_prim0**2,
                   0.5 * (m_prim * v_prim0**2 + m_pl * v_pl0**2))

    while S.shape[1]:
        z, v, y, u = S[_Z], S[_V], S[_Y], S[_U]
        zmh, cmh = S[_ZMAX], S[_CMAX]
        a1, b1 = S[_A1], S[_B1]
        h = P[_H]
        hh = 0.5 * h
        z2 = z + hh * v
        v2 = v + hh * a1
        y2 = y + hh * u
        u2 = u + hh * b1
        a2, b2, fs, fl, _, _ = _derivs(z2, v2, y2, u2, zmh, cmh, P, any_rigid)
        p2 = fs * v2
        q2 = fl * (u2 - v2)
        h3 = 0.75 * h
        z3 = z + h3 * v2
        v3 = v + h3 * a2
        y3 = y + h3 * u2
        u3 = u + h3 * b2
        a3, b3, fs, fl, _, _ = _derivs(z3, v3, y3, u3, zmh, cmh, P, any_rigid)
        p3 = fs * v3
        q3 = fl * (u3 - v3)
        zn = z + h * (2.0 / 9.0 * v + 1.0 / 3.0 * v2 + 4.0 / 9.0 * v3)
        vn = v + h * (2.0 / 9.0 * a1 + 1.0 / 3.0 * a2 + 4.0 / 9.0 * a3)
        yn = y + h * (2.0 / 9.0 * u + 1.0 / 3.0 * u2 + 4.0 / 9.0 * u3)
        un = u + h * (2.0 / 9.0 * b1 + 1.0 / 3.0 * b2 + 4.0 / 9.0 * b3)
        S[_WSOIL] += h * (2.0 / 9.0 * S[_P1] + 1.0 / 3.0 * p2 + 4.0 / 9.0 * p3)
        S[_WLL] += h * (2.0 / 9.0 * S[_Q1] + 1.0 / 3.0 * q2 + 4.0 / 9.0 * q3)
        a4, b4, fs, fl, delta, bott = _derivs(zn, vn, yn, un, zmh, cmh, P, any_rigid)
        err = np.abs(h * (-5.0 / 72.0 * v + 1.0 / 12.0 * v2 + 1.0 / 9.0 * v3 - 1.0 / 8.0 * vn))
        np.maximum(S[_ERR], err, out=S[_ERR])
        S[_N] += 1.0

        run = P[_RUNAWAY]
        diverged = ~((np.abs(zn) < run) & (np.abs(vn) < run) & (np.abs(yn) < run)
                     & (np.abs(un) < run))

        # Deepest point: the Hermite peak in the step where v turns (docs/model/baseline.md).
        turn = (v > 0.0) & (vn <= 0.0)
        depth = S[_DEPTH]
        np.maximum(depth, np.where(turn, -np.inf, zn), out=depth)
        k = np.flatnonzero(turn)
        if k.size:
            zp = _hermite_peak(z[k], v[k], zn[k], vn[k], h[k])
            depth[k] = np.maximum(depth[k], zp)

        np.maximum(zmh, zn, out=zmh)
        np.maximum(cmh, yn - zn, out=cmh)
        S[_Z], S[_V], S[_Y], S[_U] = zn, vn, yn, un
        S[_A1], S[_B1] = a4, b4
        S[_P1] = fs * vn
        S[_Q1] = fl * (un - vn)
        np.maximum(S[_PPEAK], fl * P[_INV_PL_G0], out=S[_PPEAK])
        np.maximum(S[_NPEAK], (fs - fl) * P[_INV_PRIM_G0], out=S[_NPEAK])
        S[_BOTT] = np.maximum(S[_BOTT], bott)
        S[_DELTA] = delta

        stopped = (vn <= 0.0) & (un <= 0.0)
        done = stopped | diverged | (S[_N] >= P[_NMAX])
        if done.any():
            k = np.flatnonzero(done)
            _finish(out, S[:, k], P[:, k], stopped[k], diverged[k], ke0)
            keep = ~done
            S = S[:, keep]
            P = P[:, keep]
    return _named(out)


def _finish(out, S, P, stopped, diverged, ke0):
    """Write the output rows of the impacts that have just finished."""
    idx = S[_IDX].astype(np.int64)
    h = P[_H]
    n = S[_N]
    rigid = P[_RIGID] != 0.0
    z, v, y, u = S[_Z], S[_V], S[_Y], S[_U]
    m_prim, m_pl, m_tot, g = P[_MPRIM], P[_MPL], P[_MTOT], P[_G]
    ke = np.where(rigid, 0.5 * m_tot * v * v, 0.5 * (m_prim * v * v + m_pl * u * u))
    w_grav = np.where(rigid, m_tot * g * z, g * (m_prim * z + m_pl * y))
    e_in = ke0[idx] + w_grav
    o = np.empty((len(idx), L.N_OUTPUTS))
    o[:, L.O_DEPTH] = S[_DEPTH]
    o[:, L.O_PAYLOAD_G] = S[_PPEAK]
    o[:, L.O_NOSE_G] = S[_NPEAK]
    o[:, L.O_CRUSH] = S[_DELTA]
    o[:, L.O_BOTTOMED] = S[_BOTT]
    o[:, L.O_TIMED_OUT] = np.where(stopped, 0.0, 1.0)
    o[:, L.O_T_STOP] = n * h
    o[:, L.O_EXPOSED] = P[_LBODY] - S[_DEPTH]
    o[:, L.O_PULSE] = np.nan
    o[:, L.O_DIVERGED] = 0.0
    o[:, L.O_ENERGY] = (e_in - S[_WSOIL] - S[_WLL] - ke) / e_in
    o[:, L.O_NSTEPS] = n
    o[:, L.O_STEP_ERR] = S[_ERR]
    if diverged.any():
        o[diverged] = np.nan
        o[diverged, L.O_DIVERGED] = 1.0
        o[diverged, L.O_BOTTOMED] = 0.0
        o[diverged, L.O_TIMED_OUT] = 0.0
        o[diverged, L.O_T_STOP] = (n * h)[diverged]
        o[diverged, L.O_NSTEPS] = n[diverged]
    out[idx] = o


def _named(out):
    res = {}
    for j, name in enumerate(L.OUTPUTS):
        if name == "payload_pulse_s":
            continue
        col = out[:, j]
        if name in ("bottomed", "timed_out", "diverged"):
            res[name] = col == 1.0
        elif name == "n_steps":
            res[name] = np.nan_to_num(col).astype(np.int64)
        else:
            res[name] = col.copy()
    return res
