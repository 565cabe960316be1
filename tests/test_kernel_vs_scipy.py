"""The kernel against the independent solve_ivp implementation of MODEL.md."""

import dataclasses as dc

import pytest

import penrisk
from penrisk.presets import LAB, MARS_DEM, MML, SYAR, WF34
from penrisk.reference.scipy_model import solve_impact_scipy

CASES = {
    "lab-wf34-9.6": (LAB, WF34, 9.6),
    "lab-syar-crush": (dc.replace(LAB, limiter=dc.replace(LAB.limiter, f_lim_N=2500.0)), SYAR, 9.6),
    "lab-rigid-3.1": (dc.replace(LAB, limiter=None), WF34, 3.1),
    "mml-mars-50": (MML, MARS_DEM, 50.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_kernel_agrees_with_solve_ivp(case):
    probe, soil, v0 = CASES[case]
    imp = penrisk.Impact(probe, soil, v0, solver=penrisk.Solver(dt_s=5e-6))
    k = penrisk.simulate(imp, trace=False)
    s = solve_impact_scipy(imp, method="DOP853", rtol=1e-11, atol=1e-13)
    assert k.depth_m == pytest.approx(s["depth_m"], rel=1e-6)
    assert k.payload_peak_g == pytest.approx(s["payload_peak_g"], rel=1e-4)
    assert k.nose_peak_g == pytest.approx(s["nose_peak_g"], rel=1e-4)
    assert k.crush_mm == pytest.approx(1e3 * s["crush_m"], rel=1e-4, abs=1e-4)
    assert k.bottomed == s["bottomed"]
    assert k.t_stop_s == pytest.approx(s["t_stop_s"], abs=2 * imp.solver.dt_s)
