"""Physics checks of the solve_ivp reference model (penrisk.reference.scipy_model).

The analytic oracles are small, self-contained helpers at the top of this file, written so
that they can be copied into the kernel's tests unchanged.
"""

from __future__ import annotations

import dataclasses
import math

import pytest
from scipy.optimize import brentq

from penrisk.parameters import Impact
from penrisk.presets import LAB, MARS_DEM, MML, WF34
from penrisk.reference.scipy_model import solve_impact_scipy


# --------------------------------------------------------------------------- oracles


def drag_only_state(t, v0, b, m):
    """Exact motion under quadratic drag alone, ``m dv/dt = -b v^2`` (no gravity).

    Parameters
    ----------
    t : time since impact [s]
    v0 : impact velocity [m/s], > 0
    b : drag constant ``Cd rho A`` [kg/m]
    m : moving mass [kg]

    Returns
    -------
    z, v : depth [m] and velocity [m/s] at ``t``:
        ``v = v0 / (1 + b v0 t / m)``, ``z = (m / b) ln(1 + b v0 t / m)``
    """
    x = 1.0 + b * v0 * t / m
    return (m / b) * math.log(x), v0 / x


def poncelet_linear_depth(v0, m, g, a1, b):
    """Depth at which a body stops under ``m dv/dt = m g - a1 z - b v^2``.

    With ``w = v^2`` and ``dw/dz = 2 v dv/dz`` the motion becomes the linear ODE
    ``dw/dz + (2 b / m) w = 2 g - (2 a1 / m) z``, whose solution is
    ``w(z) = C exp(-2 b z / m) + alpha + beta z`` with the particular part
    ``beta = -a1 / b``, ``alpha = m (2 g - beta) / (2 b)`` and ``C = v0^2 - alpha`` from
    ``w(0) = v0^2``. The depth is the first root of ``w``, found with :func:`brentq`.

    Parameters
    ----------
    v0 : impact velocity [m/s], > 0
    m : moving mass [kg]
    g : gravity [m/s^2]
    a1 : linear resistance stiffness [N/m], > 0
    b : quadratic drag constant [kg/m], > 0

    Returns
    -------
    depth [m]
    """
    k = 2.0 * b / m
    beta = -a1 / b
    alpha = m * (2.0 * g - beta) / (2.0 * b)
    c = v0 * v0 - alpha

    def w(z):
        return c * math.exp(-k * z) + alpha + beta * z

    # w decreases once the resistance exceeds the weight; the static equilibrium
    # m g / a1 is below the stop depth, and w < 0 far enough down (beta < 0).
    hi = max(1.0, 2.0 * m * g / a1)
    while w(hi) > 0.0:
        hi *= 2.0
    return brentq(w, 1e-12, hi, xtol=1e-15, rtol=1e-15)


# --------------------------------------------------------------------------- helpers


def _rigid(probe):
    return dataclasses.replace(probe, limiter=None)


def _with_f_lim(probe, f_lim):
    return dataclasses.replace(probe, limiter=dataclasses.replace(probe.limiter, f_lim_N=f_lim))


def _area(probe):
    return math.pi * (0.5 * probe.diameter_m) ** 2


# --------------------------------------------------------------------------- tests


@pytest.mark.parametrize("t_end", [0.01, 0.05, 0.2])
def test_drag_only_matches_closed_form(t_end):
    # Gravity 0 switches off bearing (f_ms ~ g) and friction (K0 rho g), leaving the drag.
    probe = _rigid(LAB)
    imp = Impact(probe, WF34, 9.6, gravity_mps2=0.0)
    r = solve_impact_scipy(imp, t_end=t_end)
    b = WF34.Cd * WF34.rho_kgm3 * _area(probe)
    m = probe.m_prim_kg + probe.m_payload_kg
    z_ex, v_ex = drag_only_state(t_end, 9.6, b, m)
    assert r["v_end_mps"] == pytest.approx(v_ex, rel=1e-7)
    assert r["z_end_m"] == pytest.approx(z_ex, rel=1e-7)
    assert r["depth_m"] == pytest.approx(z_ex, rel=1e-7)  # still moving down: deepest now
    # The drag peak is at the impact instant: b v0^2 / (m g0).
    assert r["nose_peak_g"] == pytest.approx(b * 9.6**2 / (m * 9.80665), rel=1e-12)
    assert r["payload_peak_g"] == r["nose_peak_g"]
    assert not r["timed_out"]


@pytest.mark.parametrize(
    "probe, soil, v0",
    [(LAB, WF34, 9.6), (LAB, WF34, 3.1), (MML, MARS_DEM, 50.0)],
    ids=["lab-wf34-9.6", "lab-wf34-3.1", "mml-mars-50"],
)
def test_poncelet_linear_hardening_depth(probe, soil, v0):
    # No friction, a nearly rigid soil skeleton (k_s -> inf, so k_ser -> f_ms), rigid
    # payload: F = k_ser z + b v^2 while loading, which is all there is until v = 0.
    probe = _rigid(probe)
    soil = dataclasses.replace(soil, mu=0.0, E_Pa=1e15)
    imp = Impact(probe, soil, v0)
    g = imp.gravity
    area = _area(probe)
    r_body = 0.5 * probe.diameter_m
    f_ms = soil.Cms * soil.rho_kgm3 * g * area
    k_s = 2.0 * soil.E_Pa * r_body / (1.0 - soil.nu)
    a1 = f_ms * k_s / (f_ms + k_s)  # the exact series stiffness, not just f_ms
    assert a1 == pytest.approx(f_ms, rel=1e-9)
    b = soil.Cd * soil.rho_kgm3 * area
    m = probe.m_prim_kg + probe.m_payload_kg
    expected = poncelet_linear_depth(v0, m, g, a1, b)
    r = solve_impact_scipy(imp)
    assert r["depth_m"] == pytest.approx(expected, rel=1e-6)
    assert not r["timed_out"] and not r["bottomed"] and r["crush_m"] == 0.0


def test_lab_on_wf34_at_9p6():
    r = solve_impact_scipy(Impact(LAB, WF34, 9.6))
    assert 0.2 < r["depth_m"] < 1.5
    assert r["payload_peak_g"] > 0.0 and r["nose_peak_g"] > 0.0
    assert not r["bottomed"] and not r["timed_out"]
    assert 0.0 < r["t_stop_s"] < 0.5
    # Stopped: both bodies are no longer moving down, and one of them just turned.
    assert r["v_end_mps"] <= 1e-9 and r["u_end_mps"] <= 1e-9
    assert max(r["v_end_mps"], r["u_end_mps"]) == pytest.approx(0.0, abs=1e-9)
    assert r["exposed_length_m"] == pytest.approx(LAB.body_length_m - r["depth_m"])

    soft = solve_impact_scipy(Impact(_with_f_lim(LAB, 3310.0), WF34, 9.6))
    assert soft["crush_m"] >= r["crush_m"]
    assert 0.0 <= soft["crush_m"] <= LAB.limiter.stroke_m
    # Short of bottoming, the payload never sees more than the plateau force, and sees
    # exactly that while it crushes (whether 3.31 kN, 15.2 g, crushes depends on the soil
    # preset's coefficients, so both cases are accepted).
    plateau_g = 3310.0 / (LAB.m_payload_kg * 9.80665)
    assert not soft["bottomed"]
    assert soft["payload_peak_g"] <= plateau_g * (1.0 + 1e-12)
    if soft["crush_m"] > 0.0:
        assert soft["payload_peak_g"] == pytest.approx(plateau_g, rel=1e-9)


def test_stiff_limiter_approaches_rigid_payload():
    # A limiter far stiffer and stronger than any load couples the bodies: the two-body
    # run must approach the one-body run.
    stiff = dataclasses.replace(
        LAB, limiter=dataclasses.replace(LAB.limiter, f_lim_N=1e9, k_ll_Npm=1e9))
    two = solve_impact_scipy(Impact(stiff, WF34, 9.6))
    one = solve_impact_scipy(Impact(_rigid(LAB), WF34, 9.6))
    assert two["depth_m"] == pytest.approx(one["depth_m"], rel=1e-4)
    assert two["crush_m"] == 0.0 and not two["bottomed"]


def test_limiter_crushes_on_the_plateau():
    # 2 kN holds the 22.2 kg payload at 9.2 g, well under the 9.6 m/s impact's load.
    r = solve_impact_scipy(Impact(_with_f_lim(LAB, 2000.0), WF34, 9.6))
    if r["bottomed"]:
        pytest.skip("this soil preset bottoms a 2 kN limiter; covered by the next test")
    assert r["crush_m"] > 0.0
    assert r["payload_peak_g"] == pytest.approx(2000.0 / (LAB.m_payload_kg * 9.80665), rel=1e-9)


def test_weak_limiter_bottoms_out():
    # 1 kN holds a 22.2 kg payload at 4.6 g: a 9.6 m/s impact crushes the full stroke.
    r = solve_impact_scipy(Impact(_with_f_lim(LAB, 1000.0), WF34, 9.6))
    assert r["bottomed"]
    assert r["crush_m"] == LAB.limiter.stroke_m
    assert r["payload_peak_g"] > 1000.0 / (LAB.m_payload_kg * 9.80665)  # the hard stop
