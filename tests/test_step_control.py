"""The step control meets the tolerances it is given, against the same impacts on a fixed
step of 1e-6 s, over every shipped probe, soil and limiter branch (crushing, bottoming, the
guard, a rigid payload, rock hits) and with effects; and it stays reproducible.

The reference is the kernel's fixed-step path, which ``test_bench`` holds against two
independent implementations (NumPy RK23 and a plain C loop, to 1e-9 m) and
``test_kernel_physics`` against closed forms and third-order convergence; the fine step is
a hundred times finer than what the step control takes.  The size knob
(``PENRISK_TEST_SIZE=full``) samples more impacts and every library effect.
"""

import dataclasses

import numpy as np
import pytest

import penrisk
from penrisk.core.layout import DEPTH_TOL, DT, F_LIM, INPUTS, M_PL, PEAK_TOL, ROCK_D, V0
from penrisk.presets import LAB, MARS_DEM, MML, SYAR, WF34
from penrisk.rows import rows_from_table

from conftest import FULL

N = 24 if FULL else 8
RNG_SEED = 13
TOLERANCES = [(1e-4, 0.01), (1e-5, 0.01)]


def _limiter(probe, **changes):
    return dataclasses.replace(probe, limiter=dataclasses.replace(probe.limiter, **changes))


GUARDED = _limiter(MML, f_lim_N=1e6, guard_m=1e-4)


def _cases():
    rng = np.random.default_rng(RNG_SEED)
    mml_v = rng.uniform(40.0, 60.0, N)
    lab_v = rng.uniform(3.0, 10.0, N)
    rock = rng.uniform(0.05, 0.4, N)
    return {
        # probe, soil, columns
        "lab/wf34": (LAB, WF34, {"v0_mps": lab_v}),
        "lab/syar": (LAB, SYAR, {"v0_mps": lab_v}),
        "lab 3.31 kN limiter (crushes)": (_limiter(LAB, f_lim_N=3310.0), WF34, {"v0_mps": lab_v}),
        "lab rigid": (dataclasses.replace(LAB, limiter=None), WF34, {"v0_mps": lab_v}),
        "mml/mars-dem": (MML, MARS_DEM, {"v0_mps": mml_v}),
        "mml rigid": (dataclasses.replace(MML, limiter=None), MARS_DEM, {"v0_mps": mml_v}),
        # a weak limiter runs out of stroke: the payload slams into the hard stop, rings,
        # lifts off and comes back onto it
        "mml bottoming": (MML, MARS_DEM, {"v0_mps": mml_v,
                                          "f_lim_N": rng.uniform(5e3, 15e3, N)}),
        # a stiff mount that never crushes, with a guard close above the seat: the payload
        # rings on it, lifts off and meets the guard
        "mml guard": (GUARDED, MARS_DEM, {"v0_mps": mml_v}),
        "mml rock hits": (MML, MARS_DEM, {"v0_mps": mml_v, "rock_diameter_m": rock,
                                          "rock_mass_kg": 2700.0 * np.pi * rock**3 / 6.0}),
    }


CASES = _cases()


def _rows(case, model=penrisk.BASELINE):
    probe, soil, cols = CASES[case]
    return rows_from_table(cols, penrisk.Impact(probe, soil, 50.0), model)


def _controlled(rows, depth_tol, peak_tol):
    r = rows.copy()
    r[:, DEPTH_TOL] = depth_tol
    r[:, PEAK_TOL] = peak_tol
    return r


def _fixed(rows, dt):
    r = rows.copy()
    r[:, DT] = dt
    r[:, DEPTH_TOL] = 0.0
    r[:, PEAK_TOL] = 0.0
    return r


def _assert_met(rows, depth_tol, peak_tol, model=penrisk.BASELINE, what="", timeouts=False,
                ref_dt=1e-6):
    """``timeouts``: impacts that time out on the fine step too (a payload still moving
    at t_max) must time out under step control as well, and are not compared."""
    got, _ = penrisk.run_rows(_controlled(rows, depth_tol, peak_tol), model=model)
    ref, _ = penrisk.run_rows(_fixed(rows, ref_dt), model=model)
    assert not got["tolerance_missed"].any(), what
    if timeouts:
        np.testing.assert_array_equal(got["timed_out"], ref["timed_out"], err_msg=what)
        keep = ~ref["timed_out"]
        got = {k: v[keep] for k, v in got.items()}
        ref = {k: v[keep] for k, v in ref.items()}
    assert not (got["diverged"] | got["timed_out"]).any(), what
    depth_err = np.abs(got["depth_m"] - ref["depth_m"])
    assert depth_err.max() <= depth_tol, (what, depth_err.max())
    for peak in ("payload_peak_g", "nose_peak_g"):
        rel = np.abs(got[peak] / ref[peak] - 1.0)
        assert rel.max() <= peak_tol, (what, peak, rel.max())
    np.testing.assert_array_equal(got["bottomed"], ref["bottomed"], err_msg=what)
    # fewer steps than the fixed 1e-5 s would take (a payload ringing on a stiff mount
    # keeps its peak in play the whole impact: about half; most cases take far fewer)
    assert got["n_steps"].mean() < 0.6 * ref["n_steps"].mean() / 10, what
    return got, ref


@pytest.mark.parametrize("depth_tol,peak_tol", TOLERANCES)
@pytest.mark.parametrize("case", list(CASES))
def test_tolerances_are_met_against_a_fine_fixed_step(case, depth_tol, peak_tol):
    _assert_met(_rows(case), depth_tol, peak_tol, what=case)


def test_the_cases_reach_the_branches_they_are_named_for():
    """The bottoming case bottoms, the guard case meets the guard, the rock case hits
    rocks that ride on the nose and rocks that are pushed aside."""
    rows = _rows("mml bottoming")
    ref, _ = penrisk.run_rows(_fixed(rows, 1e-5))
    assert ref["bottomed"].any() and not ref["bottomed"].all()
    r = penrisk.simulate(penrisk.Impact(GUARDED, MARS_DEM,
                                        float(CASES["mml guard"][2]["v0_mps"][0]),
                                        solver=penrisk.Solver(dt_s=1e-5)))
    c = r.trace["y_m"].values - r.trace["z_m"].values
    assert c.min() < -GUARDED.limiter.guard_m  # the payload lifted past the guard
    d = CASES["mml rock hits"][2]["rock_diameter_m"]
    assert (d >= MML.diameter_m).any() and (d < MML.diameter_m).any()


N_CAMPAIGN = 3000 if FULL else 300


@pytest.mark.parametrize("depth_tol", [1e-4, 1e-5])
def test_tolerances_are_met_over_the_mars_campaign_samples(depth_tol):
    """The shipped Mars campaign's own samples (four terrains, three soil classes, rock
    hits, bottomed limiters, payloads rattling between the hard stop and the guard, probes
    buried in soft drift), at its tolerances and at the default ones.  Sized to show the
    hard cases: before the Lawson step, at LOCAL_TOL_FRACTION 0.1, 3 and 7 of 3000 samples
    missed the depth tolerance by up to 10 %; with it, 10 000 samples stay within 0.29 and
    0.60 of it (on homogeneous ground, at 1e-4 and 1e-5 m)."""
    from penrisk.campaign.config import load_campaign
    from penrisk.campaign.engine import sample_rows

    cfg = load_campaign(penrisk.campaign.shipped_campaign_path("mml_mars_reference"))
    sample = sample_rows(cfg, 0, N_CAMPAIGN)
    assert sample.sampled["rock_hit"].any()
    bottomed = 0
    for group in sample.groups:  # homogeneous ground, and each layered variant
        # A fixed step across a layer boundary errs by the jump there times the step: at
        # 1e-6 s, 1e-5 m on a probe meeting ice (against 5e-7 s), where the step control
        # ends its steps at the boundary; on layered ground the reference is 1e-7 s.
        layered = group.model.profile_layers is not None
        got, ref = _assert_met(group.rows, depth_tol, 0.01, model=group.model, timeouts=True,
                               ref_dt=1e-7 if layered else 1e-6,
                               what=f"mml_mars_reference at {depth_tol} ({group.model!r})")
        bottomed += got["bottomed"].sum()
    assert bottomed > 0.1 * N_CAMPAIGN  # the hard cases are in the sample


def _campaign_samples(samples):
    """The Mars campaign's rows of ``samples`` (index: (impact speed, rock diameter)), all
    on homogeneous ground, checked against the values they were picked at; and their
    model."""
    from penrisk.campaign.config import load_campaign
    from penrisk.campaign.engine import sample_rows

    cfg = load_campaign(penrisk.campaign.shipped_campaign_path("mml_mars_reference"))
    rows = []
    for i, (v0, rock) in samples.items():
        (group,) = [g for g in sample_rows(cfg, i, i + 1).groups if len(g.rows)]
        assert group.model.profile_layers is None  # homogeneous ground
        assert group.rows[0, V0] == pytest.approx(v0, abs=1e-4), i
        assert group.rows[0, ROCK_D] == pytest.approx(rock, abs=1e-4), i
        rows.append(group.rows)
    return np.concatenate(rows), group.model


RATTLING_SAMPLES = {  # sample index: (impact speed [m/s], rock diameter [m])
    618074: (58.7488, 0.2134), 819458: (55.5365, 0.3259), 834325: (48.3106, 0.3521),
    616675: (57.1507, 0.4428), 569750: (58.9684, 0.3248), 213117: (47.5096, 0.2811),
    830535: (54.8844, 0.3331), 487347: (57.2531, 0.5185), 799790: (59.3681, 0.3125),
    923271: (54.7856, 0.4736), 954848: (52.4650, 0.2887), 239787: (57.6876, 0.4914)}
"""Of the Mars campaign's first 10^6 samples, the rock hits on homogeneous ground whose
depths were farthest from a 1e-6 s step at 1e-4 m (before USED_STROKE_TOL_SHARE), with
what they sampled: a change of the campaign's sampling that picks other impacts must
find its worst ones again."""


def test_the_campaigns_worst_rattling_rock_hits_meet_the_tolerance():
    """Rock hits whose bottomed payload rattles between the hard stop and the guard pass
    each contact's error on to the next.  These are the worst of the 117 000 such samples
    in the campaign's first 10^6 (rows depend only on the seed and their index): with the
    full local tolerance on a used stroke, 8 of them missed 1e-4 m by 1.12-1.82 tolerances,
    unflagged (test_tolerances_are_met_over_the_mars_campaign_samples, at 3000 samples,
    never met one)."""
    rows, model = _campaign_samples(RATTLING_SAMPLES)
    got, _ = _assert_met(rows, 1e-4, 0.01, model=model, what="rattling rock hits")
    assert got["bottomed"].all() and (rows[:, ROCK_D] > 0.0).all()


SOFT_STOP_SAMPLES = {  # sample index: (impact speed [m/s], rock diameter [m])
    160911: (56.5548, 0.0), 55479: (40.8509, 0.2076), 156902: (41.3118, 0.2125),
    18013: (54.0506, 0.0)}
"""Of the Mars campaign's first 200 000 samples, the bottomed impacts on homogeneous ground
whose payload peaks at 1e-4 m and 1 % were farthest from the same impacts at 1e-7 m
before the second pass (1.4-3.2 tolerances, unflagged; held here against a 1e-6 s step):
payloads pressed onto the hard stop, or only just reaching it, whose peak takes all of the
compression's drift since the impact on the stop's stiffness (docs/model/numerics.md, "A
second pass for a payload pressed onto its stop")."""


def test_payloads_meeting_the_hard_stop_softly_meet_the_peak_tolerance():
    """The payload's peak on its hard stop when the stroke runs out after a long crush: a
    micrometre of drift in the compression since the impact is 3 % of the peak there.
    One pass of the step control missed these four by 1.4-3.2 tolerances; the kernel's
    second pass, at a tolerance its drift bound picks, must bring them within one."""
    from penrisk.core.layout import N_OUTPUTS, O_NSTEPS

    rows, model = _campaign_samples(SOFT_STOP_SAMPLES)
    rows = _controlled(rows, 1e-4, 0.01)
    # the first pass alone: these are what its drift bound picks for a second
    kernel = model.kernel
    first = np.empty((len(rows), N_OUTPUTS))
    kernel.run_serial_adaptive(rows, 2.0, first)
    picked = []
    kernel.soft_stop_pass(rows, first.copy(), lambda tight, again, redo: picked.append(
        (again.copy(), tight[:, DEPTH_TOL].copy())))
    (again, tightened), = picked
    np.testing.assert_array_equal(again, np.arange(len(rows)))
    assert (tightened < 1e-4).all() and (tightened >= 1e-6).all()
    got, ref = _assert_met(rows, 1e-4, 0.01, model=model,
                           what="soft contacts with the hard stop")
    # every peak is set on the stop: above the crush force, which caps the plateau
    crush_g = rows[:, F_LIM] / (rows[:, M_PL] * 9.80665)
    assert got["bottomed"].all() and (ref["payload_peak_g"] > crush_g).all()
    # the result counts the steps of both passes
    assert (got["n_steps"] > first[:, O_NSTEPS]).all()
    # one thread, no trace (run_serial: dask's workers, a trace's sizing) takes it too
    serial, _ = penrisk.run_rows(rows, model=model, parallel=False)
    for name in ("depth_m", "payload_peak_g", "n_steps", "tolerance_missed"):
        np.testing.assert_array_equal(serial[name], got[name], err_msg=name)
    # and the trace is the second pass's: it tops out at the result's peak
    _, (trace,) = penrisk.run_rows(rows, model=model, trace_rows=[0])
    assert float(trace["payload_g"].max()) == pytest.approx(got["payload_peak_g"][0], rel=1e-3)

    # The planar model takes the same pass, on its scalar loop's step control: the same
    # impacts at zero angles, against its own fixed 1e-6 s step.  (One pass missed 18013
    # by 1.5 %.  On the planar step 160911 stops short of the stop by micrometres, which
    # the fine step does not: its peak is the crush force, 0.7 % off, and not picked.)
    from penrisk.core.planar import P_DEPTH_TOL, P_DT, P_PEAK_TOL
    from penrisk.planar import params_from_rows, run_planar_rows

    params = params_from_rows(rows, {}, 30.0)
    planar = run_planar_rows(params)
    fine = params.copy()
    fine[:, P_DEPTH_TOL], fine[:, P_PEAK_TOL], fine[:, P_DT] = 0.0, 0.0, 1e-6
    planar_ref = run_planar_rows(fine)
    rel = np.abs(planar["payload_peak_g"] / planar_ref["payload_peak_g"] - 1.0)
    assert rel.max() <= 0.01, rel
    assert not planar["tolerance_missed"].any()
    # the three the planar first pass leaves bottomed softly took the second pass, and
    # 160911 (not bottomed on it) only the first: the planar loop run raw, one pass
    from penrisk.core.planar import N_PLANAR_OUTPUTS
    from penrisk.core.planar import O_NSTEPS as P_O_NSTEPS
    from penrisk.core.planar import O_PAYLOAD_G as P_O_PAYLOAD_G

    one_pass = np.zeros((len(params), N_PLANAR_OUTPUTS))
    penrisk.BASELINE.planar.integrate_batch(params, one_pass, 1)
    assert planar["n_steps"][0] == one_pass[0, P_O_NSTEPS]
    assert (planar["n_steps"][1:] > one_pass[1:, P_O_NSTEPS]).all()
    one_rel = np.abs(one_pass[1:, P_O_PAYLOAD_G] / planar_ref["payload_peak_g"][1:] - 1.0)
    assert (one_rel > rel[1:]).all()


def test_the_second_pass_flags_what_it_cannot_mend():
    """penrisk.core.stop_pass on numbers worked by hand: the bound, the tightened tolerance
    and its floor, the merge, and the flag where a second pass did not run or its bound
    still misses."""
    from penrisk.core import stop_pass as sp

    # MML: k_stop 8.1667e8 N/m, 10 kg payload, peak at its 24.5 kN crush force
    crush_g = 24500.0 / (10.0 * 9.80665)
    bound = sp.peak_error_bound(np.array([8.1667e8]), np.array([10.0]), np.array([1e-4]),
                                np.array([crush_g]))
    assert bound[0] == pytest.approx(8.1667e8 * 0.05 * 1e-4 / 24500.0, rel=1e-12)  # 0.167
    np.testing.assert_allclose(sp.tightened_tolerance(np.array([1e-4]), np.array([0.01]),
                                                      bound), [1e-4 * 0.5 * 0.01 / bound[0]])
    # a peak tolerance of 0 cannot be met by any drift: the floor, then a flag
    assert sp.tightened_tolerance(np.array([1e-4]), np.array([0.0]), bound)[0] == 1e-4 * 0.01
    # picked: controlled, bottomed, neither diverged nor timed out, bound over peak_tol
    picked = sp.second_pass_rows(np.array([1e-4, 0.0, 1e-4, 1e-4, 1e-4, 1e-4]),
                                 np.full(6, 0.01), np.array([0.2, 0.2, 0.2, 0.2, 0.2, 0.005]),
                                 np.array([1.0, 1.0, 0.0, 1.0, 1.0, 1.0]),
                                 np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
                                 np.array([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]))
    np.testing.assert_array_equal(picked, [0])
    # the merge: columns (n_steps, n_rejected, dt_min, dt_max, missed) = (0, 1, 2, 3, 4)
    out = np.array([[100.0, 10.0, 1e-6, 1e-4, 0.0, 7.0]] * 3)
    redo = np.array([[200.0, 20.0, 2e-6, 5e-5, 0.0, 8.0],
                     [300.0, 30.0, 5e-7, 2e-4, 0.0, 9.0],
                     [np.nan] * 6])  # a row the second pass did not run
    sp.merge_second_pass(out, np.arange(3), redo, np.array([False, True, False]),
                         (0, 1, 2, 3, 4))
    np.testing.assert_array_equal(out, [[300.0, 30.0, 1e-6, 1e-4, 0.0, 8.0],
                                        [400.0, 40.0, 5e-7, 2e-4, 1.0, 9.0],
                                        [100.0, 10.0, 1e-6, 1e-4, 1.0, 7.0]])


EFFECTS = (list(penrisk.effects.LIBRARY) if FULL else ["nose_ogive", "depth_hardening"])


@pytest.mark.parametrize("effect", EFFECTS)
def test_tolerances_are_met_with_an_effect(effect):
    model = penrisk.Model([effect])
    for case in ("lab/wf34", "mml/mars-dem"):
        _assert_met(_rows(case, model)[: max(4, N // 2)], 1e-4, 0.01, model=model,
                    what=f"{effect} on {case}")


def test_the_error_falls_with_the_tolerance():
    rows = np.vstack([_rows("lab/wf34")[:4], _rows("mml/mars-dem")[:4]])
    ref, _ = penrisk.run_rows(_fixed(rows, 1e-6))
    errs, steps = [], []
    for tol in (1e-3, 1e-4, 1e-5, 1e-6):
        got, _ = penrisk.run_rows(_controlled(rows, tol, 0.01))
        errs.append(np.abs(got["depth_m"] - ref["depth_m"]).max())
        steps.append(got["n_steps"].mean())
        assert errs[-1] <= tol
    assert steps == sorted(steps)  # a tighter tolerance takes more steps
    assert errs[-1] < errs[0] / 10


def test_work_energy_balance_holds_under_step_control():
    rows = np.vstack([_rows(c)[:3] for c in CASES])
    got, _ = penrisk.run_rows(_controlled(rows, 1e-5, 0.01))
    assert np.abs(got["energy_residual"]).max() < 1e-5


def test_results_do_not_depend_on_threads_order_or_batch():
    """Each impact takes its own steps whatever its lane, its neighbours, the block it is
    dealt to and the thread count: bit for bit."""
    rows = _controlled(np.vstack([_rows(c) for c in CASES]), 1e-4, 0.01)
    a, _ = penrisk.run_rows(rows, parallel=True)
    b, _ = penrisk.run_rows(rows, parallel=False)
    perm = np.random.default_rng(0).permutation(len(rows))
    c, _ = penrisk.run_rows(rows[perm], parallel=True)
    # a batch mixing fixed-step rows in changes nothing for the controlled ones
    mixed = np.vstack([rows, _fixed(rows[:5], 1e-5)])
    d, _ = penrisk.run_rows(mixed, parallel=True)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        np.testing.assert_array_equal(a[k][perm], c[k], err_msg=k)
        np.testing.assert_array_equal(a[k], d[k][: len(rows)], err_msg=k)


def test_a_tolerance_below_reach_is_flagged_not_silently_missed():
    # 1e-15 m cannot be met by steps of 1e-8 s (the floor) on this impact's events
    r = penrisk.simulate(penrisk.Impact(LAB, WF34, 5.0, solver=penrisk.Solver(
        depth_tol_m=1e-15, t_max_s=0.2)), trace=False)
    assert r.tolerance_missed
    ok = penrisk.simulate(penrisk.Impact(LAB, WF34, 5.0), trace=False)
    assert not ok.tolerance_missed


def test_a_step_alone_is_a_fixed_step_and_the_result_says_which_steps_were_taken():
    fixed = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, 50.0, solver=penrisk.Solver(dt_s=1e-5)),
                             trace=False)
    assert fixed.dt_min_s == fixed.dt_max_s == 1e-5 and fixed.n_rejected == 0
    ctrl = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, 50.0), trace=True)
    assert ctrl.dt_min_s < ctrl.dt_max_s and ctrl.n_steps < fixed.n_steps / 4
    # the trace holds every accepted step, on its own times, and the quarters of each
    from penrisk.core.kernel import TRACE_INSIDE
    t = ctrl.trace["time"].values
    assert len(t) == TRACE_INSIDE * ctrl.n_steps + 1
    ends = t[::TRACE_INSIDE]
    np.testing.assert_allclose(np.diff(ends).min(), ctrl.dt_min_s, rtol=1e-9)
    np.testing.assert_allclose(t[-1], ctrl.t_stop_s, rtol=1e-12)
    np.testing.assert_allclose(np.diff(t).reshape(-1, TRACE_INSIDE),
                               np.repeat(np.diff(ends)[:, None] / TRACE_INSIDE, TRACE_INSIDE, 1),
                               rtol=1e-6)
    # the records inside the steps lie on the solution: a fine fixed step's trace there
    fine = penrisk.simulate(penrisk.Impact(MML, MARS_DEM, 50.0, solver=penrisk.Solver(dt_s=1e-6)))
    tf = fine.trace["time"].values
    for q, tol in (("z_m", 2e-5), ("payload_g", 0.01 * ctrl.payload_peak_g)):
        want = np.interp(t, tf, fine.trace[q].values)
        assert np.abs(ctrl.trace[q].values - want).max() <= tol, q


def test_solver_settings_are_checked():
    with pytest.raises(penrisk.ParameterError, match="peak_rel_tol"):
        penrisk.Solver(peak_rel_tol=2.0).validate()
    with pytest.raises(penrisk.ParameterError, match="depth_tol_m"):
        penrisk.Solver(depth_tol_m=-1.0).validate()
    assert penrisk.Solver().adaptive and not penrisk.Solver(dt_s=1e-5).adaptive
    assert penrisk.Solver(dt_s=2e-6, depth_tol_m=1e-4).adaptive  # a first step, then control
    rows = _rows("lab/wf34")[:1]
    rows[0, PEAK_TOL] = 0.0
    with pytest.raises(penrisk.ParameterError, match="peak_rel_tol"):
        penrisk.rows.validate_rows(rows)
    assert INPUTS.index("depth_tol_m") == DEPTH_TOL


def test_a_stop_inside_a_step_ends_the_impact_there():
    """A rock-hit Mars sample whose payload, bottomed, strikes its hard stop on the
    rebounding body: for a moment both bodies stop moving down (the end of the impact,
    MODEL.md), then the payload bounces.  The fine fixed step samples that moment; a
    step under step control that jumped it let the payload rattle on for 35 ms more and
    read a late nose peak of 624 g against the true 388 g."""
    base = penrisk.Impact(MML, MARS_DEM, 50.0)
    row = rows_from_table({k: [v] for k, v in {
        "v0_mps": 57.55038506655233, "rho_kgm3": 1241.7385470676948,
        "E_Pa": 6388603.930913698, "K0": 0.7315877818205623, "Cd": 0.9106280289751021,
        "Cms": 28.335591214032302, "rock_diameter_m": 0.20626230295530326,
        "rock_mass_kg": 12.405719968735971}.items()}, base=base)
    ref, _ = penrisk.run_rows(_fixed(row, 1e-6))
    got, _ = penrisk.run_rows(_controlled(row, 1e-4, 0.01))
    assert ref["bottomed"][0] and ref["t_stop_s"][0] == pytest.approx(0.0961, abs=1e-4)
    assert got["t_stop_s"][0] == pytest.approx(ref["t_stop_s"][0], abs=1e-4)
    assert got["nose_peak_g"][0] == pytest.approx(ref["nose_peak_g"][0], rel=0.01)
    assert got["payload_peak_g"][0] == pytest.approx(ref["payload_peak_g"][0], rel=0.01)


# ---- the Lawson step (docs/model/numerics.md, "The limiter's oscillation, integrated exactly")

def test_lawson_turns_are_the_oscillators_flow():
    """The rotation's series against libm's cos and sin, at the stages' times, over every
    turn a step may take (and free flight, w = 0)."""
    from penrisk.core.kernel import LAWSON_TURN_MAX, lawson_turns
    for w2 in (0.0, 1.0, 2.45e6, 1.2e8):
        om = np.sqrt(w2)
        h_max = LAWSON_TURN_MAX / om if om else 1e-3
        for h in np.linspace(0.0, h_max, 9)[1:]:
            got = lawson_turns(w2, h)
            for (c, s), t in zip(zip(got[0::2], got[1::2]), (h / 2, 3 * h / 4, h)):
                assert abs(c - np.cos(om * t)) <= 1.5e-15, (w2, h, t)
                want = np.sin(om * t) / om if om else t
                assert abs(s - want) <= 1.5e-15 * t, (w2, h, t)


def _one_step(exponential, h, c0=1.2e-3):
    """One step of two bodies in free space (no soil, no gravity) joined by the limiter's
    elastic range, from rest at the compression ``c0``: the relative motion is
    ``c0 cos(w t)``, the centre of mass stays put (the branch's equilibrium, ``c_s`` of
    rk23_step's ``lawson``, is ``c = 0``: no force at no compression)."""
    from penrisk.core.kernel import rk23_step
    m_prim, m_pl, k_ll, f_lim = 20.0, 10.0, 1.6e7, 24500.0  # c0 < f_lim / k_ll: elastic
    m_tot = m_prim + m_pl
    f_prim = m_prim / m_tot
    w2 = k_ll * (1.0 / m_prim + 1.0 / m_pl)
    z0, y0 = -(1.0 - f_prim) * c0, f_prim * c0
    a1, b1 = k_ll * c0 / m_prim, -k_ll * c0 / m_pl
    out = rk23_step(z0, 0.0, y0, 0.0, a1, b1, 0.0, 0.0, 0.0, c0, h, np.zeros(len(INPUTS)),
                    (0, 0, 1), False, 1.0 / m_prim, m_pl, 1.0 / m_pl, 1.0 / m_tot, 0.0,
                    (0.0, 0.0, 1e7, 0.0, 0.0), 1.0, k_ll, f_lim, 0.1, 50 * k_ll, 0.01, True,
                    exponential, (w2 if exponential else 0.0, 1.0 / w2, f_prim, 0.0))
    om = np.sqrt(w2)
    c, w = c0 * np.cos(om * h), -c0 * om * np.sin(om * h)
    exact = (-(1.0 - f_prim) * c, -(1.0 - f_prim) * w, f_prim * c, f_prim * w)
    return np.array(out[:4]), np.array(exact), np.array(out[10:14]), om


@pytest.mark.parametrize("turn", [0.1, 0.5, 1.0])
def test_a_lawson_step_follows_the_limiters_oscillation_exactly(turn):
    """On the limiter's linear branch the Lawson step is the oscillator's exact flow, to
    rounding, and its error estimate says so; the plain tableau misses by RK23's
    (w h)^4 / 24 (which the step control used to spend its steps on)."""
    _, _, _, om = _one_step(True, 1e-5)
    h = turn / om
    got, exact, err, _ = _one_step(True, h)
    scale = np.array([1.2e-3, 1.2e-3 * om, 1.2e-3, 1.2e-3 * om])
    assert np.all(np.abs(got - exact) <= 1e-14 * scale), (got - exact) / scale
    assert np.all(np.abs(err) <= 1e-14 * scale), err / scale
    plain, _, plain_err, _ = _one_step(False, h)
    miss = np.abs(plain - exact) / scale
    assert miss.max() > 0.1 * turn**4 / 24, miss


def test_a_crushing_limiter_retries_no_step_for_its_plateau():
    """On the crush plateau the payload's offset from its seat, ``e = c - delta``, sits at
    the end of the elastic range ``c_el`` to rounding (1e-15 m either side).  The kink test
    once read that as a crossing a quarter into the step and retried the step to a quarter
    of itself: 7 times in this impact, 13 per Mars campaign sample.  Driven pass by pass
    through the kernel's own lane loop, no kink retry may be placed at the plateau."""
    from penrisk.core.layout import N_OUTPUTS, N_TRACE

    k = penrisk.BASELINE.kernel
    W = k.LANES
    impact = penrisk.Impact(MML, MARS_DEM, 50.0,
                            solver=penrisk.Solver(depth_tol_m=1e-4, peak_rel_tol=0.01))
    rows = penrisk.impact_row(impact)[None, :]
    index, slot, traces = np.arange(1), np.full(1, -1), np.zeros((0, 1, N_TRACE))
    out, trace_len = np.zeros((1, N_OUTPUTS)), np.zeros(0, dtype=np.int64)
    taken = np.zeros(1, dtype=np.int64)  # the position of the next impact to take
    S, C, R, pulse, lane_k, lane_slot, lane_rec, no_trace, active = k._lanes_start(
        rows, index, 2.0, slot, traces, 1, taken)
    c_el, stroke = C[k.C_CEL * W], C[k.C_STROKE * W]
    on_plateau = at_plateau = 0
    while active > 0:
        delta = S[k.S_DELTA * W]
        e = S[k.S_Y * W] - S[k.S_Z * W] - delta
        # (1e-10 c_el: far below any step's change of e, 100 times the rounding seen)
        crushing = (abs(e - c_el) < 1e-10 * c_el and S[k.S_U * W] > S[k.S_V * W]
                    and 0.0 < delta < stroke)
        n_events, _ = k._lanes_advance_adaptive_weighted(S, C, R, pulse)
        on_plateau += crushing
        # a kink retry whose switching function starts within rounding of c_el
        at_plateau += (crushing and S[k.S_RETRY * W] == 1.0
                       and abs(S[k.S_SW0 * W]) < 1e-10 * c_el)
        if n_events:
            active = k._lanes_events(rows, index, 2.0, out, slot, traces, 1, trace_len, S, C,
                                     R, pulse, lane_k, lane_slot, lane_rec, no_trace, taken,
                                     active)
    serial = np.zeros((1, N_OUTPUTS))
    k.run_serial(rows, 2.0, serial)
    np.testing.assert_array_equal(out, serial)  # the kernel's own loop, pass by pass
    assert on_plateau >= 5, on_plateau  # the limiter crushes over several steps
    assert at_plateau == 0, f"{at_plateau} steps retried for the crush plateau's rounding"


@pytest.mark.parametrize("cd, cdd", [(0.0, 100.0), (0.1, 10.0), (0.05, 200.0)])
def test_a_foreseen_landing_on_the_seat_is_placed_at_or_just_past_it(cd, cdd):
    """A payload falling back onto its seat closes the gap ``-e`` along a convex quadratic
    (``cdd > 0``: the primary decelerates under it).  The foresight must end the step at
    or just past the landing, whose time is the quadratic's root here (by the quadratic
    formula, not by the kernel): the chord of the quadratic alone lands short, and every
    step that ended there met the kink again in the next (docs/model/numerics.md)."""
    k = penrisk.BASELINE.kernel
    e0, h = -1e-4, 2e-3  # a 0.1 mm gap, a 2 ms step
    t_land = (-cd + np.sqrt(cd * cd - 2.0 * cdd * e0)) / cdd
    assert 0.0 < t_land < h
    c_el, guard, k_ll = 1.5e-3, 0.01, 1.6e7  # the kink error large: the seat is foreseen
    th = k._foreseen_kink(0.0, e0, cd, cdd, h, c_el, guard, k_ll, k_ll, 1e8, 1e9)
    e1 = e0 + h * (cd + 0.5 * h * cdd)
    chord = e0 / (e0 - e1)
    assert chord * h < t_land  # what the foresight took before: short
    # At or past it (the tangent of a convex approach), and at most half as far from it as
    # the chord: 0.21, 0.002 and 0.29 of the chord's miss in these three cases (the nearer
    # to straight, the nearer to exact); a kink error still too large there is a retry's.
    miss = t_land - chord * h
    assert t_land <= th * h <= t_land + 0.5 * miss, (th * h, t_land)
    if cdd * h < 0.5 * cd:  # nearly straight (the second case)
        assert th * h - t_land < 0.01 * miss
    # no landing within the step: nothing foreseen
    assert k._foreseen_kink(0.0, e0, cd, cdd, 0.5 * t_land, c_el, guard, k_ll, k_ll, 1e8,
                            1e9) == 2.0
