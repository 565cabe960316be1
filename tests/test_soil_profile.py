"""Layered ground (docs/model/layers.md): the limits that must hold exactly, the work-energy
balance across interfaces, an independent implementation of the profile's force law, the
step control at layer boundaries, and bad input.

The independent implementation below is written from the documentation's equations, not
from the kernel's arrangement of them: the overburden and the shaft friction are explicit
integrals over the layers (``scipy.integrate.quad``), the interface weight and the blend
are evaluated as written, and the motion is integrated by ``scipy.integrate.solve_ivp``
(DOP853, restarted at every layer boundary, where the drag jumps).
"""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest

import penrisk
import penrisk.cli
from penrisk.parameters import Impact, Layer, ParameterError, Solver
from penrisk.presets import DURICRUST, ICE, MARS_DEM, MML, WF34

from conftest import FULL

FINE = Solver(dt_s=1e-6)
RIGID = dataclasses.replace(MML, limiter=None)


def _run(impact, **kw):
    return penrisk.simulate(impact, trace=False, **kw)


def _same(a, b, rel=1e-12):
    for name in ("depth_m", "payload_peak_g", "nose_peak_g", "crush_mm", "t_stop_s"):
        x, y = getattr(a, name), getattr(b, name)
        assert x == pytest.approx(y, rel=rel, abs=1e-15), (name, x, y)


# ---------------------------------------------------------------- the limits

@pytest.mark.parametrize("thickness", [0.05, 0.4, 3.0])
def test_a_top_layer_of_the_base_soil_changes_nothing(thickness):
    base = Impact(MML, MARS_DEM, 50.0, solver=FINE)
    layered = dataclasses.replace(base, layers=(Layer(thickness, MARS_DEM),))
    _same(_run(layered), _run(base))


def test_a_top_layer_deeper_than_the_final_depth_gives_the_homogeneous_top_soil():
    # WF 34 reaches 1.39 m: 5 m of it over ice never meets the ice, nor feels it.
    top = Impact(MML, WF34, 50.0, solver=FINE)
    layered = dataclasses.replace(top, soil=ICE, layers=(Layer(5.0, WF34),))
    r = _run(layered)
    _same(r, _run(top))
    assert r.stop_layer == 1 and r.stop_soil == "wf34"


def test_a_vanishing_layer_tends_to_the_homogeneous_base():
    base = Impact(MML, MARS_DEM, 50.0, solver=FINE)
    ref = _run(base)
    # A layer of zero thickness is passed over: the base exactly.
    _same(_run(dataclasses.replace(base, layers=(Layer(0.0, ICE),))), ref)
    # A thin ice layer on top: its effect shrinks with its thickness, to nothing.
    errors = []
    for t in (1e-3, 1e-4, 1e-5):
        r = _run(dataclasses.replace(base, layers=(Layer(t, ICE),)))
        errors.append(abs(r.depth_m - ref.depth_m))
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-3 * ref.depth_m
    # and about in proportion (a layer t thick takes work of order its strength times t)
    assert errors[1] / errors[0] == pytest.approx(0.1, rel=0.5)


# ---------------------------------------------------------------- energy, layers met

PROFILES = {
    "ice table under 0.1 m of sand": dataclasses.replace(
        Impact(MML, ICE, 50.0), layers=(Layer(0.1, MARS_DEM),)),
    "5 cm duricrust over sand": dataclasses.replace(
        Impact(MML, MARS_DEM, 50.0), layers=(Layer(0.05, DURICRUST),)),
    "stiff crust (Cms 400) over sand": dataclasses.replace(
        Impact(MML, MARS_DEM, 50.0),
        layers=(Layer(0.15, dataclasses.replace(DURICRUST, Cms=400.0)),)),
    "sand over WF 34 (weak over strong soil)": dataclasses.replace(
        Impact(MML, WF34, 45.0), layers=(Layer(0.4, dataclasses.replace(MARS_DEM, Cms=20.0)),)),
}


@pytest.mark.parametrize("name", list(PROFILES))
def test_work_energy_balance_holds_across_interfaces(name):
    """Every layer's work is counted: on a fine fixed step the balance closes to 1e-6 of
    the impact's energy (a crust's own work is 4e-3 of it).  Under step control it closes
    to the accuracy asked for: a depth error dz leaves about F dz of work unaccounted, so
    the residual is held below ``depth_tol / depth`` (docs/model/baseline.md)."""
    fine = _run(dataclasses.replace(PROFILES[name], solver=FINE))
    assert abs(fine.energy_residual) < 1e-6, fine.energy_residual
    assert not fine.diverged
    for tol in (1e-4, 1e-5):
        r = _run(dataclasses.replace(PROFILES[name],
                                     solver=Solver(depth_tol_m=tol, peak_rel_tol=0.01)))
        assert abs(r.energy_residual) < tol / r.depth_m, (tol, r.energy_residual)
        assert not r.diverged


def test_the_ice_table_stops_the_probe_in_the_ice_and_the_crust_is_punched_through():
    ice = _run(PROFILES["ice table under 0.1 m of sand"])
    assert ice.stop_layer == 2 and ice.stop_soil == "ice"
    assert 0.1 < ice.depth_m < 0.15   # a 40 MPa ice takes 37.5 kJ in about 3 cm
    assert ice.bottomed                # a 250 g limiter is no match for an ice table
    crust = _run(PROFILES["5 cm duricrust over sand"])
    homogeneous = _run(Impact(MML, MARS_DEM, 50.0))
    assert crust.stop_soil == "mars-dem"
    # 90 kPa over 5 cm takes 140 J of 37.5 kJ: a few millimetres shallower, not more
    assert 0.0 < homogeneous.depth_m - crust.depth_m < 5e-3


# ---------------------------------------------------------------- independent implementation

def _hf(phi_deg, diameter):
    phi = math.radians(phi_deg)
    a = math.pi / 4 + phi / 2
    return diameter * math.exp(a * math.tan(phi)) / (2 * math.cos(a))


def _reference(impact):
    """Depth and nose peak of a rigid probe on a profile, from the documented law."""
    from scipy.integrate import quad, solve_ivp

    probe = impact.probe
    g = impact.gravity
    D = probe.diameter_m
    A = math.pi * D * D / 4
    L = probe.body_length_m
    M = probe.m_prim_kg + probe.m_payload_kg
    soils = impact.soils
    tops = (0.0,) + impact.interfaces_m
    bottoms = impact.interfaces_m + (math.inf,)

    def index(z):
        return max(k for k in range(len(soils)) if z >= tops[k])

    def sigma(z):
        return g * sum(s.rho_kgm3 * max(0.0, min(z, b) - t)
                       for s, t, b in zip(soils, tops, bottoms))

    def bearing(z):
        k = index(z)
        s = soils[k]
        sv = sigma(z)
        p = s.Cms * sv + s.strength_Pa
        ks = 2 * s.E_Pa * (D / 2) / (1 - s.nu)
        if k + 1 < len(soils):
            n = soils[k + 1]
            hf = _hf(s.friction_angle_deg, D)
            H = bottoms[k] - z
            if H < hf:
                w = min((1 - H / hf) ** 2, 0.99)  # INTERFACE_WEIGHT_MAX, as documented
                pn = n.Cms * sv + n.strength_Pa
                kn = 2 * n.E_Pa * (D / 2) / (1 - n.nu)
                p = p * pn / ((1 - w) * pn + w * p)
                ks = ks * kn / ((1 - w) * kn + w * ks)
        P = A * p
        return P * ks * z / (P + ks * z) if z > 0 else 0.0

    def friction(z, v):
        lo = max(0.0, z - L)
        if z <= lo:
            return 0.0
        pts = [t for t in tops if lo < t < z]
        integral = quad(lambda x: soils[index(x)].mu * soils[index(x)].k0 * sigma(x), lo, z,
                        points=pts or None, epsabs=0, epsrel=1e-12, limit=200)[0]
        return math.pi * D * integral * min(1.0, v / 1e-3)

    def force(z, v):
        if z < 0:  # above ground (a trial stage of the integrator): no contact
            return 0.0
        s = soils[index(z)]
        return bearing(z) + s.Cd * s.rho_kgm3 * A * v * v + friction(z, v)

    def rhs(t, y):
        return [y[1], g - force(y[0], y[1]) / M]

    def stopped(t, y):
        return y[1]
    stopped.terminal, stopped.direction = True, -1

    t, y, peak = 0.0, [0.0, impact.v0_mps], force(0.0, impact.v0_mps)
    while True:
        nxt = [b for b in bottoms[:-1] if b > y[0] + 1e-15]
        events = [stopped]
        if nxt:
            def boundary(t, y, b=nxt[0]):
                return y[0] - b
            boundary.terminal, boundary.direction = True, 1
            events.append(boundary)
        sol = solve_ivp(rhs, (t, t + 1.0), y, method="DOP853", rtol=1e-12, atol=1e-14,
                        events=events, dense_output=True)
        ts = np.linspace(sol.t[0], sol.t[-1], 400)
        peak = max(peak, max(force(*sol.sol(x)) for x in ts))
        t, y = sol.t[-1], list(sol.y[:, -1])
        # The force's limit from above a boundary (the drag jumps there): the upper
        # stratum's drag with the lower one's bearing, a peak the samples cannot see.
        peak = max(peak, force(y[0] * (1 - 1e-13), y[1]))
        if sol.status == 1 and len(sol.t_events[0]):
            return y[0], peak / (M * 9.80665)
        y[0] = nxt[0] * (1 + 1e-15)  # on the boundary: start below it


REFERENCE_CASES = {
    "sand over ice (the load builds up)": dataclasses.replace(
        Impact(RIGID, ICE, 50.0), layers=(Layer(0.3, MARS_DEM),)),
    "stiff crust over sand (punch-through)": dataclasses.replace(
        Impact(RIGID, MARS_DEM, 50.0),
        layers=(Layer(0.15, dataclasses.replace(DURICRUST, Cms=400.0)),)),
    "two layers over WF 34": dataclasses.replace(
        Impact(RIGID, WF34, 45.0),
        layers=(Layer(0.1, DURICRUST), Layer(0.3, dataclasses.replace(MARS_DEM, Cms=20.0)))),
    # The interface weight starts inside the layer, H_f above the ice: the kernel's steps
    # go from its version without the weight to the one with it.
    "ice 0.8 m down (the weight starts mid-layer)": dataclasses.replace(
        Impact(RIGID, ICE, 50.0), layers=(Layer(0.8, MARS_DEM),)),
}


@pytest.mark.parametrize("name", list(REFERENCE_CASES))
def test_the_kernel_agrees_with_an_independent_implementation_of_the_profile(name):
    impact = REFERENCE_CASES[name]
    depth, nose_peak = _reference(impact)
    r = _run(dataclasses.replace(impact, solver=Solver(depth_tol_m=1e-7, peak_rel_tol=1e-4)))
    assert r.depth_m == pytest.approx(depth, abs=1e-6)
    assert r.nose_peak_g == pytest.approx(nose_peak, rel=2e-3)


def test_an_impact_computes_the_same_beside_any_neighbours():
    """The lane loops of a layered variant have a version with the interface weight and one
    without, chosen per step for all the lanes together: an impact's numbers must not
    depend on which its neighbours made the kernel take.  A probe far from its interface
    runs beside probes in a crust's failure zone, on both kinds of step, and computes what
    it computes alone, to the last bit."""
    from penrisk.core.layout import N_OUTPUTS
    from penrisk.rows import impact_row

    deep = dataclasses.replace(Impact(MML, ICE, 50.0), layers=(Layer(0.8, MARS_DEM),))
    crust = dataclasses.replace(Impact(MML, MARS_DEM, 50.0), layers=(Layer(0.05, DURICRUST),))
    model = penrisk.BASELINE.for_impact(deep)
    assert model.profile_layers == penrisk.BASELINE.for_impact(crust).profile_layers
    for solver in (Solver(dt_s=1e-5), Solver(depth_tol_m=1e-4)):
        rows = [impact_row(dataclasses.replace(i, v0_mps=v, solver=solver), model)
                for v in (41.0, 47.0, 53.0, 59.0) for i in (deep, crust)]
        together = np.stack(rows * 5)  # 40 impacts: lanes refill while others are mid-way
        alone = np.stack(rows[::2])
        out_all = np.empty((len(together), N_OUTPUTS))
        out_one = np.empty((len(alone), N_OUTPUTS))
        model.kernel.run_serial(together, 2.0, out_all)
        model.kernel.run_serial(alone, 2.0, out_one)
        for k in range(0, len(together), 2):
            np.testing.assert_array_equal(out_all[k], out_one[(k // 2) % 4])


# ---------------------------------------------------------------- the step control

@pytest.mark.parametrize("name", list(PROFILES) if FULL else list(PROFILES)[:2])
def test_the_step_control_meets_its_tolerances_across_layer_boundaries(name):
    impact = PROFILES[name]
    fine = _run(dataclasses.replace(impact, solver=Solver(dt_s=2e-7 if FULL else 1e-6)))
    for depth_tol in (1e-4, 1e-5):
        r = _run(dataclasses.replace(impact, solver=Solver(depth_tol_m=depth_tol)))
        assert abs(r.depth_m - fine.depth_m) <= depth_tol, (depth_tol, r.depth_m, fine.depth_m)
        assert r.payload_peak_g == pytest.approx(fine.payload_peak_g, rel=0.01)
        assert not r.tolerance_missed


# ---------------------------------------------------------------- bad input

@pytest.mark.parametrize("thickness,fragment", [
    (-0.05, "must be a finite number >= 0"), (math.nan, "must be a finite number >= 0"),
    (math.inf, "must be a finite number >= 0"), (60.0, "beyond the 50 m")])
def test_bad_thicknesses_are_refused(thickness, fragment):
    impact = Impact(MML, MARS_DEM, 50.0, layers=(Layer(thickness, DURICRUST),))
    with pytest.raises(ParameterError, match=fragment):
        _run(impact)


def test_a_profile_column_out_of_range_is_refused_in_a_table():
    impact = Impact(MML, MARS_DEM, 50.0, layers=(Layer(0.05, DURICRUST),))
    with pytest.raises(ParameterError, match="layer1.thickness_m = -0.1"):
        penrisk.simulate_batch({"layer1.thickness_m": [0.05, -0.1]}, base=impact,
                               model=penrisk.BASELINE.for_impact(impact))


def test_a_homogeneous_kernel_refuses_a_layered_impact():
    from penrisk.rows import impact_row
    with pytest.raises(ParameterError, match="for_impact"):
        impact_row(Impact(MML, MARS_DEM, 50.0, layers=(Layer(0.05, DURICRUST),)))


@pytest.mark.parametrize("spec,fragment", [
    ("0.05", "expected THICKNESS_M:SOIL"),
    ("0.05:duricrustt", "did you mean 'duricrust'"),
    ("0.05:duricrust,Cmss=3", "did you mean 'Cms'"),
    ("0.05:duricrust,Cms", "is not FIELD=VALUE"),
    ("-0.05:duricrust", "must be a finite number >= 0"),
    ("abc:duricrust", "is not a number"),
    ("60:ice", "beyond the 50 m"),
])
def test_the_command_line_names_a_bad_layer_and_writes_nothing(tmp_path, spec, fragment):
    out = tmp_path / "out.json"
    proc = subprocess.run(
        [sys.executable, "-m", "penrisk", "simulate", "--probe", "mml", "--soil", "mars-dem",
         "--v0", "50", f"--layer={spec}", "--json", str(out)],
        capture_output=True, text=True)
    assert proc.returncode == 2, proc.stderr
    assert fragment in proc.stderr
    assert not out.exists()


def test_a_config_file_gives_layers_and_a_bad_one_is_named(tmp_path):
    from penrisk.inputs import build_impact

    good = tmp_path / "site.toml"
    good.write_text('[probe]\npreset = "mml"\n[soil]\npreset = "ice"\n[impact]\nv0_mps = 50\n'
                    '[[layer]]\nthickness_m = 0.1\npreset = "mars-dem"\nCms = 90\n')
    impact = build_impact(config_file=good)
    assert impact.interfaces_m == (0.1,) and impact.layers[0].soil.Cms == 90.0
    assert impact.soils[-1].name == "ice"
    bad = tmp_path / "bad.toml"
    bad.write_text('[impact]\nv0_mps = 50\n[[layer]]\npreset = "mars-dem"\n')
    with pytest.raises(ParameterError, match=r"bad.toml: layer 1: give thickness_m"):
        build_impact(config_file=bad)


def test_a_layered_trace_file_follows_cf_and_says_where_the_probe_stopped(tmp_path):
    import json

    import xarray as xr

    from cf_check import cf_problems

    trace, out, plot = tmp_path / "t.nc", tmp_path / "o.json", tmp_path / "p.png"
    assert penrisk.cli.main(["simulate", "--probe", "mml", "--soil", "mars-dem", "--v0", "50",
                             "--layer", "0.05:duricrust", "--trace", str(trace),
                             "--json", str(out), "--plot", str(plot)]) == 0
    assert cf_problems(trace) == []
    with xr.open_dataset(trace) as ds:
        assert ds.attrs["stop_soil"] == "mars-dem" and int(ds.attrs["stop_layer"]) == 2
        assert float(ds.attrs["layer1.thickness_m"]) == 0.05
    assert json.loads(out.read_text())["layer_boundaries_m"] == [0.05]
    assert plot.stat().st_size > 0


# Young's layer-by-layer procedure (penrisk.empirical.young_layered_depth_m) is another
# theory of layered penetration: each layer's own empirical depth-velocity law, the
# velocity carried across each boundary, no interaction ahead of the nose.  Each soil's S
# number is set so that Young's homogeneous depth is the model's; how the two combine the
# layers is then compared.  The tolerance is 20 %, the accuracy usually quoted for Young's
# soil equation.  Over the shipped terrains' range (crusts of 2-20 cm, ice 5-60 cm down,
# Golombek et al. 2020; Mellon et al. 2009) they agree within it; a strong crust thicker
# than about 0.3 m does not (see the next test).
STRONG_CRUST = dataclasses.replace(DURICRUST, Cms=400.0, name="strong-crust")
YOUNG_CASES = [(DURICRUST, MARS_DEM, t) for t in (0.05, 0.2)] + [
    (STRONG_CRUST, MARS_DEM, t) for t in (0.05, 0.1, 0.2)] + [
    (MARS_DEM, ICE, t) for t in (0.05, 0.3, 0.6)]


def _young_against_the_model(top, base, thickness, v0=50.0):
    from penrisk.empirical import young_depth_m, young_layered_depth_m

    mass = MML.m_prim_kg + MML.m_payload_kg
    unit = young_depth_m(mass, MML.diameter_m, v0, 1.0, MML.nose_length_m)  # D is linear in S
    # Each soil alone, as 5 m of it over itself (the same depth: the first limit above),
    # so that a soil with a strength needs no kernel variant of its own.
    S = [_run(Impact(MML, soil, v0, layers=(Layer(5.0, soil),))).depth_m / unit
         for soil in (top, base)]
    model = _run(Impact(MML, base, v0, layers=(Layer(thickness, top),))).depth_m
    young = young_layered_depth_m(mass, MML.diameter_m, v0, S, [thickness], MML.nose_length_m)
    return model, young


@pytest.mark.parametrize("top, base, thickness", YOUNG_CASES,
                         ids=[f"{a.name}-{t}m-over-{b.name}" for a, b, t in YOUNG_CASES])
def test_young_layered_depth_agrees_within_its_scatter(top, base, thickness):
    model, young = _young_against_the_model(top, base, thickness)
    assert young == pytest.approx(model, rel=0.20)


def test_a_thick_strong_crust_is_where_young_and_the_model_part():
    """Pinned, so that a change shows: 40 cm of a crust of Cms 400 over Mars soil takes 1.7
    cm off the model's depth (the crust lies within the Prandtl failure depth of the soil
    below, about 3 diameters at phi = 40 deg, so Meyerhof & Hanna's punch-through weight
    gives it less than its own strength throughout) and 23 cm off Young's, which knows no
    interaction ahead of the nose.  Which is nearer a penetrator in the field is for drop
    tests on such a profile to say (docs/model/layers.md)."""
    model, young = _young_against_the_model(STRONG_CRUST, MARS_DEM, 0.4)
    alone = _run(Impact(MML, MARS_DEM, 50.0)).depth_m
    assert alone - model < 0.03
    assert young / model < 0.8


# ---------------------------------------------------------------- the planar model

@pytest.mark.parametrize("soil, layers, solver", [
    (MARS_DEM, (Layer(0.15, DURICRUST),), Solver(dt_s=1e-5)),
    (ICE, (Layer(0.3, MARS_DEM),), Solver(dt_s=1e-5)),
    (MARS_DEM, (Layer(0.3, MARS_DEM), Layer(0.2, DURICRUST)),
     Solver(depth_tol_m=1e-7, peak_rel_tol=1e-4))])
def test_the_planar_model_at_zero_angles_is_the_layered_kernel(soil, layers, solver):
    """Two codes, one law (docs/model/planar.md, "Layered ground"): the planar integrator
    at zero angles on a crust and an ice table on the kernel's fixed step, to 1e-9 m, and
    on two layers each under its own step control at 1e-7 m, within 2e-7 m (on the same
    fixed step they agree to 2e-10 m there: within a step across a boundary the kernel's
    stages read the strata of the step's start, the planar model's those where each stage
    is).  Here, not in tests/test_planar.py, for the kernel variants this file compiles."""
    from penrisk.planar import simulate_planar
    impact = Impact(MML, soil, 50.0, solver=solver, layers=layers)
    base = _run(impact)
    flat = simulate_planar(impact, trace=False)
    fixed = solver.depth_tol_m is None
    assert abs(flat.depth_m - base.depth_m) <= (1e-9 if fixed else 2e-7)
    assert flat.payload_peak_g == pytest.approx(base.payload_peak_g, rel=1e-9 if fixed else 2e-4)
    assert flat.t_stop_s == pytest.approx(base.t_stop_s, rel=1e-9 if fixed else 1e-3)
    if fixed:
        assert flat.payload_pulse_s == pytest.approx(base.payload_pulse_s, rel=1e-9, abs=1e-12)
