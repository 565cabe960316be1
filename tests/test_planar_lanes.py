"""The planar step on the kernel's lanes (penrisk.core.planar_lanes, issue 11).

The lanes run the scalar loop's laws (the same functions, in select form) in the same
order of operations, so the test of them is exact: every output of every impact equal to
:func:`penrisk.core.planar.integrate`'s, to the bit, over impacts that take each way an
impact can end on the lanes (at rest, ricochet, timed out, its payload bottomed, given
back to the scalar loop).  The scalar loop itself is held to the physics (energy balance,
mirror symmetry, the vertical limit, a fine fixed step) in tests/test_planar.py.
"""

import numpy as np
import pytest

import penrisk
from penrisk.core import layout as L
from penrisk.core import planar as core
from penrisk.planar import LANES_MIN, params_from_rows, run_planar_rows
from penrisk.presets import LAB, MARS_DEM, MML, WF34
from penrisk.rows import on_fixed_step
from penrisk.simulate import rows_from_table

O = core.PLANAR_OUTPUTS


def _scalar(params):
    out = np.zeros((len(params), core.N_PLANAR_OUTPUTS))
    empty = np.zeros((0, core.N_PLANAR_TRACE))
    integrate = penrisk.BASELINE.planar.integrate  # the scalar loop the lanes are built on
    for i in range(len(params)):
        integrate(params[i], out[i], empty, 0)
    return out


def _impacts(n=24, seed=11, dt=1e-5):
    """``2 n`` fixed-step planar impacts: the Micro Mars Lander on Mars DEM soil and the lab
    probe on WF 34 sand, at random angles, pitch rates and slopes; every fifth payload
    rigid, a few limiters with 2 mm of stroke (they bottom), three paths near grazing
    (they ricochet), the last two cut at 10 ms (they time out)."""
    rng = np.random.default_rng(seed)
    mml = rows_from_table({"v0_mps": rng.uniform(40, 60, n)}, penrisk.Impact(MML, MARS_DEM, 50.0))
    lab = rows_from_table({"v0_mps": rng.uniform(3, 10, n)}, penrisk.Impact(LAB, WF34, 5.0))
    rows = np.vstack([on_fixed_step(mml, dt), on_fixed_step(lab, dt)])
    m = len(rows)
    rows[::5, L.HAS_LL] = 0.0
    rows[1:n:6, L.STROKE] = 2e-3
    angles = {"path_angle_deg": rng.uniform(-40, 40, m), "attack_deg": rng.uniform(-25, 25, m),
              "pitch_rate_dps": rng.uniform(-90, 90, m), "slope_deg": rng.uniform(-15, 15, m)}
    angles["path_angle_deg"][:3] = [75.0, -80.0, 85.0][:m]
    phi = np.r_[np.full(n, MARS_DEM.phi_deg), np.full(n, WF34.phi_deg)]
    params = params_from_rows(rows, angles, phi, t_max_s=2.0)
    params[-2:, core.P_T_MAX] = 0.01
    return np.ascontiguousarray(params)


def test_the_lanes_give_the_scalar_loops_results_to_the_bit():
    params = _impacts()
    lanes = penrisk.BASELINE.planar_lanes
    assert lanes.lane_rows(params).all()
    out = np.zeros((len(params), core.N_PLANAR_OUTPUTS))
    # dealt to three lane sets, more than CI's threads: the deal never changes a result
    given_back = lanes.run_lanes_batch(params, np.arange(len(params)), out, 3)
    ref = _scalar(params)
    assert given_back == 0
    differ = [name for k, name in enumerate(O) if not np.array_equal(out[:, k], ref[:, k])]
    assert not differ, f"the lanes differ from the scalar loop in {differ}"
    # every way an impact ends on the lanes was taken (more impacts than lanes: they refill)
    assert len(params) > lanes.LANES
    for flag in ("ricochet", "bottomed", "timed_out"):
        assert ref[:, O.index(flag)].sum() >= 1, flag
    at_rest = (ref[:, O.index("ricochet")] == 0) & (ref[:, O.index("timed_out")] == 0)
    assert at_rest.sum() >= 30
    assert (ref[:, O.index("payload_pulse_s")] > 0).all()
    assert (np.abs(ref[:, O.index("tilt_rad")]) > 1e-3).sum() >= 40  # off vertical


def test_zero_angles_on_the_lanes_are_the_scalar_loops_too():
    params = _impacts(n=8, seed=3)
    for k in (core.P_GAMMA, core.P_THETA, core.P_OMEGA, core.P_SLOPE, core.P_GX):
        params[:, k] = 0.0
    lanes = penrisk.BASELINE.planar_lanes
    out = np.zeros((len(params), core.N_PLANAR_OUTPUTS))
    lanes.run_lanes(params, np.arange(len(params)), out)
    np.testing.assert_array_equal(out, _scalar(params))
    assert (out[:, O.index("tilt_rad")] == 0.0).all()
    assert (out[:, O.index("lateral_m")] == 0.0).all()


def test_a_lane_past_the_small_turns_range_goes_back_to_the_scalar_loop():
    # 200 000 deg/s of pitch on a step of 1e-4 s: a step turns 0.35 rad, past the series'
    # 0.1, which only the scalar loop's libm takes
    params = _impacts(n=2, seed=5, dt=1e-4)
    params[0, core.P_OMEGA] = np.radians(200_000.0)
    lanes = penrisk.BASELINE.planar_lanes
    out = np.zeros((len(params), core.N_PLANAR_OUTPUTS))
    assert lanes.run_lanes(params, np.arange(len(params)), out) == 1
    np.testing.assert_array_equal(out, _scalar(params))


def test_run_planar_rows_sends_only_what_the_lanes_run_to_them():
    params = _impacts(n=12, seed=7)
    # step control, a rock riding on the nose: the scalar loop's
    params[0, core.P_DEPTH_TOL] = 1e-4
    params[0, core.P_PEAK_TOL] = 0.01
    params[1, core.P_ROCK_L] = 0.05
    params[1, core.P_ROCK_W] = 0.1
    lanes = penrisk.BASELINE.planar_lanes
    on = lanes.lane_rows(params)
    assert not on[0] and not on[1] and on[2:].all() and on.sum() >= LANES_MIN
    ref = _scalar(params)
    for parallel in (True, False):
        res = run_planar_rows(params, parallel=parallel)
        np.testing.assert_array_equal(res["depth_m"], ref[:, O.index("depth_m")])
        np.testing.assert_array_equal(res["n_steps"], ref[:, O.index("n_steps")])
        np.testing.assert_array_equal(res["payload_pulse_s"], ref[:, O.index("payload_pulse_s")])


def test_a_model_with_effects_keeps_its_planar_impacts_on_the_scalar_loop():
    model = penrisk.Model(["rate_strength"])
    assert model.planar_lanes is None
    assert penrisk.BASELINE.planar_lanes is penrisk.Model().planar_lanes


@pytest.mark.parametrize("width", [0, 3])
def test_lane_rows_reads_the_profile_and_step_of_each_row(width):
    params = _impacts(n=1, seed=1)
    if width:  # a layered row: its strata count is read, never past its end
        params = np.hstack([params, np.zeros((len(params), width))])
        params[0, core.P_NSTRATA] = 2.0
    on = penrisk.BASELINE.planar_lanes.lane_rows(params)
    assert on.tolist() == ([False, True] if width else [True, True])
