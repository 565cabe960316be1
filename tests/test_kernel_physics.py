"""The kernel held against physics: analytic oracles, energy balance, convergence order,
hysteresis of the bearing and the limiter, determinism, and the step check."""

import dataclasses as dc
import math

import numpy as np
import pytest

import penrisk
from penrisk.core import forces
from penrisk.core.kernel import LANES
from penrisk.core.layout import DT, N_OUTPUTS, N_TRACE, O_DEPTH, O_DIVERGED
from penrisk.core.stability import StepSizeError
from penrisk.presets import LAB, MARS_DEM, MML, WF34

from conftest import LANE_TEST_EFFECTS, fresh_python
from oracles import drag_only_depth, drag_only_velocity, poncelet_linear_depth

RIGID_LAB = dc.replace(LAB, limiter=None)


def _impact(probe=LAB, soil=WF34, v0=9.6, dt=1e-5, t_max=2.0, gravity=None):
    return penrisk.Impact(probe, soil, v0, gravity_mps2=gravity,
                          solver=penrisk.Solver(dt_s=dt, t_max_s=t_max))


# ---------------------------------------------------------------- analytic oracles

def test_drag_only_matches_closed_form():
    """Zero gravity, rigid: only F_dd = Cd rho A v^2 acts, v = v0 / (1 + b v0 t / m)."""
    imp = _impact(RIGID_LAB, WF34, v0=9.6, t_max=0.2, gravity=0.0)
    r = penrisk.simulate(imp)
    assert r.timed_out and not r.diverged  # drag alone never stops the body
    m = LAB.m_prim_kg + LAB.m_payload_kg
    b = WF34.Cd * WF34.rho_kgm3 * math.pi * 0.1**2
    tr = r.trace
    t = tr.time.values
    v_exact = np.array([drag_only_velocity(ti, 9.6, b, m) for ti in t])
    z_exact = np.array([drag_only_depth(ti, 9.6, b, m) for ti in t])
    np.testing.assert_allclose(tr.v_mps.values, v_exact, rtol=1e-6)
    np.testing.assert_allclose(tr.z_m.values[1:], z_exact[1:], rtol=1e-6)


@pytest.mark.parametrize("v0", [3.1, 9.6])
def test_poncelet_linear_hardening_depth(v0):
    """No friction, rigid, k_s much stiffer than the bearing: F = a1 z + b v^2 has a closed-form depth."""
    soil = dc.replace(WF34, mu=0.0, E_Pa=1e12)
    r = penrisk.simulate(_impact(RIGID_LAB, soil, v0=v0), trace=False)
    m = LAB.m_prim_kg + LAB.m_payload_kg
    area = math.pi * 0.1**2
    a1 = soil.Cms * soil.rho_kgm3 * penrisk.G_EARTH * area
    b = soil.Cd * soil.rho_kgm3 * area
    exact = poncelet_linear_depth(v0, a1, b, m, penrisk.G_EARTH)
    assert r.depth_m == pytest.approx(exact, rel=1e-6)


def test_poncelet_on_mars_gravity():
    soil = dc.replace(MARS_DEM, mu=0.0, E_Pa=1e12)
    probe = dc.replace(MML, limiter=None)
    r = penrisk.simulate(_impact(probe, soil, v0=50.0), trace=False)
    m = 30.0
    area = math.pi * 0.1**2
    a1 = soil.Cms * soil.rho_kgm3 * penrisk.G_MARS * area
    b = soil.Cd * soil.rho_kgm3 * area
    assert r.depth_m == pytest.approx(poncelet_linear_depth(50.0, a1, b, m, penrisk.G_MARS), rel=1e-6)


# ---------------------------------------------------------------- energy balance

@pytest.mark.parametrize("case", ["elastic", "crush", "bottomed", "rigid", "mars"])
def test_work_energy_balance(case):
    """KE(0) + W_gravity = int F_soil v dt + int F_LL (u - v) dt + KE(t_stop), to 1e-6."""
    lim = LAB.limiter
    probe = {
        "elastic": LAB,
        "crush": dc.replace(LAB, limiter=dc.replace(lim, f_lim_N=2000.0)),
        "bottomed": dc.replace(LAB, limiter=dc.replace(lim, f_lim_N=2000.0, stroke_m=0.01)),
        "rigid": RIGID_LAB,
        "mars": MML,
    }[case]
    soil, v0 = (MARS_DEM, 60.0) if case == "mars" else (WF34, 9.6)
    r = penrisk.simulate(_impact(probe, soil, v0=v0), trace=False)
    assert not r.timed_out and not r.diverged
    if case == "crush":
        assert r.crush_mm > 1.0 and not r.bottomed
    if case == "bottomed":
        assert r.bottomed and r.crush_mm == pytest.approx(10.0)
    assert abs(r.energy_residual) < 1e-6


# ---------------------------------------------------------------- convergence order

def test_depth_converges_at_third_order(capsys):
    """Observed order of the depth under step halving, on a case without kinks."""
    soil = dc.replace(WF34, mu=0.0)
    probe = dc.replace(LAB, limiter=dc.replace(LAB.limiter, f_lim_N=1e6))
    dts = [8e-5, 4e-5, 2e-5, 1e-5]
    depths = [penrisk.simulate(_impact(probe, soil, dt=dt), trace=False).depth_m for dt in dts]
    diffs = np.abs(np.diff(depths))
    orders = np.log2(diffs[:-1] / diffs[1:])
    with capsys.disabled():
        print(f"\ndepth convergence: dt {dts} -> order {np.round(orders, 2)}")
    assert orders.min() >= 2.5


# ---------------------------------------------------------------- hysteresis

def test_bearing_unload_reload_follows_elastic_line():
    k_ser, k_s, z_max = 2e4, 4e6, 0.5
    env = k_ser * z_max
    # Fresh soil: the plastic envelope.
    assert forces.bearing_force(0.6, z_max, k_ser, k_ser, k_s) == pytest.approx(k_ser * 0.6)
    # Unloading: along k_s from the envelope at z_max, clipped at zero (no tension).
    dz = 0.5 * env / k_s
    assert forces.bearing_force(z_max - dz, z_max, k_ser, k_ser, k_s) == pytest.approx(0.5 * env)
    assert forces.bearing_force(z_max - 3 * dz, z_max, k_ser, k_ser, k_s) == 0.0
    # Reloading retraces the same elastic line and rejoins the envelope at z_max.
    assert forces.bearing_force(z_max, z_max, k_ser, k_ser, k_s) == pytest.approx(env)


def test_kernel_bearing_force_lies_on_elastic_line_after_peak():
    """In a full impact, every F_ms below the deepest point sits on the unloading line.

    A soft, never-crushing limiter makes the payload push the primary down again after it
    first stops, so the soil unloads and reloads along k_s (paper Fig. 4a)."""
    soft = dc.replace(LAB.limiter, k_ll_Npm=1e6, f_lim_N=1e6)
    r = penrisk.simulate(_impact(dc.replace(LAB, limiter=soft), WF34, v0=9.6))
    tr = r.trace
    z, f = tr.z_m.values, tr.F_ms_N.values
    z_hist = np.maximum.accumulate(z)
    area = math.pi * 0.1**2
    f_ms, k_s, k_ser = forces.bearing_stiffnesses(WF34.Cms, WF34.rho_kgm3, penrisk.G_EARTH,
                                                  area, WF34.E_Pa, WF34.nu, 0.1)
    fresh = z >= z_hist
    np.testing.assert_allclose(f[fresh], k_ser * z[fresh], rtol=1e-12)
    unl = ~fresh
    assert unl.sum() > 100  # the body did spring back
    expect = np.maximum(0.0, k_ser * z_hist[unl] - k_s * (z_hist[unl] - z[unl]))
    np.testing.assert_allclose(f[unl], expect, rtol=1e-9, atol=1e-6)


def test_limiter_plateau_crush_and_bottoming():
    k, f_lim, stroke, k_stop, guard = 4e6, 6000.0, 0.05, 2e8, 0.01
    c_el = f_lim / k
    # Elastic below the crush force.
    f, d, b = forces.limiter_force(0.5 * c_el, 0.0, k, f_lim, stroke, k_stop, guard)
    assert (f, d, b) == (pytest.approx(0.5 * f_lim), 0.0, False)
    # Plateau: loading beyond F_lim crushes at constant force.
    f, d, b = forces.limiter_force(c_el + 0.02, 0.0, k, f_lim, stroke, k_stop, guard)
    assert f == pytest.approx(f_lim) and d == pytest.approx(0.02) and not b
    # Unloading after crush: elastic spring-back, the crush stays (permanent).
    f, d, b = forces.limiter_force(c_el + 0.02 - 0.5 * c_el, c_el + 0.02, k, f_lim, stroke,
                                   k_stop, guard)
    assert f == pytest.approx(0.5 * f_lim) and d == pytest.approx(0.02)
    # Lifted off its seat: no force, no tension.
    f, _, _ = forces.limiter_force(0.01, c_el + 0.02, k, f_lim, stroke, k_stop, guard)
    assert f == 0.0
    # Bottomed: stroke used up, force rises along the hard stop.
    c = stroke + c_el + 1e-4
    f, d, b = forces.limiter_force(c, c, k, f_lim, stroke, k_stop, guard)
    assert b and d == stroke and f == pytest.approx(f_lim + k_stop * 1e-4)
    # Guard: the payload cannot lift more than `guard` above its seat.
    f, _, _ = forces.limiter_force(-guard - 1e-3, 0.0, k, f_lim, stroke, k_stop, guard)
    assert f == pytest.approx(-k_stop * 1e-3)


def test_kernel_limiter_plateaus_at_flim_and_crush_is_permanent():
    probe = dc.replace(LAB, limiter=dc.replace(LAB.limiter, f_lim_N=2000.0))
    r = penrisk.simulate(_impact(probe, WF34, v0=9.6))
    f_ll = r.trace.F_LL_N.values
    assert f_ll.max() == pytest.approx(2000.0, rel=1e-9)  # plateau, not beyond
    assert r.crush_mm > 5.0 and not r.bottomed
    assert r.payload_peak_g == pytest.approx(2000.0 / (LAB.m_payload_kg * 9.80665), rel=1e-9)
    c = r.trace.y_m.values - r.trace.z_m.values
    assert r.crush_mm == pytest.approx(1e3 * (c.max() - 2000.0 / LAB.limiter.k_ll_Npm), rel=1e-6)


def test_bottoming_is_flagged_and_peaks_rise():
    lim = dc.replace(LAB.limiter, f_lim_N=2000.0)
    short = penrisk.simulate(_impact(dc.replace(LAB, limiter=dc.replace(lim, stroke_m=0.005))),
                             trace=False)
    long = penrisk.simulate(_impact(dc.replace(LAB, limiter=lim)), trace=False)
    assert short.bottomed and not long.bottomed
    assert short.payload_peak_g > long.payload_peak_g * 1.5


def test_rigid_payload_reads_the_body_deceleration():
    r = penrisk.simulate(_impact(RIGID_LAB, WF34, v0=9.6))
    assert r.crush_mm == 0.0 and not r.bottomed
    assert r.payload_peak_g == pytest.approx(r.nose_peak_g, rel=1e-12)


def test_payload_pulse_matches_the_trace():
    """The kernel's level histogram agrees with the pulse width read off the trace."""
    r = penrisk.simulate(_impact(MML, MARS_DEM, v0=50.0))
    g = r.trace.payload_g.values
    t = r.trace.time.values
    above = g >= 0.5 * g.max()
    from_trace = np.sum(np.diff(t)[above[1:]])
    assert r.payload_pulse_s == pytest.approx(from_trace, rel=0.03)


# ---------------------------------------------------------------- determinism

def test_batch_results_do_not_depend_on_threads_or_split():
    import numba

    v0 = np.linspace(3.0, 10.0, 24)
    base = _impact(LAB, WF34)
    n0 = numba.get_num_threads()
    full = penrisk.simulate_batch({"v0_mps": v0}, base=base)
    try:
        numba.set_num_threads(1)
        one = penrisk.simulate_batch({"v0_mps": v0}, base=base)
    finally:
        numba.set_num_threads(n0)
    halves = [penrisk.simulate_batch({"v0_mps": part}, base=base) for part in (v0[:7], v0[7:])]
    serial = penrisk.simulate_batch({"v0_mps": v0}, base=base, parallel=False)
    for name in full:
        np.testing.assert_array_equal(full[name], one[name])
        np.testing.assert_array_equal(full[name], np.concatenate([h[name] for h in halves]))
        np.testing.assert_array_equal(full[name], serial[name])


def test_the_batch_is_dealt_to_the_threads_of_the_call():
    """run_batch runs as many lane sets as numba runs threads at the call.  The count was
    a constant of the compiled kernel, numba's thread count when it compiled:
    a kernel first compiled under NUMBA_NUM_THREADS=1 ran every later campaign from the
    disk cache in one block, on one core (a 10^6-sample Mars campaign's kernel at half
    speed), and a cache warmed on a small machine used no more cores of a larger one."""
    import numba

    from penrisk.core.layout import DEPTH_TOL, PEAK_TOL

    k = penrisk.BASELINE.kernel
    fixed = _mixed_rows(penrisk.BASELINE)[:24]
    controlled = fixed.copy()
    controlled[:, DEPTH_TOL], controlled[:, PEAK_TOL] = 1e-4, 0.01
    rows = np.vstack([fixed, controlled])
    n = len(rows)

    def run(threads=None):
        out = np.zeros((n, N_OUTPUTS))
        args = (rows, 2.0, np.full(n, -1), np.zeros((0, 1, N_TRACE)), 1, out,
                np.zeros(0, dtype=np.int64))
        return k.run_batch(*args, threads=threads), out

    n0 = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one_blocks, one = run()
    finally:
        numba.set_num_threads(n0)
    blocks, full = run()
    assert one_blocks == (1, 1)
    assert blocks == (n0, n0)  # one lane set of each kind per thread
    np.testing.assert_array_equal(one, full)
    # more lane sets than threads, to any count: which lane takes a row never changes it
    dealt, more = run(threads=5)
    assert dealt == (5, 5)
    np.testing.assert_array_equal(more, full)


def test_python_threads_take_turns_at_the_parallel_kernel():
    """run_batch releases the GIL (a campaign samples its next batch meanwhile), so it holds
    core.jit.PARALLEL_LOCK instead: two Python threads never launch numba's parallel layer
    at once, which the workqueue layer answers by aborting the process."""
    import threading

    from penrisk.core.jit import PARALLEL_LOCK

    k = penrisk.BASELINE.kernel
    rows = _mixed_rows(penrisk.BASELINE)[:8]
    out = np.zeros((len(rows), N_OUTPUTS))
    args = (rows, 2.0, np.full(len(rows), -1), np.zeros((0, 1, N_TRACE)), 1, out,
            np.zeros(0, dtype=np.int64))
    k.run_batch(*args)  # loaded or compiled before the clock matters
    expected, out[:] = out.copy(), 0.0
    with PARALLEL_LOCK:
        other = threading.Thread(target=k.run_batch, args=args)
        other.start()
        other.join(timeout=1.0)
        assert other.is_alive()  # waiting for the lock this thread holds
        assert not out.any()
    other.join(timeout=60.0)
    assert not other.is_alive()
    np.testing.assert_array_equal(out, expected)


def _mixed_rows(model, theta=()):
    """Rows that take every path of the step: lab and MML, a rigid payload, a nose-riding
    rock (the limiter crushes), one that diverges, one that bottoms."""
    rows = [penrisk.impact_row(_impact(LAB, WF34, v0=v), model, theta) for v in (3.0, 6.5, 9.6)]
    rows += [penrisk.impact_row(_impact(MML, MARS_DEM, v0=v, dt=2e-5), model, theta)
             for v in (40.0, 52.0, 60.0)]
    rows.append(penrisk.impact_row(_impact(RIGID_LAB, WF34, v0=7.0), model, theta))
    rows.append(penrisk.impact_row(dc.replace(_impact(LAB, WF34, v0=9.6), rock_diameter_m=0.1),
                                   model, theta))
    rows.append(penrisk.impact_row(_impact(dt=1e-2), model, theta))  # past the step check
    weak = dc.replace(LAB, limiter=dc.replace(LAB.limiter, f_lim_N=300.0, stroke_m=2e-3))
    rows.append(penrisk.impact_row(_impact(weak, WF34, v0=9.6), model, theta))
    rows = np.array(rows)
    # More rows than lanes, in an order that puts each kind beside every other.
    return rows[np.random.default_rng(7).integers(0, len(rows), 3 * LANES + 5)]


@pytest.mark.parametrize("effects", [(), LANE_TEST_EFFECTS],
                         ids=["baseline", "variant"])
def test_an_impact_does_not_depend_on_its_lane_neighbours_or_trace(effects):
    """The kernel advances LANES impacts per thread together (SIMD across impacts): each
    impact's outputs must be the same to the last bit alone, beside any others, in any
    lane or block, traced or not, on one thread or all."""
    model = penrisk.Model(effects)
    theta = model.param_initial
    rows = _mixed_rows(model, theta)
    k = model.kernel
    n = len(rows)
    serial = np.zeros((n, N_OUTPUTS))
    k.run_serial(rows, 2.0, serial)
    traced = np.zeros((n, N_OUTPUTS))
    k.run_batch(rows, 2.0, np.arange(n), np.zeros((n, 4, N_TRACE)), 500, traced,
                np.zeros(n, dtype=np.int64))
    parallel = np.zeros((n, N_OUTPUTS))
    k.run_batch(rows, 2.0, np.full(n, -1), np.zeros((0, 1, N_TRACE)), 1, parallel,
                np.zeros(0, dtype=np.int64))
    perm = np.random.default_rng(1).permutation(n)
    shuffled = np.zeros((n, N_OUTPUTS))
    k.run_serial(rows[perm], 2.0, shuffled)
    np.testing.assert_array_equal(serial, traced)
    np.testing.assert_array_equal(serial, parallel)
    np.testing.assert_array_equal(serial[perm], shuffled)
    for i in range(10):  # alone, beside 15 idle lanes
        alone = np.zeros((1, N_OUTPUTS))
        k.run_serial(rows[i:i + 1], 2.0, alone)
        np.testing.assert_array_equal(alone[0], serial[i])
    from penrisk.core.layout import O_BOTTOMED, O_CRUSH, O_TIMED_OUT
    assert serial[:, O_DIVERGED].any() and serial[:, O_BOTTOMED].any()
    assert (serial[:, O_CRUSH] > 0).any()
    short = np.zeros((n, N_OUTPUTS))  # t_max cut short: lanes end on the step count
    k.run_serial(rows, 0.1, short)
    short_traced = np.zeros((n, N_OUTPUTS))
    k.run_batch(rows, 0.1, np.arange(n), np.zeros((n, 4, N_TRACE)), 7, short_traced,
                np.zeros(n, dtype=np.int64))
    np.testing.assert_array_equal(short, short_traced)
    assert short[:, O_TIMED_OUT].any() and not short[:, O_TIMED_OUT].all()


@pytest.mark.parametrize("layered", [False, True], ids=["homogeneous", "layered"])
def test_idle_lanes_flag_no_event(layered):
    """Lanes without an impact (a block's tail, a batch under LANES) must not wake the scalar
    pass: an advance over idle lanes reports no event, and leaves their state put (on a
    layered variant too, whose idle lanes hold strata they never leave)."""
    from penrisk.parameters import Layer
    from penrisk.presets import DURICRUST
    model = penrisk.BASELINE
    if layered:
        model = model.for_impact(penrisk.Impact(penrisk.presets.MML, penrisk.presets.MARS_DEM,
                                                50.0, layers=(Layer(0.05, DURICRUST),)))
    k = model.kernel
    W = k.LANES
    for advance in (k._lanes_advance_fixed_weighted, k._lanes_advance_adaptive_weighted,
                    k._lanes_advance_fixed_unweighted, k._lanes_advance_adaptive_unweighted):
        S, C = np.zeros(k.N_STATE * W), np.ones(k.N_CONST * W)
        R, pulse = np.zeros((k.PROFILE_SLOT + k.N_PROFILE_SLOTS + 30) * W), np.zeros((W, 64))
        for j in range(W):
            k._lane_idle(j, S, C, R)
        before = S.copy()
        n_events, _ = advance(S, C, R, pulse)
        assert n_events == 0
        for slot in (k.S_Z, k.S_V, k.S_Y, k.S_U, k.S_DEPTH):
            np.testing.assert_array_equal(S[slot * W:(slot + 1) * W],
                                          before[slot * W:(slot + 1) * W])
        assert not pulse.any()


def test_trace_records_every_stride_and_the_end_state():
    """A trace holds the start, every ``stride``-th step and the step the impact ended on."""
    impact = _impact(v0=9.6)
    r = penrisk.simulate(impact, trace_stride=7)
    t = r.trace["time"].values
    steps = np.rint(t / impact.solver.dt_s).astype(int)
    assert steps[0] == 0 and np.all(steps[1:-1] % 7 == 0) and np.all(np.diff(steps[:-1]) == 7)
    assert steps[-1] == r.n_steps
    assert r.trace["z_m"].values.max() <= r.depth_m + 1e-12


def test_batch_equals_single_impacts():
    v0 = [4.0, 9.6]
    out = penrisk.simulate_batch({"v0_mps": v0}, base=_impact())
    for k, v in enumerate(v0):
        assert out["depth_m"][k] == penrisk.simulate(_impact(v0=v), trace=False).depth_m


# ---------------------------------------------------------------- step check, divergence

def test_too_large_step_is_refused_with_the_term_and_a_step():
    with pytest.raises(StepSizeError, match=r"(?s)hard stop .*Use dt <= .* s \(simulate: --set solver.dt_s="):
        penrisk.simulate(_impact(dt=2e-3), trace=False)


def test_friction_band_is_part_of_the_check():
    soil = dc.replace(WF34, mu=5.0, E_Pa=1e5)
    probe = dc.replace(RIGID_LAB)
    with pytest.raises(StepSizeError, match="shaft friction sign band"):
        penrisk.simulate(_impact(probe, soil, dt=5e-4), trace=False)


def test_diverged_impact_is_flagged_not_returned_as_a_number():
    """Run the kernel past the step check: the row is flagged and its outputs are NaN."""
    row = penrisk.impact_row(_impact(dt=1e-2))[None, :]
    out = np.zeros((1, N_OUTPUTS))
    penrisk.BASELINE.kernel.run_batch(row, 2.0, np.array([-1]), np.zeros((0, 1, N_TRACE)), 1,
                                      out, np.zeros(0, dtype=np.int64))
    assert out[0, O_DIVERGED] == 1.0 and np.isnan(out[0, O_DEPTH])
    assert row[0, DT] == 1e-2


# ---------------------------------------------------------------- references from the paper

def test_lab_probe_does_not_crush_at_drop_test_speeds():
    """Table 5: no crush for the 6.24 kN limiter on stone-free quartz sand (#0-#4)."""
    out = penrisk.simulate_batch({"v0_mps": [3.1, 4.3, 6.2, 9.6]}, base=_impact())
    assert np.all(out["crush_mm"] == 0.0)
    assert np.all(np.diff(out["depth_m"]) > 0)  # deeper when faster


def test_a_runaway_state_is_flagged_and_never_hangs_the_pulse_histogram():
    # A non-finite payload level once doubled the histogram's range forever (top *= 2
    # never passes inf), so a campaign sample that ran away hung the whole run.
    from penrisk.core.kernel import _pulse_add

    hist = np.zeros(8)
    assert _pulse_add.py_func(hist, 1.0, np.inf, 1e-5) == 1.0
    assert _pulse_add.py_func(hist, 1.0, np.nan, 1e-5) == 1.0 and not hist.any()
    code = ("import penrisk, warnings; warnings.simplefilter('ignore')\n"
            "from penrisk.presets import LAB, WF34\n"
            "out = penrisk.simulate_batch({'Cms': [20.0, 1e300]}, "
            "base=penrisk.Impact(LAB, WF34, 5.0))\n"
            "print(out['diverged'].values.tolist())")
    assert fresh_python(code, timeout=300) == "[False, True]"
