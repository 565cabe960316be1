"""The docs/model/baseline.md baseline solved with :func:`scipy.integrate.solve_ivp`: a reference.

This is an independent implementation of the baseline impact model (``docs/model/baseline.md``,
sections "Frame and state" to "Integration and outputs"), written from that specification
alone so that it can cross-check the compiled fixed-step kernel in tests and benchmarks.
It trades speed for clarity: adaptive steps with tight tolerances, events located by root
finding, and every force law written once, as a plain scalar function.

How the history is made part of a smooth ODE
--------------------------------------------
docs/model/baseline.md updates the history (deepest depth ``z_max``, largest limiter compression
``c_max``) after each fixed step. An adaptive solver has no "after each step" hook that
its error control would see, so here the history is carried as two extra state
variables with switching rates::

    d(z_max)/dt = v       if z >= z_max and v > 0,      else 0
    d(c_max)/dt = u - v   if c >= c_max and u - v > 0,  else 0      (c = y - z)

While the body loads fresh soil, ``z_max`` and ``z`` integrate the same rate, so they stay
equal; once ``v`` turns, ``z_max`` freezes. The force laws use ``max(z_max, z)`` and
``max(c_max, c)`` exactly as docs/model/baseline.md writes them, so a rounding-level lag of the
integrated history behind ``z`` (or ``c``) changes no force, and every force stays a
continuous function of the extended state. The switches in the history rates (and the
kinks of the force laws) are where the adaptive step control shrinks the step.

The two-body state is ``[z, v, c, w, z_max, c_max]`` with ``c = y - z`` and
``w = u - v``: docs/model/baseline.md's equations of motion, with the payload carried relative to the
primary so that the limiter compression (a fraction of a millimetre while elastic) gets its
own error control instead of being the difference of two positions near a metre. A rigid
payload (no limiter) has the state ``[z, v, z_max]`` and the mass ``m_prim + m_pl``.

How the run stops
-----------------
docs/model/baseline.md stops when both bodies have stopped moving down (``v <= 0`` and ``u <= 0``). Here
that is one terminal event on ``max(v, u)`` crossing zero from above: ``max`` of two
continuous functions is continuous, so the root finder locates the first instant at which
*both* velocities are non-positive. If the primary turns while the payload is still moving
down (``u > 0``), the event does not fire and the integration simply goes on, which is the
behaviour docs/model/baseline.md asks for without restarting the solver. A second, non-terminal event on
``v`` crossing zero from above records every turning point of the primary; the depth is
the largest ``z`` at those events (the analogue of docs/model/baseline.md's Hermite maximum, but located
on the solver's dense output to root-finder precision), or the end state's ``z`` if the
primary is still moving down when the integration ends (``t_end``, or the time limit).
Events are seen as sign changes between accepted steps, like docs/model/baseline.md's end-of-step test.

How the peaks are sampled
-------------------------
The peak decelerations are maxima over the trajectory of ``F_LL / (m_pl g0)`` and
``(F_soil - F_LL) / (m_prim g0)``. They are evaluated on the union of (i) every accepted
step of the solver (``sol.t``, the states ``sol.y``), (ii) the event instants, and (iii)
``n_dense`` (default 20000) evenly spaced instants on ``[0, t_stop]`` evaluated with the
dense output ``sol.sol`` (about 5 us apart for a 0.1 s impact, finer than the kernel's
default 10 us step). The best sample is then refined by a bounded 1-D maximisation on the
dense output between its two neighbours, so a smooth peak is found to interpolation
accuracy rather than to sampling accuracy; a plateau peak (the limiter crushing at
``F_lim``) or the impact instant (the drag peak of the nose at ``t = 0``) is kept as sampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from penrisk.parameters import G_EARTH, Impact

G0 = G_EARTH
"""Unit of every peak-g output [m/s^2]."""

SIGN_BAND_MPS = 1e-3
"""Half-width of the velocity band over which the friction sign ``s(v)`` is linear [m/s]
(docs/model/baseline.md: ``s = v / 1e-3`` for ``|v| < 1e-3 m/s``)."""


@dataclass(frozen=True)
class _Coefficients:
    """Everything the force laws need, as plain floats [SI], derived once per impact."""

    g: float  # local gravity [m/s^2]
    m_prim: float  # primary mass [kg]
    m_pl: float  # payload mass [kg]
    rigid: bool  # no limiter: one body of mass m_prim + m_pl
    drag: float  # Cd rho A [kg/m]
    k_ser: float  # plastic-envelope loading stiffness [N/m]
    k_s: float  # elastic unloading / reloading stiffness [N/m]
    friction: float  # mu K0 rho g pi D [N/m^2]: multiplies I(z) [m^2] and s(v)
    l_body: float  # full body length, nose and cylinder [m]
    f_lim: float = 0.0  # limiter crush force [N]
    k_ll: float = 0.0  # limiter elastic stiffness [N/m]
    stroke: float = 0.0  # usable crush stroke [m]
    k_stop: float = 0.0  # hard-stop and guard stiffness [N/m]
    guard: float = 0.0  # payload lift-off allowance [m]


def _coefficients(impact: Impact) -> _Coefficients:
    """Derive the force-law coefficients of docs/model/baseline.md from an :class:`Impact`."""
    probe, soil, g = impact.probe, impact.soil, impact.gravity
    r = 0.5 * probe.diameter_m
    area = math.pi * r * r  # the baseline idealises the body as a cylinder
    f_ms = soil.Cms * soil.rho_kgm3 * g * area  # plastic stiffness, grows with g [N/m]
    k_s = 2.0 * soil.E_Pa * r / (1.0 - soil.nu)  # docs/model/baseline.md keeps the paper's (1 - nu)
    k_ser = f_ms * k_s / (f_ms + k_s)  # the two springs in series
    friction = soil.mu * soil.k0 * soil.rho_kgm3 * g * math.pi * probe.diameter_m
    common = dict(
        g=g, m_prim=probe.m_prim_kg, m_pl=probe.m_payload_kg, drag=soil.Cd * soil.rho_kgm3 * area,
        k_ser=k_ser, k_s=k_s, friction=friction, l_body=probe.body_length_m,
    )
    lim = probe.limiter
    if lim is None:
        return _Coefficients(rigid=True, **common)
    return _Coefficients(
        rigid=False, f_lim=lim.f_lim_N, k_ll=lim.k_ll_Npm, stroke=lim.stroke_m,
        k_stop=lim.k_stop, guard=lim.guard_m, **common,
    )


def soil_forces(k: _Coefficients, z: float, v: float, z_max: float) -> tuple[float, float, float]:
    """Bearing, dispersion drag and shaft friction of docs/model/baseline.md.

    Parameters
    ----------
    k : coefficients from :func:`_coefficients`
    z : nose depth below the surface [m], positive down
    v : primary velocity [m/s], positive down
    z_max : deepest depth reached so far (history) [m]

    Returns
    -------
    F_ms, F_dd, F_fr : bearing, drag and friction forces [N], positive resisting downward
        motion
    """
    # Contact from the impact instant: z > 0, or z = 0 while moving in (otherwise the
    # drag would start one step late).
    if z < 0.0 or (z == 0.0 and v <= 0.0):
        return 0.0, 0.0, 0.0
    zm = max(z_max, z)
    if z >= zm:  # fresh soil: plastic loading along the envelope
        f_ms = k.k_ser * z
    else:  # unloaded or reloading: elastic along k_s from the envelope, no tension
        f_ms = max(0.0, k.k_ser * zm - k.k_s * (zm - z))
    f_dd = k.drag * v * v if v > 0.0 else 0.0  # drag only while moving into the soil
    # Embedded shaft length integral of the geostatic lateral pressure, I(z) [m^2].
    if z <= k.l_body:
        i_z = 0.5 * z * z
    else:
        i_z = k.l_body * (z - 0.5 * k.l_body)
    s = v / SIGN_BAND_MPS if abs(v) < SIGN_BAND_MPS else math.copysign(1.0, v)
    f_fr = k.friction * i_z * s
    return f_ms, f_dd, f_fr


def limiter_force(k: _Coefficients, c: float, c_max: float) -> tuple[float, float]:
    """Load-limiter force of docs/model/baseline.md, with the hard stop and the payload guard.

    Parameters
    ----------
    k : coefficients from :func:`_coefficients` (with a limiter)
    c : compression ``y - z`` [m], positive when the payload moves down relative to the
        primary
    c_max : largest compression so far (history) [m]

    Returns
    -------
    F_LL : force on the payload, upward, and on the primary, downward [N]
    delta : permanent crush [m], in ``[0, stroke]``
    """
    c_el = k.f_lim / k.k_ll  # elastic compression at the crush force [m]
    cm = max(c_max, c)
    delta = min(max(cm - c_el, 0.0), k.stroke)
    e = c - delta  # elastic compression [m]
    if e <= 0.0:  # payload lifted off its seat
        f_ll = 0.0
    elif k.k_ll * e <= k.f_lim:
        f_ll = k.k_ll * e
    elif delta < k.stroke:  # crushing on the plateau
        f_ll = k.f_lim
    else:  # bottomed out: the hard stop
        f_ll = k.f_lim + k.k_stop * (e - c_el)
    if c < -k.guard:  # the guard stops the payload lifting further; adds to the limiter
        f_ll -= k.k_stop * (-k.guard - c)
    return f_ll, delta


def _rhs_two_body(k: _Coefficients):
    """RHS for the state ``[z, v, c, w, z_max, c_max]``, ``c = y - z``, ``w = u - v``.

    The payload is carried relative to the primary (``c``, ``w`` instead of ``y``, ``u``):
    the same equations of motion, but the compression, a fraction of a millimetre while
    the limiter is elastic, is then integrated to its own tolerance instead of being the
    difference of two positions of about a metre (which would cost it about five digits).
    """

    def rhs(t, s):
        z, v, c, w, z_max, c_max = s
        f_ms, f_dd, f_fr = soil_forces(k, z, v, z_max)
        f_ll, _ = limiter_force(k, c, c_max)
        # m_prim dv/dt = m_prim g - F_soil + F_LL,   m_pl du/dt = m_pl g - F_LL
        a_prim = k.g - (f_ms + f_dd + f_fr - f_ll) / k.m_prim
        a_pl = k.g - f_ll / k.m_pl
        dz_max = v if (z >= z_max and v > 0.0) else 0.0
        dc_max = w if (c >= c_max and w > 0.0) else 0.0
        return [v, a_prim, w, a_pl - a_prim, dz_max, dc_max]

    return rhs


def _rhs_rigid(k: _Coefficients):
    """RHS for the state ``[z, v, z_max]`` of a rigid payload (one body)."""
    m = k.m_prim + k.m_pl

    def rhs(t, s):
        z, v, z_max = s
        f_ms, f_dd, f_fr = soil_forces(k, z, v, z_max)
        dv = k.g - (f_ms + f_dd + f_fr) / m
        dz_max = v if (z >= z_max and v > 0.0) else 0.0
        return [v, dv, dz_max]

    return rhs


def _refined_max(dense, times, values, f) -> float:
    """Largest value of ``f(dense(t))``, from samples refined around the best one.

    Parameters
    ----------
    dense : the solver's dense output, ``state = dense(t)``
    times : sample instants [s], increasing
    values : ``f`` at those instants
    f : scalar function of the state

    Returns
    -------
    the larger of the best sample and a bounded 1-D maximisation of ``f`` between that
    sample's neighbours (a plateau or a kink is handled: the sample is kept if better)
    """
    i = int(np.argmax(values))
    best = float(values[i])
    lo, hi = times[max(i - 1, 0)], times[min(i + 1, len(times) - 1)]
    if hi > lo:
        res = minimize_scalar(lambda t: -f(dense(t)), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-12})
        best = max(best, -float(res.fun))
    return best


def integrate(impact: Impact, *, method: str = "RK23", rtol: float, atol: float,
              max_step: float | None = None, t_end: float | None = None,
              dense_output: bool = False):
    """``(coefficients, solve_ivp solution)`` of one impact: the state ``(z, v, z_max)``
    (rigid payload) or ``(z, v, c, w, z_max, c_max)``, with the turning-point event and,
    unless integrating to a fixed ``t_end`` [s], the terminal stop event."""
    k = _coefficients(impact)
    v0 = float(impact.v0_mps)

    if k.rigid:
        rhs = _rhs_rigid(k)
        s0 = [0.0, v0, 0.0]

        def stop(t, s):
            return s[1]
    else:
        rhs = _rhs_two_body(k)
        s0 = [0.0, v0, 0.0, 0.0, 0.0, 0.0]  # z, v, c, w = u - v, z_max, c_max

        def stop(t, s):
            # Both bodies have stopped moving down exactly when max(v, u) <= 0 (u = v + w).
            return max(s[1], s[1] + s[3])

    stop.terminal = True
    stop.direction = -1.0

    def turning(t, s):
        return s[1]

    turning.terminal = False
    turning.direction = -1.0

    events = [turning] if t_end is not None else [turning, stop]
    t_final = float(t_end) if t_end is not None else float(impact.solver.t_max_s)
    sol = solve_ivp(
        rhs, (0.0, t_final), s0, method=method, rtol=rtol, atol=atol,
        max_step=np.inf if max_step is None else max_step,
        events=events, dense_output=dense_output,
    )
    if sol.status < 0:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return k, sol


def depth_of(k, sol) -> float:
    """Deepest nose depth [m] of an :func:`integrate` solution: the largest ``z`` at a
    turning point of the primary, or the end state's if it is still moving down (then it
    is deeper than any earlier turn)."""
    s_end = sol.y[:, -1]
    candidates = [float(ev[0]) for ev in sol.y_events[0]]
    if s_end[1] > 0.0 or not candidates:
        candidates.append(float(max(s_end[0], s_end[2 if k.rigid else 4])))
    return max(candidates)


def solve_impact_scipy(
    impact: Impact,
    *,
    method: str = "RK23",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_step: float | None = None,
    t_end: float | None = None,
    n_dense: int = 20000,
) -> dict:
    """Solve one impact of the docs/model/baseline.md baseline with :func:`scipy.integrate.solve_ivp`.

    Parameters
    ----------
    impact : the impact (probe, soil, ``v0``, gravity); ``impact.solver.t_max_s`` [s] is
        the time limit, ``impact.solver.dt_s`` is not used (steps are adaptive)
    method : a :func:`solve_ivp` method name (``"RK23"``, ``"RK45"``, ``"DOP853"``, ...)
    rtol, atol : solver tolerances [-] and [SI units of each state component]
    max_step : largest step [s]; ``None`` for no limit
    t_end : if given, integrate to this fixed time [s] without the stop event (for
        oracles that never stop, e.g. drag only without gravity); the outputs then refer
        to ``[0, t_end]`` and the ``*_end`` keys give the state at ``t_end``
    n_dense : number of evenly spaced dense-output instants on which, together with the
        accepted steps, the peaks are sampled [-]

    Returns
    -------
    dict with keys
        ``depth_m`` deepest nose depth [m]; ``payload_peak_g``, ``nose_peak_g`` peak
        decelerations [g0]; ``crush_m`` final permanent crush [m]; ``bottomed`` (bool);
        ``timed_out`` (bool, reached ``t_max_s`` before stopping); ``t_stop_s`` stop time
        [s] (``t_end`` or ``t_max_s`` if it did not stop); ``n_rhs`` RHS evaluations
        (``sol.nfev``, the solver's only; the peak evaluation is not counted);
        ``exposed_length_m`` ``L_body - depth`` [m]; ``z_end_m``,
        ``v_end_mps``, ``y_end_m``, ``u_end_mps`` the final state [m, m/s] (for a rigid
        payload ``y = z`` and ``u = v``).

    Notes
    -----
    For a rigid payload (``probe.limiter is None``) both peaks are
    ``F_soil / ((m_prim + m_pl) g0)``, the crush is 0 and ``bottomed`` is False.
    """
    impact.validate()
    if t_end is not None and not t_end > 0.0:
        raise ValueError(f"t_end = {t_end!r} must be positive")
    k, sol = integrate(impact, method=method, rtol=rtol, atol=atol, max_step=max_step,
                       t_end=t_end, dense_output=True)
    stopped = t_end is None and len(sol.t_events[1]) > 0
    timed_out = t_end is None and not stopped
    t_stop = float(sol.t[-1])  # the stop-event instant when it fired (solve_ivp ends there)
    s_end = sol.y[:, -1]
    depth = depth_of(k, sol)

    # Peaks: accepted steps + event instants + a fine dense-output grid, then refined
    # between the neighbours of the best sample (module docstring).
    t_ev = np.concatenate([np.asarray(te, dtype=float) for te in sol.t_events])
    times = np.unique(np.concatenate([sol.t, t_ev, np.linspace(0.0, t_stop, n_dense)]))
    states = sol.sol(times)
    # The dense output passes through the accepted steps; use the step values themselves
    # there, so that no interpolation error enters at the nodes.
    states[:, np.searchsorted(times, sol.t)] = sol.y
    if k.rigid:
        m = k.m_prim + k.m_pl

        def decelerations(s):
            z, v, z_max = s
            f_soil = sum(soil_forces(k, z, v, z_max))
            return f_soil / (m * G0), f_soil / (m * G0), -math.inf
    else:

        def decelerations(s):
            z, v, c, w, z_max, c_max = s
            f_soil = sum(soil_forces(k, z, v, z_max))
            f_ll, _ = limiter_force(k, c, c_max)
            return f_ll / (k.m_pl * G0), (f_soil - f_ll) / (k.m_prim * G0), max(c, c_max)

    acc = np.array([decelerations(s) for s in states.T])  # columns: payload, nose, c
    payload_peak = _refined_max(sol.sol, times, acc[:, 0], lambda s: decelerations(s)[0])
    nose_peak = _refined_max(sol.sol, times, acc[:, 1], lambda s: decelerations(s)[1])
    if k.rigid:
        crush = 0.0
        bottomed = False
        y_end, u_end = s_end[0], s_end[1]
    else:
        c_el = k.f_lim / k.k_ll
        # The final crush follows from the largest compression ever reached.
        c_max_end = max(s_end[5], s_end[2])
        crush = min(max(c_max_end - c_el, 0.0), k.stroke)
        # Bottomed: at some instant delta = stroke and k_LL e > F_lim, which together
        # mean c > stroke + F_lim / k_LL; c_max is the running maximum of c.
        bottomed = max(float(acc[:, 2].max()), c_max_end) > k.stroke + c_el
        y_end, u_end = s_end[0] + s_end[2], s_end[1] + s_end[3]

    return {
        "depth_m": depth,
        "payload_peak_g": float(payload_peak),
        "nose_peak_g": float(nose_peak),
        "crush_m": float(crush),
        "bottomed": bool(bottomed),
        "timed_out": bool(timed_out),
        "t_stop_s": t_stop,
        "n_rhs": int(sol.nfev),
        "exposed_length_m": k.l_body - depth,
        "z_end_m": float(s_end[0]),
        "v_end_mps": float(s_end[1]),
        "y_end_m": float(y_end),
        "u_end_mps": float(u_end),
    }
